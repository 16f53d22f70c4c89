"""``uncertain-crowd study``: a tiny study end to end, its resumption, its report's arithmetic.

References: the report's numbers are recomputed from the cells' ``summary.json``; the t-table
against a numerical integration of the Student-t density; a rerun keeps every file it finds and
a removed cell comes back with the same numbers (the evaluation depends on its seeds only).
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from policies.predictor import UncertaintyPredictor
from trainers.study.report import T975, over_seeds, t_interval
from trainers.study.runner import StudyArgs, study

TINY_TRAIN = {"max_cycles": "60", "learning_starts": "100", "random_transitions": "100"}


def tiny_predictor(path):
    p = UncertaintyPredictor(n_beams=180, hidden_size=8)
    g = torch.Generator().manual_seed(0)
    with torch.no_grad():
        for param in p.parameters():
            param.uniform_(-0.3, 0.3, generator=g)
    p.set_calibration(0.02, 0.5)
    return p.save(path)


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory):
    root = tmp_path_factory.mktemp("study")
    args = StudyArgs(out=root / "s", predictor=tiny_predictor(root / "predictor.pt"),
                     seeds=(0, 1), variants=("baseline", "uncertainty"), preset="quick",
                     episodes=1, malfunctions=("fill0.1", "stuck"), fovs_deg=(90.0,),
                     behaviours=("encounter", "corridor0.7", "uncertain_corridor"),
                     behaviour_repeats=1,
                     repeats=1, sweep_repeats=1, n_robots=3, probe_episodes=1, workers=1,
                     generalisation=("crowd",), generalisation_malfunctions=("stuck",),
                     generalisation_repeats=1, extra_train=TINY_TRAIN)
    return args, study(args)


def summary(args, run, cell):
    return json.loads((args.out / "cells" / run / cell / "summary.json").read_text())


def test_the_study_evaluates_the_generalisation_set_and_aggregates_it(tiny_study):
    args, report = tiny_study
    # the crowd scene healthy and under stuck beams, from its fixed test seeds
    g = summary(args, "baseline-seed1", "gen-crowd-stuck-fov90")
    assert g["malfunction"] == "stuck" and g["effective_fov_deg"] == 90.0
    assert g["robot_episodes"] == 24 and g["seed_range"]["first"] == 900_000
    assert g["config"]["batch"] == args.eval_batch == 10  # the cells' repeats in lockstep
    assert summary(args, "uncertainty-seed0", "gen-crowd")["effective_fov_deg"] is None
    text = report.read_text()
    assert "## Resilience over training seeds (rliable)" in text
    assert "| generalisation, no fault |" in text and "| generalisation, stuck at 90 deg |" in text
    assert (args.out / "profiles.png").stat().st_size > 0


def test_the_study_trains_probes_evaluates_and_reports_every_cell(tiny_study):
    args, report = tiny_study
    for run in ("baseline-seed0", "baseline-seed1", "uncertainty-seed0", "uncertainty-seed1"):
        assert (args.out / run / "policy.pt").is_file()
        assert json.loads((args.out / run / "config.json").read_text())["episodes"] == 1
    assert (args.out / "uncertainty-seed0" / "probe" / "probe.json").is_file()
    assert not (args.out / "baseline-seed0" / "probe").exists()
    s = summary(args, "uncertainty-seed1", "stuck-fov90")
    assert s["malfunction"] == "stuck" and s["effective_fov_deg"] == 90.0
    assert s["robot_episodes"] == 3 and s["seed_range"] == {"first": 0, "last": 0}
    assert summary(args, "baseline-seed0", "full")["effective_fov_deg"] is None
    with open(args.out / "cells.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * 2 * (3 + 2)  # 3 sweep cells and 2 of the generalisation set
    text = report.read_text()
    for section in ("## Training budgets", "## Full field of view", "## Uncertainty sensitivity",
                    "### fill0.1: blind beams read 0.1 m", "### stuck: blind beams stuck"):
        assert section in text
    # the full-FOV row of the baseline is the mean over its two seeds' summaries
    rates = [summary(args, f"baseline-seed{s}", "full")["rates"]["success"]["rate"]
             for s in (0, 1)]
    assert f"| baseline | {over_seeds(rates)} |" in text
    assert "uncertainty vs baseline: **" in text
    # the budgets say how best_policy.pt is selected and which actor the cells evaluate
    cfg = json.loads((args.out / "baseline-seed0" / "config.json").read_text())
    assert (f"{cfg['eval_episodes']} episodes of {cfg['scenario']} every {cfg['eval_every']} "
            "episodes.") in text
    assert "| baseline | 1 | 1 | " in text and "| last (after episode 1) |" in text
    assert (args.out / "sweep.png").stat().st_size > 0
    # behaviour scenes: each mode of the uncertainty-aware policy, the baseline once
    cells = args.out / "cells" / "uncertainty-seed0"
    for mode in ("over_confident", "balanced", "over_conservative"):
        m = json.loads((cells / f"encounter-{mode}" / "metrics.json").read_text())
        assert m["min_distance_m"] >= 0 and m["robot_episodes"] == 1
    assert json.loads((cells / "encounter-balanced" / "summary.json").read_text())["mode"] \
        == "balanced"
    assert (args.out / "cells" / "baseline-seed1" / "corridor0.7" / "metrics.json").is_file()
    c = json.loads((cells / "corridor0.7-balanced" / "summary.json").read_text())
    assert c["scenario"] == "narrow_corridor"
    assert c["config"]["env"]["env_options"] == {"width": 0.7}
    assert "### corridor0.7: `narrow_corridor`" in text and "| uncertainty (over_confident) |" \
        in text
    # the uncertain corridor's clearance is the behaviour metric of the cell's poses
    # (trainers.evaluation.behaviours)
    u = json.loads((cells / "uncertain_corridor-balanced" / "metrics.json").read_text())
    assert set(u) >= {"clearance_noisy_m", "clearance_plain_m", "signed_mean_x_m", "route"}
    assert "### uncertain_corridor: `uncertain_corridor`" in text
    # the folder records the invocation that ran the tasks, and the report states its time
    with open(args.out / "invocations.csv", newline="") as f:
        (row,) = list(csv.DictReader(f))  # the fixture's one invocation (the module's first test)
    assert row["checkpoint"] == "last" and row["workers"] == "1" and float(row["wall_s"]) > 0
    assert f"took {float(row['wall_s']) / 60:.1f} min in all" in text
    # the claims table: one row per malfunction and scene, a verdict for the aware variant
    table = text.split("## The paper's four claims")[1].split("\n## ")[0]
    assert "| claim | case | uncertainty |" in table
    for case in ("fill0.1", "stuck", "encounter", "corridor0.7", "uncertain_corridor"):
        assert f"| {case} | " in table


def test_a_rerun_keeps_what_is_there_and_recomputes_a_removed_cell_identically(tiny_study):
    args, _ = tiny_study
    kept = {p: p.stat().st_mtime_ns for p in (args.out / "baseline-seed0" / "checkpoint.pt",
                                              args.out / "cells" / "baseline-seed1" / "full" /
                                              "summary.json")}
    cell = args.out / "cells" / "uncertainty-seed0" / "fill0.1-fov90"
    before = json.loads((cell / "summary.json").read_text())
    for f in cell.iterdir():
        f.unlink()
    study(args)
    assert {p: p.stat().st_mtime_ns for p in kept} == kept
    after = json.loads((cell / "summary.json").read_text())
    assert after["rates"] == before["rates"] and after["counts"] == before["counts"]


def test_the_best_checkpoints_are_evaluated_beside_the_last_ones(tiny_study):
    """--checkpoint best: the same runs, their best_policy.pt evaluated and probed into folders
    and a report of their own; what --checkpoint last made is left as it was."""
    args, report = tiny_study
    last = report.read_text()
    best = replace(args, checkpoint="best", malfunctions=("stuck",), behaviours=())
    path = study(best)
    assert path == args.out / "REPORT_best.md" and report.read_text() == last
    for run in ("baseline-seed0", "uncertainty-seed1"):
        for cell in ("full", "stuck-fov90"):
            s = json.loads((args.out / "cells_best" / run / cell / "summary.json").read_text())
            assert s["policy_file"] == str(args.out / run / "best_policy.pt")
            assert summary(args, run, cell)["policy_file"] == str(args.out / run / "policy.pt")
    probe = json.loads((args.out / "uncertainty-seed0" / "probe_best" / "probe.json").read_text())
    assert probe["summary"] is not None
    assert (args.out / "sweep_best.png").is_file() and (args.out / "cells_best.csv").is_file()
    text = path.read_text()
    assert "best checkpoints (best_policy.pt)" in text
    # the evaluated actor is the one best_policy.pt records, with its in-training success
    info = torch.load(args.out / "uncertainty-seed1" / "best_policy.pt", weights_only=True)["info"]
    e = info["last_eval"]
    assert (f"| uncertainty | 1 | 1 | {info['updates']:,} | ") in text
    assert (f"best: after episode {info['episode']}, in-training success "
            f"{100 * e['success_rate']:.1f} % of {e['robot_episodes']} robot-episodes |") in text
    with pytest.raises(ValueError, match="checkpoint"):
        study(replace(args, checkpoint="first"))


def test_a_report_only_rewrite_adds_no_invocation_and_says_so(tiny_study):
    args, report = tiny_study
    rows = (args.out / "invocations.csv").read_text()
    text = study(replace(args, report_only=True)).read_text()
    assert (args.out / "invocations.csv").read_text() == rows
    assert "this report was rewritten from the folder (`--report-only`)" in text
    n = len(rows.splitlines()) - 1
    assert f"the {n} invocation{'s' * (n != 1)} recorded in `invocations.csv`" in text


def test_an_interrupted_invocation_is_recorded(tiny_study, tmp_path, monkeypatch):
    import trainers.study.runner

    def interrupted(*_args, **_kwargs):
        raise KeyboardInterrupt

    args, _ = tiny_study
    monkeypatch.setattr(trainers.study.runner, "run_graph", interrupted)
    with pytest.raises(KeyboardInterrupt):
        study(replace(args, out=tmp_path / "interrupted"))
    with open(tmp_path / "interrupted" / "invocations.csv", newline="") as f:
        (row,) = list(csv.DictReader(f))
    assert row["checkpoint"] == "last" and float(row["wall_s"]) >= 0


def test_an_invocation_killed_without_warning_keeps_its_time_to_its_last_task(tiny_study,
                                                                              tmp_path,
                                                                              monkeypatch):
    """The row is written when the invocation starts and rewritten as each task ends, so a kill
    -9 (which runs no ``finally``) leaves the time up to the last finished task."""
    import time as clock

    import trainers.study.runner

    seen = []

    def one_task_then_killed(roots, on_done, *_args):
        clock.sleep(0.2)
        on_done(roots[0])  # the first task ends
        with open(out / "invocations.csv", newline="") as f:
            seen.extend(csv.DictReader(f))
        raise KeyboardInterrupt

    args, _ = tiny_study
    out = tmp_path / "killed"
    monkeypatch.setattr(trainers.study.runner, "run_graph", one_task_then_killed)
    monkeypatch.setattr(trainers.study.runner, "after_training", lambda *_a: [])
    with pytest.raises(KeyboardInterrupt):
        study(replace(args, out=out))
    (row,) = seen  # one row for this invocation, updated in place, before any finally
    assert float(row["wall_s"]) >= 0.2
    with open(out / "invocations.csv", newline="") as f:
        (last,) = list(csv.DictReader(f))
    assert last["started_utc"] == row["started_utc"] and float(last["wall_s"]) >= 0.2


def test_two_workers_give_the_numbers_of_one(tiny_study, tmp_path):
    args, _ = tiny_study

    pooled = replace(args, out=tmp_path / "pooled", workers=2, variants=("uncertainty",),
                     seeds=(1,), malfunctions=("stuck",))
    study(pooled)
    for cell in ("full", "stuck-fov90"):
        a = summary(args, "uncertainty-seed1", cell)
        b = summary(pooled, "uncertainty-seed1", cell)
        assert a["rates"] == b["rates"] and a["counts"] == b["counts"]
    probe = [json.loads((d / "uncertainty-seed1" / "probe" / "probe.json").read_text())["summary"]
             for d in (args.out, pooled.out)]
    assert probe[0] == probe[1]


def test_t_table_is_the_student_t_quantile():
    # P(|T| <= t) for the Student-t density with df degrees of freedom, integrated numerically
    for df, t in enumerate(T975, start=1):
        x = np.linspace(0.0, t, 200_001)
        c = math.gamma((df + 1) / 2) / (math.sqrt(df * math.pi) * math.gamma(df / 2))
        pdf = c * (1 + x ** 2 / df) ** (-(df + 1) / 2)
        assert 2 * np.trapezoid(pdf, x) == pytest.approx(0.95, abs=2e-4)


def test_the_central_claim_is_read_from_the_seed_means():
    from trainers.study.report import claim_line

    args = StudyArgs(seeds=(0, 1, 2), fovs_deg=(120.0, 60.0))

    def data(ours, base):  # per FOV, per seed success rates
        cells = {}
        for v, rates in (("uncertainty", ours), ("baseline", base)):
            for f, per_seed in zip((120, 60), rates):
                for s, r in enumerate(per_seed):
                    cells[v, s, f"noise-fov{f}"] = {"rates": {"success": {"rate": r}}}
        return {"cells": cells}

    # ours better at 120 (+0.1 on every seed), equal on average at 60 -> holds, worst FOV 60
    text = claim_line(args, data([[0.9, 0.8, 0.7], [0.5, 0.7, 0.6]],
                                 [[0.8, 0.7, 0.6], [0.6, 0.6, 0.6]]), "noise", "uncertainty")
    assert "**holds**" in text and "FOV 60 deg: +0.0 %" in text and "includes 0" in text
    # worse by 0.1 on every seed at 60: does not hold, and the interval excludes 0
    text = claim_line(args, data([[0.9, 0.8, 0.7], [0.5, 0.5, 0.5]],
                                 [[0.8, 0.7, 0.6], [0.6, 0.6, 0.6]]), "noise", "uncertainty")
    assert "**does not hold**" in text and "FOV 60 deg: -10.0 %" in text
    assert "includes 0" not in text
    zero = [[0.0] * 3, [0.0] * 3]
    assert "not informative" in claim_line(args, data(zero, zero), "noise", "uncertainty")
    assert "not measured yet" in claim_line(args, {"cells": {}}, "noise", "uncertainty")


def test_a_claim_pairs_a_variant_with_the_baseline_of_its_training_scenes():
    from trainers.study.config import VARIANTS, baseline_for
    from trainers.study.report import claim_line

    assert baseline_for("uncertainty") == baseline_for("uncertainty_mono1") == "baseline"
    assert baseline_for("uncertainty_cap1_hazards") == "baseline_hazards"
    assert all(baseline_for(v) for v in VARIANTS)  # exactly one for each variant
    args = StudyArgs(seeds=(0, 1), fovs_deg=(60.0,))
    cells = {(v, s, "noise-fov60"): {"rates": {"success": {"rate": r}}}
             for v, r in (("uncertainty_hazards", 0.5), ("baseline", 0.4),
                          ("baseline_hazards", 0.6)) for s in (0, 1)}
    text = claim_line(args, {"cells": cells}, "noise", "uncertainty_hazards")
    assert text.startswith("- uncertainty_hazards vs baseline_hazards: **does not hold**")
    assert "-10.0 %" in text


def scene_data(v, seeds, b, by_mode):
    """Behaviour-cell metrics for the report's functions: ``by_mode[mode][key]`` per seed."""
    return {"scenes": {(v, s, f"{b}-{mode}"): {k: vals[i] for k, vals in metrics.items()}
                       for mode, metrics in by_mode.items() for i, s in enumerate(seeds)}}


def test_every_variant_is_a_valid_training_configuration():
    from trainers.sac.config import resolve_config
    from trainers.study.config import VARIANTS

    for name, options in VARIANTS.items():
        extra = {"predictor": "p.pt"} if options["policy"] == "uncertainty" else {}
        cfg = resolve_config("study", **options, **extra)
        assert cfg.policy == options["policy"], name
    cfg = resolve_config("study", predictor="p.pt",
                         **VARIANTS["uncertainty_fault_aug_mask_unchanged"])
    assert (cfg.fault_evidence, cfg.fault_mask) == (True, "unchanged")
    assert resolve_config("study", predictor="p.pt",
                          **VARIANTS["uncertainty_fault_aug"]).fault_mask == "all"


def test_the_scene_claims_follow_the_reproduce_criteria_on_seed_means():
    from trainers.study.report import scene_claim

    args = StudyArgs(seeds=(0, 1), variants=("uncertainty",))
    # uncertain corridor: balanced 0.5 m from the noisy pillars on average, over-confident 0.4 m
    d = scene_data("uncertainty", (0, 1), "uncertain_corridor", {
        "balanced": {"clearance_noisy_m": [0.6, 0.4], "signed_mean_x_m": [0.3, -0.1]},
        "over_confident": {"clearance_noisy_m": [0.2, 0.6], "signed_mean_x_m": [0.0, 0.1]}})
    verdict, numbers = scene_claim(args, d, "uncertain_corridor", "uncertainty")
    assert verdict == "holds" and "balanced 0.50 m vs over-confident 0.40 m" in numbers
    d["scenes"]["uncertainty", 1, "uncertain_corridor-balanced"]["clearance_noisy_m"] = 0.1
    assert scene_claim(args, d, "uncertain_corridor", "uncertainty")[0] == "does not hold"
    # a mode that never reached the corridor on a seed (its mean x is NaN): not measured
    d["scenes"]["uncertainty", 0, "uncertain_corridor-over_confident"]["signed_mean_x_m"] = \
        float("nan")
    assert scene_claim(args, d, "uncertain_corridor", "uncertainty")[0] == "not measured"
    # encounter: over-conservative 1.2 > balanced 1.0 m and over-confident hit on one seed
    d = scene_data("uncertainty", (0, 1), "encounter", {
        "over_conservative": {"min_distance_m": [1.2, 1.2]},
        "balanced": {"min_distance_m": [1.0, 1.0]},
        "over_confident": {"collision": [0.0, 0.5]}})
    assert scene_claim(args, d, "encounter", "uncertainty")[0] == "holds"
    d["scenes"]["uncertainty", 1, "encounter-over_confident"]["collision"] = 0.0
    assert scene_claim(args, d, "encounter", "uncertainty")[0] == "does not hold"
    # narrow corridor: over-confident sooner, over-conservative enters in 25 % of the repeats
    d = scene_data("uncertainty", (0, 1), "corridor0.7", {
        "over_confident": {"time_to_goal_s": [10.0, 12.0]},
        "balanced": {"time_to_goal_s": [12.0, 12.0], "success": [1.0, 0.5]},
        "over_conservative": {"entered_rate": [0.5, 0.0]}})
    assert scene_claim(args, d, "corridor0.7", "uncertainty")[0] == "holds"
    scenes = d["scenes"]
    scenes["uncertainty", 0, "corridor0.7-over_conservative"]["entered_rate"] = 1.0
    assert scene_claim(args, d, "corridor0.7", "uncertainty")[0] == "does not hold"
    # the balanced mode never arrives (no time to goal): the claim fails, it is not unmeasured
    scenes["uncertainty", 0, "corridor0.7-over_conservative"]["entered_rate"] = 0.0
    for s in (0, 1):
        scenes["uncertainty", s, "corridor0.7-balanced"].update(success=0.0,
                                                                time_to_goal_s=float("nan"))
    verdict, numbers = scene_claim(args, d, "corridor0.7", "uncertainty")
    assert verdict == "does not hold" and "never arrives" in numbers
    # it arrives on one seed, the over-confident mode on none: no times to compare
    scenes["uncertainty", 1, "corridor0.7-balanced"].update(success=0.5, time_to_goal_s=14.0)
    for s in (0, 1):
        scenes["uncertainty", s, "corridor0.7-over_confident"]["time_to_goal_s"] = float("nan")
    assert scene_claim(args, d, "corridor0.7", "uncertainty")[0] == "not measured"


def test_the_claims_table_gives_each_aware_variant_a_verdict_per_case():
    from trainers.study.report import claims_section

    args = StudyArgs(seeds=(0,), fovs_deg=(60.0,), malfunctions=("noise",),
                     behaviours=("encounter",),
                     variants=("baseline", "uncertainty", "uncertainty_hazards"))
    cells = {(v, 0, "noise-fov60"): {"rates": {"success": {"rate": r}}}
             for v, r in (("uncertainty", 0.7), ("baseline", 0.6),
                          ("uncertainty_hazards", 0.9))}
    table = claims_section(args, {"cells": cells, "scenes": {}})
    assert "| claim | case | uncertainty | uncertainty_hazards |" in table
    assert "| sensor malfunction (V-D) | noise | holds | no baseline in the study |" in table
    assert "| encounter (V-B) | encounter | not measured | not measured |" in table
    assert claims_section(replace(args, variants=("baseline",)), {"cells": cells}) == []


def test_t_interval_worked_example():
    # values 0.8, 0.9, 1.0: mean 0.9, sd 0.1, half-width 4.303 * 0.1 / sqrt(3) = 0.24844
    mean, lo, hi = t_interval([0.8, 0.9, 1.0])
    assert mean == pytest.approx(0.9)
    assert hi - mean == pytest.approx(0.24844, abs=1e-5) and mean - lo == pytest.approx(hi - mean)
    assert t_interval([0.7]) == (0.7, None, None)


@pytest.mark.parametrize("kwargs, match", [
    (dict(variants=("baseline", "nope")), r"unknown variant\(s\) \['nope'\]; valid variants: "),
    (dict(variants=()), "variants must be a non-empty sequence of variants"),
    (dict(malfunctions=("melted",)), r"unknown malfunction\(s\) \['melted'\]"),
    (dict(fovs_deg=(180.0,)), r"fovs_deg must be a finite number in \(0, 180\) degrees .*got 180"),
    (dict(repeats=0), "repeats must be an integer >= 1, got 0"),
    (dict(workers=True), "workers must be an integer >= 1, got True"),
    (dict(seeds=(1, 1)), r"seeds must be distinct training seeds, got \(1, 1\)"),
    (dict(predictor="missing.pt"), "predictor 'missing.pt' is not a file"),
])
def test_bad_study_options_are_clear_errors(kwargs, match, tmp_path):
    with pytest.raises(ValueError, match=match):
        study(StudyArgs(out=tmp_path / "s", **kwargs))
    assert not (tmp_path / "s").exists()
