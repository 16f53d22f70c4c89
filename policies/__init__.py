"""Policies: the controllers that map observations (and env state) to actions for all robots.

Torch-free parts (the heuristic controller, the classical baselines) import without torch; the
learned networks (later) need the ``train`` extra.
"""

from policies.base import Policy
from policies.heuristic import GoalSeeker

__all__ = ["GoalSeeker", "Policy"]
