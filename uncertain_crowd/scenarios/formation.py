"""Groups of robots on a grid, as the crossing and corridor scenarios place them."""

from __future__ import annotations

import math

import numpy as np

from uncertain_crowd.scenarios.base import ScenarioError

NOMINAL_SPEED = 0.5  # m/s, half the top speed: what a default time limit assumes
NOMINAL_DT = 0.1  # s, the env's default control step
TIME_LIMIT_SLACK = 100  # control steps added to the nominal travel time


def slots_across(span: float, spacing: float) -> int:
    """How many grid slots ``spacing`` apart fit with their centres inside ``span`` metres."""
    return int(math.floor(span / spacing + 1e-9)) + 1


def grid_formation(n: int, n_across: int, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """``n`` grid points, ``n_across`` per column; returns (along, across) offsets in metres.

    Column ``k`` (``along = k * spacing``, k = 0, 1, ...) fills up before the next one; ``across``
    is centred on 0 over ``min(n, n_across)`` slots.
    """
    m = np.arange(n)
    slots = max(1, min(n, n_across))
    along = (m // n_across) * spacing
    across = (m % n_across - (slots - 1) / 2) * spacing
    return along.astype(np.float64), across.astype(np.float64)


def formation_depth(n: int, n_across: int, spacing: float) -> float:
    """Distance along the direction of travel from the first to the last column (metres)."""
    return (math.ceil(n / n_across) - 1) * spacing if n else 0.0


def check_jitter(scenario: str, spacing: float, jitter: float, robot_radius: float) -> None:
    """Grid neighbours, each moved by up to ``jitter`` per axis, must still not touch."""
    closest = spacing - 2 * math.sqrt(2) * jitter
    if closest <= 2 * robot_radius:
        raise ScenarioError(
            f"{scenario}: spacing {spacing} m with position_jitter {jitter} m lets robots come "
            f"{closest:.3f} m apart, but robots of radius {robot_radius} m touch below "
            f"{2 * robot_radius} m; use a larger spacing or a smaller jitter"
        )


def jitter(rng: np.random.Generator, n: int, amount: float) -> np.ndarray:
    """(n, 2) offsets uniform in ``[-amount, amount]`` per axis (zeros without a draw if 0)."""
    if amount == 0:
        return np.zeros((n, 2))
    return rng.uniform(-amount, amount, (n, 2))


def default_time_limit(distance: float) -> int:
    """Control steps to cover ``distance`` m at the nominal speed, plus slack."""
    return int(math.ceil(distance / NOMINAL_SPEED / NOMINAL_DT)) + TIME_LIMIT_SLACK
