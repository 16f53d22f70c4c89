"""benchmarks/time_to_policy.py: curves read from run folders, the time to a target, the mean over
seeds, and the files it writes (on small hand-made run folders)."""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import time_to_policy as ttp  # noqa: E402


def _summary(success: float, n: int = 60) -> dict:
    return {"robot_episodes": n, "rates": {
        "success": {"rate": success, "ci95": [success - 0.05, min(success + 0.05, 1.0)]},
        "collision": {"rate": 0.0, "ci95": [0.0, 0.05]},
        "stuck": {"rate": 1 - success, "ci95": [0.0, 1.0]}}}


def _ours(run: Path, evals: list[tuple[float, float]], final: float | None) -> None:
    run.mkdir(parents=True)
    with open(run / "eval.csv", "w", newline="") as f:
        w = csv.DictWriter(f, ["episode", "wall_s", "success_rate"])
        w.writeheader()
        for k, (wall_s, s) in enumerate(evals):
            w.writerow({"episode": 10 * k + 9, "wall_s": wall_s, "success_rate": s})
    with open(run / "metrics.csv", "w", newline="") as f:
        w = csv.DictWriter(f, ["episode", "updates", "wall_s"])
        w.writeheader()
        w.writerow({"episode": 69, "updates": 25_000, "wall_s": evals[-1][0] + 6.0})
    if final is not None:
        (run / "eval_sensor_malfunction").mkdir()
        (run / "eval_sensor_malfunction" / "summary.json").write_text(
            json.dumps(_summary(final, 1000)))


def _sb3(run: Path, seed: int) -> None:
    run.mkdir(parents=True)
    snaps = [{"minutes": 5.0, "file": "snapshot_5min.zip", "wall_s": 300.0},
             {"minutes": 10.0, "file": "snapshot_10min.zip", "wall_s": 600.0}]
    (run / "train.json").write_text(json.dumps({
        "config": {"seed": seed}, "snapshots": snaps, "wall_s": 900.0, "episodes": 30,
        "updates": 9000}))
    for name, s in (("snapshot_5min", 0.0), ("snapshot_10min", 0.05)):
        (run / f"eval_sensor_malfunction_{name}").mkdir()
        (run / f"eval_sensor_malfunction_{name}" / "summary.json").write_text(
            json.dumps(_summary(s)))


def test_curves_crossings_and_the_mean_over_seeds(tmp_path):
    _ours(tmp_path / "study" / "baseline-seed0", [(60, 0.5), (180, 0.96), (300, 0.9)], 0.93)
    _ours(tmp_path / "study" / "baseline-seed1", [(120, 0.2), (240, 0.4)], None)
    _sb3(tmp_path / "sb3" / "anything", seed=1)
    args = ttp.Args(study=tmp_path / "study", sb3=None, sb3_runs=[tmp_path / "sb3" / "anything"],
                    seeds=(0, 1), out=tmp_path / "out")
    curves = ttp.collect(args)
    assert set(curves) == {"baseline", "sb3"} and set(curves["baseline"]) == {0, 1}
    c0 = curves["baseline"][0]
    assert c0["minutes"] == [0.0, 1.0, 3.0, 5.0] and c0["success"] == [0.0, 0.5, 0.96, 0.9]
    assert c0["final"]["success"] == 0.93 and c0["training_minutes"] == pytest.approx(5.1)
    assert ttp.first_crossing(c0, 0.95) == 3.0
    assert ttp.first_crossing(curves["baseline"][1], 0.95) is None
    # the mean at t = 0.5, 1.5, 3.5, 6 min: seed 0 holds 0, 0.5, 0.96, 0.9; seed 1 holds 0, 0,
    # 0.2 (from 2 min), 0.4 (from 4 min, held after its end)
    grid = np.array([0.5, 1.5, 3.5, 6.0])
    mean = ttp.mean_curve(list(curves["baseline"].values()), grid)
    np.testing.assert_allclose(mean, [0.0, 0.25, (0.96 + 0.2) / 2, (0.9 + 0.4) / 2])
    sb3 = curves["sb3"][1]   # the seed comes from train.json
    assert sb3["minutes"] == [0.0, 5.0, 10.0] and sb3["success"] == [0.0, 0.0, 0.05]
    ttp.main(args)
    for name in ("time_to_policy.png", "table.md", "curves.json"):
        assert (tmp_path / "out" / name).stat().st_size > 0
    table = (tmp_path / "out" / "table.md").read_text()
    assert "| 3.0 |" in table and "never" in table and "93.0% [88.0%, 98.0%]" in table


def test_missing_runs_and_bad_options_are_named(tmp_path):
    with pytest.raises(ValueError, match="no run folder found"):
        ttp.collect(ttp.Args(study=tmp_path, sb3=None))
    with pytest.raises(ValueError, match="--target must be in"):
        ttp.main(ttp.Args(study=tmp_path, target=1.5))
    _sb3(tmp_path / "s", seed=0)
    (tmp_path / "s" / "eval_sensor_malfunction_snapshot_5min" / "summary.json").unlink()
    (tmp_path / "s" / "eval_sensor_malfunction_snapshot_10min" / "summary.json").unlink()
    with pytest.raises(ValueError, match="no evaluated snapshot"):
        ttp.sb3_curve(tmp_path / "s")
