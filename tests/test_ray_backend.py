"""The Ray backend: the tiny study gives the local backend's numbers on a Ray started
for the command, and on a local multi-node cluster that loses a worker node in the middle of a
training; without Ray, asking for it is an error naming the extra.

The fault test starts a head (no CPUs) and two worker nodes of one CPU each as separate
``ray start`` processes on the loopback (:class:`trainers.backends.ray_cluster.LocalRayCluster`),
runs the study as a command pointed at it with ``--ray-address``, and kills one node (SIGKILL to
its ``ray start``, raylet and workers) while that node trains a run that has written a checkpoint:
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

from trainers.common.env_spec import EnvSpec
from trainers.evaluation.evaluate import EvaluateArgs, evaluate
from trainers.study.config import StudyArgs
from trainers.study.runner import study

CELLS = ("full", "stuck-fov90")
BEHAVIOUR_CELLS = {"baseline": ("encounter",),
                   "uncertainty": tuple(f"encounter-{m}" for m in
                                        ("over_confident", "balanced", "over_conservative"))}
STUDY_TIMEOUT_S = 300


def tiny_args(root: Path, **kwargs) -> StudyArgs:
    return StudyArgs(out=root / "local", predictor=root / "predictor.pt", seeds=(0,),
                     variants=("baseline", "uncertainty"), preset="quick", episodes=1,
                     malfunctions=("stuck",), fovs_deg=(90.0,), repeats=1, sweep_repeats=1,
                     behaviours=("encounter",), behaviour_repeats=1, n_robots=3,
                     probe_episodes=1, workers=1, extra_train=TINY_TRAIN, generalisation=(),
                     **kwargs)


def assert_same_numbers(a: StudyArgs, b: StudyArgs) -> None:
    """Every cell's counts, rates and time to goal, every behaviour cell's metrics, every probe,
    and REPORT.md from its first table of results on (the header and the training minutes are
    times) are equal."""
    for v in a.variants:
        for s in a.seeds:
            cells = [d.out / "cells" / f"{v}-seed{s}" for d in (a, b)]
            for cell in CELLS + BEHAVIOUR_CELLS[v]:
                x, y = (json.loads((c / cell / "summary.json").read_text()) for c in cells)
                for key in ("counts", "rates", "time_to_goal_s"):
                    assert x[key] == y[key], (v, s, cell, key)
            for cell in BEHAVIOUR_CELLS[v]:
                x, y = (json.loads((c / cell / "metrics.json").read_text()) for c in cells)
                assert x == y, (v, s, cell)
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
    with pytest.raises(ImportError, match=r"uncertain-crowd\[ray\]"):
        evaluate(EvaluateArgs(policy="goal_seeker", repeats=1, env=EnvSpec(n_robots=2),
                              backend="ray", out=tmp_path / "e", progress=False))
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
    base = EvaluateArgs(policy="goal_seeker", repeats=3, env=EnvSpec(n_robots=3, max_cycles=80),
                        save_poses=False, progress=False, out=tmp_path / "local")
    local = evaluate(base)
    on_ray = evaluate(replace(base, backend="ray", workers=2, out=tmp_path / "ray"))
    assert on_ray.rows == local.rows and on_ray.summary["rates"] == local.summary["rates"]
    # a learned policy with repeats in lockstep: each Ray task takes whole batches, so every
    # repeat shares its batch with the repeats it shares it with locally (5 repeats: 2, 2, 1)
    import torch

    from policies.actors import GaussianActor
    from policies.learned import save_policy

    actor = GaussianActor(n_beams=180, conv_channels=4, fc_sizes=(8, 8),
                          generator=torch.Generator().manual_seed(0))
    learned = replace(base, policy=str(save_policy(tmp_path / "p.pt", actor)), repeats=5,
                      batch=2, env=EnvSpec(n_robots=6, max_cycles=40), out=tmp_path / "l")
    local = evaluate(learned)
    on_ray = evaluate(replace(learned, backend="ray", workers=2, out=tmp_path / "lr"))
    assert on_ray.rows == local.rows and on_ray.summary["rates"] == local.summary["rates"]


FAULT_TRAIN = {**TINY_TRAIN, "checkpoint_every": "1"}


def study_command(args: StudyArgs, address: str) -> list[str]:
    """The `uncertain-crowd study` command line of ``args`` on the cluster at ``address``."""
    extra = [x for kv in args.extra_train.items() for x in kv]
    return [sys.executable, "-m", "trainers.cli", "study", "--out", str(args.out),
            "--predictor", str(args.predictor), "--seeds", *map(str, args.seeds),
            "--variants", *args.variants, "--preset", args.preset,
            "--episodes", str(args.episodes), "--malfunctions", *args.malfunctions,
            "--fovs-deg", *map(str, args.fovs_deg), "--repeats", "1", "--sweep-repeats", "1",
            "--behaviours", *args.behaviours, "--behaviour-repeats", str(args.behaviour_repeats),
            "--generalisation", *args.generalisation, "--n-robots", str(args.n_robots),
            "--probe-episodes", "1", "--extra-train", *extra,
            "--backend", "ray", "--ray-address", address]


def kill_while_training(cluster, node, out: Path, deadline: float, killed: dict) -> None:
    """Kill ``node`` as soon as one of its workers holds a run folder's lock (a training in
    progress: the lock file names its holder's PID) and that run has written a checkpoint."""
    while time.monotonic() < deadline and not killed:
        pids = {p.pid for p in cluster.processes(node)}
        for lock in out.glob("*-seed*/.lock"):
            holder = lock.read_text().split()
            if len(holder) > 1 and int(holder[1]) in pids and \
                    (lock.parent / "checkpoint.pt").is_file():
                killed.update(run=lock.parent.name, pid=int(holder[1]),
                              processes=cluster.kill_node(node))
                return
        time.sleep(0.1)


@needs_ray
def test_the_study_survives_a_lost_worker_node_with_the_numbers_of_a_local_run(local_study):
    from trainers.backends.ray_cluster import LocalRayCluster

    root = local_study.out.parent
    local = replace(local_study, out=root / "fault-local", seeds=(0, 1), episodes=3,
                    extra_train=FAULT_TRAIN)
    study(local)  # the uninterrupted reference
    on_ray = replace(local, out=root / "fault-ray")
    with LocalRayCluster(Path("/tmp") / f"uc-ray-{root.name}") as cluster:
        doomed = cluster.add_node(num_cpus=1)
        cluster.add_node(num_cpus=1)
        killed: dict = {}
        killer = threading.Thread(target=kill_while_training, daemon=True,
                                  args=(cluster, doomed, on_ray.out,
                                        time.monotonic() + STUDY_TIMEOUT_S, killed))
        killer.start()
        done = subprocess.run(study_command(on_ray, cluster.address), capture_output=True,
                              text=True, timeout=STUDY_TIMEOUT_S)
        killer.join(5)
        assert done.returncode == 0, done.stderr[-3000:]
        assert killed, "the doomed node never trained a run with a checkpoint"
        assert not cluster.processes(doomed)  # the node is gone, workers and all
    # Ray retried the lost task; the retry found the checkpoint the lost attempt had written,
    # so it resumed from there (train_task resumes whenever checkpoint.pt exists)
    assert "retries remaining, so the task will be retried" in done.stdout + done.stderr
    assert_same_numbers(local, on_ray)
    with open(on_ray.out / killed["run"] / "metrics.csv") as f:  # no episode written twice
        assert [line.split(",")[0] for line in f][1:] == ["0", "1", "2"]
