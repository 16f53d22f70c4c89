"""Reading and writing the project's self-describing checkpoints (policy files, SAC training
checkpoints, predictor checkpoints): :func:`save_checkpoint` writes one atomically, and the
readers give one clear ValueError for each thing that can be wrong with one.

A checkpoint is a dict with a ``format`` key (what it is) and usually a ``version`` key (which
layout of that thing); :func:`load_checked` reads one from a file, :func:`check_format` checks a
dict already in memory (a predictor checkpoint inside a policy file).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from policies.atomic_io import atomic_open


def check_format(ckpt: Any, source: str, expected_format: str, kind: str,
                 version: int | None = None, version_kind: str | None = None) -> dict[str, Any]:
    """``ckpt`` if it is a dict with ``format == expected_format`` (and, when ``version`` is
    given, ``version == version``); a ValueError naming ``source``, the value found and the one
    expected otherwise.

    Args:
        ckpt: the loaded object.
        source: where it came from, as the messages name it (a path).
        expected_format: the ``format`` value it must have.
        kind: what that format is, with its article (``"a SAC policy file"``).
        version: the ``version`` value it must have; None skips the check.
        version_kind: what the version message calls it (``"SAC checkpoint"``); defaults to
            ``kind`` without its article.
    """
    if not isinstance(ckpt, dict) or ckpt.get("format") != expected_format:
        found = ckpt.get("format") if isinstance(ckpt, dict) else type(ckpt).__name__
        raise ValueError(f"{source} is not {kind} (format {found!r}, expected "
                         f"{expected_format!r})")
    if version is not None and ckpt.get("version") != version:
        name = version_kind if version_kind is not None else kind.split(" ", 1)[-1]
        raise ValueError(f"{source} is {name} version {ckpt.get('version')!r}; this code "
                         f"reads version {version}")
    return ckpt


def load_checked(path: str | Path, what: str, expected_format: str, kind: str,
                 version: int | None = None, version_kind: str | None = None) -> dict[str, Any]:
    """Load the checkpoint file ``path`` on the CPU (``weights_only``) and check it with
    :func:`check_format`.

    Raises ValueError when ``path`` is not a file (``"{what} {path} is not a file"``), when torch
    cannot read it (``"{what} {path} is corrupt or not a torch file: ..."``), or when it is not
    ``kind`` of the expected version (see :func:`check_format`, with ``source=str(path)``).
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{what} {path} is not a file")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises many kinds for a damaged file
        raise ValueError(f"{what} {path} is corrupt or not a torch file: "
                         f"{type(err).__name__}: {err}") from None
    return check_format(ckpt, str(path), expected_format, kind, version, version_kind)


def save_checkpoint(ckpt: dict[str, Any], path: str | Path) -> Path:
    """Write ``ckpt`` with ``torch.save`` to ``path`` atomically (its folder made if missing;
    see :func:`policies.atomic_io.atomic_open`); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "wb") as f:
        torch.save(ckpt, f)
    return path


__all__ = ["check_format", "load_checked", "save_checkpoint"]
