"""``circle``: robots evenly spaced on a circle, each with the antipodal goal."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uncertain_crowd.core.layout import Layout
from uncertain_crowd.scenarios.base import Scenario, ScenarioError, register_scenario
from uncertain_crowd.scenarios.checks import angles, lengths, time_limit


@register_scenario("circle")
@dataclass
class Circle(Scenario):
    """``n_robots`` on a circle of ``radius`` m (0 picks the smallest radius that keeps
    ``min_separation`` between neighbours, and at least 2 m), facing the centre, goals antipodal.

    ``position_jitter`` (m) and ``angle_jitter`` (rad) perturb the starts from the env's generator;
    both 0 gives the same layout for every seed.
    """

    n_robots: int = 20
    radius: float = 0.0
    min_separation: float = 0.6
    position_jitter: float = 0.0
    angle_jitter: float = 0.0
    max_cycles: int = 0

    def __post_init__(self) -> None:
        super().__post_init__()
        lengths(self, "radius", "min_separation", "position_jitter")
        angles(self, "angle_jitter")
        time_limit(self, zero_means_default=True)

    def build(self, rng: np.random.Generator, robot_radius: float) -> Layout:
        n = self.n_robots
        need = self.min_separation / (2 * np.sin(np.pi / n)) if n > 1 else 0.0
        radius = self.radius or max(2.0, need)
        if n > 1 and 2 * radius * np.sin(np.pi / n) < max(self.min_separation, 2 * robot_radius):
            raise ScenarioError(
                f"cannot place {n} robots on a circle of radius {radius} m without overlap "
                f"(neighbours {2 * radius * np.sin(np.pi / n):.3f} m apart, need "
                f"{max(self.min_separation, 2 * robot_radius)} m); use radius >= {need:.2f}"
            )
        phi = 2 * np.pi * np.arange(n) / n
        phi = phi + rng.normal(0.0, self.angle_jitter, n) if self.angle_jitter else phi
        pos = radius * np.column_stack([np.cos(phi), np.sin(phi)])
        if self.position_jitter:
            pos = pos + rng.normal(0.0, self.position_jitter, pos.shape)
        goals = -radius * np.column_stack([np.cos(phi), np.sin(phi)])
        headings = np.arctan2(-pos[:, 1], -pos[:, 0])
        extent = radius + 1.0
        max_cycles = self.max_cycles or int(np.ceil(2 * radius / 0.5 / 0.1)) + 100
        return Layout(
            starts=np.column_stack([pos, headings]),
            goals=goals,
            bounds=(-extent, -extent, extent, extent),
            max_cycles=max_cycles,
        )
