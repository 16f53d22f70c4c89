"""The named sensor malfunctions that evaluations, the study's sweep and the fault-detection
protocol apply (``uncertain_crowd.wrappers.SensorMalfunction`` over a sector outside the
effective field of view)."""

from __future__ import annotations

from typing import Literal

#: a ``SensorMalfunction`` kind (``uncertain_crowd.wrappers.MALFUNCTION_KINDS``)
MalfunctionKind = Literal["fill", "noise", "dropout", "stuck"]

#: malfunction -> (SensorMalfunction kind, fill value in metres or None)
MALFUNCTIONS: dict[str, tuple[MalfunctionKind, float | None]] = {
    "fill0.1": ("fill", 0.1),    # the paper's 0.1 m
    "fill0.4": ("fill", 0.4),    # the paper's other reading: 0.1 of the normalised range
    "fill4": ("fill", 4.0),      # the maximum range: the blind sector looks free
    "noise": ("noise", None),    # detectable: the reading jumps from step to step
    "dropout": ("dropout", None),
    "stuck": ("stuck", None),
}


__all__ = ["MALFUNCTIONS", "MalfunctionKind"]
