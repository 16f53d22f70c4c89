"""The fault-aware uncertainty: the predictor's per-beam sigma combined with per-beam fault
evidence (:class:`uncertain_crowd.core.fault_detector.FaultDetector`), so that a beam the
detector suspects reads as uncertain to the actor whatever the predictor made of it.

Eq. 5 trains sigma on healthy data: a broken beam that is constant or stuck is the easiest thing
to predict, and the predictor calls it certain. The evidence ``e`` in [0, 1] is mapped onto the
same scale as the calibration of eq. 6 and the larger of the two is kept, beam by beam::

    sigma_fault = max(sigma, sigma_lo + e (sigma_hi - sigma_lo))

so that eq. 6's ``sigma_bar_z = clip((sigma - sigma_lo) / (sigma_hi - sigma_lo), 0, 1)`` becomes
``max(sigma_bar_z, e)``: a fully suspect beam counts as fully uncertain, a healthy one (e = 0)
keeps the predictor's sigma.

A suspect beam's reading is not trusted either: where ``e >= SUSPECT`` (0.5, the detector's own
level) the scan that the predictor and the actor read says "no return" (the maximum range)
instead, :func:`mask_suspect_beams`. A broken beam that reads 0.1 m (inside the robot) would
otherwise show the actor an obstacle it cannot escape; masked, the fault looks like a blind
sector, which the uncertainty then makes the actor cautious about. The detector itself always
reads the raw scan.

Which suspect beams are masked is ``fault_mask`` (:data:`FAULT_MASKS`): ``all`` (every suspect
beam; the form the ten-seed study's fault-aware actors trained with) or ``unchanged`` (only a
suspect beam whose raw reading repeats the last step's exactly, and every suspect beam of an
episode's first scan). A frozen reading (a fill, a stuck beam) says nothing about the world; a
noisy one still says, on average, where the obstacle is, and "no return" would erase it
(``results/study/ten_seeds/README.md``, "What masking the suspect beams does"). The paper's form
(sigma alone, the scan as read) stays the default everywhere.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uncertain_crowd.core.fault_detector import SUSPECT, FaultDetector

#: which suspect beams the fault-aware observation reads as no return (module docstring)
FAULT_MASKS = ("all", "unchanged")


def with_fault_evidence(sigma: np.ndarray, evidence: np.ndarray, sigma_lo: float,
                        sigma_hi: float) -> np.ndarray:
    """``max(sigma, sigma_lo + evidence (sigma_hi - sigma_lo))`` (module docstring), float32."""
    sigma = np.asarray(sigma, dtype=np.float32)
    evidence = np.asarray(evidence, dtype=np.float32)
    if sigma.shape != evidence.shape:
        raise ValueError(f"sigma and evidence must have the same shape, got {sigma.shape} and "
                         f"{evidence.shape}")
    lo, hi = float(sigma_lo), float(sigma_hi)
    if not hi > lo:
        raise ValueError(f"the calibration needs sigma_hi > sigma_lo, got {lo!r}, {hi!r}")
    return np.maximum(sigma, np.float32(lo) + np.clip(evidence, 0.0, 1.0) * np.float32(hi - lo))


def mask_suspect_beams(scans: np.ndarray, evidence: np.ndarray, max_range: float,
                       previous: np.ndarray | None = None) -> np.ndarray:
    """``scans`` with every beam whose evidence is at least ``SUSPECT`` read as no return
    (``max_range``), float32; with ``previous`` (the same robots' raw scans one step earlier:
    the ``unchanged`` mask) only those of them whose reading equals the previous one."""
    scans = np.asarray(scans, dtype=np.float32)
    suspect = np.asarray(evidence) >= SUSPECT
    if previous is not None:
        previous = np.asarray(previous, dtype=np.float32)
        if previous.shape != scans.shape:
            raise ValueError(f"previous scans of shape {previous.shape} for scans of shape "
                             f"{scans.shape}")
        suspect &= previous == scans
    return np.where(suspect, np.float32(max_range), scans)


def fault_detector_for(env: Any, n_robots: int | None = None) -> FaultDetector:
    """A :class:`FaultDetector` for ``env``'s LiDAR, robot radius and control step, with a state
    for each of its robots (``n_robots``: the env's by default)."""
    base = env.unwrapped
    n = len(base.possible_agents) if n_robots is None else n_robots
    return FaultDetector(n, base.lidar.angles, base.lidar.max_range, base.robot_radius, base.dt)


__all__ = ["FAULT_MASKS", "fault_detector_for", "mask_suspect_beams", "with_fault_evidence"]
