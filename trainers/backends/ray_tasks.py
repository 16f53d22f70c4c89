"""The Ray backend (``--backend ray``): the study's task graph and ``evaluate``'s chunks of
repeats as Ray tasks, on a cluster (``--ray-address auto|HOST:PORT``) or on a Ray started on this
machine for one command. Imported only when the backend is asked for; Ray comes with the extra
``pip install 'uncertain-crowd[ray]'``.

Each task declares its resources (one CPU; one GPU with ``--device cuda``) and is retried up to
:data:`MAX_RETRIES` times when its worker or node is lost. A retry is safe because every task
is idempotent (see :mod:`trainers.backends.task_graph`): a training resumes from its last
checkpoint, a cell or probe whose marker file (``summary.json``, ``probe.json``) exists is kept,
and those files are written atomically and last (:mod:`policies.atomic_io`), so a killed
task never leaves a file that looks finished.

What goes over the network: the tasks' arguments (options and paths, a few kB) and their
results (small dicts; for ``evaluate``, the repeats' outcomes and pose logs). Files are not
shipped: the study folder, the predictor and the policy files are read and written by the tasks
where they run, so on a cluster they must lie on a file system that every node mounts at the
same path (the paths are made absolute before they are sent).
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any

from trainers.backends.task_graph import Task, call

EXTRA = "pip install 'uncertain-crowd[ray]'"
MAX_RETRIES = 3
#: a Ray started for one command serves this machine only: its node is addressed on the
#: loopback (Ray replaces 127.0.0.1 by the machine's outward address, not 127.0.0.2)
LOOPBACK_IP = "127.0.0.2" if sys.platform.startswith("linux") else None
LOCK_WAIT_S = 120.0  # a retry waits this long for a lost attempt's run-folder lock to go


def require_ray() -> Any:
    """The ``ray`` module; an ImportError naming the extra when it is not installed."""
    try:
        import ray
    except ImportError as e:
        raise ImportError(f"--backend ray needs Ray, which is not installed: {EXTRA} (or "
                          f"--backend local)") from e
    return ray


@contextlib.contextmanager
def session(address: str | None, num_cpus: int) -> Iterator[Any]:
    """Ray connected for the block: to the cluster at ``address`` (``auto`` or HOST:PORT), or to
    a Ray started here with ``num_cpus`` CPUs (None); an existing connection is reused and
    kept."""
    ray = require_ray()
    if ray.is_initialized():
        yield ray
        return
    if address is None:
        ip = {"_node_ip_address": LOOPBACK_IP} if LOOPBACK_IP else {}
        # "local": a new Ray, never one that `ray start` left running on this machine
        ray.init(address="local", num_cpus=num_cpus, include_dashboard=False, **ip)
    else:
        ray.init(address=address)
    try:
        yield ray
    finally:
        ray.shutdown()


def _in_worker(task: Task) -> Any:
    """Run ``task`` in a Ray worker. A retried training may find the run folder still locked
    by its lost attempt (whose process is going away): wait for it, up to LOCK_WAIT_S."""
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch's first import here
    from trainers.common.run_lock import RunFolderLocked

    deadline = time.monotonic() + LOCK_WAIT_S
    while True:
        try:
            return call(task)
        except RunFolderLocked:
            if time.monotonic() > deadline:
                raise
            time.sleep(1.0)


def _remote(ray: Any, device: str, num_cpus: int = 1) -> Any:
    return ray.remote(_in_worker).options(num_cpus=num_cpus,
                                          num_gpus=1 if device == "cuda" else 0,
                                          max_retries=MAX_RETRIES)


def _completed(ray: Any, remote: Any, roots: list[Task],
               followers: Callable[[Task], list[Task]], bar: Any) -> Iterator[tuple[Task, Any]]:
    """(task, result) as tasks finish; each finished task submits its followers. A task's
    error cancels the rest and is raised here."""
    pending = {remote.remote(t): t for t in roots}
    try:
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            task = pending.pop(ready[0])
            result = ray.get(ready[0])
            more = followers(task)
            pending.update({remote.remote(t): t for t in more})
            bar.total += len(more)
            bar.update(1)
            yield task, result
    finally:
        for ref in pending:
            ray.cancel(ref)
        bar.close()


def run_graph(roots: list[Task], followers: Callable[[Task], list[Task]],
              address: str | None, device: str, workers: int, desc: str = "study") -> int:
    """:func:`trainers.backends.task_graph.run_graph` on Ray: ``roots`` and, as each finishes, its
    ``followers``, as Ray tasks; returns the number of tasks run."""
    from tqdm import tqdm

    with session(address, workers) as ray:
        bar = tqdm(desc=f"{desc} (ray)", unit="task", total=len(roots))
        return sum(1 for _ in _completed(ray, _remote(ray, device), roots, followers, bar))


def map_tasks(fn: Callable[..., Any], arg_tuples: list[tuple[Any, ...]], address: str | None,
              device: str, workers: int, num_cpus: int = 1, desc: str = "",
              progress: bool = True) -> list[Any]:
    """``[fn(*a) for a in arg_tuples]``, each call a Ray task of ``num_cpus`` CPUs."""
    from tqdm import tqdm

    tasks = [(fn, a) for a in arg_tuples]
    with session(address, workers) as ray:
        bar = tqdm(desc=desc, unit="task", total=len(tasks), disable=not progress)
        results = {id(t): r for t, r in _completed(ray, _remote(ray, device, num_cpus), tasks,
                                                   lambda t: [], bar)}
    return [results[id(t)] for t in tasks]


__all__ = ["EXTRA", "MAX_RETRIES", "map_tasks", "require_ray", "run_graph", "session"]
