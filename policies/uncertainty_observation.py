"""``UncertaintyObservation``: adds the predictor's next-scan prediction and uncertainty to every
robot's observation, so any MARL code can train on uncertainty-augmented observations.

Over the env's flat observation ``[scan | goal | velocity]`` the result is::

    [scan (m) | goal | velocity | predicted_scan (m) | uncertainty (sigma, normalised)]

(the layout :func:`policies.layouts.uncertainty_layout` names); the slices are in
:attr:`UncertaintyObservation.obs_layout`. Over any other flat observation with ``scan`` and
``velocity`` slices in its ``obs_layout`` (e.g. under ``ScanHistory``) the two parts are appended
at the end; dict observations get the keys ``predicted_scan`` and ``uncertainty``.

The predictor reads the scan and velocity of the observation it wraps (so under
``SensorMalfunction`` it sees the malfunctioning scan, as the robot does). Every step, one batched
call serves every robot in the observation dict (:class:`~policies.predictor.PredictorRunner`:
per robot its GRU hidden state, or with ``mode="window"`` its last T steps; all reset at
``reset``). The prediction in the observation of step t is that of the scan at t + 1
from the steps up to t.

Spaces: ``predicted_scan`` in ``[0, max_range]``; ``uncertainty`` in ``[exp(lo/2), exp(hi/2)]``
with ``(lo, hi)`` the predictor's ``log_var_bounds``. Values are clipped into the bounds after the
float32 cast.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from pettingzoo import ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper

from policies.predictor import PredictorRunner, UncertaintyPredictor
from uncertain_crowd.wrappers import stack_scans_and_velocities


class UncertaintyObservation(BaseParallelWrapper):
    """Augment each robot's observation with the predicted next scan and its per-beam sigma.

    Args:
        env: an :class:`~uncertain_crowd.env.UncertainCrowdEnv`, possibly inside the sensor
            wrappers; flat or dict observations. Apply SuperSuit's wrappers outside it.
        predictor: a trained :class:`~policies.predictor.UncertaintyPredictor` or the path of its
            checkpoint. Its beam count and range must be the env's.
        mode: ``"recurrent"`` (hidden state carried over the episode; default, as the SAC
            trainer runs it) or ``"window"`` (the last ``window_length`` steps re-read every
            step: exactly the training input), see :class:`~policies.predictor.PredictorRunner`.
    """

    def __init__(self, env: ParallelEnv, predictor: UncertaintyPredictor | str | Path,
                 mode: str = "recurrent"):
        super().__init__(env)
        base = env.unwrapped
        n_beams = int(base.lidar.n_beams)
        if isinstance(predictor, (str, Path)):
            predictor = UncertaintyPredictor.load(predictor, n_beams=n_beams)
        if not isinstance(predictor, UncertaintyPredictor):
            raise TypeError(f"predictor must be an UncertaintyPredictor or a checkpoint path, got "
                            f"{type(predictor).__name__}")
        if predictor.n_beams != n_beams:
            raise ValueError(f"predictor was trained for {predictor.n_beams} beams, the env has "
                             f"{n_beams}")
        if not np.isclose(predictor.max_range, base.lidar.max_range):
            raise ValueError(f"predictor was trained for max_range {predictor.max_range} m, the "
                             f"env has {base.lidar.max_range} m")
        self.predictor = predictor
        self.runner = PredictorRunner(predictor, len(env.possible_agents), mode)
        self._index = {a: i for i, a in enumerate(env.possible_agents)}
        inner = env.observation_space(env.possible_agents[0])
        self.max_range = float(base.lidar.max_range)
        self.sigma_bounds = predictor.sigma_bounds
        b = n_beams
        pred_space = gymnasium.spaces.Box(0.0, self.max_range, (b,), np.float32)
        sigma_space = gymnasium.spaces.Box(self.sigma_bounds[0], self.sigma_bounds[1], (b,),
                                           np.float32)
        layout = getattr(env, "obs_layout", None)
        self._space: gymnasium.Space
        if isinstance(inner, gymnasium.spaces.Dict):
            missing = {"scan", "velocity"} - set(inner.spaces)
            if missing:
                raise ValueError(f"UncertaintyObservation needs 'scan' and 'velocity' in the "
                                 f"observation, missing {sorted(missing)}")
            self._format = "dict"
            self._inner_layout = layout
            self._space = gymnasium.spaces.Dict(
                {**inner.spaces, "predicted_scan": pred_space, "uncertainty": sigma_space})
            size = 0
        else:
            if (not isinstance(inner, gymnasium.spaces.Box) or layout is None
                    or "scan" not in layout or "velocity" not in layout
                    or inner.shape != (max(s.stop for s in layout.values()),)):
                raise ValueError(
                    f"UncertaintyObservation needs a flat observation with 'scan' and 'velocity' "
                    f"slices in obs_layout, got space {inner}; apply it inside (before) wrappers "
                    f"that change the observation, such as SuperSuit's frame_stack_v1")
            self._format = "flat"
            self._inner_layout = layout
            size = inner.shape[0]
            self._space = gymnasium.spaces.Box(
                np.concatenate([inner.low, pred_space.low, sigma_space.low]),
                np.concatenate([inner.high, pred_space.high, sigma_space.high]),
                dtype=np.float32)
        #: Slices of the flat observation (given for dict observations too, as the env does).
        self.obs_layout = {**(layout or {}), "predicted_scan": slice(size, size + b),
                           "uncertainty": slice(size + b, size + 2 * b)}
        self.observation_spaces = dict.fromkeys(env.possible_agents, self._space)

    def observation_space(self, agent: str) -> gymnasium.Space:
        self.env.observation_space(agent)  # the wrapped env's check of the name
        return self._space

    def reset(self, seed: int | None = None, options: dict | None = None):
        obs, infos = self.env.reset(seed=seed, options=options)
        self.runner.reset()
        return self._augment(obs), infos

    def step(self, actions: dict[str, Any]):
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        return self._augment(obs), rewards, terms, truncs, infos

    def _augment(self, obs: dict[str, Any]) -> dict[str, Any]:
        names = list(obs)
        if not names:
            return obs
        idx = np.array([self._index[a] for a in names])
        scans, vels, flat = stack_scans_and_velocities(obs, names, self._format,
                                                       self._inner_layout)
        pred, sigma = self.runner(idx, scans, vels)
        pred = np.clip(pred, 0.0, self.max_range).astype(np.float32)
        sigma = np.clip(sigma.astype(np.float32), *self.sigma_bounds)
        if self._format == "dict":
            return {a: {**obs[a], "predicted_scan": pred[k], "uncertainty": sigma[k]}
                    for k, a in enumerate(names)}
        out = np.concatenate([flat, pred, sigma], axis=1)
        return dict(zip(names, out))
