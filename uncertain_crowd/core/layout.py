"""What a scenario builds: the full description of one episode's world."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uncertain_crowd.core.dynamic import DynamicObstacle
from uncertain_crowd.core.geometry import Obstacle, Wall


@dataclass
class Layout:
    """Walls, static obstacles, robot starts and goals, dynamic obstacles, and the time limit.

    ``starts`` is (N, 3) ``[x, y, heading]``, ``goals`` is (N, 2); metres and radians in the world
    frame. ``bounds`` ``(xmin, ymin, xmax, ymax)`` is the region drawn by the renderer.
    ``max_cycles`` is the scenario's default time limit in control steps.
    """

    starts: np.ndarray
    goals: np.ndarray
    bounds: tuple[float, float, float, float]
    walls: list[Wall] = field(default_factory=list)
    obstacles: list[Obstacle] = field(default_factory=list)
    dynamic_obstacles: list[DynamicObstacle] = field(default_factory=list)
    max_cycles: int = 500

    def __post_init__(self) -> None:
        self.starts = np.asarray(self.starts, dtype=np.float64).reshape(-1, 3)
        self.goals = np.asarray(self.goals, dtype=np.float64).reshape(-1, 2)
        if len(self.starts) != len(self.goals):
            raise ValueError(
                f"a layout needs one goal per start, got {len(self.starts)} starts and "
                f"{len(self.goals)} goals"
            )

    @property
    def n_robots(self) -> int:
        return len(self.starts)
