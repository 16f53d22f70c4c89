"""An observation-only controller: head to the goal, slow down and steer away near obstacles."""

from __future__ import annotations

from typing import Any

import numpy as np

from policies.base import Policy, observation_fields
from uncertain_crowd.validation import check_real


class GoalSeeker(Policy):
    """Turn towards the goal; slow down as the nearest beam ahead gets short; veer from it.

    Uses only a robot's own observation (scan, relative goal), read with the layout of the env
    it is given (:func:`~policies.base.observation_fields`), so it runs under every wrapper of
    ``uncertain_crowd.wrappers``, ``ScanHistory`` included. It is a smoke-test controller, not a
    baseline: it has no notion of other robots' motion.

    Args:
        slow_distance: it slows down when the nearest beam ahead reads less (m), > 0.
        stop_distance: it stops when the nearest beam ahead reads less (m), in
            ``[0, slow_distance)``.
        turn_gain: angular speed per radian of goal bearing, >= 0.
        avoid_gain: the largest turn away from the nearest beam ahead (rad/s), >= 0.
    """

    def __init__(self, slow_distance: float = 1.0, stop_distance: float = 0.3,
                 turn_gain: float = 1.5, avoid_gain: float = 0.8):
        self.slow_distance = check_real("slow_distance", slow_distance, 0.0, low_open=True,
                                        unit="m")
        self.stop_distance = check_real("stop_distance", stop_distance, 0.0, self.slow_distance,
                                        high_open=True, unit="m", hint=" (below slow_distance)")
        self.turn_gain = check_real("turn_gain", turn_gain, 0.0)
        self.avoid_gain = check_real("avoid_gain", avoid_gain, 0.0)

    def act(self, observations: dict[str, Any], env: Any) -> dict[str, np.ndarray]:
        base = env.unwrapped
        names = [a for a in base.agents if a in observations]
        if not names:
            return {}
        read = observation_fields(observations, names, env, ("scan", "goal"))
        scans, goals = read["scan"], read["goal"]
        angles = base.lidar.angles
        front = np.abs(angles) < np.deg2rad(45)
        ahead = scans[:, front]
        nearest = ahead.min(axis=1)
        nearest_angle = angles[front][ahead.argmin(axis=1)]
        dist, bearing = goals[:, 0], goals[:, 1]
        w = self.turn_gain * bearing
        danger = np.clip((self.slow_distance - nearest) / self.slow_distance, 0.0, 1.0)
        w -= self.avoid_gain * danger * np.sign(nearest_angle + 1e-9)
        room = np.clip((nearest - self.stop_distance) / (self.slow_distance - self.stop_distance),
                       0.0, 1.0)
        v = np.minimum(room * np.clip(np.cos(bearing), 0.0, 1.0), np.clip(dist, 0.05, 1.0))
        actions = np.column_stack([v, np.clip(w, -1.0, 1.0)]).astype(np.float32)
        return dict(zip(names, actions))
