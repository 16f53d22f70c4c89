"""Option checks shared by the scenarios, on top of :mod:`uncertain_crowd.validation`.

Each check reads the named fields of a scenario, replaces them by their canonical value
(``float`` metres, ``int`` counts, ``bool`` flags) and raises :class:`ScenarioError` naming the
scenario, the option, its valid range and the value given.
"""

from __future__ import annotations

import math
from typing import Any

from uncertain_crowd.scenarios.base import ScenarioError
from uncertain_crowd.validation import (
    MAX_COUNT,
    MAX_LENGTH_M,
    MAX_SPEED_MPS,
    MAX_STEPS,
    MIN_SIZE_M,
    check_bool,
    check_int,
    check_real,
)


def lengths(scenario: Any, *names: str, positive: bool = False) -> None:
    """Each option is a length in metres: finite, in ``[0, MAX_LENGTH_M]`` (``(0, ...]`` when
    ``positive``)."""
    for name in names:
        setattr(scenario, name, check_real(
            name, getattr(scenario, name), 0.0, MAX_LENGTH_M, low_open=positive, unit="m",
            error=ScenarioError, context=scenario.name))


def sizes(scenario: Any, *names: str) -> None:
    """Each option is a polygon obstacle's size in ``[MIN_SIZE_M, MAX_LENGTH_M]`` metres."""
    for name in names:
        setattr(scenario, name, check_real(
            name, getattr(scenario, name), MIN_SIZE_M, MAX_LENGTH_M, unit="m",
            error=ScenarioError, context=scenario.name))


def speeds(scenario: Any, *names: str) -> None:
    """Each option is a speed in ``[0, MAX_SPEED_MPS]`` m/s."""
    for name in names:
        setattr(scenario, name, check_real(
            name, getattr(scenario, name), 0.0, MAX_SPEED_MPS, unit="m/s", error=ScenarioError,
            context=scenario.name))


def angles(scenario: Any, *names: str) -> None:
    """Each option is an angle (a spread) in ``[0, pi]`` rad."""
    for name in names:
        setattr(scenario, name, check_real(
            name, getattr(scenario, name), 0.0, math.pi, unit="rad", error=ScenarioError,
            context=scenario.name))


def counts(scenario: Any, *names: str, low: int = 0, high: int = MAX_COUNT) -> None:
    """Each option is an integer in ``[low, high]``."""
    for name in names:
        setattr(scenario, name, check_int(name, getattr(scenario, name), low, high,
                                          error=ScenarioError, context=scenario.name))


def time_limit(scenario: Any, zero_means_default: bool) -> None:
    """``max_cycles``: control steps in ``[1, MAX_STEPS]``, or 0 (the scenario's own limit)
    when ``zero_means_default``."""
    hint = " (0: sized for the scene)" if zero_means_default else ""
    scenario.max_cycles = check_int("max_cycles", scenario.max_cycles,
                                    0 if zero_means_default else 1, MAX_STEPS,
                                    error=ScenarioError, context=scenario.name, hint=hint)


def flags(scenario: Any, *names: str) -> None:
    """Each option is True or False."""
    for name in names:
        setattr(scenario, name, check_bool(name, getattr(scenario, name), error=ScenarioError,
                                           context=scenario.name))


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
