"""``ScanHistory``: the last T scans and velocities of each robot (the predictor's input)."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from pettingzoo import ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper

from uncertain_crowd.validation import MAX_HISTORY, check_int
from uncertain_crowd.wrappers.observation_history import ObservationHistory, observation_format


class ScanHistory(BaseParallelWrapper):
    """Adds each robot's last ``T`` scans and velocities to its observation.

    The uncertainty predictor (paper eq. 4) reads the last T steps of (scan, velocity).

    Flat observations become the history followed by the wrapped observation, unchanged::

        [scan_{t-T+1} ... scan_t | velocity_{t-T+1} ... velocity_t | scan_t | goal | velocity]
         <-------- T * B ------->  <----------- T * 2 ----------->  <- wrapped observation ->

    oldest first, so ``obs[layout["scan_history"]].reshape(T, B)[-1]`` is the current scan.
    The slices are in :attr:`obs_layout` (``scan_history``, ``velocity_history``, and the wrapped
    env's fields, shifted). Dict observations get two more keys: ``scan_history`` (T, B) and
    ``velocity_history`` (T, 2), same order.

    At reset the history holds T copies of the first scan and of the first velocity (the robot
    has not moved yet: (0, 0)). A robot's history ends with its episode.

    Apply it last among the sensor wrappers (``ScanHistory(SensorMalfunction(env, F), T)``), so
    the history holds what the robot sees, and before SuperSuit's wrappers.

    Args:
        env: an :class:`~uncertain_crowd.env.UncertainCrowdEnv`, flat or dict observations,
            possibly inside :class:`SensorMalfunction` / :class:`LidarNoise`.
        T: history length (steps), an integer in [1, 1000].
    """

    def __init__(self, env: ParallelEnv, T: int):
        T = check_int("T", T, 1, MAX_HISTORY, hint=" (history length in steps)")
        super().__init__(env)
        self.T = T
        self._format, inner_layout = observation_format(env, "ScanHistory")
        inner = env.observation_space(env.possible_agents[0])
        if self._format == "dict":
            scan_sp, vel_sp = inner["scan"], inner["velocity"]
            scan_lo, scan_hi = scan_sp.low, scan_sp.high
            vel_lo, vel_hi = vel_sp.low, vel_sp.high
        else:
            scan_lo, scan_hi = inner.low[inner_layout["scan"]], inner.high[inner_layout["scan"]]
            vel_lo = inner.low[inner_layout["velocity"]]
            vel_hi = inner.high[inner_layout["velocity"]]
        self.n_beams = len(scan_lo)
        t, b = self.T, self.n_beams
        scan_h = gymnasium.spaces.Box(np.tile(scan_lo, (t, 1)), np.tile(scan_hi, (t, 1)),
                                      dtype=np.float32)
        vel_h = gymnasium.spaces.Box(np.tile(vel_lo, (t, 1)), np.tile(vel_hi, (t, 1)),
                                     dtype=np.float32)
        head = t * b + 2 * t
        #: Slices of the flat observation (also given for dict observations, as the env does).
        self.obs_layout = {
            "scan_history": slice(0, t * b),
            "velocity_history": slice(t * b, head),
            **{k: slice(s.start + head, s.stop + head) for k, s in inner_layout.items()},
        }
        space: gymnasium.Space
        if self._format == "dict":
            space = gymnasium.spaces.Dict(
                {**inner.spaces, "scan_history": scan_h, "velocity_history": vel_h})
        else:
            space = gymnasium.spaces.Box(
                np.concatenate([scan_h.low.ravel(), vel_h.low.ravel(), inner.low]),
                np.concatenate([scan_h.high.ravel(), vel_h.high.ravel(), inner.high]),
                dtype=np.float32)
        self._space = space
        self.observation_spaces = dict.fromkeys(env.possible_agents, space)
        self._history = ObservationHistory(env.possible_agents, t, b, self._format,
                                           inner_layout)

    def observation_space(self, agent: str) -> gymnasium.Space:
        self.env.observation_space(agent)  # the wrapped env's check of the name
        return self._space

    def reset(self, seed: int | None = None, options: dict | None = None):
        obs, infos = self.env.reset(seed=seed, options=options)
        return self._history.record(obs, fill=True), infos

    def step(self, actions: dict[str, Any]):
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        return self._history.record(obs, fill=False), rewards, terms, truncs, infos
