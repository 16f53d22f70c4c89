"""``uncertain-crowd study --precision``: one precision for every run of a study folder.

A study compares runs that should differ in their seeds only; ``--precision auto`` resolved per
run would give a folder resumed on another kind of CPU runs in bf16 beside runs in fp32. The
reference is the runs' own ``config.json``: what the study resolves must be what they hold.
"""

from __future__ import annotations

import json
from dataclasses import replace

import pytest
from test_study import TINY_TRAIN

from trainers.common import hardware
from trainers.study.report import precision_text
from trainers.study.runner import StudyArgs, run_config, study, study_precision


def hold_run(folder, variant, seed, precision):
    """A run folder holding only the config.json the study would give it in ``precision``."""
    cfg = run_config(StudyArgs(out=folder, precision=precision), variant, seed)
    run = folder / f"{variant}-seed{seed}"
    run.mkdir(parents=True)
    (run / "config.json").write_text(json.dumps(cfg.to_json()))


def tiny(out, **kwargs):
    """A study of one baseline run of one episode and two cells of one robot-episode each."""
    return StudyArgs(out=out, variants=("baseline",), preset="quick", episodes=1,
                     malfunctions=("stuck",), fovs_deg=(90.0,), behaviours=(), probe=False,
                     generalisation=(), repeats=1, sweep_repeats=1, n_robots=3, workers=1,
                     extra_train=TINY_TRAIN, **kwargs)


@pytest.fixture
def bf16_machine(monkeypatch):
    """This machine's ``auto`` picks bf16 (a CPU with bf16 units), whatever the CPU is."""
    monkeypatch.setattr(hardware, "cpu_has_bf16", lambda: True)


def test_auto_keeps_the_precision_the_folder_holds(tmp_path, bf16_machine):
    assert study_precision(StudyArgs(out=tmp_path / "new")) == "bf16"  # nothing held: here
    hold_run(tmp_path / "s", "baseline", 0, "fp32")
    assert study_precision(StudyArgs(out=tmp_path / "s")) == "fp32"
    # a new folder that continues another study's runs takes theirs
    args = StudyArgs(out=tmp_path / "more", warm_start=tmp_path / "s")
    assert study_precision(args) == "fp32"


def test_a_precision_the_runs_do_not_have_is_an_error_naming_them(tmp_path):
    hold_run(tmp_path, "baseline", 0, "fp32")
    hold_run(tmp_path, "baseline", 1, "fp32")
    with pytest.raises(ValueError, match=r"trained in fp32 \(fp32: baseline-seed0, "
                                         r"baseline-seed1\), this study asks for 'bf16'"):
        study_precision(StudyArgs(out=tmp_path, precision="bf16"))
    hold_run(tmp_path, "baseline_aug", 0, "bf16")
    for asked in ("auto", "fp32"):
        with pytest.raises(ValueError, match=r"trained in bf16 and fp32 \(bf16: "
                                             r"baseline_aug-seed0; fp32: baseline-seed0, "):
            study_precision(StudyArgs(out=tmp_path, precision=asked))


def test_the_study_stops_before_any_work_on_a_mixed_folder(tmp_path):
    hold_run(tmp_path, "baseline", 0, "fp32")
    hold_run(tmp_path, "baseline", 1, "bf16")
    with pytest.raises(ValueError, match="a study's runs share one precision"):
        study(tiny(tmp_path, seeds=(0, 1, 2)))
    assert not (tmp_path / "baseline-seed2").exists()
    assert not (tmp_path / "invocations.csv").exists()


def test_precision_through_extra_train_points_at_the_option(tmp_path):
    with pytest.raises(ValueError, match="extra_train sets precision 'fp32': give --precision "
                                         "instead"):
        study(StudyArgs(out=tmp_path / "s", extra_train={"precision": "fp32"}))


def test_a_run_added_on_a_bf16_machine_trains_in_the_folders_fp32(tmp_path, monkeypatch):
    args = tiny(tmp_path / "s", seeds=(0,), precision="fp32")
    study(args)
    monkeypatch.setattr(hardware, "cpu_has_bf16", lambda: True)
    report = study(replace(args, seeds=(0, 1), precision="auto"))
    for seed in (0, 1):
        saved = json.loads((args.out / f"baseline-seed{seed}" / "config.json").read_text())
        assert saved["precision"] == "fp32"
    text = report.read_text()
    assert "| baseline | 1 | 1 | " in text and " | fp32 | " in text
    assert "not all trained alike" not in text


def test_the_report_warns_where_runs_were_trained_in_two_precisions():
    def run(precision):
        return {"episodes": 100, "updates": 1, "minutes": 1.0, "precision": precision}

    data = {"runs": {("baseline", 0): run("fp32"), ("baseline", 1): run("bf16"),
                     ("ufa", 0): run("fp32"), ("ufa", 1): None}}
    (_, line, _) = precision_text(data)
    assert line == ("**The runs were not all trained alike**: bf16 for baseline seed 1; fp32 for "
                    "the others. Differences between these runs are not the seeds' alone.")
    data["runs"][("baseline", 1)] = run("fp32")
    assert precision_text(data) == []
