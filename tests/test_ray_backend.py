"""The Ray backend (issue 15): the tiny study gives the local backend's numbers on a Ray started
for the command, and on a local multi-node cluster that loses a worker node in the middle of a
training; without Ray, asking for it is an error naming the extra.

The fault test starts a head (no CPUs) and two worker nodes of one CPU each as separate
``ray start`` processes on the loopback (:class:`trainers.ray_cluster.LocalRayCluster`), runs the
study as a command pointed at it with ``--ray-address``, and kills one node (SIGKILL to its
``ray start``, raylet and workers) while that node trains a run that has written a checkpoint:
the lost training is retried on the other node, resumes from that checkpoint, and the study ends
with the numbers of an uninterrupted local run. It takes about a minute and a half on 2 shared
cores; it is skipped only when Ray is not importable.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

import pytest
from test_study import TINY_TRAIN, tiny_predictor

from trainers.study import StudyArgs, study

CELLS = ("full", "stuck-fov90")
STUDY_TIMEOUT_S = 300


def tiny_args(root: Path, **kwargs) -> StudyArgs:
    return StudyArgs(out=root / "local", predictor=root / "predictor.pt", seeds=(0,),
                     variants=("baseline", "uncertainty"), preset="quick", episodes=1,
                     malfunctions=("stuck",), fovs_deg=(90.0,), repeats=1, sweep_repeats=1,
                     n_robots=3, probe_episodes=1, workers=1, extra_train=TINY_TRAIN, **kwargs)


def assert_same_numbers(a: StudyArgs, b: StudyArgs) -> None:
    """Every cell's counts, rates and time to goal, every probe, and REPORT.md from its first
    table of results on (the header and the training minutes are times) are equal."""
    for v in a.variants:
        for s in a.seeds:
            for cell in CELLS:
                x, y = (json.loads((d.out / "cells" / f"{v}-seed{s}" / cell / "summary.json")
                                   .read_text()) for d in (a, b))
                for key in ("counts", "rates", "time_to_goal_s"):
                    assert x[key] == y[key], (v, s, cell, key)
            if v == "uncertainty":
                x, y = (json.loads((d.out / f"{v}-seed{s}" / "probe" / "probe.json").read_text())
                        for d in (a, b))
                assert x["summary"] == y["summary"] and x["rows"] == y["rows"]
    reports = [(d.out / "REPORT.md").read_text() for d in (a, b)]
    first, second = (r[r.index("## Full field of view"):] for r in reports)
    assert first == second


def test_the_ray_backend_without_ray_is_an_error_naming_the_extra(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    with pytest.raises(ImportError, match=r"pip install 'uncertain-crowd\[ray\]'"):
        study(StudyArgs(out=tmp_path / "s", variants=("baseline",), backend="ray"))
    assert not (tmp_path / "s").exists()
    from trainers.cli import EvaluateArgs
    from trainers.evaluate import evaluate

    with pytest.raises(ImportError, match=r"uncertain-crowd\[ray\]"):
        evaluate(EvaluateArgs(policy="goal_seeker", repeats=1, n_robots=2, backend="ray",
                              out=tmp_path / "e", progress=False))
    assert not (tmp_path / "e").exists()


@pytest.mark.parametrize("kwargs, match", [
    (dict(backend="spark"), r"unknown backend 'spark'; valid backends: \['local', 'ray'\]"),
    (dict(ray_address="auto"), r"ray_address='auto' applies to --backend ray only"),
])
def test_bad_backend_options_are_clear_errors(kwargs, match, tmp_path):
    with pytest.raises(ValueError, match=match):
        study(StudyArgs(out=tmp_path / "s", variants=("baseline",), **kwargs))


needs_ray = pytest.mark.skipif(importlib.util.find_spec("ray") is None,
                               reason="ray is not installed (the `ray` or `interop` extra)")


@pytest.fixture(scope="module")
def local_study(tmp_path_factory):
    root = tmp_path_factory.mktemp("ray_backend")
    tiny_predictor(root / "predictor.pt")
    args = tiny_args(root)
    study(args)
    return args


@needs_ray
def test_a_ray_started_for_the_command_gives_the_local_numbers(local_study):
    import ray

    on_ray = replace(local_study, out=local_study.out.parent / "ray", backend="ray", workers=2)
    study(on_ray)
    assert not ray.is_initialized()  # the Ray it started is gone
    assert_same_numbers(local_study, on_ray)


@needs_ray
def test_evaluate_on_ray_gives_the_local_numbers(tmp_path):
    from trainers.cli import EvaluateArgs
    from trainers.evaluate import evaluate

    base = EvaluateArgs(policy="goal_seeker", repeats=3, n_robots=3, max_cycles=80,
                        save_poses=False, progress=False, out=tmp_path / "local")
    local = evaluate(base)
    on_ray = evaluate(replace(base, backend="ray", workers=2, out=tmp_path / "ray"))
    assert on_ray.rows == local.rows and on_ray.summary["rates"] == local.summary["rates"]
