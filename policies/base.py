"""The policy interface shared by every controller: all robots at once.

A policy gets the observations of the live robots and the env (for its layout and its
``unwrapped.world_state()``, which only privileged baselines read) and returns one action per live
robot. Trained networks and classical baselines sit behind the same two calls.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

ENV_FIELDS = ("scan", "goal", "velocity")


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


def observation_fields(observations: dict[str, Any], names: Sequence[str], env: Any,
                       fields: Sequence[str] = ENV_FIELDS) -> dict[str, np.ndarray]:
    """The ``fields`` of ``observations[a]`` for ``a`` in ``names``, stacked: ``{field: (n, ...)}``.

    Dict observations are read by key. Flat ones are sliced with the layout of the env that
    returned them, ``env.obs_layout``: the outermost wrapper's (``ScanHistory`` puts its history
    first and shifts the env's fields), as PettingZoo wrappers pass the attribute through from
    the innermost env that defines it. ``env`` is the env the policy acts in (the wrapper stack,
    not ``env.unwrapped``).

    Raises ValueError when a field is missing or when the flat observations do not have the
    layout's size (a wrapper outside changed them without giving its own ``obs_layout``).
    """
    first = observations[names[0]]
    if isinstance(first, Mapping):
        missing = [f for f in fields if f not in first]
        if missing:
            raise ValueError(f"observations have no field(s) {missing}; they have {list(first)}")
        return {f: np.stack([np.asarray(observations[a][f]) for a in names]) for f in fields}
    layout = getattr(env, "obs_layout", None)
    if layout is None:
        raise ValueError(
            f"flat observations need the env's obs_layout; {type(env).__name__} has none")
    missing = [f for f in fields if f not in layout]
    if missing:
        raise ValueError(f"the observation layout has no field(s) {missing}; it has {list(layout)}")
    flat = np.stack([np.asarray(observations[a]) for a in names])
    size = max(s.stop for s in layout.values())
    if flat.ndim != 2 or flat.shape[1] != size:
        raise ValueError(
            f"observations of shape {flat.shape[1:]} do not match the env's obs_layout "
            f"({size} floats: {list(layout)}); a wrapper that changes the observation must "
            f"give its own obs_layout, or the policy must sit inside it"
        )
    return {f: flat[:, layout[f]] for f in fields}
