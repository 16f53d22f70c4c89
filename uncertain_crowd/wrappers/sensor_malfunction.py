"""``SensorMalfunction``: a LiDAR whose effective field of view shrinks (paper, section V-D)."""

from __future__ import annotations

import numpy as np
from pettingzoo import ParallelEnv

from uncertain_crowd.validation import check_choice, check_real
from uncertain_crowd.wrappers.scan_transform import ScanTransform

#: What the beams outside the effective field of view read (see :class:`SensorMalfunction`).
MALFUNCTION_KINDS = ("fill", "noise", "dropout", "stuck")


class SensorMalfunction(ScanTransform):
    """Beams outside the centred effective field of view malfunction; ``kind`` says how.

    The paper evaluates robots whose LiDAR loses the sides of its field of view: "the laser beams
    outside of the effective FOV are set to a small value (0.1 m)". The input size is unchanged
    (still ``n_beams`` ranges). A beam at relative angle ``a`` (``env.unwrapped.lidar.angles``,
    radians, 0 straight ahead) keeps its reading iff ``|a| <= effective_fov/2`` (+1e-9 rad);
    with the default 180 beams over 180 deg, an effective FOV of F deg keeps the F centre beams.
    The other beams (the *blind* beams) read, by ``kind``:

    - ``"fill"`` (the paper's): ``fill_value`` m at every step (0.1 m as in the paper; the
      paper's other reading, 0.1 of the normalised range, is 0.4 m of a 4 m LiDAR; ``max_range``
      makes the blind sector look free).
    - ``"noise"``: the true range plus Gaussian noise of ``noise_std`` m, drawn anew each step
      for each blind beam (returns or not), clipped to ``[0, max_range]``.
    - ``"dropout"``: each blind beam, each step, independently with probability ``dropout``
      reads ``max_range`` (a lost return: the sector looks free where it is not); otherwise its
      true range.
    - ``"stuck"``: the reading each robot's blind beams had in the observation of ``reset``,
      at every later step (beams stuck at an old reading).

    ``noise`` and ``dropout`` change from step to step, so a predictor of the next scan can
    notice them; ``fill`` and ``stuck`` are constant.

    Seeding (``noise``, ``dropout``): the generator is derived from the seed of
    ``reset(seed=...)``, independent of the env's own stream, as for
    :class:`~uncertain_crowd.wrappers.LidarNoise`; draws are made over the scans of all robots
    in each observation dict, in its order. ``fill`` and ``stuck`` draw nothing.

    Compose in the order ``ScanHistory(SensorMalfunction(LidarNoise(env, ...), F), T)``: noise
    first (a blind beam reads exactly what its kind says), the history last (it records what
    the robot sees).

    Args:
        env: an :class:`~uncertain_crowd.env.UncertainCrowdEnv`, flat or dict observations,
            possibly inside other sensor wrappers.
        effective_fov_deg: effective field of view in degrees, in (0, 360]; a value at or above
            the sensor's own field of view changes nothing.
        fill_value: what a blind beam reads under ``kind="fill"`` (metres), in [0, max_range].
        kind: one of :data:`MALFUNCTION_KINDS`.
        noise_std: the range noise of ``kind="noise"`` (m), > 0.
        dropout: the probability of a lost return under ``kind="dropout"``, in (0, 1].
    """

    def __init__(self, env: ParallelEnv, effective_fov_deg: float, fill_value: float = 0.1,
                 kind: str = "fill", noise_std: float = 0.5, dropout: float = 0.5):
        fov = check_real("effective_fov_deg", effective_fov_deg, 0.0, 360.0, low_open=True,
                         unit="degrees")
        kind = check_choice("malfunction kind", kind, MALFUNCTION_KINDS)
        std = check_real("noise_std", noise_std, 0.0, None, low_open=True, unit="m")
        p = check_real("dropout", dropout, 0.0, 1.0, low_open=True)
        super().__init__(env)
        fill = check_real("fill_value", fill_value, 0.0, self.max_range, unit="m",
                          hint=" (max_range)")
        self.effective_fov_deg = fov
        self.fill_value = fill
        self.kind = kind
        self.noise_std = std
        self.dropout = p
        angles = np.asarray(env.unwrapped.lidar.angles)
        #: (B,) bool: the beams inside the effective field of view, which keep their readings.
        self.inside = np.abs(angles) <= np.deg2rad(fov) / 2 + 1e-9
        self._stuck: dict[str, np.ndarray] = {}  # robot -> its blind beams' reading at reset

    def on_reset(self, seed: int | None) -> None:
        self._stuck = {}
        if self.kind in ("noise", "dropout"):
            self.reseed(seed, "SensorMalfunction")

    def transform_scans(self, scans: np.ndarray) -> np.ndarray:
        out = scans.astype(np.float64)
        blind = ~self.inside
        n_blind = int(blind.sum())
        if self.kind == "fill":
            out[:, blind] = self.fill_value
        elif self.kind == "noise":
            noise = self.generator().standard_normal((len(out), n_blind)) * self.noise_std
            out[:, blind] = np.clip(out[:, blind] + noise, 0.0, self.max_range)
        elif self.kind == "dropout":
            lost = self.generator().random((len(out), n_blind)) < self.dropout
            sector = out[:, blind]
            sector[lost] = self.max_range
            out[:, blind] = sector
        else:  # stuck
            for k, name in enumerate(self.scan_agents):
                out[k, blind] = self._stuck.setdefault(name, out[k, blind].copy())
        return out
