"""Forked runs (``trainers.sac.fork``) and a study that continues an earlier study's runs to a
larger budget (``uncertain-crowd study --warm-start``).

References: a fork resumed to 4 episodes against a run trained for 4 episodes from the start
(every weight and optimiser state equal, as the trainer's own bit-for-bit resume); the source
folder's files byte for byte before and after; the forked study's cells against those of a study
trained to the larger budget from the start.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import replace
from pathlib import Path

import pytest
import torch

from tests.test_sac import tiny_config
from tests.test_study import TINY_TRAIN
from trainers.fork import FORKED_FROM, fork_run, is_fork
from trainers.train_sac import read_checkpoint, resume, train
from trainers.study import StudyArgs, study


def digests(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and p.name != ".lock"}


def test_a_fork_continues_as_the_run_would_have_and_leaves_the_source_as_it_was(tmp_path):
    whole = train(tiny_config("baseline"), tmp_path / "whole", progress=False)
    assert whole.episodes_done == 4
    train(tiny_config("baseline", episodes=2), tmp_path / "source", progress=False)
    (tmp_path / "source" / "probe").mkdir()  # made from the source's policy: not forked
    (tmp_path / "source" / "probe" / "probe.json").write_text("{}")
    before = digests(tmp_path / "source")

    fork_run(tmp_path / "source", tmp_path / "fork")
    assert is_fork(tmp_path / "fork") and not is_fork(tmp_path / "source")
    record = json.loads((tmp_path / "fork" / FORKED_FROM).read_text())
    assert record["episode"] == 2 and record["source"] == str((tmp_path / "source").resolve())
    # the buffer and checkpoint are shared (hard links on one file system), the logs copied
    assert record["files"]["replay_buffer.npz"] == "linked"
    assert (tmp_path / "fork" / "replay_buffer.npz").stat().st_ino == \
        (tmp_path / "source" / "replay_buffer.npz").stat().st_ino
    assert (tmp_path / "fork" / "metrics.csv").stat().st_ino != \
        (tmp_path / "source" / "metrics.csv").stat().st_ino
    assert not (tmp_path / "fork" / "probe").exists()
    assert list((tmp_path / "fork" / "tb").glob("events.out.tfevents.*"))

    done = resume(tmp_path / "fork", episodes=4, progress=False)
    assert done.finished and done.episodes_done == 4
    assert digests(tmp_path / "source") == before  # not one byte of the source changed
    a, b = (read_checkpoint(tmp_path / r)["learner"] for r in ("whole", "fork"))
    assert a["updates"] == b["updates"] > 20
    for part in ("actor", "critic", "target"):
        for k in a[part]:
            assert torch.equal(a[part][k], b[part][k]), (part, k)
    rows = [(tmp_path / r / "metrics.csv").read_text().splitlines() for r in ("whole", "fork")]
    assert len(rows[1]) == 5  # header and episodes 0-3: the source's two, then the fork's own
    for ra, rb in zip(rows[0][1:], rows[1][1:]):
        assert ra.split(",")[:3] == rb.split(",")[:3]


def test_fork_errors_name_the_folder(tmp_path):
    with pytest.raises(ValueError, match="no checkpoint at"):
        fork_run(tmp_path / "nothing", tmp_path / "fork")
    train(tiny_config("baseline", episodes=1), tmp_path / "run", progress=False)
    with pytest.raises(ValueError, match="cannot be forked into its own folder"):
        fork_run(tmp_path / "run", tmp_path / "run")
    fork_run(tmp_path / "run", tmp_path / "fork")
    with pytest.raises(ValueError, match=f"{tmp_path / 'fork'} already holds a run"):
        fork_run(tmp_path / "run", tmp_path / "fork")


@pytest.fixture(scope="module")
def short_study(tmp_path_factory):
    root = tmp_path_factory.mktemp("warm")
    args = StudyArgs(out=root / "short", seeds=(0,), variants=("baseline",), preset="quick",
                     episodes=1, malfunctions=("stuck",), fovs_deg=(90.0,), behaviours=(),
                     generalisation=(), repeats=1, sweep_repeats=1, n_robots=3, workers=1,
                     probe=False, extra_train=TINY_TRAIN)
    study(args)
    return args


def test_a_warm_started_study_gives_the_cells_of_a_study_of_that_budget(short_study, tmp_path):
    before = digests(short_study.out)
    longer = replace(short_study, out=tmp_path / "longer", episodes=2,
                     warm_start=short_study.out)
    report = study(longer).read_text()
    assert digests(short_study.out) == before  # the earlier study is left as it was
    assert is_fork(longer.out / "baseline-seed0")
    assert read_checkpoint(longer.out / "baseline-seed0")["episode"] == 2
    straight = replace(short_study, out=tmp_path / "straight", episodes=2)
    study(straight)
    for cell in ("full", "stuck-fov90"):
        a, b = (json.loads((s.out / "cells" / "baseline-seed0" / cell / "summary.json")
                           .read_text()) for s in (longer, straight))
        assert a["counts"] == b["counts"] and a["rates"] == b["rates"]
    # a rerun keeps the fork and its cells
    kept = digests(longer.out / "cells")
    study(longer)
    assert digests(longer.out / "cells") == kept


def test_warm_start_and_budget_errors_are_clear(short_study, tmp_path):
    other = replace(short_study, out=tmp_path / "other", episodes=2, warm_start=short_study.out,
                    extra_train={**TINY_TRAIN, "batch_size": "8"})
    with pytest.raises(ValueError, match=r"not the one this study trains: batch_size 128 there, "
                                         r"8 here"):
        study(other)
    with pytest.raises(ValueError, match="warm_start .* is not a folder"):
        study(replace(short_study, out=tmp_path / "x", warm_start=tmp_path / "missing"))
    with pytest.raises(ValueError, match="is --out itself"):
        study(replace(short_study, warm_start=short_study.out))
    # the same folder with a larger budget: its cells would mix two budgets
    with pytest.raises(ValueError, match=r"was trained for 1 episodes \(1 done\), this study "
                                         r"gives 2: .*--warm-start"):
        study(replace(short_study, episodes=2))
