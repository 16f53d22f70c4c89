"""Policies: the controllers that map observations (and env state) to actions for all robots.

Torch-free parts (the heuristic controller, the classical baselines) import without torch; the
learned networks (actors, critics, the predictor) need the ``train`` extra and load torch on first
access (``policies.UncertaintyAwareActor``) or by importing their module.
"""

from policies.base import Policy
from policies.classical import ORCA, NavgroundPolicy, SocialForce
from policies.heuristic import GoalSeeker

# Torch-dependent names, imported on first access (``import policies`` loads no torch).
_LAZY = {
    "uncertainty_mapping": "policies.mapping",
    "UncertaintyAwareActor": "policies.actors",
    "GaussianActor": "policies.actors",
    "TwinQCritic": "policies.critics",
    "LongTrunk": "policies.trunk",
    "LearnedPolicy": "policies.learned",
    "UncertaintyPredictor": "policies.predictor",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'policies' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = ["ORCA", "GoalSeeker", "NavgroundPolicy", "Policy", "SocialForce", *_LAZY]
