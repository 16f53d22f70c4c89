"""A trained SAC actor behind the :class:`~policies.base.Policy` interface, and its policy file.

:class:`LearnedPolicy` keeps the per-robot perception state (the three-scan stack of the
baseline, or the frozen predictor's hidden state of the uncertainty-aware actor, see
:mod:`policies.observers`) and acts for all live robots at once, deterministically
(``squash(mean)``) by default. It reads the scan, goal and velocity of the observations it is
given with the layout of the env it is given (:func:`~policies.base.observation_fields`), under
the sensor wrappers and ``ScanHistory`` alike, flat or dict; the predictor it runs itself.

A policy file (``policy.pt``, written by ``uncertain-crowd train``) is self-contained: the actor's
kind, configuration and weights, and for the uncertainty-aware actor the predictor's checkpoint::

    policy = LearnedPolicy.load("runs/<run>/policy.pt", mode="over_conservative")
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from policies.actors import SquashedGaussianActor, UncertaintyAwareActor, make_actor
from policies.atomic_io import library_versions
from policies.base import Policy, observation_fields
from policies.checkpoint_io import load_checked, save_checkpoint
from policies.observers import observer_for

POLICY_FORMAT = "uncertain-crowd/sac-policy"
POLICY_VERSION = 1


def policy_checkpoint(actor: SquashedGaussianActor, predictor: Any = None,
                      info: dict[str, Any] | None = None) -> dict[str, Any]:
    """The dict that :func:`save_policy` writes."""
    if isinstance(actor, UncertaintyAwareActor) and predictor is None:
        raise ValueError("an uncertainty-aware actor needs its predictor in the policy file")
    return {
        "format": POLICY_FORMAT, "version": POLICY_VERSION, "kind": actor.kind,
        "config": actor.config(),
        "state_dict": {k: v.detach().cpu().clone() for k, v in actor.state_dict().items()},
        "predictor": None if predictor is None else predictor.checkpoint(),
        "versions": library_versions(),
        "info": dict(info or {}),
    }


def save_policy(path: str | Path, actor: SquashedGaussianActor, predictor: Any = None,
                info: dict[str, Any] | None = None) -> Path:
    """Write a self-contained policy file (atomically)."""
    return save_checkpoint(policy_checkpoint(actor, predictor, info), path)


def load_policy(path: str | Path, device: torch.device | str = "cpu"
                ) -> tuple[SquashedGaussianActor, Any]:
    """Read a policy file: (actor in eval mode, predictor or None), both on ``device``. Raises
    ValueError with the reason when the file is missing, corrupt or not a policy file."""
    path = Path(path)
    ckpt = load_checked(path, "policy file", POLICY_FORMAT, "a SAC policy file")
    actor = make_actor(ckpt["kind"], **ckpt["config"])
    actor.load_state_dict(ckpt["state_dict"])
    predictor = None
    if ckpt["predictor"] is not None:
        from policies.predictor import UncertaintyPredictor

        predictor = UncertaintyPredictor.from_checkpoint(ckpt["predictor"], f"{path} (predictor)")
        predictor = predictor.to(device)
    return actor.to(device).eval(), predictor


def policy_info(path: str | Path) -> dict[str, Any]:
    """The ``info`` a policy file was saved with (``episode``, ``updates``, ``last_eval``, ...;
    empty when none was given). Raises ValueError as :func:`load_policy` does."""
    ckpt = load_checked(Path(path), "policy file", POLICY_FORMAT, "a SAC policy file")
    return dict(ckpt.get("info") or {})


class LearnedPolicy(Policy):
    """A SAC actor acting for every live robot.

    Args:
        actor: :class:`~policies.actors.UncertaintyAwareActor` or
            :class:`~policies.actors.GaussianActor`.
        predictor: the frozen predictor (uncertainty-aware actor only).
        deterministic: act with ``squash(mean)`` (True) or sample (False, with ``generator``).
        mode: evaluation mode of the uncertainty-aware actor (``over_confident``, ``balanced``,
            ``over_conservative``); None keeps the actor's.
        generator: torch generator for sampled actions.
        ensemble: more predictors whose disagreement with ``predictor`` adds to its sigma
            (:mod:`policies.ensemble`, the epistemic option; uncertainty-aware actor only).
        epistemic_weight: the weight of that disagreement.
    """

    def __init__(self, actor: SquashedGaussianActor, predictor: Any = None,
                 deterministic: bool = True, mode: str | None = None,
                 generator: torch.Generator | None = None, ensemble: Sequence[Any] = (),
                 epistemic_weight: float = 1.0):
        if isinstance(actor, UncertaintyAwareActor):
            if predictor is None:
                raise ValueError("an uncertainty-aware actor needs its predictor")
            if mode is not None:
                actor.mode = mode
        elif mode is not None:
            raise ValueError(f"mode {mode!r} applies to the uncertainty-aware actor only")
        elif len(ensemble):
            raise ValueError("an ensemble of predictors applies to the uncertainty-aware actor "
                             "only")
        self.ensemble, self.epistemic_weight = list(ensemble), epistemic_weight
        self.actor, self.predictor = actor.eval(), predictor
        self.deterministic, self.generator = deterministic, generator
        self._observer: Any = None
        self._started = False

    @classmethod
    def load(cls, path: str | Path, **kwargs: Any) -> LearnedPolicy:
        """A policy from a policy file (see :func:`load_policy`)."""
        actor, predictor = load_policy(path)
        return cls(actor, predictor, **kwargs)

    def reset(self, env: Any, seed: int | None = None) -> None:
        self.reset_many([env], [seed])

    def reset_many(self, envs: Sequence[Any], seeds: Sequence[int | None] | None = None
                   ) -> None:
        """Start an episode in each of ``envs`` at once (after their ``reset``), for
        :meth:`act_many`: one perception state over the robots of all of them (env ``i``'s
        robots after those of envs ``0 .. i-1``). The envs must share the LiDAR, robot radius
        and control step (copies of one env with other seeds)."""
        if not len(envs):
            raise ValueError("reset_many needs at least one env")
        first = envs[0].unwrapped
        inputs: Any = self.actor.inputs
        self._index, n = [], 0
        for env in envs:
            base = env.unwrapped
            if (inputs.n_beams, inputs.max_range) != (base.lidar.n_beams, base.lidar.max_range):
                raise ValueError(
                    f"the policy was trained for {inputs.n_beams} beams of {inputs.max_range} m; "
                    f"the env has {base.lidar.n_beams} beams of {base.lidar.max_range} m")
            if (base.robot_radius, base.dt) != (first.robot_radius, first.dt):
                raise ValueError("reset_many needs envs with one robot radius and control step")
            self._index.append({a: n + i for i, a in enumerate(base.possible_agents)})
            n += len(base.possible_agents)
        self._observer = observer_for(self.actor, self.predictor, envs[0], n, self.ensemble,
                                      self.epistemic_weight)
        self._started = False

    def act(self, observations: dict[str, Any], env: Any) -> dict[str, np.ndarray]:
        return self.act_many([observations], [env])[0]

    def act_many(self, observations: Sequence[dict[str, Any]], envs: Sequence[Any]
                 ) -> list[dict[str, np.ndarray]]:
        """The actions of every live robot of each env of :meth:`reset_many` (a dict per env,
        empty for an env with none live), from one pass of the networks over all of them.

        The actions are those each env would get alone up to rounding: a matrix product's
        kernel, and so its last bits, depends on how many rows it has (measured: the actor's
        for 1-3 rows, the predictor's GRU for irregular counts), and the episodes of a
        closed-loop rollout part from there."""
        if self._observer is None:
            raise RuntimeError("LearnedPolicy.act() before reset(env)")
        if len(envs) != len(self._index) or len(observations) != len(envs):
            raise ValueError(f"act_many needs the {len(self._index)} env(s) of reset_many and "
                             f"their observations, got {len(envs)} env(s) and "
                             f"{len(observations)} observation dict(s)")
        lives = [list(env.agents) for env in envs]
        group = [i for i, live in enumerate(lives) if live]
        if not group:
            return [{} for _ in envs]
        fields = [observation_fields(observations[i], lives[i], envs[i]) for i in group]
        idx = np.array([self._index[i][a] for i in group for a in lives[i]], dtype=np.int64)
        raw = np.concatenate([np.concatenate([f["scan"], f["goal"], f["velocity"]], axis=1)
                              for f in fields])  # under any wrapper, flat or dict
        x = (self._observer.step if self._started else self._observer.reset)(idx, raw)
        self._started = True
        device = next(self.actor.parameters()).device
        a = self.actor.act(torch.from_numpy(x).to(device), self.deterministic,
                           self.generator).cpu().numpy()
        out: list[dict[str, np.ndarray]] = [{} for _ in envs]
        start = 0
        for i in group:
            out[i] = dict(zip(lives[i], a[start:start + len(lives[i])]))
            start += len(lives[i])
        return out


__all__ = ["LearnedPolicy", "load_policy", "policy_checkpoint", "policy_info", "save_policy"]
