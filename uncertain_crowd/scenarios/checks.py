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
