"""The policy interface shared by every controller: all robots at once.

A policy gets the observations of the live robots and the env (for its layout and its
``unwrapped.world`` state, which only privileged baselines read) and returns one action per live
robot. Trained networks and classical baselines sit behind the same two calls.
"""

from __future__ import annotations

import abc
from typing import Any

import numpy as np


class Policy(abc.ABC):
    """``reset`` after each ``env.reset``; ``act`` once per step for all live robots."""

    #: True when the policy reads env state a LiDAR robot could not sense (neighbours' velocities).
    privileged: bool = False

    def reset(self, env: Any, seed: int | None = None) -> None:  # noqa: B027  (optional hook)
        """Called after ``env.reset``; per-episode state goes here."""

    @abc.abstractmethod
    def act(self, observations: dict[str, Any], env: Any) -> dict[str, np.ndarray]:
        """Actions (v, w) for every live agent (``env.agents``); ``observations`` may also hold
        the robots that ended in the last step, which get no action."""
