"""Files that are either whole or absent: write to a temporary name beside the target, then
``os.replace`` it (atomic on POSIX within one file system), so that a process killed mid-write
never leaves a half-written file under the final name. Every file the project writes goes
through :func:`atomic_open` (checkpoints through :func:`policies.checkpoint_io.save_checkpoint`);
it lives in the lowest layer that writes files. :func:`library_versions` is what every
checkpoint and summary records of the software that made it.

Programs that skip work whose output exists (the study's cells and probes, a finished training)
rely on it: the file that marks a piece of work as done (``summary.json``, ``probe.json``,
``checkpoint.pt``) is written atomically and last.
"""

from __future__ import annotations

import contextlib
import os
import platform
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

_UMASK = os.umask(0o022)  # read the process's umask (mkstemp's files are 0600)
os.umask(_UMASK)


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path`` for writing (``mode`` "w" or "wb", ``kwargs`` as
    :func:`open`'s); on a clean exit of the block it replaces ``path``, on an error it is
    removed and ``path`` is left as it was. Each call gets its own temporary name, so two
    writers of one path never mix their bytes: the last to finish wins whole."""
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open writes a whole file: mode 'w' or 'wb', got {mode!r}")
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)  # the permissions open() would have given
        with os.fdopen(fd, mode, **kwargs) as f:
            yield f
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_open`); returns the path."""
    with atomic_open(path, "w") as f:
        f.write(text)
    return Path(path)


def library_versions() -> dict[str, str]:
    """The versions of this project, numpy, Python and (when it is loaded) torch."""
    import numpy as np

    import uncertain_crowd

    out = {"uncertain_crowd": uncertain_crowd.__version__, "numpy": np.__version__,
           "python": platform.python_version()}
    if "torch" in sys.modules:
        out["torch"] = str(sys.modules["torch"].__version__)
    return out


__all__ = ["atomic_open", "library_versions", "write_text_atomic"]
