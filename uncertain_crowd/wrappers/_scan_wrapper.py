"""Shared machinery of the sensor wrappers: find the scan in an observation, transform it, seed.

The sensor wrappers change the LiDAR scan of every observation and nothing else. They work on
both observation formats of :class:`~uncertain_crowd.env.UncertainCrowdEnv`: the flat ``Box``
(the scan is ``obs[env.obs_layout["scan"]]``) and the ``Dict`` (the scan is ``obs["scan"]``).
They must sit inside wrappers that change the observation's shape (SuperSuit's ``frame_stack_v1``,
``black_death_v3``, and :class:`~uncertain_crowd.wrappers.ScanHistory`): each checks this at
construction and says which order to use.
"""

from __future__ import annotations

import zlib
from typing import Any, NamedTuple

import gymnasium
import numpy as np
from pettingzoo import ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper


def derived_rng(seed: int | None, salt: str) -> np.random.Generator:
    """A generator derived deterministically from ``seed`` and a wrapper's name.

    The stream is independent of the env's own ``np_random`` (which is seeded with ``seed``
    alone): ``SeedSequence(seed, spawn_key=(crc32(salt),))`` is a child of the env's sequence.
    ``seed=None`` gives a generator seeded from the operating system, as the env does.
    """
    if seed is None:
        return np.random.default_rng()
    key = zlib.crc32(salt.encode())
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(key,)))


def check_real(name: str, value: Any, valid: str) -> float:
    """``value`` as a float; a ValueError naming ``name``, ``valid`` and the value for bools,
    non-numbers and NaN or infinities."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not np.isfinite(value):
        raise ValueError(f"{name} must be a finite real number in {valid}, got {value!r}")
    return float(value)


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
        return "dict", layout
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


class ScanTransform(BaseParallelWrapper):
    """Base of the wrappers that change the scan of every observation (reset and step).

    Subclasses implement :meth:`transform_scans` on the stacked scans ``(n, B)`` of all robots
    in one observation dict (in the dict's order), in metres, and may override
    :meth:`on_reset`. Over an env with ``normalize_obs=True`` the scans are converted to metres
    for the transform and back. Spaces are the wrapped env's (the same objects every call).
    """

    def __init__(self, env: ParallelEnv):
        super().__init__(env)
        self._format, self._layout = observation_format(env, type(self).__name__)
        self.max_range = float(env.unwrapped.lidar.max_range)
        # metres per unit of the observed scan
        self._scan_unit = self.max_range if getattr(env.unwrapped, "normalize_obs", False) else 1.0

    def reset(self, seed: int | None = None, options: dict | None = None):
        obs, infos = self.env.reset(seed=seed, options=options)
        self.on_reset(seed)
        return self._apply(obs), infos

    def step(self, actions: dict[str, Any]):
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        return self._apply(obs), rewards, terms, truncs, infos

    def on_reset(self, seed: int | None) -> None:
        """Per-episode state (a generator) goes here; called after the wrapped env's reset."""

    def transform_scans(self, scans: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _apply(self, obs: dict[str, Any]) -> dict[str, Any]:
        names = list(obs)
        if not names:
            return obs
        if self._format == "dict":
            scans = np.stack([obs[a]["scan"] for a in names])
        else:
            scans = np.stack([obs[a][self._layout["scan"]] for a in names])
        if self._scan_unit == 1.0:
            new = self.transform_scans(scans).astype(np.float32, copy=False)
        else:
            metres = self.transform_scans(scans.astype(np.float64) * self._scan_unit)
            new = np.clip(metres / self._scan_unit, 0.0, 1.0).astype(np.float32)
        out = {}
        for k, a in enumerate(names):
            if self._format == "dict":
                out[a] = {**obs[a], "scan": new[k]}
            else:
                o = np.array(obs[a], dtype=np.float32, copy=True)
                o[self._layout["scan"]] = new[k]
                out[a] = o
        return out
