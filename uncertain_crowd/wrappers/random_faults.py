"""``RandomSensorFaults``: sensor-fault augmentation, a new random malfunction (or none) every
episode, for training policies that have seen faults."""

from __future__ import annotations

import numpy as np
from pettingzoo import ParallelEnv

from uncertain_crowd.validation import check_choices, check_interval, check_real
from uncertain_crowd.wrappers.scan_transform import derived_rng
from uncertain_crowd.wrappers.sensor_malfunction import MALFUNCTION_KINDS, SensorMalfunction


class RandomSensorFaults(SensorMalfunction):
    """At every reset, with probability ``probability``, the episode's LiDAR malfunctions: a kind
    drawn from ``kinds`` (:data:`MALFUNCTION_KINDS`), an effective field of view drawn uniformly
    from ``fov_range`` (deg) and, for ``fill``, a fill value drawn uniformly from ``fill_range``
    (m); otherwise the episode is healthy. Within an episode the malfunction is that of
    :class:`SensorMalfunction` with the drawn values (:attr:`current` says which, None when
    healthy).

    Leave some kinds out of ``kinds`` to test a policy on faults it never saw in training.

    Seeding: the draws come from a generator derived from the seed of ``reset(seed=...)`` (salt
    ``RandomSensorFaults``), apart from the env's and from the noise of the kinds themselves;
    ``reset()`` without a seed goes on with the current generators.

    Args:
        env: as for :class:`SensorMalfunction`.
        kinds: the malfunction kinds drawn from (a non-empty subset of :data:`MALFUNCTION_KINDS`).
        probability: the chance that an episode is faulty, in [0, 1].
        fov_range: (low, high) effective FOV in degrees, within (0, 360].
        fill_range: (low, high) fill value in metres, within [0, max_range].
        noise_std, dropout: as for :class:`SensorMalfunction`.
    """

    def __init__(self, env: ParallelEnv, kinds: tuple[str, ...] = MALFUNCTION_KINDS,
                 probability: float = 0.5, fov_range: tuple[float, float] = (60.0, 150.0),
                 fill_range: tuple[float, float] = (0.1, 4.0), noise_std: float = 0.5,
                 dropout: float = 0.5):
        self.kinds = check_choices("kinds", kinds, MALFUNCTION_KINDS, item="malfunction kind")
        self.probability = check_real("probability", probability, 0.0, 1.0)
        self.fov_range = check_interval("fov_range", fov_range, 0.0, 360.0, unit="degrees")
        if self.fov_range[0] <= 0.0:
            raise ValueError(f"fov_range must lie in (0, 360] degrees, got {fov_range!r}")
        super().__init__(env, self.fov_range[1], kind=self.kinds[0], noise_std=noise_std,
                         dropout=dropout)
        self.fill_range = check_interval("fill_range", fill_range, 0.0, self.max_range, unit="m")
        self._angles = np.asarray(env.unwrapped.lidar.angles)
        self._draws: np.random.Generator | None = None
        #: (kind, effective FOV deg, fill m or None) of the current episode; None: healthy
        self.current: tuple[str, float, float | None] | None = None

    def on_reset(self, seed: int | None) -> None:
        if seed is None and self._draws is None:
            seed = getattr(self.unwrapped, "np_random_seed", None)
        if seed is not None:
            self._draws = derived_rng(seed, "RandomSensorFaults")
        assert self._draws is not None
        rng = self._draws
        faulty = rng.random() < self.probability
        kind = self.kinds[int(rng.integers(len(self.kinds)))]
        fov = float(rng.uniform(*self.fov_range))
        fill = float(rng.uniform(*self.fill_range))
        if faulty:
            self.kind, self.effective_fov_deg, self.fill_value = kind, fov, fill
            self.inside = np.abs(self._angles) <= np.deg2rad(fov) / 2 + 1e-9
            self.current = (kind, fov, fill if kind == "fill" else None)
        else:
            self.inside = np.ones(len(self._angles), bool)
            self.current = None
        super().on_reset(seed)


__all__ = ["RandomSensorFaults"]
