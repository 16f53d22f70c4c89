"""Per-robot perception state that turns the env's observations into what an actor reads.

Both observers keep one state per robot index, take the env's flat observations
``[scan | goal | velocity]`` of a subset of robots as a ``[k, n_beams + 4]`` array, and return the
actor's flat observations (:mod:`policies.inputs`), ``[k, 3 * n_beams + 4]`` float32:

- :class:`ScanStackObserver` (baseline): the last three scans, oldest first; at a robot's episode
  start the first scan is repeated.
- :class:`PredictorObserver` (uncertainty-aware): runs the frozen
  :class:`~policies.predictor.UncertaintyPredictor` one step at a time over all given robots at
  once, with a GRU hidden state per robot that starts from zeros at the robot's episode start
  (:class:`~policies.predictor.PredictorRunner`), and appends the predicted next scan (metres)
  and its per-beam sigma (normalised units), as ``UncertaintyObservation`` does.

``reset(idx, obs)`` starts the episodes of robots ``idx``; ``step(idx, obs)`` advances them by one
control step.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from policies.fault_aware import (
    FAULT_MASKS,
    fault_detector_for,
    mask_suspect_beams,
    with_fault_evidence,
)
from policies.layouts import scan_stack_layout, uncertainty_layout
from uncertain_crowd.validation import check_choice
from uncertain_crowd.wrappers import HistoryBuffer

if TYPE_CHECKING:
    from policies.predictor import UncertaintyPredictor
    from uncertain_crowd.core.fault_detector import FaultDetector


def _split(obs: np.ndarray, n_beams: int) -> tuple[np.ndarray, np.ndarray]:
    obs = np.asarray(obs, dtype=np.float32)
    if obs.ndim != 2 or obs.shape[1] != n_beams + 4:
        raise ValueError(
            f"expected env observations of shape [robots, {n_beams + 4}] "
            f"([scan | goal | velocity] with {n_beams} beams), got {obs.shape}"
        )
    return obs[:, :n_beams], obs[:, n_beams:]


class ScanStackObserver:
    """Three (``n_frames``) consecutive scans per robot: ``[scan_{t-2} | scan_{t-1} | scan_t |
    goal | velocity]``."""

    def __init__(self, n_robots: int, n_beams: int, n_frames: int = 3):
        self.n_beams, self.n_frames = int(n_beams), int(n_frames)
        self.history = HistoryBuffer(n_robots, n_frames, n_beams)
        self.layout = scan_stack_layout(self.n_beams, self.n_frames)

    def reset(self, idx: np.ndarray, obs: np.ndarray) -> np.ndarray:
        return self._push(idx, obs, fill=True)

    def step(self, idx: np.ndarray, obs: np.ndarray) -> np.ndarray:
        return self._push(idx, obs, fill=False)

    def _push(self, idx: np.ndarray, obs: np.ndarray, fill: bool) -> np.ndarray:
        scan, rest = _split(obs, self.n_beams)
        scans, _ = self.history.push(idx, scan, rest[:, -2:], fill)  # rest = [goal | velocity]
        return self.layout.pack(scans=scans.reshape(len(rest), -1), goal=rest[:, :2],
                                velocity=rest[:, 2:4])


class PredictorObserver:
    """The frozen predictor with a hidden state per robot:
    ``[scan | goal | velocity | predicted_scan (m) | sigma]``.

    Runs :class:`~policies.predictor.PredictorRunner` (recurrent mode) and clips as
    :class:`~policies.uncertainty_observation.UncertaintyObservation` does, so the two give the
    same observations (``tests/test_sac.py`` checks it). With ``ensemble`` (more predictors),
    sigma is the predictor's combined with the members' disagreement
    (:class:`~policies.ensemble.EnsembleRunner`, the epistemic option). With ``fault_detector``
    (a :class:`~uncertain_crowd.core.fault_detector.FaultDetector` for the same robots, the
    fault-aware option, :mod:`policies.fault_aware`), the detector reads the raw scan, suspect
    beams are masked (no return) in the scan the predictor and the actor read (all of them, or
    with ``fault_mask="unchanged"`` those whose reading repeats the last step's), and sigma is
    combined with the evidence.
    """

    def __init__(self, predictor: UncertaintyPredictor, n_robots: int,
                 ensemble: Sequence[UncertaintyPredictor] = (), epistemic_weight: float = 1.0,
                 fault_detector: FaultDetector | None = None, fault_mask: str = "all"):
        from policies.ensemble import EnsembleRunner
        from policies.predictor import PredictorRunner

        self.predictor = predictor.eval()
        self.n_beams = int(predictor.n_beams)
        self.max_range = float(predictor.max_range)
        self.runner: PredictorRunner | EnsembleRunner = (
            EnsembleRunner(predictor, [m.eval() for m in ensemble], n_robots, "recurrent",
                           epistemic_weight) if len(ensemble)
            else PredictorRunner(predictor, n_robots, "recurrent"))
        self.sigma_bounds = predictor.sigma_bounds
        if fault_detector is not None and (fault_detector.n_robots, fault_detector.n_beams) != (
                int(n_robots), self.n_beams):
            raise ValueError(f"the fault detector keeps {fault_detector.n_robots} robots of "
                             f"{fault_detector.n_beams} beams; the observer {n_robots} of "
                             f"{self.n_beams}")
        self.fault_detector = fault_detector
        self.fault_mask = check_choice("fault_mask", fault_mask, FAULT_MASKS)
        # each robot's raw scan of the last step (the ``unchanged`` mask compares with it)
        self._last_scan = np.zeros((int(n_robots), self.n_beams), np.float32)
        self.layout = uncertainty_layout(self.n_beams)

    def _run(self, idx: np.ndarray, obs: np.ndarray, first: bool) -> np.ndarray:
        scan, rest = _split(obs, self.n_beams)
        evidence = None
        if self.fault_detector is not None:  # on the raw scan; predictor and actor read it masked
            evidence = self.fault_detector(idx, scan, rest[:, 2:4])
            previous = None
            if self.fault_mask == "unchanged":  # a first scan has no past: all suspect masked
                previous = scan if first else self._last_scan[idx]
                self._last_scan[idx] = scan
            scan = mask_suspect_beams(scan, evidence, self.max_range, previous)
        pred, sigma = self.runner(idx, scan, rest[:, 2:4])
        pred = np.clip(pred, 0.0, self.max_range).astype(np.float32)
        if evidence is not None:
            sigma = with_fault_evidence(sigma, evidence, float(self.predictor.sigma_lo),
                                        float(self.predictor.sigma_hi))
        sigma = np.clip(sigma.astype(np.float32), *self.sigma_bounds)
        return self.layout.pack(scan=scan, goal=rest[:, :2], velocity=rest[:, 2:4],
                                predicted_scan=pred, uncertainty=sigma)

    def reset(self, idx: np.ndarray, obs: np.ndarray) -> np.ndarray:
        self.runner.reset(np.asarray(idx, dtype=np.int64))
        if self.fault_detector is not None:
            self.fault_detector.reset(np.asarray(idx, dtype=np.int64))
        return self._run(idx, obs, first=True)

    def step(self, idx: np.ndarray, obs: np.ndarray) -> np.ndarray:
        return self._run(idx, obs, first=False)


def observer_for(actor: Any, predictor: UncertaintyPredictor | None, env: Any, n_robots: int,
                 ensemble: Sequence[UncertaintyPredictor] = (), epistemic_weight: float = 1.0
                 ) -> PredictorObserver | ScanStackObserver:
    """The perception state ``actor`` reads through, for ``n_robots`` robots of ``env`` (or of
    copies of it): with ``predictor`` (an uncertainty-aware actor), a :class:`PredictorObserver`
    over it and ``ensemble``, with a fault detector for ``env``'s LiDAR and the actor's
    ``fault_mask`` when the actor is fault-aware (``fault_evidence``; policy files from before
    the mask mask every suspect beam); without, the baseline's :class:`ScanStackObserver` of the
    actor's scan frames. The one place that builds an actor's observer: acting, training and
    the probe."""
    if predictor is None:
        return ScanStackObserver(n_robots, actor.inputs.n_beams, actor.inputs.n_frames)
    detector = (fault_detector_for(env, n_robots) if getattr(actor, "fault_evidence", False)
                else None)
    return PredictorObserver(predictor, n_robots, ensemble, epistemic_weight, detector,
                             getattr(actor, "fault_mask", "all"))


__all__ = ["PredictorObserver", "ScanStackObserver", "observer_for"]
