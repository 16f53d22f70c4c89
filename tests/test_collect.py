"""Data collection, the trajectory dataset and its split, training windows, the training loop's
resumption, and the collect -> train-predictor -> eval-predictor CLI end to end."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from trainers.common.env_spec import EnvSpec
from trainers.predictor.collect import (
    CollectArgs,
    collect,
    hit_codes,
    make_behaviour_policy,
    plan_shards,
)
from trainers.predictor.config import TrainPredictorArgs
from trainers.predictor.dataset import (
    NOISY_FLAG,
    STEP_ARRAYS,
    ScanWindows,
    TrajectoryDataset,
    hit_classes,
    scans_from_storage,
    scans_to_storage,
    split_trajectories,
)
from uncertain_crowd.core.geometry import CircleObstacle, Wall
from uncertain_crowd.core.layout import Layout
from uncertain_crowd.core.lidar import HitKind

torch.set_num_threads(1)
ROOT = Path(__file__).resolve().parents[1]
TINY_ENV = {"world_size": "6.0", "min_start_goal_distance": "2.0", "n_beams": "24"}


def tiny_args(out: Path, episodes: int = 3, seed: int = 0, **kw) -> CollectArgs:
    env = dict(scenario="random", n_robots=3, max_cycles=30, env_options=dict(TINY_ENV))
    env.update({k: kw.pop(k) for k in ("scenario", "n_robots", "max_cycles", "env_options")
                if k in kw})
    opts = dict(policies=("goal_seeker",), episodes=episodes, seed=seed, episodes_per_shard=1,
                progress=False)
    opts.update(kw)
    return CollectArgs(out=out, env=EnvSpec(**env), **opts)


def load_all(root: Path) -> dict[tuple[int, int], dict[str, np.ndarray]]:
    data = TrajectoryDataset(root)
    out = {}
    for j, t in enumerate(data.trajectories):
        key = (int(t["episode"]), int(t["robot"]))
        assert key not in out, f"trajectory {key} stored twice"
        out[key] = data.trajectory(j)
    return out


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("data") / "d"
    collect(tiny_args(root, episodes=4, n_robots=4))
    return root


# ---------------------------------------------------------------------------------- collection
def test_collection_is_deterministic(tmp_path):
    collect(tiny_args(tmp_path / "a", episodes=2))
    collect(tiny_args(tmp_path / "b", episodes=2))
    collect(tiny_args(tmp_path / "c", episodes=2, seed=1))
    a, b, c = (load_all(tmp_path / x) for x in "abc")
    assert a.keys() == b.keys() == {(e, r) for e in range(2) for r in range(3)}
    for key in a:
        for name in STEP_ARRAYS:
            assert np.array_equal(a[key][name], b[key][name], equal_nan=True), (key, name)
    assert not np.array_equal(a[(0, 0)]["poses"][0], c[(0, 0)]["poses"][0])


def test_trajectories_hold_what_the_env_gave(dataset_dir):
    data = TrajectoryDataset(dataset_dir)
    assert data.n_beams == 24 and data.max_range == 4.0
    for j, t in enumerate(data.trajectories):
        traj = data.trajectory(j)
        n = int(t["length"])
        assert n >= 2 and all(len(traj[k]) == n for k in STEP_ARRAYS)
        assert np.isnan(traj["actions"][-1]).all() and np.isfinite(traj["actions"][:-1]).all()
        # the velocity observed at step t+1 is the action taken at t (clipped to the bounds)
        assert np.allclose(traj["velocities"][1:], traj["actions"][:-1], atol=1e-6)
        assert np.array_equal(traj["velocities"][0], [0.0, 0.0])
        assert int(t["outcome"]) in (1, 2, 3)
        # a beam with a return hit something, one at the maximum range hit nothing
        kinds = traj["hits"] & 0x7F
        assert np.all((kinds == HitKind.NONE) == (traj["scans"] >= 4.0 - 5e-4))


def test_navground_behaviour_policies_alternate(tmp_path):
    root = tmp_path / "nav"
    collect(tiny_args(root, episodes=2, policies=("orca", "social_force"), max_cycles=15,
                      action_noise=0.05))
    data = TrajectoryDataset(root)
    assert data.policies == ["orca", "social_force"]
    t = data.trajectories
    assert set(t["policy"][t["episode"] == 0]) == {0} and set(t["policy"][t["episode"] == 1]) == {1}
    for j in range(len(data)):
        traj = data.trajectory(j)
        assert np.allclose(traj["velocities"][1:], traj["actions"][:-1], atol=1e-6)
        assert np.all(traj["actions"][:-1, 0] >= 0) and np.all(np.abs(traj["actions"][:-1]) <= 1)


def test_scans_stored_in_millimetres():
    x = np.array([0.0, 0.0004, 0.0006, 1.23456, 3.9996, 4.0, 5.0], np.float32)
    back = scans_from_storage(scans_to_storage(x, 4.0))
    assert np.all(np.abs(back - np.clip(x, 0, 4)) <= 0.0005 + 1e-7)
    assert back[-2] == 4.0 and back[-1] == 4.0


def test_hit_codes_flag_noisy_obstacles(layout_env):
    # a robot at the origin facing +x: a noisy disc ahead, a plain disc to its left, a wall right
    layout = Layout(
        starts=[[0.0, 0.0, 0.0]], goals=[[3.0, 3.0]], bounds=(-5, -5, 5, 5),
        walls=[Wall((-3.0, -1.0), (3.0, -1.0))],
        obstacles=[CircleObstacle((2.0, 0.0), 0.3, noise_std=0.2),
                   CircleObstacle((0.0, 2.0), 0.3)])
    env = layout_env(layout, n_beams=181)
    codes = hit_codes(env.world_state(scan=True))[0]
    ahead, left, right = 90, 180, 0  # beam index of 0, +90 and -90 degrees
    assert codes[ahead] == HitKind.OBSTACLE | NOISY_FLAG
    assert codes[left] == HitKind.OBSTACLE
    assert codes[right] == HitKind.WALL
    cls = hit_classes(codes)
    assert [cls[i] for i in (ahead, left, right)] == [4, 1, 1]


def test_resume_continues_without_duplicates(tmp_path):
    full = tmp_path / "full"
    collect(tiny_args(full, episodes=3))
    part = tmp_path / "part"
    collect(tiny_args(part, episodes=3))
    # a run killed while writing its last shard: the complete shard is gone, a partial one left
    shutil.rmtree(part / "shard_00000002")
    (part / "shard_00000002.partial").mkdir()
    (part / "shard_00000002.partial" / "scans.npy").write_bytes(b"half")
    collect(tiny_args(part, episodes=3))
    assert not (part / "shard_00000002.partial").exists()
    a, b = load_all(full), load_all(part)
    assert a.keys() == b.keys()
    for key in a:
        assert np.array_equal(a[key]["scans"], b[key]["scans"])
    # running it again adds nothing; raising the episode count adds only the new episode
    collect(tiny_args(part, episodes=3))
    assert len(load_all(part)) == 9
    collect(tiny_args(part, episodes=4))
    grown = load_all(part)
    assert sorted({e for e, _ in grown}) == [0, 1, 2, 3] and len(grown) == 12
    with pytest.raises(ValueError, match="action_noise: folder 0.0 vs now 0.1"):
        collect(tiny_args(part, episodes=5, action_noise=0.1))


def test_shard_plan_fills_the_gaps():
    assert plan_shards([], 7, 3) == [(0, 3), (3, 6), (6, 7)]
    assert plan_shards([(0, 3), (6, 7)], 10, 3) == [(3, 6), (7, 9), (9, 10)]
    assert plan_shards([(0, 3), (3, 5)], 4, 3) == []


def test_workers_give_the_same_data(tmp_path):
    collect(tiny_args(tmp_path / "one", episodes=4, episodes_per_shard=2))
    collect(tiny_args(tmp_path / "two", episodes=4, episodes_per_shard=2, workers=2))
    a, b = load_all(tmp_path / "one"), load_all(tmp_path / "two")
    assert a.keys() == b.keys() and len(a) == 12
    for key in a:
        for name in STEP_ARRAYS:
            assert np.array_equal(a[key][name], b[key][name], equal_nan=True), (key, name)


def test_behaviour_policy_choices():
    assert type(make_behaviour_policy("goal_seeker")).__name__ == "GoalSeeker"
    valid = r"valid policies: \['orca', 'social_force', 'goal_seeker'\]"
    with pytest.raises(ValueError, match=valid):
        make_behaviour_policy("nh_orca")
    with pytest.raises(ValueError, match="checkpoint"):
        make_behaviour_policy("runs/sac/actor.pt")


# ------------------------------------------------------------------------------- split, windows
def test_split_is_by_trajectory_and_stable(dataset_dir):
    data = TrajectoryDataset(dataset_dir)
    train, held = data.split_indices("train"), data.split_indices("held_out")
    assert len(train) and len(held)
    assert not set(train) & set(held) and len(train) + len(held) == len(data)
    for split, trajs in (("train", train), ("held_out", held)):
        w = ScanWindows(data, split, T=3)
        assert set(np.unique(w.trajectory_index)) == set(trajs)
    # the side of a trajectory depends on (seed, episode, robot) alone: it never changes when
    # the dataset grows, and the share held out is about 20%
    episodes = np.repeat(np.arange(2000), 5)
    robots = np.tile(np.arange(5), 2000)
    big = split_trajectories(episodes, robots, 0.2, seed=0)
    assert abs(big.mean() - 0.2) < 0.015
    small = split_trajectories(episodes[:500], robots[:500], 0.2, seed=0)
    assert np.array_equal(small, big[:500])
    assert not np.array_equal(split_trajectories(episodes, robots, 0.2, seed=1), big)


def test_windows_are_the_last_T_steps_and_the_next_scan(dataset_dir):
    data = TrajectoryDataset(dataset_dir)
    w = ScanWindows(data, "all", T=4)
    assert len(w) == int((data.trajectories["length"] - 1).sum())
    j = int(w.trajectory_index[0])
    traj = data.trajectory(j)
    k0 = int(np.flatnonzero(w.trajectory_index == j)[0])
    for t in (0, 2, 3, 7):
        batch = w.batch(np.array([k0 + t]))
        rows = np.maximum(np.arange(t - 3, t + 1), 0)  # padded with the first step
        assert np.array_equal(batch["scans"][0], traj["scans"][rows])
        assert np.array_equal(batch["velocities"][0], traj["velocities"][rows])
        assert np.array_equal(batch["target"][0], traj["scans"][t + 1])
    # a batch across shards keeps the order it was asked in
    idx = np.array([len(w) - 1, 0, len(w) // 2])
    batch = w.batch(idx)
    for i, k in enumerate(idx):
        assert np.array_equal(batch["target"][i], w[int(k)][2])


# ------------------------------------------------------------------------------------ training
def tiny_train_args(data: Path, out: Path, **kw) -> TrainPredictorArgs:
    opts = dict(preset="quick", epochs=2, batch_size=64, windows_per_epoch=128, T=3,
                hidden_size=8, eval_windows=64, calibration_windows=64, threads=1,
                progress=False)
    opts.update(kw)
    return TrainPredictorArgs(data=data, out=out, **opts)


def test_training_resumes_exactly(dataset_dir, tmp_path):
    from policies.predictor import UncertaintyPredictor
    from trainers.predictor.train import train_predictor

    straight = train_predictor(tiny_train_args(dataset_dir, tmp_path / "a"))
    train_predictor(tiny_train_args(dataset_dir, tmp_path / "b", epochs=1))
    with pytest.raises(ValueError, match="--resume"):
        train_predictor(tiny_train_args(dataset_dir, tmp_path / "b"))
    with pytest.raises(ValueError, match="hidden_size: 8 -> 16"):
        train_predictor(tiny_train_args(dataset_dir, tmp_path / "b", resume=True, hidden_size=16))
    resumed = train_predictor(tiny_train_args(dataset_dir, tmp_path / "b", resume=True))
    a, b = UncertaintyPredictor.load(straight), UncertaintyPredictor.load(resumed)
    for (k, va), vb in zip(a.state_dict().items(), b.state_dict().values()):
        assert torch.equal(va, vb), k
    assert a.calibrated and 0 < float(a.sigma_lo) < float(a.sigma_hi)
    info = a.train_info
    assert info["epochs_done"] == 2 and info["T"] == 3 and info["held_out_fraction"] == 0.2
    history = json.loads((tmp_path / "b" / "history.json").read_text())
    assert [r["epoch"] for r in history] == [1, 2]
    assert any((tmp_path / "a" / "tb").iterdir())


def test_training_leaves_the_global_torch_generator_alone(dataset_dir, tmp_path):
    """The weights come from the seed, not from the caller's generator, and the caller's
    generator is where it was (no global random state is changed)."""
    from policies.predictor import UncertaintyPredictor
    from trainers.predictor.train import train_predictor

    weights = []
    for caller_seed, out in ((1, "a"), (2, "b")):
        torch.manual_seed(caller_seed)
        before = torch.get_rng_state()
        path = train_predictor(tiny_train_args(dataset_dir, tmp_path / out, epochs=1))
        assert torch.equal(torch.get_rng_state(), before)
        weights.append(UncertaintyPredictor.load(path).state_dict())
    for k, v in weights[0].items():
        assert torch.equal(v, weights[1][k]), k


# --------------------------------------------------------------------------------- end to end
def test_cli_collect_train_eval(tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1"}
    cli = [sys.executable, "-m", "trainers.cli"]
    data, run = tmp_path / "data", tmp_path / "run"
    opts = [x for k, v in TINY_ENV.items() for x in (k, v)]
    steps = [
        ["collect", "--out", str(data), "--scenario", "random", "--policies", "goal_seeker",
         "--episodes", "2", "--n-robots", "3", "--max-cycles", "30", "--no-progress",
         "--env-options", *opts],
        ["train-predictor", "--data", str(data), "--out", str(run), "--preset", "quick",
         "--max-steps", "3", "--batch-size", "32", "--hidden-size", "8", "--T", "3",
         "--threads", "1", "--no-progress"],
        ["eval-predictor", "--predictor", str(run / "predictor.pt"), "--data", str(data),
         "--stream-trajectories", "2", "--threads", "1"],
    ]
    for args in steps:
        proc = subprocess.run(cli + args, cwd=ROOT, env=env, capture_output=True, text=True,
                              timeout=120)
        assert proc.returncode == 0, f"{args[0]} failed:\n{proc.stdout}\n{proc.stderr}"
    metrics = json.loads((run / "eval" / "metrics.json").read_text())
    assert metrics["split"] == "held_out" and metrics["n_windows"] > 0
    for key in ("nll", "rmse_m", "coverage_1sigma", "coverage_2sigma",
                "spearman_sigma_abs_error", "reliability", "by_hit", "streaming"):
        assert key in metrics
    for fig in ("reliability.png", "predictions.png", "sigma_by_hit.png", "sigma_vs_error.png"):
        assert (run / "eval" / fig).stat().st_size > 1000


def test_a_collection_written_with_string_options_resumes(tmp_path):
    # earlier versions kept the command line's strings in manifest.json ("6.0"); the options
    # compare by their typed values, so such a folder resumes, and another value is refused
    root = tmp_path / "old"
    collect(tiny_args(root, episodes=1))
    manifest = json.loads((root / "manifest.json").read_text())
    assert manifest["config"]["env_options"] == {"world_size": 6.0,
                                                 "min_start_goal_distance": 2.0, "n_beams": 24}
    manifest["config"]["env_options"] = dict(TINY_ENV)
    (root / "manifest.json").write_text(json.dumps(manifest))
    collect(tiny_args(root, episodes=2))
    assert len(load_all(root)) == 6
    with pytest.raises(ValueError, match="env_options"):
        collect(tiny_args(root, episodes=3, env_options={**TINY_ENV, "world_size": "7.0"}))


def test_the_hazards_set_reaches_the_predictors_data(tmp_path):
    """``training_set hazards`` is an option of the predictor's data too: the random walkers are
    in the scans, as dynamic obstacles."""
    root = tmp_path / "hz"
    collect(tiny_args(root, episodes=1, n_robots=6, scenario="multi_scenario", max_cycles=40,
                      env_options={"n_beams": 24, "training_set": "hazards",
                                   "weights": {"random": 1.0}}))
    data = TrajectoryDataset(root)
    kinds = np.concatenate([data.trajectory(j)["hits"] & 0x7F
                            for j in range(len(data.trajectories))])
    assert np.any(kinds == HitKind.DYNAMIC)
