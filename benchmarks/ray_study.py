"""The study on the Ray backend against the local pool: wall-clock time of a tiny study on 1 and
2 local Ray worker nodes (and on the local pool of 1 and 2 processes), and the scheduling
overhead per evaluation cell (the same cells, on the local pool and on Ray).

The cluster is :class:`trainers.backends.ray_cluster.LocalRayCluster`: a head without CPUs and
worker nodes of one CPU each, separate ``ray start`` processes on the loopback of this machine,
started before the timing (their start-up is printed apart). A study's time includes the driver's
connection to the cluster. The cells' timing runs the evaluation cells of the tiny study's trained
runs again, with a connection made before it: total time / cells, and Ray minus local.

    .venv/bin/python benchmarks/ray_study.py            # markdown tables
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

import tyro

from trainers.backends.task_graph import run_graph
from trainers.evaluation.malfunctions import MALFUNCTIONS
from trainers.study.config import StudyArgs
from trainers.study.runner import eval_task, study

TINY_TRAIN = {"max_cycles": "60", "learning_starts": "100", "random_transitions": "100"}


@dataclass
class Args:
    nodes: tuple[int, ...] = (1, 2)
    """worker-node counts of the study timing (one CPU each)"""
    out: Path | None = None
    """scratch folder (None: a temporary one, removed after)"""


def tiny_study(root: Path) -> StudyArgs:
    from policies.predictor import UncertaintyPredictor

    predictor = UncertaintyPredictor(n_beams=180, hidden_size=8)
    predictor.set_calibration(0.02, 0.5)
    return StudyArgs(out=root / "study", predictor=predictor.save(root / "predictor.pt"),
                     seeds=(0, 1), variants=("baseline", "uncertainty"), preset="quick",
                     episodes=1, malfunctions=("fill0.1", "stuck"), fovs_deg=(90.0,),
                     repeats=1, sweep_repeats=1, n_robots=3, probe_episodes=1,
                     behaviours=(),  # the timed workload of BENCHMARKS.md: no behaviour cells
                     generalisation=(),  # nor generalisation cells (added after it was timed)
                     extra_train=TINY_TRAIN)


def timed(fn, *a) -> float:
    start = time.perf_counter()
    fn(*a)
    return time.perf_counter() - start


def time_cells(args: StudyArgs, workers: int, address: str | None) -> tuple[int, float]:
    """(cells, seconds) of every run's full cell and each malfunction at 90 deg, redone."""
    cells = [(None, None)] + [(m, 90.0) for m in MALFUNCTIONS]
    roots = [(eval_task, (args, v, s, m, f)) for v in args.variants for s in args.seeds
             for m, f in cells]
    shutil.rmtree(args.out / "cells", ignore_errors=True)
    if address is None:
        return len(roots), timed(run_graph, roots, lambda t: [], workers, "cells")
    from trainers.backends.ray_tasks import run_graph as run_on_ray
    from trainers.backends.ray_tasks import session

    with session(address, workers):
        return len(roots), timed(run_on_ray, roots, lambda t: [], address, "cpu", workers)


def main(a: Args) -> None:
    from trainers.backends.ray_cluster import LocalRayCluster

    root = Path(a.out or tempfile.mkdtemp(prefix="uc-ray-bench-"))
    args = tiny_study(root)
    load0 = os.getloadavg()[0]
    rows, cell_rows = [], []
    for workers in (1, 2):
        run = replace(args, out=root / f"local{workers}", workers=workers)
        rows.append((f"local pool, {workers} process(es)", timed(study, run), None))
        cell_rows.append((f"local pool, {workers} process(es)", *time_cells(run, workers, None)))
    for n in a.nodes:
        with LocalRayCluster(root / f"cluster{n}") as cluster:
            t = time.perf_counter()
            for _ in range(n):
                cluster.add_node(num_cpus=1)
            up = time.perf_counter() - t
            run = replace(args, out=root / f"ray{n}", backend="ray", ray_address=cluster.address)
            rows.append((f"Ray, {n} worker node(s)", timed(study, run), up))
            cell_rows.append((f"Ray, {n} worker node(s)", *time_cells(run, n, cluster.address)))
    print(f"load average {load0:.2f} -> {os.getloadavg()[0]:.2f}\n")
    print("| backend | tiny study (s) | cluster start-up (s) |\n|---|---|---|")
    for name, s, up in rows:
        print(f"| {name} | {s:.1f} | {'-' if up is None else f'{up:.1f}'} |")
    print("\n| backend | cells | total (s) | per cell (s) |\n|---|---|---|---|")
    for name, n, s in cell_rows:
        print(f"| {name} | {n} | {s:.1f} | {s / n:.2f} |")
    if a.out is None:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main(tyro.cli(Args))
