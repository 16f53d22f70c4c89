"""Observation-history helpers: find the scan and velocity in an observation, keep the last T.

Public, for wrappers and for policies that keep a history themselves:

- :func:`observation_format`: ``("flat", layout)`` or ``("dict", layout)`` for what an env
  returns, with a clear error when a wrapper already changed the observation's shape.
- :func:`stack_scans_and_velocities`: the scans and velocities of many robots, stacked.
- :class:`HistoryBuffer`: the last T scans and velocities per robot, oldest first.
- :class:`ObservationHistory`: :class:`~uncertain_crowd.wrappers.ScanHistory`'s observations,
  ``[scan_history | velocity_history | observation]``, built from a buffer.

Both observation formats of :class:`~uncertain_crowd.env.UncertainCrowdEnv` are read: the flat
``Box`` (the scan is ``obs[env.obs_layout["scan"]]``) and the ``Dict`` (``obs["scan"]``).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import gymnasium
import numpy as np
from pettingzoo import ParallelEnv


def observation_format(env: ParallelEnv, wrapper: str) -> tuple[str, dict[str, slice]]:
    """``("flat", layout)`` or ``("dict", layout)`` for the observations ``env`` returns.

    Raises ValueError when the observation is not the env's flat or dict observation any more
    (an inner wrapper changed its shape), naming the order to use.
    """
    space = env.observation_space(env.possible_agents[0])
    layout = getattr(env, "obs_layout", None)
    has_history = ("scan_history" in space.spaces if isinstance(space, gymnasium.spaces.Dict)
                   else layout is not None and "scan_history" in layout)
    if has_history:
        if wrapper == "ScanHistory":
            raise ValueError("the observation already has a scan history: apply ScanHistory once")
        raise ValueError(
            f"{wrapper} cannot wrap ScanHistory: the history would hold unchanged scans; "
            f"apply ScanHistory outside it, e.g. ScanHistory({wrapper}(env), T)"
        )
    if isinstance(space, gymnasium.spaces.Dict):
        if "scan" not in space.spaces:
            raise ValueError(
                f"{wrapper} needs observations with a 'scan' key, got keys {list(space.spaces)}"
            )
        return "dict", layout if layout is not None else {}
    if isinstance(space, gymnasium.spaces.Box) and layout is not None:
        size = max(s.stop for s in layout.values())
        if space.shape == (size,):
            return "flat", layout
    raise ValueError(
        f"{wrapper} needs the env's flat or dict observation, got a {type(space).__name__} of "
        f"shape {space.shape}; apply it before "
        f"(inside) wrappers that change the observation, such as SuperSuit's frame_stack_v1 "
        f"and black_death_v3"
    )


class StackedObservations(NamedTuple):
    """The scans ``(n, B)`` and velocities ``(n, 2)`` of the robots of one observation dict (in
    the dict's order), and for flat observations the stacked observations ``(n, size)`` float32
    they were sliced from (None for dict observations)."""

    scans: np.ndarray
    velocities: np.ndarray
    flat: np.ndarray | None


def stack_scans_and_velocities(obs: dict[str, Any], names: list[str], fmt: str,
                               layout: dict[str, slice] | None) -> StackedObservations:
    """Stack the ``scan`` and ``velocity`` of ``obs[a]`` for ``a`` in ``names``.

    ``fmt`` is ``"dict"`` (read the keys) or ``"flat"`` (read ``layout["scan"]`` and
    ``layout["velocity"]``), as :func:`observation_format` gives.
    """
    if fmt == "dict":
        scans = np.stack([obs[a]["scan"] for a in names])
        velocities = np.stack([obs[a]["velocity"] for a in names])
        return StackedObservations(scans, velocities, None)
    if layout is None:
        raise ValueError("flat observations need the env's obs_layout")
    flat = np.stack([obs[a] for a in names]).astype(np.float32, copy=False)
    return StackedObservations(flat[:, layout["scan"]], flat[:, layout["velocity"]], flat)


class HistoryBuffer:
    """The last ``T`` scans and velocities of each of ``n_agents`` robots, oldest first.

    :meth:`push` with ``fill=True`` (an episode's first observation) sets all ``T`` entries to
    the given one; otherwise it shifts the robots' histories by one and appends. It returns the
    histories ``(n, T, B)`` and ``(n, T, 2)`` of the robots pushed (copies).
    """

    def __init__(self, n_agents: int, T: int, n_beams: int):
        self.scans = np.zeros((n_agents, T, n_beams), np.float32)
        self.velocities = np.zeros((n_agents, T, 2), np.float32)

    def push(self, idx: np.ndarray, scans: np.ndarray, velocities: np.ndarray,
             fill: bool) -> tuple[np.ndarray, np.ndarray]:
        if fill:
            self.scans[idx] = scans[:, None, :]
            self.velocities[idx] = velocities[:, None, :]
        else:
            self.scans[idx, :-1] = self.scans[idx, 1:]
            self.scans[idx, -1] = scans
            self.velocities[idx, :-1] = self.velocities[idx, 1:]
            self.velocities[idx, -1] = velocities
        return self.scans[idx], self.velocities[idx]  # copies (fancy indexing)


class ObservationHistory:
    """``ScanHistory``'s observations: per agent of ``agents`` the last ``T`` scans and
    velocities (a :class:`HistoryBuffer`) put before the observation it was given.

    :meth:`record` takes one observation dict (``fill=True`` at an episode's first) in the
    wrapped format ``fmt`` (``"flat"`` with ``layout``'s ``scan`` and ``velocity`` slices, or
    ``"dict"``) and returns ``[scan_history | velocity_history | observation]`` per agent, or
    for dict observations the observation with the keys ``scan_history`` and
    ``velocity_history``. Used by the wrapper and by policies that keep the history themselves.
    """

    def __init__(self, agents: list[str], T: int, n_beams: int, fmt: str,
                 layout: dict[str, slice] | None):
        self._index = {a: i for i, a in enumerate(agents)}
        self._buffer = HistoryBuffer(len(agents), T, n_beams)
        self._format, self._layout = fmt, layout

    def record(self, obs: dict[str, Any], fill: bool) -> dict[str, Any]:
        names = list(obs)
        if not names:
            return obs
        idx = np.array([self._index[a] for a in names])
        scans, vels, flat = stack_scans_and_velocities(obs, names, self._format, self._layout)
        hs, hv = self._buffer.push(idx, scans, vels, fill)
        if self._format == "dict":
            return {a: {**obs[a], "scan_history": hs[k], "velocity_history": hv[k]}
                    for k, a in enumerate(names)}
        n = len(names)
        out = np.concatenate([hs.reshape(n, -1), hv.reshape(n, -1), flat], axis=1)
        return dict(zip(names, out))


__all__ = ["HistoryBuffer", "ObservationHistory", "StackedObservations", "observation_format",
           "stack_scans_and_velocities"]
