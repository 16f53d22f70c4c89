"""``BlackDeath``: every robot keeps its row until the episode ends, for vector-env converters."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from pettingzoo import ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper


class BlackDeath(BaseParallelWrapper):
    """A robot that has ended stays in ``agents`` with a zero observation until every robot has
    ended: what SuperSuit's ``pettingzoo_env_to_vec_env_v1`` (one vector row per robot) and
    Stable-Baselines3 on top of it need. Use it instead of SuperSuit's ``black_death_v3``::

        env = BlackDeath(uncertain_crowd.parallel_env(normalize_obs=True))
        vec = supersuit.pettingzoo_env_to_vec_env_v1(env)
        vec = supersuit.concat_vec_envs_v1(vec, 2, num_cpus=0, base_class="stable_baselines3")

    What a learner sees, row by row, and where ``black_death_v3`` (SuperSuit 3.11) differs:

    - the step a robot ends reports its own termination or truncation; ``black_death_v3``
      reports every robot as running until all have ended, so an arrival or a collision is never
      a terminal transition for the learner, which bootstraps through a chain of zero rows;
    - a time-limit truncation adds ``info["TimeLimit.truncated"] = True`` to that step's info
      (SB3 then bootstraps from the last observation instead of treating the time limit as a
      terminal state); ``black_death_v3`` reports the time limit one phantom step late, with
      empty infos, as a termination;
    - after its end, until the episode ends, the robot's row reads a zero observation, reward 0,
      ``terminated`` True and an empty info: absorbing, worth nothing, so these rows (that a
      vector env cannot drop) teach the critic only that a zero observation is worth 0. They
      also count as one-step episodes for ``VecMonitor``: count outcomes from the ending step's
      ``outcome_code`` instead;
    - ``reset`` returns empty infos: SuperSuit's vector env merges the reset infos over the
      last step's, which would overwrite ``TimeLimit.truncated`` and ``outcome_code``.

    The infos therefore change keys between steps, unlike the env's own fixed schema: use this
    wrapper for SuperSuit/SB3, not for TorchRL or RLlib, which take the env as it is. Needs
    ``Box`` observation spaces (``obs_format="flat"``).
    """

    def __init__(self, env: ParallelEnv):
        super().__init__(env)
        space = env.observation_space(env.possible_agents[0])
        if not isinstance(space, gymnasium.spaces.Box):
            raise ValueError(
                f"BlackDeath needs Box observations (obs_format='flat'), got a "
                f"{type(space).__name__}"
            )
        self._zero = np.zeros(space.shape, space.dtype)
        self.agents: list[str] = []

    def reset(self, seed: int | None = None, options: dict | None = None):
        obs, _ = self.env.reset(seed=seed, options=options)
        self.agents = list(self.env.possible_agents)
        return obs, {a: {} for a in self.agents}

    def step(self, actions: dict[str, Any]):
        live = set(self.env.agents)
        obs, rewards, terms, truncs, infos = self.env.step(
            {a: act for a, act in actions.items() if a in live})
        out: tuple[dict[str, Any], ...] = ({}, {}, {}, {}, {})
        for a in self.agents:
            if a in obs:
                info = dict(infos[a])
                if truncs[a]:
                    info["TimeLimit.truncated"] = True
                values = (obs[a], rewards[a], terms[a], truncs[a], info)
            else:
                values = (self._zero.copy(), 0.0, True, False, {})
            for d, v in zip(out, values):
                d[a] = v
        if not self.env.agents:
            self.agents = []
        return out
