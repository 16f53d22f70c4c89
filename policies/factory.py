"""Classical controllers by name, for command lines and configs."""

from __future__ import annotations

from policies.base import Policy

CLASSICAL_POLICIES = ("orca", "social_force", "goal_seeker")


def make_classical_policy(name: str) -> Policy:
    """``orca`` / ``social_force`` (navground, privileged state) or ``goal_seeker`` (own obs)."""
    if name == "goal_seeker":
        from policies.heuristic import GoalSeeker

        return GoalSeeker()
    if name in ("orca", "social_force"):
        from policies.classical import ORCA, SocialForce

        return ORCA() if name == "orca" else SocialForce()
    raise ValueError(f"unknown policy {name!r}; valid policies: {list(CLASSICAL_POLICIES)}")
