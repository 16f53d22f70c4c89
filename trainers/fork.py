"""Fork a training run: a copy of a run folder that continues on its own, the original untouched.

A study that gives every run a larger budget continues the runs of an earlier study instead of
training them again (``uncertain-crowd study --warm-start``): each run is forked into the new
study folder and resumed there to the new number of episodes (:func:`trainers.train_sac.resume`
with ``episodes``), bit for bit the run it would have been had it been given that budget at the
start and stopped at its checkpoint (the replay buffer, optimisers, schedules and random states
all resume).

The files that the trainer only ever replaces whole (:mod:`trainers.atomic_io`: a new file under
the old name) are hard-linked where the file system allows, so the fork of a run with its 0.7 GB
replay buffer costs no disk until it writes its own: ``checkpoint.pt``, ``replay_buffer.npz``,
``policy.pt``, ``best_policy.pt``. Everything else (``metrics.csv`` and ``eval.csv``, which a
resume rewrites in place, ``config.json``, ``tb/``) is copied; other folders in a run folder are
what programs made from its policy (a study's ``probe/``) and stay behind, since the fork's policy
will be another. ``forked_from.json`` records the
source and the episode it had reached. The source's lock is held while it is read, so a run
being written is never copied half-way; the fork's ``checkpoint.pt`` is written last, so a fork
interrupted half-way is no run and is made again.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

from trainers.atomic_io import write_text_atomic
from trainers.run_lock import LOCK_NAME, RunLock

#: files the trainer replaces whole, never rewrites in place: shared by hard links
LINKED = ("replay_buffer.npz", "policy.pt", "best_policy.pt", "checkpoint.pt")
#: the record of where a forked run came from
FORKED_FROM = "forked_from.json"


def _link_or_copy(src: Path, dst: Path) -> str:
    try:
        os.link(src, dst)
        return "linked"
    except OSError:  # another file system, or links not allowed: a copy does the same job
        shutil.copy2(src, dst)
        return "copied"


def fork_run(source: str | Path, run_dir: str | Path) -> Path:
    """Make ``run_dir`` (new, or without a checkpoint) a fork of the run in ``source``; returns
    ``run_dir``. ValueError when ``source`` holds no run or ``run_dir`` already holds one."""
    from trainers.train_sac import read_checkpoint

    source, run_dir = Path(source), Path(run_dir)
    if source.resolve() == run_dir.resolve():
        raise ValueError(f"a run cannot be forked into its own folder ({source})")
    read_checkpoint(source)  # the clear error when there is no run, before anything is made
    with RunLock(run_dir):
        if (run_dir / "checkpoint.pt").exists():
            raise ValueError(f"{run_dir} already holds a run; a fork needs a folder without one")
        with RunLock(source, create=False):
            episode = int(read_checkpoint(source)["episode"])  # the clear error if not a run
            files = sorted(p for p in [*source.glob("*"), *(source / "tb").rglob("*")]
                           if p.is_file() and p.name != LOCK_NAME and not p.name.endswith(".tmp"))
            how = {}
            for path in files:  # the checkpoint last: it marks the fork as a run
                if path.name == "checkpoint.pt" and path.parent == source:
                    continue
                rel = path.relative_to(source)
                (run_dir / rel).parent.mkdir(parents=True, exist_ok=True)
                if rel.name in LINKED and rel.parent == Path("."):
                    how[str(rel)] = _link_or_copy(path, run_dir / rel)
                else:
                    shutil.copy2(path, run_dir / rel)
            write_text_atomic(run_dir / FORKED_FROM, json.dumps({
                "source": str(source.resolve()), "episode": episode,
                "forked_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime()),
                "files": how}, indent=1) + "\n")
            _link_or_copy(source / "checkpoint.pt", run_dir / "checkpoint.pt")
    return run_dir


def is_fork(run_dir: str | Path) -> bool:
    """Whether ``run_dir`` was made by :func:`fork_run`."""
    return (Path(run_dir) / FORKED_FROM).is_file()


__all__ = ["FORKED_FROM", "LINKED", "fork_run", "is_fork"]
