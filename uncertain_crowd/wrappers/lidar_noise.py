"""``LidarNoise``: Gaussian range noise and beam dropout on every scan, from a seeded generator."""

from __future__ import annotations

import numpy as np
from pettingzoo import ParallelEnv

from uncertain_crowd.validation import MAX_LENGTH_M, check_real
from uncertain_crowd.wrappers.scan_transform import ScanTransform


class LidarNoise(ScanTransform):
    """Sensor-wide LiDAR noise: Gaussian range noise and beam dropout.

    Every beam that got a return (reading below ``max_range``) gets Gaussian noise of ``std`` m,
    and the result is clipped to ``[0, max_range]``. A beam with no return keeps reading
    ``max_range``: there is no range to perturb. Then each beam is dropped independently with
    probability ``dropout`` and reads ``dropout_value`` (default ``max_range``: a LiDAR that gets
    no return). This is sensor-wide noise, unlike the per-obstacle ``noise_std`` of the scenarios,
    which only beams hitting that obstacle get.

    Seeding: the generator is derived from the seed of ``reset(seed=...)`` (independent of the
    env's own stream), so the same seed gives the same noise; ``reset()`` without a seed goes on
    with the current generator (the first time, it derives one from the seed the env drew,
    ``env.unwrapped.np_random_seed``). Draws are made over the scans of all robots in each
    observation dict, in its order.

    Args:
        env: an :class:`~uncertain_crowd.env.UncertainCrowdEnv`, flat or dict observations,
            possibly inside other sensor wrappers (apply it before :class:`SensorMalfunction` and
            :class:`ScanHistory`).
        std: range noise standard deviation (m), in [0, 1000].
        dropout: probability that a beam is dropped, in [0, 1].
        dropout_value: what a dropped beam reads (m), in [0, max_range]; None: ``max_range``.
    """

    def __init__(self, env: ParallelEnv, std: float, dropout: float = 0.0,
                 dropout_value: float | None = None):
        std_ = check_real("std", std, 0.0, MAX_LENGTH_M, unit="m")
        p = check_real("dropout", dropout, 0.0, 1.0, hint=" (a probability)")
        super().__init__(env)
        value = self.max_range if dropout_value is None else check_real(
            "dropout_value", dropout_value, 0.0, self.max_range, unit="m",
            hint=" (max_range) or None")
        self.std = std_
        self.dropout = p
        self.dropout_value = value

    def on_reset(self, seed: int | None) -> None:
        self.reseed(seed, "LidarNoise")

    def transform_scans(self, scans: np.ndarray) -> np.ndarray:
        rng = self.generator()
        out = scans.astype(np.float64)
        if self.std > 0:
            noisy = out + rng.standard_normal(out.shape) * self.std
            np.clip(noisy, 0.0, self.max_range, out=noisy)
            out = np.where(scans < self.max_range, noisy, out)
        if self.dropout > 0:
            out[rng.random(out.shape) < self.dropout] = self.dropout_value
        return out
