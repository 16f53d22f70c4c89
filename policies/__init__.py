"""Policies: the controllers that map observations (and env state) to actions for all robots.

The layer between the env and the programs: it imports ``uncertain_crowd``, never ``trainers``
(ARCHITECTURE.md at the repository's root).

``import policies`` loads only the interface and the heuristic controller. The classical
baselines (navground) and the learned networks (torch) come with the ``train`` extra and are
imported on first access (``policies.ORCA``, ``policies.UncertaintyAwareActor``) or by importing
their module.
"""

from policies.base import Policy, observation_fields
from policies.heuristic import GoalSeeker

#: the distribution this package belongs to (``trainers`` checks it: PyPI holds another
#: distribution whose top-level package is also called ``policies``)
DISTRIBUTION = "uncertain-crowd"

# Names imported on first access (``import policies`` loads neither navground nor torch).
_LAZY = {
    "ORCA": "policies.classical",
    "SocialForce": "policies.classical",
    "NavgroundPolicy": "policies.classical",
    "uncertainty_mapping": "policies.mapping",
    "UncertaintyAwareActor": "policies.actors",
    "GaussianActor": "policies.actors",
    "TwinQCritic": "policies.critics",
    "LongTrunk": "policies.trunk",
    "LearnedPolicy": "policies.learned",
    "UncertaintyPredictor": "policies.predictor",
    "UncertaintyObservation": "policies.uncertainty_observation",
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


__all__ = ["DISTRIBUTION", "GoalSeeker", "Policy", "observation_fields", *_LAZY]
