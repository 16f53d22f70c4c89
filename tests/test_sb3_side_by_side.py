"""``benchmarks/sb3_sac.py``: SB3 SAC through SuperSuit, trained and evaluated as our baseline is.

A tiny config throughout (circle, 3 robots, 12 beams, 20 steps per episode, 40 env steps of
training with 30 warm-up transitions) keeps each test at a few seconds on one torch thread.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from script_loading import load_script

from trainers.evaluation.evaluate import summarise
from uncertain_crowd.core.layout import Layout
from uncertain_crowd.wrappers import ScanHistory

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "sb3_sac.py"
sb3_sac = load_script(SCRIPT)

N_BEAMS = 12
T = 3
OBS_DIM = T * N_BEAMS + 2 * T + N_BEAMS + 4


def tiny_args(out: Path, **kwargs) -> sb3_sac.Args:
    base = dict(out=out, scenario="circle", n_robots=3, max_cycles=20,
                env_options={"n_beams": str(N_BEAMS)}, max_env_steps=40, learning_starts=30,
                minutes=1.0, snapshot_minutes=0.0, progress=False,
                eval_scenario="circle", eval_n_robots=3, eval_max_cycles=15,
                eval_env_options={"n_beams": str(N_BEAMS)}, repeats=2, save_poses=False)
    base.update(kwargs)
    return sb3_sac.Args(**base)


@pytest.fixture(scope="module", autouse=True)
def one_torch_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> tuple[Path, dict]:
    """One tiny training run (seed 0): its folder and train.json."""
    out = tmp_path_factory.mktemp("sb3") / "run"
    record = sb3_sac.train(tiny_args(out))
    return out, record


def _parameters(path: Path) -> dict[str, torch.Tensor]:
    from stable_baselines3 import SAC

    model = SAC.load(path, device="cpu")
    params = dict(model.policy.state_dict())
    params["log_ent_coef"] = model.log_ent_coef.detach().clone()
    return params


# ------------------------------------------------------------------------------ (a) training
def test_training_writes_the_model_and_train_json(trained) -> None:
    out, record = trained
    assert (out / "model.zip").is_file() and (out / "train.json").is_file()
    assert any((out / "tb").rglob("events.out.tfevents.*"))
    saved = json.loads((out / "train.json").read_text())
    assert saved["env_steps"] == 40 and saved["stopped_by"] == "max_env_steps"
    assert saved["transitions"] == 40 * 3 and saved["n_robots"] == 3
    # one update per env step of all robots once more than learning_starts (30) transitions are
    # stored, i.e. from step 11 on; the step at which the budget stops learn() gets none
    assert saved["updates"] == 40 - 30 // 3 - 1
    assert saved["observation_dim"] == OBS_DIM
    assert saved["sb3"]["buffer_size"] == 300_000 and saved["sb3"]["net_arch"] == [256, 256]
    assert saved["sb3"]["train_freq"] == [1, "step"] and saved["sb3"]["gradient_steps"] == 1
    assert saved["torch_threads"] == 1
    # 20-step episodes end one phantom step late (black_death_v3 of SuperSuit 3.11): 21 steps
    assert saved["episodes"] == 40 // 21
    assert saved["robot_episodes"] == 3 * saved["episodes"]
    assert sum(saved["training_outcomes"].values()) == saved["robot_episodes"]
    assert 0.0 <= saved["black_death_fraction"] < 1.0
    assert {"stable_baselines3", "torch", "supersuit"} <= saved["versions"].keys()
    assert saved == json.loads(json.dumps(record, default=str))


def test_wall_clock_budget_stops_training_and_takes_snapshots(tmp_path) -> None:
    budget_min, every_min = 0.02, 0.01  # 1.2 s of training, a snapshot after 0.6 s
    record = sb3_sac.train(tiny_args(tmp_path, max_env_steps=None, minutes=budget_min,
                                     snapshot_minutes=every_min))
    assert record["stopped_by"] == "minutes"
    # not before the budget; how long after it depends on the machine's load, so no upper bound
    assert record["wall_s"] >= budget_min * 60
    # snapshots at 0.6 s only (none at the budget itself: that is model.zip)
    assert sorted(p.name for p in tmp_path.glob("snapshot_*.zip")) == ["snapshot_0.01min.zip"]
    (snap,) = record["snapshots"]
    assert snap["minutes"] == every_min and every_min * 60 <= snap["wall_s"] < record["wall_s"]
    assert 0 < snap["env_steps"] < record["env_steps"]
    assert (tmp_path / "model.zip").is_file()
    assert sb3_sac.snapshot_minutes_of(tmp_path / "snapshot_0.01min.zip") == 0.01


def test_training_is_deterministic_for_a_seed(trained, tmp_path) -> None:
    out, record = trained
    again = sb3_sac.train(tiny_args(tmp_path / "again"))
    sb3_sac.train(tiny_args(tmp_path / "other", seed=1))
    a, b, c = (_parameters(p / "model.zip") for p in (out, tmp_path / "again",
                                                      tmp_path / "other"))
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k
    assert any(not torch.equal(a[k], c[k]) for k in a)  # the seed matters
    for key in ("env_steps", "updates", "episodes", "training_outcomes", "black_death_fraction"):
        assert record[key] == again[key]


# ------------------------------------------------------------------------------ (b, c) adapter
class RecordingModel:
    """A model whose ``predict`` inputs are kept."""

    def __init__(self, model) -> None:
        self.model = model
        self.observation_space = model.observation_space
        self.inputs: list[np.ndarray] = []

    def predict(self, obs, deterministic: bool = False):
        self.inputs.append(np.array(obs, copy=True))
        return self.model.predict(obs, deterministic=deterministic)


def _layout() -> Layout:
    """robot_2 arrives at step 3, robots 0 and 1 collide head-on at step 4, robot_3 stands still
    until the time limit (12 steps) under ``DRIVE``."""
    return Layout(starts=[(-0.5, 0.0, 0.0), (0.5, 0.0, np.pi), (0.0, 3.0, 0.0), (3.0, -3.0, 0.0)],
                  goals=[(5.0, 0.0), (-5.0, 0.0), (0.35, 3.0), (-3.0, 3.0)],
                  bounds=(-6, -6, 6, 6))


DRIVE = {"robot_0": (1.0, 0.0), "robot_1": (1.0, 0.0), "robot_2": (1.0, 0.0), "robot_3": (0.0, 0.0)}


def test_adapter_sees_what_scan_history_gives_and_acts_as_predict(trained, layout_env) -> None:
    """Step by step, over two episodes in which robots end at steps 3, 4, 4 and 12: the adapter's
    input to ``predict`` is ScanHistory(T=3)'s observation of the live robots (b), and its actions
    are ``model.predict(that observation, deterministic=True)`` (c)."""
    from stable_baselines3 import SAC

    out, _ = trained
    model = SAC.load(out / "model.zip", device="cpu")
    recorder = RecordingModel(model)
    policy = sb3_sac.SB3Policy(recorder, history=T)
    raw = layout_env(_layout(), n_beams=N_BEAMS, max_cycles=12)
    wrapped = ScanHistory(layout_env(_layout(), n_beams=N_BEAMS, max_cycles=12), T)
    for seed in (0, 1):  # the second episode checks that reset clears the history
        obs_r, _ = raw.reset(seed=seed)
        obs_w, _ = wrapped.reset(seed=seed)
        policy.reset(raw, seed)
        ended: dict[str, int] = {}
        step = 0
        while raw.agents:
            live = list(raw.agents)
            assert live == wrapped.agents
            n_calls = len(recorder.inputs)
            actions = policy.act(obs_r, raw)
            assert len(recorder.inputs) == n_calls + 1  # one batch for all live robots
            want = np.stack([obs_w[a] for a in live])
            np.testing.assert_array_equal(recorder.inputs[-1], want)  # (b)
            expected, _ = model.predict(want, deterministic=True)
            assert list(actions) == live
            np.testing.assert_array_equal(np.stack([actions[a] for a in live]), expected)  # (c)
            drive = {a: np.array(DRIVE[a], np.float32) for a in live}
            obs_r, _, terms, truncs, _ = raw.step(drive)
            obs_w, *_ = wrapped.step(drive)
            step += 1
            ended.update({a: step for a in terms if terms[a] or truncs[a]})
        assert ended == {"robot_0": 4, "robot_1": 4, "robot_2": 3, "robot_3": 12}
    assert policy.act(obs_r, raw) == {}  # nobody left


def test_adapter_rejects_an_env_of_another_lidar(trained, layout_env) -> None:
    out, _ = trained
    policy = sb3_sac.SB3Policy.load(out / "model.zip", history=T)
    with pytest.raises(RuntimeError, match="before reset"):
        policy.act({}, None)
    env = layout_env(_layout(), n_beams=N_BEAMS + 1)
    with pytest.raises(ValueError, match=rf"\({OBS_DIM},\).*\({OBS_DIM + 4},\).*13 beams"):
        policy.reset(env, 0)
    with pytest.raises(ValueError, match="cannot wrap ScanHistory|apply ScanHistory once"):
        policy.reset(ScanHistory(layout_env(_layout(), n_beams=N_BEAMS), T), 0)


# ------------------------------------------------------------------------------ (d) evaluation
def test_evaluation_through_our_evaluator(trained, tmp_path) -> None:
    out, _ = trained
    args = tiny_args(out, repeats=2)
    pairs = sb3_sac.models_to_evaluate(args)
    assert pairs == [(out / "model.zip", out / "eval_circle")]
    summary = sb3_sac.evaluate_model(args, out / "model.zip", tmp_path / "eval")
    saved = json.loads((tmp_path / "eval" / "summary.json").read_text())
    assert saved == json.loads(json.dumps(summary, default=str))
    assert saved["robot_episodes"] == 2 * 3 and saved["seed_range"] == {"first": 0, "last": 1}
    assert saved["scenario"] == "circle" and saved["n_robots"] == 3
    assert saved["policy_kind"] == "SB3Policy" and saved["policy_file"] == str(out / "model.zip")
    assert sum(r["rate"] for r in saved["rates"].values()) == pytest.approx(1.0)
    assert sum(saved["counts"].values()) == 6
    assert (tmp_path / "eval" / "robot_episodes.csv").is_file()


def _summary(success: int, collision: int, stuck: int, **extra) -> dict:
    rows = ([{"outcome": "success", "time_s": 1.0}] * success
            + [{"outcome": "collision", "time_s": 1.0}] * collision
            + [{"outcome": "stuck", "time_s": 1.0}] * stuck)
    return {"scenario": "sensor_malfunction", "n_robots": 20, "repeats": 50,
            "seed_range": {"first": 0, "last": 49},
            **summarise(rows), **extra}


@pytest.mark.parametrize("ours, theirs, verdict", [((90, 8, 2), (50, 40, 10), "yes"),
                                                   ((50, 40, 10), (90, 8, 2), "NO")])
def test_comparison_table(tmp_path, ours, theirs, verdict) -> None:
    base, sb3 = tmp_path / "baseline", tmp_path / "sb3"
    (base / "eval_sensor_malfunction").mkdir(parents=True)
    (sb3 / "eval_sensor_malfunction").mkdir(parents=True)
    (base / "eval_sensor_malfunction" / "summary.json").write_text(json.dumps(_summary(*ours)))
    (sb3 / "eval_sensor_malfunction" / "summary.json").write_text(json.dumps(_summary(*theirs)))
    (base / "config.json").write_text(json.dumps({"torch_threads": 1}))
    (base / "metrics.csv").write_text("episode,transitions,updates,wall_s\n1,10,1,6.0\n"
                                      "134,192446,18745,3714.98\n")
    (sb3 / "train.json").write_text(json.dumps({"wall_s": 3720.0, "updates": 250000,
                                                "transitions": 2500000, "torch_threads": 1,
                                                "snapshots": []}))
    table = sb3_sac.compare(sb3_sac.Args(out=sb3, baseline_run=base, mode="compare"))
    assert (sb3 / "comparison.md").read_text() == table
    lines = table.splitlines()
    ours_row = next(x for x in lines if x.startswith("| ours"))
    sb3_row = next(x for x in lines if x.startswith("| SB3 SAC"))
    assert "| 61.9 | 18,745 | 192,446 | 1 |" in ours_row
    assert "| 62.0 | 250,000 | 2,500,000 | 1 |" in sb3_row
    s = _summary(*ours)["rates"]["success"]
    assert f"{s['rate']:.1%} [{s['ci95'][0]:.1%}, {s['ci95'][1]:.1%}]" in ours_row
    assert f"**{verdict}**" in table and "WARNING" not in table


def test_comparison_warns_when_the_evaluations_differ(tmp_path) -> None:
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps(_summary(9, 1, 0)))
    b.write_text(json.dumps(_summary(9, 1, 0, n_robots=10)))
    table = sb3_sac.comparison_table(a, b, tmp_path, tmp_path / "none.json")
    assert "WARNING: the evaluations differ in n_robots" in table
    with pytest.raises(FileNotFoundError, match="missing.json"):
        sb3_sac.comparison_table(tmp_path / "missing.json", b)


# ------------------------------------------------------------------------------ (e) bad input
@pytest.mark.parametrize("flag, value, match", [
    ("--minutes", "0", "--minutes must be a finite number > 0, got 0.0"),
    ("--minutes", "-5", "--minutes must be a finite number > 0, got -5.0"),
    ("--minutes", "nan", "--minutes must be a finite number > 0"),
    ("--snapshot-minutes", "-1", "--snapshot-minutes must be a finite number >= 0, got -1.0"),
    ("--max-env-steps", "0", "--max-env-steps must be an integer >= 1, got 0"),
    ("--torch-threads", "0", "--torch-threads must be an integer >= 1, got 0"),
    ("--repeats", "0", "--repeats must be an integer >= 1, got 0"),
])
def test_bad_options_are_clear_errors(tmp_path, flag, value, match) -> None:
    with pytest.raises(ValueError, match=match):
        sb3_sac.main(["--mode", "train", "--out", str(tmp_path / "x"), flag, value])
    assert not (tmp_path / "x").exists()  # rejected before any work


def test_missing_model_is_a_clear_error(tmp_path) -> None:
    missing = tmp_path / "nothing" / "model.zip"
    with pytest.raises(FileNotFoundError, match=f"no SB3 model file at {missing}"):
        sb3_sac.main(["--mode", "evaluate", "--out", str(tmp_path / "nothing")])
    with pytest.raises(FileNotFoundError, match="no SB3 model file at .*other.zip"):
        sb3_sac.SB3Policy.load(tmp_path / "other.zip")


def test_training_into_a_used_folder_needs_overwrite(trained) -> None:
    out, _ = trained
    with pytest.raises(FileExistsError, match="--overwrite"):
        sb3_sac.train(tiny_args(out))


def test_help_explains_every_option() -> None:
    done = subprocess.run([sys.executable, str(SCRIPT), "--help"], capture_output=True,
                          text=True, timeout=300, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    for name in sb3_sac.Args.__dataclass_fields__:
        assert "--" + name.replace("_", "-") in done.stdout, name
