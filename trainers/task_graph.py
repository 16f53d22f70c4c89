"""Where the tasks of a program run: the backend options shared by ``study`` and ``evaluate``,
and the local backend of the study's task graph (a spawned process pool).

A task is ``(function, arguments)``: a module-level function (so that it pickles by name) whose
result depends on its arguments only and that skips work whose output files exist, so that it
may run anywhere, in any order, and again. The Ray backend (:mod:`trainers.ray_backend`, imported
only when asked for) runs the same tasks as Ray tasks.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any, Literal

Task = tuple[Callable[..., Any], tuple[Any, ...]]
STOP_WAIT_S = 20.0  # seconds a stopped worker may take to end its task
QUIET_TRACKER = "ignore:resource_tracker:UserWarning"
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


def _interruptible() -> None:
    """A pool worker's initializer: SIGINT raises KeyboardInterrupt in its task (also where the
    parent was started with SIGINT ignored, as a shell's background job is), which is how
    :func:`run_graph` stops it."""
    import signal

    signal.signal(signal.SIGINT, signal.default_int_handler)


def run_graph(roots: list[Task], followers: Callable[[Task], list[Task]], workers: int,
              desc: str = "study") -> int:
    """Run ``roots`` and, as each task finishes, the tasks ``followers(task)`` names, on
    ``workers`` spawned processes (inline for one); returns the number of tasks run. Depth
    first: a finished task's followers run before the roots not yet started (a run's cells
    right after its training), and at most ``workers`` tasks are in flight. A task's error stops
    the study (the tasks already finished keep their files); so does KeyboardInterrupt (Ctrl-C,
    or SIGTERM turned into it), which stops the workers at once: every task can be run again."""
    from tqdm import tqdm

    bar = tqdm(desc=desc, unit="task", total=len(roots))
    queue = list(roots)
    done = 0
    if workers == 1:
        while queue:
            task = queue.pop(0)
            call(task)
            done += 1
            more = followers(task)
            queue = more + queue
            bar.total += len(more)
            bar.update(1)
        bar.close()
        return done
    import multiprocessing as mp
    import os
    from concurrent.futures import FIRST_COMPLETED, wait

    # a stopped worker leaves the semaphores of its queues to multiprocessing's resource
    # tracker, which removes them and says so at exit: a warning about nothing left behind
    os.environ["PYTHONWARNINGS"] = ",".join(
        w for w in (os.environ.get("PYTHONWARNINGS"), QUIET_TRACKER) if w)
    pool = ProcessPoolExecutor(workers, mp.get_context("spawn"), initializer=_interruptible)
    pending: dict[Any, Task] = {}
    try:
        while queue or pending:
            while queue and len(pending) < workers:
                task = queue.pop(0)
                pending[pool.submit(call, task)] = task
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                task = pending.pop(future)
                future.result()  # re-raises a task's error here
                done += 1
                more = followers(task)
                queue = more + queue
                bar.total += len(more)
                bar.update(1)
    except BaseException as err:
        # Ctrl-C in a terminal (a KeyboardInterrupt without arguments) reached the workers too;
        # SIGTERM, turned into KeyboardInterrupt("SIGTERM"), or an error reached only this one
        bar.close()
        _stop(pool, pending, workers_interrupted=isinstance(err, KeyboardInterrupt)
              and not err.args)
        raise
    pool.shutdown()
    bar.close()
    return done


def _stop(pool: ProcessPoolExecutor, pending: dict[Any, Task], workers_interrupted: bool
          ) -> None:
    """Stop ``pool``'s workers now: interrupt their tasks (KeyboardInterrupt inside the task,
    which the pool hands back as the task's result, so the worker exits cleanly), cancel what
    has not started, and terminate a worker still busy after ``STOP_WAIT_S``. Every task can
    be run again."""
    import os
    import signal
    from concurrent.futures import wait

    processes = list(getattr(pool, "_processes", {}).values())  # the executor's own workers
    if not workers_interrupted:
        for p in processes:
            if p.is_alive():
                os.kill(p.pid, signal.SIGINT)
    wait(list(pending), timeout=STOP_WAIT_S)  # every task in flight is running: see run_graph
    for p in processes:
        if p.is_alive():
            p.terminate()
    pool.shutdown(wait=True, cancel_futures=True)


__all__ = ["BACKENDS", "BackendArgs", "Task", "call", "check_backend", "run_graph"]
