"""Every program's policy by name: one function, :func:`make_policy`, that builds a classical
controller or loads a trained policy file.

A name is ``orca`` or ``social_force`` (navground, privileged state, :mod:`policies.classical`),
``goal_seeker`` (:mod:`policies.heuristic`), or a policy file written by ``uncertain-crowd train``
(``policy.pt`` or ``best_policy.pt``, or the run folder that holds ``policy.pt``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from policies.base import Policy
from policies.factory import CLASSICAL_POLICIES, make_classical_policy


def policy_file(name: str | Path) -> Path | None:
    """The policy file ``name`` names (a ``.pt`` path, an existing file, or a run folder holding
    ``policy.pt``), or None when ``name`` is not a path."""
    path = Path(name)
    if path.is_dir() and (path / "policy.pt").is_file():
        return path / "policy.pt"
    if path.suffix == ".pt" or path.is_file():
        return path
    return None


def check_mode(mode: str | None) -> str | None:
    """``mode`` if it is None or one of the uncertainty-aware policy's evaluation modes."""
    if mode is None:
        return None
    from policies.inputs import MODES

    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; valid modes: {list(MODES)}")
    return mode


def make_policy(name: str | Path, mode: str | None = None, stochastic: bool = False,
                device: str = "cpu", ensemble: Sequence[str | Path] = (),
                epistemic_weight: float = 1.0) -> tuple[Policy, dict[str, Any]]:
    """The policy ``name`` names (a classical one, or a policy file) and what it is:
    ``{"kind": "orca" | ... | "uncertainty" | "baseline", "mode": ..., "file": ...}``. A learned
    policy acts with ``squash(mean)``, or with ``stochastic`` samples drawn with its
    ``generator`` (seed it before each episode); its networks run on ``device``
    (:func:`trainers.common.hardware.resolve_device`). ``ensemble`` names predictor checkpoints
    whose disagreement with an uncertainty-aware policy's predictor adds to its sigma, times
    ``epistemic_weight`` (:mod:`policies.ensemble`)."""
    check_mode(mode)
    name = str(name)
    if name in CLASSICAL_POLICIES:
        if len(ensemble):
            raise ValueError(f"an ensemble of predictors applies to an uncertainty-aware policy "
                             f"file; {name!r} is a classical policy")
        if mode is not None:
            raise ValueError(f"mode {mode!r} applies to an uncertainty-aware policy file; "
                             f"{name!r} is a classical policy")
        if stochastic:
            raise ValueError(f"stochastic actions apply to a policy file; {name!r} is a "
                             f"classical policy")
        return make_classical_policy(name), {"kind": name, "mode": None, "file": None}
    path = policy_file(name)
    if path is None:
        raise ValueError(f"unknown policy {name!r}; valid policies: {list(CLASSICAL_POLICIES)} or "
                         f"a policy file (policy.pt written by `uncertain-crowd train`, or its "
                         f"run folder)")
    import torch

    from policies.learned import LearnedPolicy, load_policy
    from trainers.common.hardware import resolve_device

    where = resolve_device(device)
    actor, predictor = load_policy(path, where)
    if mode is not None and actor.kind != "uncertainty":
        raise ValueError(f"mode {mode!r} applies to an uncertainty-aware policy; {path} holds a "
                         f"{actor.kind!r} policy")
    members = []
    if len(ensemble):
        if actor.kind != "uncertainty":
            raise ValueError(f"an ensemble of predictors applies to an uncertainty-aware "
                             f"policy; {path} holds a {actor.kind!r} policy")
        from policies.predictor import UncertaintyPredictor

        members = [UncertaintyPredictor.load(p, predictor.n_beams).to(where)
                   for p in ensemble]
    policy = LearnedPolicy(actor, predictor, deterministic=not stochastic, mode=mode,
                           generator=torch.Generator() if stochastic else None,
                           ensemble=members, epistemic_weight=epistemic_weight)
    return policy, {"kind": actor.kind, "mode": getattr(actor, "mode", None), "file": str(path)}


def _describe_space(space: Any) -> str:
    import gymnasium

    if isinstance(space, gymnasium.spaces.Box):
        return f"observations of shape {tuple(space.shape)}"
    if isinstance(space, gymnasium.spaces.Dict):
        return f"dict observations ({', '.join(space.spaces)})"
    return f"{type(space).__name__} observations"


def check_policy_fits(policy: Policy, env: Any, source: str) -> None:
    """A ValueError naming both layouts when ``policy`` is a learned one whose observation layout
    (flat ``[scan | goal | velocity]``) or LiDAR (beams, range) is not ``env``'s."""
    inputs = getattr(getattr(policy, "actor", None), "inputs", None)
    if inputs is None:
        return
    base = env.unwrapped
    lidar = base.lidar
    space = env.observation_space(base.possible_agents[0])
    want = (inputs.n_beams + 4,)
    import gymnasium

    if not isinstance(space, gymnasium.spaces.Box) or space.shape != want \
            or lidar.n_beams != inputs.n_beams or not np.isclose(lidar.max_range, inputs.max_range):
        raise ValueError(
            f"policy {source} was trained for flat observations [scan | goal | velocity] of shape "
            f"{want} from {inputs.n_beams} beams of {inputs.max_range} m; the env gives "
            f"{_describe_space(space)} from {lidar.n_beams} beams of {lidar.max_range} m")


__all__ = ["CLASSICAL_POLICIES", "check_mode", "check_policy_fits", "make_policy", "policy_file"]
