"""Model (epistemic) uncertainty from an ensemble of predictors (the epistemic option).

Eq. 5 trains the predictor's sigma on data (aleatoric) uncertainty, which by construction says
little about inputs unlike the training data (the blind sector of a malfunctioning LiDAR).
Lakshminarayanan et al. 2017, Lütjens et al. 2019 and Kahn et al. 2017 read model uncertainty
from the disagreement of independently trained models. :class:`EnsembleRunner` runs the policy's
own predictor and K >= 1 more members (trained on other data or from other initial weights) on
the same inputs and gives, beam by beam,

- the predicted scan of the policy's predictor (the first member), unchanged, and
- ``sigma = sqrt(sigma_0 ** 2 + (w * s) ** 2)``: the first member's sigma combined in quadrature
  with ``s``, the sample standard deviation (ddof 1) of all members' predicted scans, in the
  predictor's normalised units, times the ``epistemic_weight`` ``w`` (default 1),

before eq. 6 maps it with the policy's calibration (:func:`combined_sigma`). Where the members
agree, the policy sees what it was trained on; where they disagree it sees more uncertainty.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from uncertain_crowd.validation import check_real


def combined_sigma(sigma: np.ndarray, predictions: np.ndarray, weight: float = 1.0
                   ) -> np.ndarray:
    """``sqrt(sigma ** 2 + (weight * std(predictions, axis=0, ddof=1)) ** 2)``.

    ``sigma`` (n, B) is the first member's, ``predictions`` (K + 1, n, B) every member's
    predicted scan, both in the same units."""
    spread = np.std(predictions, axis=0, ddof=1)
    return np.sqrt(np.square(sigma) + np.square(weight * spread)).astype(np.float32)


def check_members(predictor: Any, members: Sequence[Any]) -> list[Any]:
    """The members as a list; a ValueError when one reads another beam count or range."""
    members = list(members)
    if not members:
        raise ValueError("an ensemble needs at least one member beside the policy's predictor")
    for k, m in enumerate(members, start=1):
        if (m.n_beams, float(m.max_range)) != (predictor.n_beams, float(predictor.max_range)):
            raise ValueError(
                f"ensemble member {k} reads {m.n_beams} beams of {float(m.max_range)} m; the "
                f"policy's predictor reads {predictor.n_beams} beams of "
                f"{float(predictor.max_range)} m")
    return members


class EnsembleRunner:
    """:class:`~policies.predictor.PredictorRunner`'s interface over the policy's predictor and
    ``members``: the first's predicted scan (m) and the combined sigma (normalised units)."""

    def __init__(self, predictor: Any, members: Sequence[Any], n_robots: int,
                 mode: str = "recurrent", epistemic_weight: float = 1.0):
        from policies.predictor import PredictorRunner

        self.members = check_members(predictor, members)
        self.weight = check_real("epistemic_weight", epistemic_weight, 0.0)
        self.max_range = float(predictor.max_range)
        self.runners = [PredictorRunner(p, n_robots, mode) for p in [predictor, *self.members]]

    def reset(self, robots: np.ndarray | None = None) -> None:
        for runner in self.runners:
            runner.reset(robots)

    def __call__(self, robots: np.ndarray, scans: np.ndarray, velocities: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        outs = [runner(robots, scans, velocities) for runner in self.runners]
        predictions = np.stack([pred for pred, _ in outs]) / self.max_range
        return outs[0][0], combined_sigma(outs[0][1], predictions, self.weight)


__all__ = ["EnsembleRunner", "check_members", "combined_sigma"]
