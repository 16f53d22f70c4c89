"""The robots' observation: its space, its layout, and how it is built from the world.

``[scan | goal | velocity]``: ``n_beams`` LiDAR ranges (m, clipped to ``max_range``), the goal
in polar form in the robot's frame (distance m capped at ``max_goal_distance``, bearing rad in
[-pi, pi]) and the command in effect (v, w). Flat (one ``Box``; the slices in :attr:`layout`)
or a ``Dict(scan, goal, velocity)``. With ``normalize`` the scan and the distance are divided by
their caps and the bearing by pi (the spaces say so); the velocity is already in [0, 1] x [-1, 1].
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np

from uncertain_crowd.actions import V_MAX, W_MAX
from uncertain_crowd.core.lidar import LidarConfig
from uncertain_crowd.core.world import World

OBS_FORMATS = ("flat", "dict")


class ObservationSpec:
    """One robot's observation space and the builder of every robot's observation.

    Args:
        lidar: the beam geometry (``n_beams``, ``max_range``).
        obs_format: ``"flat"`` or ``"dict"`` (checked by the env).
        normalize: scale the scan and the goal into [0, 1] and [-1, 1].
        max_goal_distance: the cap of the observed goal distance (m).
    """

    def __init__(self, lidar: LidarConfig, obs_format: str, normalize: bool,
                 max_goal_distance: float):
        b = lidar.n_beams
        self.obs_format, self.normalize = obs_format, normalize
        self.max_goal_distance = max_goal_distance
        #: The slices of the flat vector (also valid for the dict's parts concatenated).
        self.layout = {"scan": slice(0, b), "goal": slice(b, b + 2),
                       "velocity": slice(b + 2, b + 4)}
        # what one unit of the observation is: metres, metres and radians, or 1 when normalised
        self.scan_unit = lidar.max_range if normalize else 1.0
        self.goal_unit = (max_goal_distance, np.pi) if normalize else (1.0, 1.0)
        self.space = self._space(b, lidar.max_range)

    def _space(self, b: int, max_range: float) -> gymnasium.Space:
        scan = gymnasium.spaces.Box(0.0, max_range / self.scan_unit, (b,), np.float32)
        d_hi = self.max_goal_distance / self.goal_unit[0]
        bearing_hi = np.pi / self.goal_unit[1]
        goal = gymnasium.spaces.Box(np.array([0.0, -bearing_hi], np.float32),
                                    np.array([d_hi, bearing_hi], np.float32), dtype=np.float32)
        velocity = gymnasium.spaces.Box(np.array([0.0, -W_MAX], np.float32),
                                        np.array([V_MAX, W_MAX], np.float32), dtype=np.float32)
        if self.obs_format == "dict":
            return gymnasium.spaces.Dict({"scan": scan, "goal": goal, "velocity": velocity})
        parts = (scan, goal, velocity)
        return gymnasium.spaces.Box(np.concatenate([p.low for p in parts]),
                                    np.concatenate([p.high for p in parts]), dtype=np.float32)

    def build(self, world: World, idx: np.ndarray,
              polar: tuple[np.ndarray, np.ndarray]) -> list[Any]:
        """The observations of robots ``idx`` (in that order), scanning the world once.

        ``polar``: their goals' (distance, bearing) at the current poses
        (:meth:`~uncertain_crowd.core.robots.RobotState.goal_polar`, which the step needs for
        the reward too).
        """
        scans, _, _ = world.scan(idx)
        distance, bearing = polar
        b = scans.shape[1]
        out = np.empty((len(idx), b + 4), np.float32)  # scan, goal, velocity: one row a robot
        if self.normalize:
            np.divide(scans, self.scan_unit, out=out[:, :b])  # float32 quotients
        else:
            out[:, :b] = scans
        # the goal's float64 quotients and the velocity command, rounded once to float32
        out[:, b] = np.minimum(distance, self.max_goal_distance) / self.goal_unit[0]
        out[:, b + 1] = bearing / self.goal_unit[1]
        out[:, b + 2:] = world.robots.commands[idx]
        if self.obs_format == "flat":
            return list(out)
        return [{"scan": row[:b], "goal": row[b:b + 2], "velocity": row[b + 2:]} for row in out]


__all__ = ["OBS_FORMATS", "ObservationSpec"]
