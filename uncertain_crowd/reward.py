"""The navigation reward of the paper's eq. (3), as a pure function with named constants.

Per robot and control step (Fan et al. 2020, eq. 3; Long et al. 2018)::

    r = ARRIVAL_REWARD                          if the robot arrived (||p - g|| < goal tolerance)
        COLLISION_REWARD                        if it collided (this takes precedence)
        PROGRESS_GAIN * (d_prev - d)            otherwise
      + ROTATION_GAIN * |w|  if rotation_penalty and |w| > ROTATION_THRESHOLD  (Long et al.)
      + k * (|b_prev| - |b|)  heading shaping, gain k per rad (off in the paper: k = 0)
      - c                     a time cost per control step (off in the paper: c = 0)

The heading term is potential-based shaping (Ng et al. 1999) with the potential ``-k |b|`` of
the goal bearing ``b`` in the robot's frame, undiscounted like the progress term (which is the
difference of the potential ``-PROGRESS_GAIN * d``). Over an episode it sums to ``k`` times the
fall of ``|b|`` from the start to the last step before the end, at most ``k * pi``, so it does not
pay for a detour; it rewards turning towards the goal in the step it happens. That is the step a
robot beside its goal needs: without it, learned policies circle a goal at a radius of v / w,
just outside the tolerance, with the goal at about 90 deg (``results/quick_preset/README.md``).
Like the progress term, it is replaced by the arrival or collision reward.

The time cost ``c`` (``time_cost``) is paid in every step that ends in neither an arrival nor a
collision, so standing still or circling is no longer free: without it, eq. 3 pays nothing for a
robot that stops beside its goal or holds it abeam, and learned policies do both
(``results/study/ten_seeds/README.md``). It is not potential-based: over an episode it sums to
``-c`` times the steps before the end, so it prefers shorter episodes, and a time-out costs
``c * max_cycles`` (4.0 for c = 0.01 over 400 steps, less than a collision's 20).

:func:`navigation_reward` returns the four parts (what the env puts into ``infos``) for many
robots at once; :class:`~uncertain_crowd.env.UncertainCrowdEnv` calls it every step.

>>> import numpy as np
>>> r = navigation_reward(np.array([3.0, 0.15, 1.0]), np.array([2.5, 0.05, 0.9]),
...                       arrived=np.array([False, True, False]),
...                       collided=np.array([False, False, True]))
>>> r.total.tolist()  # 2.5 * 0.5 m of progress; an arrival; a collision
[1.25, 20.0, -20.0]
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

ARRIVAL_REWARD = 20.0  # eq. (3): r_arrival
COLLISION_REWARD = -20.0  # eq. (3): r_collision
PROGRESS_GAIN = 2.5  # eq. (3): omega_g, per metre of progress towards the goal
GOAL_TOLERANCE_M = 0.1  # eq. (3): the robot has arrived within this distance of its goal
ROTATION_THRESHOLD = 0.7  # rad/s: Long et al. 2018 penalise turning faster than this
ROTATION_GAIN = -0.1  # per rad/s of |w| above the threshold (Long et al. 2018's omega_w)
MAX_HEADING_GAIN = 100.0  # per rad: the largest heading-shaping gain the env accepts
MAX_TIME_COST = 1.0  # per step: the largest time cost the env accepts


class RewardParts(NamedTuple):
    """The reward of each robot, part by part, as arrays of one shape (floats)."""

    arrival: np.ndarray
    collision: np.ndarray
    progress: np.ndarray
    rotation: np.ndarray
    heading: np.ndarray
    time: np.ndarray

    @property
    def total(self) -> np.ndarray:
        """arrival + collision + progress + rotation + heading + time."""
        return self.arrival + self.collision + self.progress + self.rotation + self.heading + \
            self.time


def navigation_reward(previous_distance: np.ndarray, distance: np.ndarray, arrived: np.ndarray,
                      collided: np.ndarray, angular_speed: np.ndarray | None = None,
                      rotation_penalty: bool = False, previous_bearing: np.ndarray | None = None,
                      bearing: np.ndarray | None = None,
                      heading_shaping: float = 0.0, time_cost: float = 0.0) -> RewardParts:
    """Paper eq. (3) for each robot.

    Args:
        previous_distance: distance to the goal before the step (m).
        distance: distance to the goal after the step (m).
        arrived: the robot reached its goal in this step (the env: ``distance`` below the goal
            tolerance and no collision).
        collided: the robot touched something in this step.
        angular_speed: the command's w (rad/s); needed with ``rotation_penalty``.
        rotation_penalty: add Long et al.'s penalty on fast turning (off in the paper).
        previous_bearing: the goal's bearing in the robot's frame before the step (rad);
            needed with ``heading_shaping``.
        bearing: the goal's bearing after the step (rad); needed with ``heading_shaping``.
        heading_shaping: the gain ``k`` of the heading term, per rad (0: the paper's reward).
        time_cost: ``c``, paid (as ``-c``) in each step without an arrival or a collision (0:
            the paper's reward).

    Returns:
        The parts; an arrival or a collision replaces the progress, heading and time terms.
    """
    arrived, collided = np.asarray(arrived, bool), np.asarray(collided, bool)
    progress = PROGRESS_GAIN * (np.asarray(previous_distance) - np.asarray(distance))  # eq. (3)
    ended = arrived | collided
    r_arrival = np.where(arrived, ARRIVAL_REWARD, 0.0)
    r_collision = np.where(collided, COLLISION_REWARD, 0.0)
    r_progress = np.where(ended, 0.0, progress)
    r_rotation = np.zeros(progress.shape)
    if rotation_penalty:
        if angular_speed is None:
            raise ValueError("rotation_penalty=True needs angular_speed (w of each robot, rad/s)")
        w = np.abs(np.asarray(angular_speed, dtype=np.float64))
        r_rotation = np.where(w > ROTATION_THRESHOLD, ROTATION_GAIN * w, 0.0)
    r_heading = np.zeros(progress.shape)
    if heading_shaping:
        if previous_bearing is None or bearing is None:
            raise ValueError("heading_shaping needs previous_bearing and bearing (the goal's "
                             "bearing of each robot before and after the step, rad)")
        fall = np.abs(np.asarray(previous_bearing)) - np.abs(np.asarray(bearing))
        r_heading = np.where(ended, 0.0, heading_shaping * fall)
    r_time = np.where(ended, 0.0, 0.0 - float(time_cost)) if time_cost else np.zeros(ended.shape)
    return RewardParts(r_arrival, r_collision, r_progress, r_rotation, r_heading, r_time)


__all__ = ["ARRIVAL_REWARD", "COLLISION_REWARD", "GOAL_TOLERANCE_M", "MAX_HEADING_GAIN",
           "MAX_TIME_COST", "PROGRESS_GAIN", "ROTATION_GAIN", "ROTATION_THRESHOLD", "RewardParts",
           "navigation_reward"]
