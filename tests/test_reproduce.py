"""``uncertain-crowd reproduce``: the whole chain on a tiny budget writes a report with every
section and a verdict per claim, ``--from`` re-evaluates the same checkpoints to the same numbers,
the claim verdicts and the behaviour metrics against hand-computed cases, and the errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from trainers.cli import main
from trainers.evaluation.behaviours import (
    MODES,
    encounter_metrics,
    layout_of,
    narrow_corridor_metrics,
    uncertain_corridor_metrics,
)
from trainers.evaluation.episodes import RobotOutcome
from trainers.evaluation.evaluate import Evaluation, RepeatResult, summarise
from trainers.reproduce.protocol import CLAIMS, FOVS_DEG, SECTIONS
from trainers.reproduce.runner import ReproduceArgs, claims, find_policies, resolve_budget
from trainers.reproduce.runner import main as reproduce_main

VERDICTS = ("held", "did not hold", "not measured")


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("reproduce") / "quick"
    report = reproduce_main(ReproduceArgs(preset="quick", tiny=True, out=out, progress=False))
    assert report == out / "REPORT.md"
    return out


def _claim_lines(text: str) -> list[str]:
    body = text.split("## Claims", 1)[1].split("## Commands", 1)[0]
    return [line for line in body.splitlines() if line.startswith("- **")]


def test_quick_preset_writes_a_report_with_every_section(quick_run):
    text = (quick_run / "REPORT.md").read_text()
    for section in SECTIONS:
        assert f"\n## {section}\n" in text, section
    for fig in ("sensor_malfunction", "encounter", "narrow_corridor", "uncertain_corridor"):
        assert f"(figures/{fig}.png)" in text
        assert (quick_run / "figures" / f"{fig}.png").stat().st_size > 1000
    # the sweep table has a row per policy and FOV, each behaviour table a row per mode
    for policy in ("uncertainty", "baseline", "orca"):
        for fov in FOVS_DEG:
            assert f"| {policy} | {fov:g} |" in text
    assert text.count("| over_conservative |") == 3
    lines = _claim_lines(text)
    assert len(lines) == len(CLAIMS)
    results = json.loads((quick_run / "results.json").read_text())
    for line, key in zip(lines, CLAIMS):
        verdict = results["claims"][key][0]
        assert verdict in VERDICTS
        assert f"**: {verdict}." in line
    # the verdicts are the ones the saved numbers give
    sweep = {p: {float(f): m for f, m in v.items()} for p, v in results["sweep"].items()}
    assert {k: list(v) for k, v in claims(sweep, results["behaviours"]).items()} \
        == results["claims"]
    # the commands that made it: the chain's programs, then one evaluation per case
    commands = text.split("## Commands", 1)[1]
    for program in ("reproduce", "collect", "train-predictor", "train --policy baseline",
                    "train --policy uncertainty"):
        assert f"uncertain-crowd {program}" in commands
    assert commands.count("uncertain-crowd evaluate") == 3 * len(FOVS_DEG) + 3 * 3
    assert (quick_run / "baseline" / "policy.pt").is_file()
    assert (quick_run / "uncertainty" / "policy.pt").is_file()
    # the sweep keeps rates only; the behaviours keep the poses their metrics and figures use
    sweep_dirs = list((quick_run / "eval" / "sensor_malfunction").iterdir())
    assert len(sweep_dirs) == 3 * len(FOVS_DEG)
    assert all((d / "summary.json").is_file() and not (d / "poses").exists() for d in sweep_dirs)
    assert (quick_run / "eval" / "encounter" / "balanced" / "poses").is_dir()


def test_from_reevaluates_the_checkpoints_to_the_same_numbers(quick_run, tmp_path):
    out = tmp_path / "again"
    report = reproduce_main(ReproduceArgs(preset="quick", tiny=True, from_dir=quick_run, out=out,
                                         progress=False))
    text = report.read_text()
    assert "Evaluation of existing checkpoints" in text
    commands = text.split("## Commands", 1)[1]
    assert "uncertain-crowd train " not in commands and "uncertain-crowd collect" not in commands
    assert f"--from {quick_run}" in commands
    first = json.loads((quick_run / "results.json").read_text())
    again = json.loads((out / "results.json").read_text())
    assert again["sweep"] == first["sweep"]
    assert again["behaviours"] == first["behaviours"]
    assert again["claims"] == first["claims"]
    assert not (out / "baseline").exists()  # nothing was trained


def test_from_finds_the_run_folders_of_train(quick_run, tmp_path):
    for kind in ("baseline", "uncertainty"):
        for stamp in ("20260101-000000", "20260102-000000"):
            run = tmp_path / f"{kind}-circle-quick-seed0-{stamp}"
            run.mkdir()
            shutil.copy(quick_run / kind / "policy.pt", run / "policy.pt")
    found = find_policies(tmp_path)
    assert found == {k: tmp_path / f"{k}-circle-quick-seed0-20260102-000000" / "policy.pt"
                     for k in ("baseline", "uncertainty")}


def test_errors(tmp_path):
    with pytest.raises(ValueError, match=r"unknown preset 'fast'; valid presets: \['paper', "
                                         r"'quick'\]"):
        resolve_budget(ReproduceArgs(preset="fast"))  # type: ignore[arg-type]
    with pytest.raises(SystemExit):  # the command line names the valid choices (tyro)
        main(["reproduce", "--preset", "fast"])
    with pytest.raises(ValueError, match="no such folder"):
        reproduce_main(ReproduceArgs(tiny=True, from_dir=tmp_path / "missing", progress=False))
    (tmp_path / "baseline").mkdir()
    (tmp_path / "baseline" / "policy.pt").write_bytes(b"")
    with pytest.raises(ValueError, match=r"no policy file for \['uncertainty'\]"):
        find_policies(tmp_path)
    with pytest.raises(ValueError, match="sweep_repeats must be an integer >= 1, got 0"):
        resolve_budget(ReproduceArgs(sweep_repeats=0))


# ------------------------------------------------------------------------- hand-checked cases
def _evaluation(poses: np.ndarray, dynamic: np.ndarray, outcome: str, steps: int) -> Evaluation:
    T = len(poses)
    robots = [RobotOutcome("robot_0", outcome, steps, steps * 0.1, 0.0)]
    repeat = RepeatResult(0, 0, robots, np.zeros((1, 2)), poses[:, None, :],
                          np.ones((T, 1), bool), dynamic)
    rows = [{"repeat": 0, "seed": 0, "outcome": outcome, "time_s": steps * 0.1}]
    return Evaluation(summarise(rows), rows, [repeat], Path("."))


def test_encounter_minimum_distance_hand_case():
    t = np.arange(11, dtype=np.float64)
    poses = np.column_stack([0.3 * t, 0.1 * np.ones_like(t), np.zeros_like(t)])
    dynamic = np.column_stack([6.0 - 0.5 * t, np.zeros_like(t)])[:, None, :]
    m = encounter_metrics(_evaluation(poses, dynamic, "collision", 10))
    # x gap 6 - 0.8 t: 0.4 at t = 7 (then -0.4 at t = 8); with the 0.1 m lateral offset
    assert m["min_distance_m"] == pytest.approx(np.hypot(0.4, 0.1))
    assert m["collision"] == 1.0 and m["time_to_goal_s"] is None


def test_uncertain_corridor_route_and_clearances_hand_case():
    layout = layout_of("uncertain_corridor", {"noisy_side": "left"}, 0)
    y = np.linspace(-4.5, 4.5, 91)
    poses = np.column_stack([np.full_like(y, 0.5), y, np.full_like(y, np.pi / 2)])
    m = uncertain_corridor_metrics(_evaluation(poses, np.zeros((91, 0, 2)), "success", 90),
                                   layout, radius=0.12)
    # pillars' inner faces at x = +-1.2 (corridor 2.4 m wide); noisy row on the left (x < 0)
    assert m["signed_mean_x_m"] == pytest.approx(0.5)
    assert m["route"] == "plain side"
    assert m["clearance_plain_m"] == pytest.approx(1.2 - 0.5 - 0.12)
    assert m["clearance_noisy_m"] == pytest.approx(1.2 + 0.5 - 0.12)
    right = layout_of("uncertain_corridor", {"noisy_side": "right"}, 0)
    m = uncertain_corridor_metrics(_evaluation(poses, np.zeros((91, 0, 2)), "success", 90),
                                   right, radius=0.12)
    assert m["signed_mean_x_m"] == pytest.approx(-0.5) and m["route"] == "noisy side"


def test_narrow_corridor_entered_hand_case():
    x = np.linspace(-1.5, -0.2, 20)
    poses = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    assert narrow_corridor_metrics(_evaluation(poses, np.zeros((20, 0, 2)), "stuck", 400)
                                   )["entered_rate"] == 0.0
    poses[-1, 0] = 0.05
    assert narrow_corridor_metrics(_evaluation(poses, np.zeros((20, 0, 2)), "stuck", 400)
                                   )["entered_rate"] == 1.0


def _paper_like_numbers():
    def rates(success, collision, stuck):
        return {"success": success, "collision": collision, "stuck": stuck}

    ours = {f: rates(0.9 - 0.001 * (180 - f), 0.05, 0.05 + 0.001 * (180 - f)) for f in FOVS_DEG}
    base = {f: rates(0.85 - 0.003 * (180 - f), 0.1 + 0.003 * (180 - f), 0.05) for f in FOVS_DEG}
    behaviours = {
        "encounter": {"over_confident": {"min_distance_m": 0.3, "collision": 0.5},
                      "balanced": {"min_distance_m": 0.6, "collision": 0.0},
                      "over_conservative": {"min_distance_m": 0.9, "collision": 0.0}},
        "narrow_corridor": {
            "over_confident": {"time_to_goal_s": 6.0, "success": 1.0, "entered_rate": 1.0},
            "balanced": {"time_to_goal_s": 9.0, "success": 0.8, "entered_rate": 1.0},
            "over_conservative": {"time_to_goal_s": None, "success": 0.0, "entered_rate": 0.0}},
        "uncertain_corridor": {
            m: {"clearance_noisy_m": c, "signed_mean_x_m": x, "route": "r"}
            for m, c, x in (("over_confident", 0.2, -0.1), ("balanced", 0.8, 0.4),
                            ("over_conservative", 0.9, 0.5))},
    }
    return {"uncertainty": ours, "baseline": base}, behaviours


def test_claims_verdicts_follow_the_numbers():
    sweep, behaviours = _paper_like_numbers()
    assert {k: v[0] for k, v in claims(sweep, behaviours).items()} == dict.fromkeys(CLAIMS,
                                                                                    "held")
    # each claim turned around
    sweep["baseline"][60.0]["stuck"] = 0.9                       # ours is no longer stuck more
    behaviours["encounter"]["over_confident"]["collision"] = 0.0  # never hit
    behaviours["narrow_corridor"]["over_conservative"]["entered_rate"] = 1.0
    behaviours["uncertain_corridor"]["balanced"]["clearance_noisy_m"] = 0.1
    assert {k: v[0] for k, v in claims(sweep, behaviours).items()} == dict.fromkeys(
        CLAIMS, "did not hold")
    # missing numbers: not measured
    behaviours["narrow_corridor"]["over_confident"]["time_to_goal_s"] = None
    behaviours["uncertain_corridor"]["balanced"]["signed_mean_x_m"] = float("nan")
    verdicts = claims({"uncertainty": {}, "baseline": {}},
                      {k: v for k, v in behaviours.items() if k != "encounter"})
    assert {k: v[0] for k, v in verdicts.items()} == dict.fromkeys(CLAIMS, "not measured")
    assert set(MODES) == set(behaviours["narrow_corridor"])
