"""An exclusive lock on a run folder, so that two programs never write one run at once.

A resume started while the first run still ran interleaved both runs' rows in ``metrics.csv``
and ``eval.csv``. A program that writes a run folder holds :class:`RunLock` on it for as long as
it writes::

    with RunLock(run_dir):
        ...  # read the checkpoint, train, write

The lock is ``fcntl.flock`` (exclusive, non-blocking) on ``<run_dir>/.lock``. A second holder,
in this process or another, is refused at once with :class:`RunFolderLocked`, which names the
folder and the holder's PID and host (written into the lock file while it is held). The
operating system releases the lock when its holder exits in any way, ``kill -9`` included, so a
lock never outlives its process. A holder that ended without releasing it (killed, crashed)
leaves its PID and host in the file; that stale file blocks nothing: the next holder takes the
lock over and says so in one line on stderr (:attr:`RunLock.taken_over` keeps the old text).
The file stays (empty) after a release, because removing it would let two processes lock two
different files of one name. A child forked while the lock is held shares it until the child
exits.

``flock`` works between processes of one machine; on network file systems it may not lock
across machines. Where ``fcntl`` is missing (Windows) the lock warns and does nothing.
"""

from __future__ import annotations

import os
import re
import socket
import sys
import time
import warnings
from pathlib import Path
from types import TracebackType

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]

LOCK_NAME = ".lock"
#: the text a holder writes into the lock file (``PID <pid> on <host> since <time>``)
HOLDER_TEXT = re.compile(r"^PID (?P<pid>\d+) on (?P<host>\S+) since (?P<since>.+)$")


class RunFolderLocked(RuntimeError):
    """Another holder has the lock on the run folder; ``run_dir`` and ``holder`` (the lock file's
    text: PID, host, since when; empty if it could not be read) say which."""

    def __init__(self, run_dir: Path, holder: str):
        self.run_dir, self.holder = run_dir, holder
        found = HOLDER_TEXT.match(holder)
        who = f"held by {holder}" if holder else "its holder's PID could not be read"
        which = f"PID {found['pid']} (on {found['host']})" if found else "that program"
        super().__init__(
            f"run folder {run_dir} is in use by another program ({run_dir / LOCK_NAME} is "
            f"{who}); wait for {which} to end or stop it, or use another run folder (removing "
            f"the lock file does not free the folder: the lock goes with its holder's process)"
        )

    def __reduce__(self) -> tuple[type, tuple[Path, str]]:
        # raised in a worker process, it travels back pickled (a study's process pool)
        return type(self), (self.run_dir, self.holder)


def stale_lock_note(run_dir: Path, stale: str) -> str:
    """The one line that says a lock left by a holder that ended without releasing it (its
    text ``stale`` still in the lock file) is taken over."""
    found = HOLDER_TEXT.match(stale)
    who = (f"PID {found['pid']} on {found['host']} (holder since {found['since']})" if found
           else f"a holder whose lock file reads {stale!r}")
    return (f"run folder {run_dir}: taking over the lock left by {who}, which ended without "
            f"releasing it (the operating system released it; nothing else holds the folder)")


class RunLock:
    """An exclusive, non-blocking lock on ``run_dir`` for the duration of a ``with`` block.

    Args:
        run_dir: the run folder.
        create: create ``run_dir`` (and its parents) when missing; with False a missing folder
            is a ``FileNotFoundError``.

    Raises:
        RunFolderLocked: on entry, when another holder (another process, or another
            ``RunLock`` in this one) has the folder.
    """

    def __init__(self, run_dir: str | Path, create: bool = True):
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / LOCK_NAME
        self.create = bool(create)
        self._fd: int | None = None
        #: the text of a holder that ended without releasing the lock, found when this object
        #: took the lock over (None: the lock file was empty)
        self.taken_over: str | None = None

    @property
    def held(self) -> bool:
        """Whether this object holds the lock now."""
        return self._fd is not None

    def acquire(self) -> RunLock:
        """Take the lock (see the class docstring); returns ``self``."""
        if self._fd is not None:
            raise RuntimeError(f"this RunLock already holds {self.path}")
        if fcntl is None:  # pragma: no cover - not POSIX
            warnings.warn(f"no fcntl on this platform: {self.run_dir} is not locked",
                          stacklevel=2)
            return self
        if self.create:
            self.run_dir.mkdir(parents=True, exist_ok=True)
        elif not self.run_dir.is_dir():
            raise FileNotFoundError(f"run folder {self.run_dir} does not exist")
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 4096, 0).decode(errors="replace").strip()
            os.close(fd)
            raise RunFolderLocked(self.run_dir, holder) from None
        except BaseException:
            os.close(fd)
            raise
        # text left in the file now that the lock is ours: its holder ended without releasing it
        stale = os.pread(fd, 4096, 0).decode(errors="replace").strip()
        self.taken_over = stale or None
        if stale:
            print(stale_lock_note(self.run_dir, stale), file=sys.stderr, flush=True)
        since = time.strftime("%Y-%m-%d %H:%M:%S")
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"PID {os.getpid()} on {socket.gethostname()} since {since}\n".encode(), 0)
        self._fd = fd
        return self

    def release(self) -> None:
        """Let the lock go (the lock file is emptied and kept); nothing if not held."""
        fd, self._fd = self._fd, None
        if fd is None or fcntl is None:
            return
        try:
            os.ftruncate(fd, 0)  # before unlocking: a new holder's PID is never erased
            fcntl.flock(fd, fcntl.LOCK_UN)
        finally:
            os.close(fd)

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.release()

    def __del__(self) -> None:
        if getattr(self, "_fd", None) is not None:
            self.release()


__all__ = ["HOLDER_TEXT", "LOCK_NAME", "RunFolderLocked", "RunLock", "stale_lock_note"]
