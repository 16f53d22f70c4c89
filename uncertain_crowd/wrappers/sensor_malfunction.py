"""``SensorMalfunction``: a LiDAR whose effective field of view shrinks (paper, section V-D)."""

from __future__ import annotations

import numpy as np
from pettingzoo import ParallelEnv

from uncertain_crowd.validation import check_real
from uncertain_crowd.wrappers.scan_transform import ScanTransform


class SensorMalfunction(ScanTransform):
    """Beams outside the centred effective field of view read ``fill_value``.

    The paper evaluates robots whose LiDAR loses the sides of its field of view: "the laser beams
    outside of the effective FOV are set to a small value (0.1 m)". The input size is unchanged
    (still ``n_beams`` ranges). A beam at relative angle ``a`` (``env.unwrapped.lidar.angles``,
    radians, 0 straight ahead) keeps its reading iff ``|a| <= effective_fov/2`` (+1e-9 rad);
    with the default 180 beams over 180 deg, an effective FOV of F deg keeps the F centre beams.

    Deterministic: no randomness. Compose in the order
    ``ScanHistory(SensorMalfunction(LidarNoise(env, ...), F), T)``: noise first (a blind beam
    reads exactly ``fill_value``), the history last (it records what the robot sees).

    Args:
        env: an :class:`~uncertain_crowd.env.UncertainCrowdEnv`, flat or dict observations,
            possibly inside other sensor wrappers.
        effective_fov_deg: effective field of view in degrees, in (0, 360]; a value at or above
            the sensor's own field of view changes nothing.
        fill_value: what a blind beam reads (metres), in [0, max_range]; 0.1 m as in the paper.
    """

    def __init__(self, env: ParallelEnv, effective_fov_deg: float, fill_value: float = 0.1):
        fov = check_real("effective_fov_deg", effective_fov_deg, 0.0, 360.0, low_open=True,
                         unit="degrees")
        super().__init__(env)
        fill = check_real("fill_value", fill_value, 0.0, self.max_range, unit="m",
                          hint=" (max_range)")
        self.effective_fov_deg = fov
        self.fill_value = fill
        angles = np.asarray(env.unwrapped.lidar.angles)
        #: (B,) bool: the beams inside the effective field of view, which keep their readings.
        self.inside = np.abs(angles) <= np.deg2rad(fov) / 2 + 1e-9

    def transform_scans(self, scans: np.ndarray) -> np.ndarray:
        out = scans.copy()
        out[:, ~self.inside] = self.fill_value
        return out
