"""The evaluator: Wilson intervals against worked examples, outcome counts of a hand-checked
scripted case, determinism and parallel = serial, the command line end to end, bad input."""

from __future__ import annotations

import csv
import json
import math
import re
import subprocess
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest

import uncertain_crowd
from policies.base import Policy
from trainers.cli import main
from trainers.common.env_spec import EnvSpec
from trainers.common.stats import wilson_interval
from trainers.evaluation.evaluate import EvaluateArgs, evaluate, make_eval_env, seed_range
from uncertain_crowd.core.geometry import Wall
from uncertain_crowd.core.layout import Layout
from uncertain_crowd.scenarios import Scenario, register_scenario

ROOT = Path(__file__).resolve().parents[1]
N_BEAMS = 24


def eval_args(**kw) -> EvaluateArgs:
    """EvaluateArgs with the env spec's fields (scenario, n_robots, ...) given flat, as on the
    command line."""
    env = {k: kw.pop(k) for k in ("scenario", "n_robots", "max_cycles", "env_options") if k in kw}
    return EvaluateArgs(env=EnvSpec(**env), **kw)


# ------------------------------------------------------------------------------ Wilson
def test_wilson_interval_worked_examples():
    # By hand, z = 1.96, z^2 = 3.8416, n = 10: z^2/n = 0.38416, denominator 1.38416.
    # 8 of 10: p = 0.8; centre = (0.8 + 0.19208) / 1.38416 = 0.716738;
    #   half = 1.96 / 1.38416 * sqrt(0.8 * 0.2 / 10 + 3.8416 / 400) = 1.416022 * sqrt(0.025604)
    #        = 1.416022 * 0.160012 = 0.226581  ->  (0.490157, 0.943319)
    assert wilson_interval(8, 10) == pytest.approx((0.490157, 0.943319), abs=2e-6)
    # 0 of 10: centre = 0.19208 / 1.38416 = 0.138770 and half = 1.96 * (1.96 / 20) / 1.38416
    #   = 0.138770 too, so (0, 0.38416 / 1.38416) = (0, 0.277540)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.277540), abs=2e-6)
    # 10 of 10: the mirror image, (1 - 0.277540, 1)
    assert wilson_interval(10, 10) == pytest.approx((0.722460, 1.0), abs=2e-6)
    # a wider level widens it: z = 2.576 (99 %)
    lo99, hi99 = wilson_interval(8, 10, z=2.576)
    assert lo99 < 0.490157 and hi99 > 0.943319


@pytest.mark.parametrize("k, n", [(1, 7), (8, 10), (3, 50), (49, 50), (0, 3)])
def test_wilson_bounds_solve_the_score_test_equation(k, n):
    # independent characterisation: the bounds are the p0 where the score statistic
    # |p_hat - p0| / sqrt(p0 (1 - p0) / n) equals z (a bound at 0 or 1 is the clipped root)
    z = 1.96
    p_hat = k / n
    for p0 in wilson_interval(k, n, z):
        if 0.0 < p0 < 1.0:
            assert (p_hat - p0) ** 2 == pytest.approx(z * z * p0 * (1 - p0) / n, rel=1e-9)
        else:
            assert p0 == p_hat


def test_wilson_bad_input():
    for k, n, match in [(11, 10, r"successes must be .* \[0, 10\], got 11"),
                        (-1, 10, "got -1"), (0, 0, "n must be an integer >= 1, got 0"),
                        (1.5, 10, "got 1.5")]:
        with pytest.raises(ValueError, match=match):
            wilson_interval(k, n)
    with pytest.raises(ValueError, match="z must be .* > 0, got -1"):
        wilson_interval(1, 2, z=-1.0)


# ------------------------------------------------------------------------------ hand-checked case
WALL_SCENARIO = "_test_evaluate_wall_and_goal"


@register_scenario(WALL_SCENARIO)
@dataclass
class WallAndGoal(Scenario):
    """robot_0 faces a wall 0.5 m ahead; robot_1, 3 m away, has its goal 1.05 m straight ahead."""

    n_robots: int = 2

    def build(self, rng: np.random.Generator, robot_radius: float) -> Layout:
        return Layout(starts=[(0.0, 0.0, 0.0), (0.0, 3.0, 0.0)], goals=[(2.0, 0.0), (1.05, 3.0)],
                      bounds=(-1.0, -1.0, 3.0, 4.0), walls=[Wall((0.5, -0.5), (0.5, 0.5))],
                      max_cycles=30)


class Scripted(Policy):
    """Even seeds: both robots drive straight at 1 m/s. Odd seeds: robot_0 stays still and
    robot_1 waits 5 steps, then drives straight at 1 m/s."""

    def reset(self, env, seed=None) -> None:
        self.odd, self.t = seed % 2 == 1, 0

    def act(self, observations, env):
        self.t += 1
        go = np.array([1.0, 0.0], np.float32)
        stop = np.zeros(2, np.float32)
        if not self.odd:
            return {a: go for a in env.agents}
        return {a: (stop if a == "robot_0" or self.t <= 5 else go) for a in env.agents}


def test_outcome_counts_rates_and_time_to_goal_equal_the_hand_checked_case(tmp_path):
    # By hand (dt = 0.1 s, v = 1 m/s: 0.1 m per step, radius 0.12 m, goal tolerance 0.1 m):
    # seed 4 (even): robot_0's front reaches the wall (x = 0.5) when x > 0.38, at step 4:
    #   collision, 0.4 s; robot_1 is within 0.1 m of its goal when x > 0.95, at step 10: success,
    #   1.0 s. seed 5 (odd): robot_0 never moves: stuck at the time limit, step 30, 3.0 s;
    #   robot_1 starts at step 6 and arrives at step 15: success, 1.5 s.
    # Over the 4 robot-episodes: success 2 (0.5), collision 1 (0.25), stuck 1 (0.25); time to goal
    # mean (1.0 + 1.5) / 2 = 1.25 s, sample std |1.5 - 1.0| / sqrt(2) = 0.353553 s.
    # Wilson 95 %, n = 4, z^2/n = 0.9604: 2 of 4: centre 0.5, half 1.96 / 1.9604 *
    # sqrt(0.0625 + 0.060025) = 0.349964 -> (0.150036, 0.849964); 1 of 4: centre
    # (0.25 + 0.4802) / 1.9604 = 0.372475, half 0.99980 * sqrt(0.046875 + 0.060025) = 0.326889
    # -> (0.045586, 0.699364).
    args = eval_args(policy="scripted", scenario=WALL_SCENARIO, repeats=2, seed=4,
                        out=tmp_path / "eval", progress=False)
    result = evaluate(args, policy=Scripted())
    got = [(r["repeat"], r["seed"], r["agent"], r["outcome"], r["steps"]) for r in result.rows]
    assert got == [(0, 4, "robot_0", "collision", 4), (0, 4, "robot_1", "success", 10),
                   (1, 5, "robot_0", "stuck", 30), (1, 5, "robot_1", "success", 15)]
    s = result.summary
    assert s["robot_episodes"] == 4
    assert s["counts"] == {"success": 2, "collision": 1, "stuck": 1}
    assert {k: v["rate"] for k, v in s["rates"].items()} == {
        "success": 0.5, "collision": 0.25, "stuck": 0.25}
    assert s["rates"]["success"]["ci95"] == pytest.approx([0.150036, 0.849964], abs=2e-6)
    assert s["rates"]["collision"]["ci95"] == pytest.approx([0.045586, 0.699364], abs=2e-6)
    assert s["rates"]["stuck"]["ci95"] == s["rates"]["collision"]["ci95"]
    t = s["time_to_goal_s"]
    assert t["n"] == 2
    assert t["mean_s"] == pytest.approx(1.25) and t["median_s"] == pytest.approx(1.25)
    assert t["std_s"] == pytest.approx(0.353553, abs=1e-6)

    # the files say the same
    out = tmp_path / "eval"
    assert json.loads((out / "summary.json").read_text())["counts"] == s["counts"]
    with open(out / "robot_episodes.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["agent"], r["outcome"], int(r["steps"])) for r in rows] == [g[2:] for g in got]
    assert (out / "outcome_rates.png").stat().st_size > 1000
    # per-step poses: after the reset and after each of the 10 / 30 steps of each episode
    p4 = np.load(out / "poses" / "seed_4.npz")
    assert p4["poses"].shape == (11, 2, 3) and p4["dynamic_positions"].shape == (11, 0, 2)
    np.testing.assert_allclose(p4["poses"][:, 1, 0], 0.1 * np.arange(11), atol=1e-5)
    assert p4["active"][:, 0].tolist() == [True] * 4 + [False] * 7   # robot_0 ends at step 4
    np.testing.assert_allclose(p4["goals"], [(2.0, 0.0), (1.05, 3.0)])
    p5 = np.load(out / "poses" / "seed_5.npz")
    assert p5["poses"].shape == (31, 2, 3)
    np.testing.assert_allclose(p5["poses"][:, 0, :2], [(0.0, 0.0)] * 31, atol=1e-6)


# ------------------------------------------------------------------------------ determinism
def _numbers(result):
    s = {k: v for k, v in result.summary.items() if k not in ("wall_s", "config")}
    return s, result.rows, [(r.poses, r.active) for r in result.repeats]


def _assert_same(a, b):
    sa, rows_a, poses_a = _numbers(a)
    sb, rows_b, poses_b = _numbers(b)
    assert sa == sb and rows_a == rows_b
    for (pa, aa), (pb, ab) in zip(poses_a, poses_b, strict=True):
        np.testing.assert_array_equal(pa, pb)
        np.testing.assert_array_equal(aa, ab)


def test_evaluation_is_deterministic_and_two_workers_give_the_serial_numbers(tmp_path):
    args = eval_args(policy="orca", scenario="sensor_malfunction", n_robots=4, max_cycles=60,
                        repeats=3, seed=11, effective_fov_deg=120.0, lidar_noise_std=0.05,
                        out=tmp_path / "a", progress=False)
    serial = evaluate(args)
    again = evaluate(replace(args, out=tmp_path / "b"))
    parallel = evaluate(replace(args, out=tmp_path / "c", workers=2))
    _assert_same(serial, again)
    _assert_same(serial, parallel)
    assert [r["seed"] for r in serial.rows] == [11] * 4 + [12] * 4 + [13] * 4
    assert serial.summary["seed_range"] == {"first": 11, "last": 13}  # the rows' seeds
    assert serial.summary["robot_episodes"] == 12
    assert sum(v["count"] for v in serial.summary["rates"].values()) == 12
    # another seed gives other episodes
    other = evaluate(replace(args, seed=12, repeats=1, out=tmp_path / "d"))
    assert not np.array_equal(other.repeats[0].poses, serial.repeats[0].poses)


@pytest.fixture(scope="module")
def policy_files(tmp_path_factory) -> dict[str, Path]:
    """Tiny untrained policy files for 24 beams: uncertainty-aware (with its predictor) and
    baseline, made as tests/test_networks.py makes them."""
    import torch

    from policies.actors import GaussianActor, UncertaintyAwareActor
    from policies.learned import save_policy
    from policies.predictor import UncertaintyPredictor

    root = tmp_path_factory.mktemp("policies")
    g = torch.Generator().manual_seed(3)
    pred = UncertaintyPredictor(n_beams=N_BEAMS, hidden_size=8)
    pred.set_calibration(0.02, 0.3)
    ours = UncertaintyAwareActor.from_predictor(pred, conv_channels=4, fc_sizes=(8, 8),
                                                generator=g)
    baseline = GaussianActor(n_beams=N_BEAMS, conv_channels=4, fc_sizes=(8, 8), generator=g)
    fault = UncertaintyAwareActor.from_predictor(pred, conv_channels=4, fc_sizes=(8, 8),
                                                 fault_evidence=True, generator=g)
    return {"uncertainty": save_policy(root / "ours.pt", ours, pred),
            "baseline": save_policy(root / "baseline.pt", baseline),
            "fault_aware": save_policy(root / "fault.pt", fault, pred)}


@pytest.mark.parametrize("kind", ["baseline", "uncertainty", "fault_aware"])
def test_repeats_in_lockstep_are_deterministic_and_act_as_each_env_alone(policy_files, kind,
                                                                         tmp_path):
    from policies.learned import LearnedPolicy

    # 5 repeats in chunks of 3 and 2: the robots of each env end at their own steps, so the
    # batch the networks see shrinks as they do
    args = eval_args(policy=str(policy_files[kind]), scenario="sensor_malfunction", n_robots=20,
                     max_cycles=40, repeats=5, seed=3, effective_fov_deg=90.0,
                     malfunction="dropout", env_options={"n_beams": str(N_BEAMS)}, batch=3,
                     out=tmp_path / "a", progress=False)
    lockstep = evaluate(args)
    _assert_same(lockstep, evaluate(replace(args, out=tmp_path / "b")))
    _assert_same(lockstep, evaluate(replace(args, workers=2, out=tmp_path / "par")))
    assert len({r["steps"] for r in lockstep.rows}) > 1  # robots ended at different steps
    assert lockstep.summary["config"]["batch"] == 3 and lockstep.summary["robot_episodes"] == 100
    # one step of three envs in lockstep against each alone, on the same observations: the same
    # actions up to the last bits of the matrix products
    envs = [make_eval_env(args) for _ in range(3)]
    obs = [env.reset(seed=s)[0] for env, s in zip(envs, (3, 4, 5))]
    together = LearnedPolicy.load(policy_files[kind])
    together.reset_many(envs, [3, 4, 5])
    alone = [LearnedPolicy.load(policy_files[kind]) for _ in envs]
    for policy, env, s in zip(alone, envs, (3, 4, 5)):
        policy.reset(env, s)
    for _ in range(10):
        acts = together.act_many(obs, envs)
        for env, o, a, policy in zip(envs, obs, acts, alone):
            own = policy.act(o, env)
            assert a.keys() == own.keys() == set(env.agents)
            for agent in own:
                np.testing.assert_allclose(a[agent], own[agent], rtol=0, atol=1e-5)
        obs = [env.step(a)[0] for env, a in zip(envs, acts)]
    from policies.heuristic import GoalSeeker
    from trainers.evaluation.episodes import run_episodes

    with pytest.raises(TypeError, match="GoalSeeker acts for one: use run_episode"):
        run_episodes(envs, GoalSeeker(), [3, 4, 5])
    with pytest.raises(ValueError, match="one seed per env, at least one env: got 3 envs and 2"):
        run_episodes(envs, together, [3, 4])


@pytest.mark.parametrize("repeats, batch, parts", [(5, 1, 2), (5, 3, 2), (20, 10, 2), (7, 2, 3),
                                                   (3, 4, 5), (1, 1, 2)])
def test_the_repeats_are_split_in_whole_lockstep_batches(repeats, batch, parts):
    from trainers.evaluation.evaluate import whole_batches

    chunks = whole_batches(repeats, batch, parts)
    assert [k for c in chunks for k in c] == list(range(repeats))  # each once, in order
    assert 1 <= len(chunks) <= parts and all(chunks)
    for c in chunks:  # a chunk starts a batch and holds whole batches (the last may be short)
        assert c[0] % batch == 0 and (len(c) % batch == 0 or c[-1] == repeats - 1)


def test_learned_policy_in_each_mode_and_in_two_workers(policy_files, tmp_path):
    args = eval_args(policy=str(policy_files["uncertainty"]), scenario="circle", n_robots=3,
                        max_cycles=15, repeats=2, effective_fov_deg=60.0,
                        env_options={"n_beams": str(N_BEAMS)}, save_poses=False,
                        out=tmp_path / "serial", progress=False)
    serial = evaluate(args)
    assert serial.summary["policy_kind"] == "uncertainty"
    assert serial.summary["mode"] == "balanced"              # the file's
    assert serial.summary["robot_episodes"] == 6
    assert not (tmp_path / "serial" / "poses").exists()
    _assert_same(serial, evaluate(replace(args, out=tmp_path / "par", workers=2)))
    # sampled actions: the mode sets the spread (eq. 6), seeded per repeat, so still the same
    # in two workers; no uncertainty (log-std -2) and doubled uncertainty move differently
    moves = {}
    for mode in ("over_confident", "over_conservative"):
        r = evaluate(replace(args, mode=mode, stochastic=True, out=tmp_path / mode))
        assert r.summary["mode"] == mode and r.summary["stochastic"]
        moves[mode] = r
    _assert_same(moves["over_confident"],
                 evaluate(replace(args, mode="over_confident", stochastic=True, workers=2,
                                  out=tmp_path / "par2")))
    assert not np.array_equal(moves["over_confident"].repeats[0].poses,
                              moves["over_conservative"].repeats[0].poses)
    base = evaluate(replace(args, policy=str(policy_files["baseline"]), out=tmp_path / "base"))
    assert base.summary["policy_kind"] == "baseline" and base.summary["mode"] is None


# ------------------------------------------------------------------------------ command line
def test_cli_runs_end_to_end(tmp_path):
    out = tmp_path / "cli"
    cmd = [sys.executable, "-m", "trainers.cli", "evaluate", "--policy", "orca", "--repeats", "2",
           "--n-robots", "3", "--max-cycles", "50", "--effective-fov-deg", "90", "--workers", "2",
           "--out", str(out), "--no-progress"]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "6 robot-episodes (2 repeats x 3 robots)" in proc.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["effective_fov_deg"] == 90.0
    assert summary["seed_range"] == {"first": 0, "last": 1} and "seeds" not in summary
    assert summary["config"]["workers"] == 2
    assert sum(v["rate"] for v in summary["rates"].values()) == pytest.approx(1.0)
    with open(out / "robot_episodes.csv") as f:
        assert len(list(csv.DictReader(f))) == 6
    assert sorted(p.name for p in (out / "poses").iterdir()) == ["seed_0.npz", "seed_1.npz"]
    assert (out / "outcome_rates.png").is_file()


def test_the_seed_range_names_the_first_and_last_seeds_of_new_and_old_summaries():
    # repeat k has seed `seed + k`: 50 repeats from 10000 are seeds 10000..10049
    assert seed_range({"repeats": 50, "seed_range": {"first": 10000, "last": 10049}}) == (
        10000, 10049)
    assert seed_range({"repeats": 50, "seeds": [10000, 10049]}) == (10000, 10049)  # older files
    assert seed_range({"repeats": 1, "seeds": [3, 3]}) == (3, 3)
    with pytest.raises(ValueError, match=r"no seed_range .*its keys: \['repeats'\]"):
        seed_range({"repeats": 2})


def test_the_wrapper_stack_is_the_one_asked_for():
    from uncertain_crowd.wrappers import LidarNoise, SensorMalfunction

    env = make_eval_env(eval_args(scenario="circle", n_robots=2, effective_fov_deg=90.0,
                                     lidar_noise_std=0.01))
    assert isinstance(env, SensorMalfunction) and isinstance(env.env, LidarNoise)
    obs, _ = env.reset(seed=0)
    scan = obs["robot_0"][:180]
    assert env.inside.sum() == 90          # 180 beams over 180 deg: the 90 centre ones
    assert np.all(scan[~env.inside] == np.float32(0.1))
    assert not isinstance(make_eval_env(eval_args(scenario="circle", n_robots=2)),
                          (LidarNoise, SensorMalfunction))


def test_blind_beams_read_the_fill_value_asked_for(tmp_path):
    env = make_eval_env(eval_args(scenario="circle", n_robots=2, effective_fov_deg=90.0,
                                     malfunction_fill_m=4.0))
    obs, _ = env.reset(seed=0)
    scan = obs["robot_0"][:180]
    assert np.all(scan[~env.inside] == np.float32(4.0))
    plain, _ = make_eval_env(eval_args(scenario="circle", n_robots=2)).reset(seed=0)
    np.testing.assert_array_equal(scan[env.inside], plain["robot_0"][:180][env.inside])
    result = evaluate(eval_args(scenario="circle", n_robots=2, max_cycles=5, repeats=1,
                                   effective_fov_deg=90.0, malfunction_fill_m=4.0,
                                   out=tmp_path / "e", save_poses=False, progress=False))
    assert result.summary["malfunction_fill_m"] == 4.0
    default = evaluate(eval_args(scenario="circle", n_robots=2, max_cycles=5, repeats=1,
                                    effective_fov_deg=90.0, out=tmp_path / "d",
                                    save_poses=False, progress=False))
    assert default.summary["malfunction_fill_m"] == 0.1


@pytest.mark.parametrize("kind", ["noise", "dropout", "stuck"])
def test_the_malfunction_kind_asked_for_reaches_the_wrapper_and_the_summary(kind, tmp_path):
    env = make_eval_env(eval_args(scenario="circle", n_robots=2, effective_fov_deg=90.0,
                                     malfunction=kind))
    assert env.kind == kind
    result = evaluate(eval_args(scenario="circle", n_robots=2, max_cycles=5, repeats=1,
                                   effective_fov_deg=90.0, malfunction=kind,
                                   out=tmp_path / "e", save_poses=False, progress=False))
    assert result.summary["malfunction"] == kind
    assert result.summary["malfunction_fill_m"] is None


@pytest.mark.parametrize("kwargs, match", [
    (dict(malfunction="stuck"), "malfunction='stuck' only applies with effective_fov_deg"),
    (dict(malfunction="broken", effective_fov_deg=90.0),
     r"unknown malfunction 'broken'; valid choices: \['fill', 'noise', 'dropout', 'stuck'\]"),
    (dict(malfunction="noise", effective_fov_deg=90.0, malfunction_fill_m=0.4),
     "malfunction_fill_m=0.4 is what blind beams read under malfunction 'fill', not 'noise'"),
])
def test_a_malfunction_kind_that_does_not_apply_is_a_clear_error(kwargs, match, tmp_path):
    with pytest.raises(ValueError, match=match):
        evaluate(eval_args(scenario="circle", n_robots=2, out=tmp_path, progress=False,
                              **kwargs))
    assert not any(tmp_path.iterdir())


# ------------------------------------------------------------------------------ bad input
@pytest.mark.parametrize("fill", [-0.5, 4.5, math.nan])
def test_a_fill_value_outside_the_range_is_a_clear_error(fill, tmp_path):
    # the wrapper's own message (uncertain_crowd.validation), named by the option it came from
    with pytest.raises(ValueError, match=r"malfunction_fill_m: fill_value must be .*\[0, "
                                         r"4(\.0)?\].* got"):
        evaluate(eval_args(scenario="circle", n_robots=2, effective_fov_deg=90.0,
                              malfunction_fill_m=fill, out=tmp_path, progress=False))
    assert not any(tmp_path.iterdir())


def test_a_fill_value_without_an_effective_fov_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match=r"malfunction_fill_m=0.4 only applies with "
                                         r"effective_fov_deg"):
        evaluate(eval_args(scenario="circle", n_robots=2, malfunction_fill_m=0.4,
                              out=tmp_path, progress=False))
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("fov", [0.0, -30.0, 181.0, 360.0, math.nan])
def test_a_fov_outside_0_180_is_a_clear_error(fov, tmp_path):
    with pytest.raises(ValueError, match=r"effective_fov_deg must be in \(0, 180\] degrees, got"):
        evaluate(eval_args(scenario="circle", n_robots=2, effective_fov_deg=fov,
                              out=tmp_path, progress=False))
    assert not any(tmp_path.iterdir())   # nothing ran, nothing written


def test_bad_policy_mode_and_checkpoint_give_clear_errors(policy_files, tmp_path):
    small = dict(scenario="circle", n_robots=2, repeats=1, out=tmp_path / "x", progress=False)
    ours = str(policy_files["uncertainty"])
    with pytest.raises(ValueError, match=r"unknown mode 'reckless'; valid modes: "
                       r"\['over_confident', 'balanced', 'over_conservative'\]"):
        evaluate(eval_args(policy=ours, mode="reckless", **small))
    with pytest.raises(ValueError, match=r"mode 'balanced' applies to an uncertainty-aware "
                       r"policy file; 'orca' is a classical policy"):
        evaluate(eval_args(policy="orca", mode="balanced", **small))
    with pytest.raises(ValueError, match=r"stochastic actions apply to a policy file; 'orca'"):
        evaluate(eval_args(policy="orca", stochastic=True, **small))
    with pytest.raises(ValueError, match=r"mode 'balanced' applies .* holds a 'baseline'"):
        evaluate(eval_args(policy=str(policy_files["baseline"]), mode="balanced", **small))
    with pytest.raises(ValueError, match=r"unknown policy 'rvo'; valid policies: \['orca', "
                       r"'social_force', 'goal_seeker'\] or a policy file"):
        evaluate(eval_args(policy="rvo", **small))
    with pytest.raises(ValueError, match=r"policy file .*missing\.pt is not a file"):
        evaluate(eval_args(policy=str(tmp_path / "missing.pt"), **small))
    # a checkpoint for another beam count, and for another observation layout
    with pytest.raises(ValueError, match=r"trained for flat observations .* shape \(28,\) from 24 "
                       r"beams of 4.0 m; the env gives observations of shape \(184,\) from 180 "
                       r"beams of 4.0 m"):
        evaluate(eval_args(policy=ours, **small))
    with pytest.raises(ValueError, match=r"shape \(28,\) from 24 beams .* the env gives dict "
                       r"observations \(goal, scan, velocity\) from 24 beams"):
        evaluate(eval_args(policy=ours, env_options={"n_beams": "24", "obs_format": "dict"},
                              **small))
    with pytest.raises(ValueError, match="repeats must be an integer >= 1, got 0"):
        evaluate(eval_args(**{**small, "repeats": 0}))
    assert not (tmp_path / "x").exists()


def test_cli_reports_bad_input_before_running(tmp_path, capsys):
    # one line, "error: ...", exit status 2 (tests/test_cli_errors.py runs the real command)
    for argv, message in (
            (["evaluate", "--effective-fov-deg", "200", "--out", str(tmp_path / "y")],
             r"error: effective_fov_deg must be in \(0, 180\].*got 200"),
            (["evaluate", "--policy", "orca", "--mode", "calm", "--out", str(tmp_path / "y")],
             "error: unknown mode 'calm'")):
        with pytest.raises(SystemExit) as stop:
            main(argv)
        assert stop.value.code == 2
        assert re.search(message, capsys.readouterr().err)
    assert not (tmp_path / "y").exists()


def test_rollout_runs_a_policy_file_and_rejects_unknown_names(policy_files, tmp_path):
    """`uncertain-crowd rollout` takes a trained policy file (the main job's last step) as well
    as a classical name; the outcomes it writes are those of run_episode on the same seed."""
    from policies.learned import LearnedPolicy, load_policy
    from trainers.evaluation.episodes import run_episode
    from trainers.evaluation.rollout_command import RolloutArgs, rollout

    args = RolloutArgs(env=EnvSpec("circle", n_robots=3, max_cycles=15,
                                   env_options={"n_beams": N_BEAMS}),
                       policy=str(policy_files["baseline"]), episodes=1, out=tmp_path, gif=True,
                       gif_every=5)
    run_dir = rollout(args)
    assert (run_dir / "episode_0.gif").is_file()
    with open(run_dir / "outcomes.csv") as f:
        rows = list(csv.DictReader(f))
    env = uncertain_crowd.parallel_env(scenario="circle", n_robots=3, max_cycles=15,
                                       n_beams=N_BEAMS)
    actor, _ = load_policy(policy_files["baseline"])
    expected = run_episode(env, LearnedPolicy(actor), seed=0)
    assert [r["outcome"] for r in rows] == [r.outcome for r in expected.robots]
    with pytest.raises(ValueError, match="unknown policy 'nope'.*orca"):
        rollout(replace(args, policy="nope"))
    with pytest.raises(ValueError, match="24 beams"):
        rollout(replace(args, env=replace(args.env, env_options={})))
