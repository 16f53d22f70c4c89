"""Option checks shared by the scenarios; a failure names the scenario, the option and its value."""

from __future__ import annotations

import math
from typing import Any

from uncertain_crowd.scenarios.base import ScenarioError


def _number(scenario: str, name: str, value: Any) -> float:
    if isinstance(value, bool):
        raise ScenarioError(f"{scenario}: {name} must be a number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ScenarioError(f"{scenario}: {name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ScenarioError(f"{scenario}: {name} must be finite, got {value!r}")
    return x


def require_positive(scenario: str, **values: Any) -> None:
    """Every ``name=value`` must be a finite number > 0."""
    for name, value in values.items():
        if _number(scenario, name, value) <= 0:
            raise ScenarioError(f"{scenario}: {name} must be > 0, got {value!r}")


def require_nonnegative(scenario: str, **values: Any) -> None:
    """Every ``name=value`` must be a finite number >= 0."""
    for name, value in values.items():
        if _number(scenario, name, value) < 0:
            raise ScenarioError(f"{scenario}: {name} must be >= 0, got {value!r}")


def require_count(scenario: str, **values: Any) -> None:
    """Every ``name=value`` must be an integer >= 0."""
    for name, value in values.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or int(value) != value \
                or value < 0:
            raise ScenarioError(f"{scenario}: {name} must be an integer >= 0, got {value!r}")


def require_room_for_robots(scenario: str, robot_radius: float, n_robots: int, spacing: float,
                            **clearances: float) -> None:
    """Each ``name=clearance`` must exceed the robot radius, and a queue of ``n_robots`` robots
    ``spacing`` m apart must not overlap."""
    r = robot_radius
    for name, value in clearances.items():
        if value <= r:
            raise ScenarioError(f"{scenario}: {name} {value} m must exceed the robot radius {r} m")
    if n_robots > 1 and spacing <= 2 * r:
        raise ScenarioError(
            f"{scenario}: queued robots {spacing} m apart overlap (radius {r} m); "
            f"spacing must be > {2 * r} m"
        )
