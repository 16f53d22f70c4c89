"""Where the tasks of a program run: the backend options shared by ``study`` and ``evaluate``,
and the local backend of the study's task graph (a spawned process pool).

A task is ``(function, arguments)``: a module-level function (so that it pickles by name) whose
result depends on its arguments only and that skips work whose output files exist, so that it
may run anywhere, in any order, and again. The Ray backend (:mod:`trainers.backends.ray_tasks`,
imported only when asked for) runs the same tasks as Ray tasks.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any, Literal

Task = tuple[Callable[..., Any], tuple[Any, ...]]
BACKENDS = ("local", "ray")


@dataclass
class BackendArgs:
    """Options that choose where the tasks run (a base of the programs' argument classes)."""

    backend: Literal["local", "ray"] = "local"
    """Where the tasks run: `local` (processes on this machine, --workers of them) or `ray`
    (Ray tasks on a Ray cluster, one CPU each, a GPU each with --device cuda; needs
    `pip install 'uncertain-crowd[ray]'`)."""
    ray_address: str | None = None
    """With --backend ray: the cluster to join, `auto` (the one started on this machine by
    `ray start`) or HEAD_HOST:PORT; None: start a Ray on this machine for this command, with
    --workers CPUs."""


def check_backend(args: BackendArgs) -> None:
    """Clear errors for a bad backend or a Ray address without the Ray backend."""
    if args.backend not in BACKENDS:
        raise ValueError(f"unknown backend {args.backend!r}; valid backends: {list(BACKENDS)}")
    if args.ray_address is not None and args.backend != "ray":
        raise ValueError(f"ray_address={args.ray_address!r} applies to --backend ray only, "
                         f"got --backend {args.backend}")


def call(task: Task) -> Any:
    """Run ``task`` with one torch thread (the pool's processes share the cores)."""
    fn, fn_args = task
    import torch

    torch.set_num_threads(1)
    return fn(*fn_args)


def run_graph(roots: list[Task], followers: Callable[[Task], list[Task]], workers: int,
              desc: str = "study") -> int:
    """Run ``roots`` and, as each task finishes, the tasks ``followers(task)`` names, on
    ``workers`` spawned processes (inline for one); returns the number of tasks run. A task's
    error stops the study (the tasks already finished keep their files)."""
    from concurrent.futures import FIRST_COMPLETED, wait

    from tqdm import tqdm

    bar = tqdm(desc=desc, unit="task", total=len(roots))
    done = 0
    if workers == 1:
        queue = list(roots)
        while queue:
            task = queue.pop(0)
            call(task)
            done += 1
            more = followers(task)
            queue = more + queue  # depth first: a run's cells right after its training
            bar.total += len(more)
            bar.update(1)
        bar.close()
        return done
    import multiprocessing as mp

    with ProcessPoolExecutor(workers, mp.get_context("spawn")) as pool:
        pending = {pool.submit(call, t): t for t in roots}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                task = pending.pop(future)
                future.result()  # re-raises a task's error here
                done += 1
                for t in followers(task):
                    pending[pool.submit(call, t)] = t
                    bar.total += 1
                bar.update(1)
    bar.close()
    return done


__all__ = ["BACKENDS", "BackendArgs", "Task", "call", "check_backend", "run_graph"]
