"""``ScanTransform``: the base of the sensor wrappers, which change the LiDAR scan of every
observation and nothing else; and the seeding they share.

They work on both observation formats of :class:`~uncertain_crowd.env.UncertainCrowdEnv`, flat
and dict. They must sit inside wrappers that change the observation's shape (SuperSuit's
``frame_stack_v1``, ``black_death_v3``, and :class:`~uncertain_crowd.wrappers.ScanHistory`):
each checks this at construction and says which order to use.
"""

from __future__ import annotations

import zlib
from typing import Any

import numpy as np
from pettingzoo import ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper

from uncertain_crowd.wrappers.observation_history import observation_format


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


class ScanTransform(BaseParallelWrapper):
    """Base of the wrappers that change the scan of every observation (reset and step).

    Subclasses implement :meth:`transform_scans` on the stacked scans ``(n, B)`` of all robots
    in one observation dict (in the dict's order, named by :attr:`scan_agents`), in metres,
    and may override :meth:`on_reset`. A subclass that draws noise seeds its generator there with
    :meth:`reseed` and takes it with :meth:`generator`. Over an env with ``normalize_obs=True``
    the scans are converted to metres for the transform and back. Spaces are the wrapped env's
    (the same objects every call).
    """


    def __init__(self, env: ParallelEnv):
        super().__init__(env)
        self._format, self._layout = observation_format(env, type(self).__name__)
        self.max_range = float(env.unwrapped.lidar.max_range)
        # metres per unit of the observed scan
        self._scan_unit = self.max_range if getattr(env.unwrapped, "normalize_obs", False) else 1.0
        #: the robots of the scans the current :meth:`transform_scans` call gets, in row order
        self.scan_agents: list[str] = []
        self._rng: np.random.Generator | None = None

    def reset(self, seed: int | None = None, options: dict | None = None):
        obs, infos = self.env.reset(seed=seed, options=options)
        self.on_reset(seed)
        return self._apply(obs), infos

    def step(self, actions: dict[str, Any]):
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        return self._apply(obs), rewards, terms, truncs, infos

    def on_reset(self, seed: int | None) -> None:
        """Per-episode state (a generator) goes here; called after the wrapped env's reset."""

    def reseed(self, seed: int | None, salt: str) -> None:
        """Derive the generator from ``reset``'s ``seed`` and ``salt`` (:func:`derived_rng`);
        ``reset()`` without a seed goes on with the current generator (the first time, it
        derives one from the seed the env drew, ``env.unwrapped.np_random_seed``)."""
        if seed is None and self._rng is None:  # the env drew its own seed: derive from that
            seed = getattr(self.unwrapped, "np_random_seed", None)
        if seed is not None:
            self._rng = derived_rng(seed, salt)

    def generator(self) -> np.random.Generator:
        """The generator :meth:`reseed` made; a RuntimeError before the first reset."""
        if self._rng is None:
            raise RuntimeError(f"{type(self).__name__}: call reset() before step()")
        return self._rng

    def transform_scans(self, scans: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _apply(self, obs: dict[str, Any]) -> dict[str, Any]:
        names = list(obs)
        if not names:
            return obs
        self.scan_agents = names
        if self._format == "dict":
            scans = np.stack([obs[a]["scan"] for a in names])
        else:
            scans = np.stack([obs[a][self._layout["scan"]] for a in names])
        if self._scan_unit == 1.0:
            new = self.transform_scans(scans).astype(np.float32, copy=False)
        else:
            metres = self.transform_scans(scans.astype(np.float64) * self._scan_unit)
            new = np.clip(metres / self._scan_unit, 0.0, 1.0).astype(np.float32)
        out: dict[str, Any] = {}
        for k, a in enumerate(names):
            if self._format == "dict":
                out[a] = {**obs[a], "scan": new[k]}
            else:
                o = np.array(obs[a], dtype=np.float32, copy=True)
                o[self._layout["scan"]] = new[k]
                out[a] = o
        return out


__all__ = ["ScanTransform", "derived_rng"]
