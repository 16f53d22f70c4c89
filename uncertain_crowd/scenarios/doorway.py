"""``doorway``: two rooms joined by one door; every robot's goal is in the other room."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uncertain_crowd.core.geometry import Wall, rectangle_walls
from uncertain_crowd.core.layout import Layout
from uncertain_crowd.scenarios.base import Scenario, ScenarioError, register_scenario, sample_points
from uncertain_crowd.scenarios.checks import lengths, time_limit
from uncertain_crowd.validation import MAX_LENGTH_M, check_interval


@register_scenario("doorway")
@dataclass
class Doorway(Scenario):
    """A passage where caution costs time: a ``world_size`` x ``world_size`` m room
    (default 8) enclosed by walls and split along x = 0 by a wall with one door.

    Each episode draws the door's width uniformly from ``door_width`` (default (0.5, 1.0) m: two
    to four diameters of the default 0.12 m robot) and its centre's y uniformly from
    ``[-door_offset, door_offset]`` (default 1.5 m). Robots alternate between the rooms (robot 0
    in the left one, x < 0); each start and each goal is drawn uniformly in its room at least
    ``wall_clearance`` m (default 0.5) from the dividing wall and within ``lane_half_width`` m
    (default 1.0) of the door's centre in y, starts ``min_separation`` m apart (default 0.6),
    goals too. Every goal is in the other room, so every robot passes the door, from both sides
    at once; the straight line to the goal passes within ``lane_half_width`` of the door, so a
    local planner can find it (no global path is needed). ``max_cycles`` default 500 (50 s at
    dt 0.1 s).
    """

    n_robots: int = 10
    world_size: float = 8.0
    door_width: tuple[float, float] = (0.5, 1.0)
    door_offset: float = 1.5
    wall_clearance: float = 0.5
    lane_half_width: float = 1.0
    min_separation: float = 0.6
    max_cycles: int = 500

    def __post_init__(self) -> None:
        super().__post_init__()
        lengths(self, "world_size", positive=True)
        lengths(self, "door_offset", "wall_clearance", "min_separation")
        lengths(self, "lane_half_width", positive=True)
        self.door_width = check_interval("door_width", self.door_width, 0.0, MAX_LENGTH_M,
                                         low_open=True, unit="m", error=ScenarioError,
                                         context=self.name)
        time_limit(self, zero_means_default=False)
        half = self.world_size / 2
        if self.door_offset + self.door_width[1] / 2 >= half:
            raise ScenarioError(
                f"{self.name}: a door up to {self.door_width[1]} m wide centred up to "
                f"{self.door_offset} m off the axis does not fit a {self.world_size} m wall; "
                f"door_offset + door_width[1] / 2 must be < world_size / 2 = {half} m"
            )

    def extent(self, robot_radius: float) -> tuple[float, float, float, float]:
        half = self.world_size / 2  # without a draw: placing robots may fail for some draws
        return (-half, -half, half, half)

    def build(self, rng: np.random.Generator, robot_radius: float) -> Layout:
        r, half = robot_radius, self.world_size / 2
        if self.door_width[0] <= 2 * r:
            raise ScenarioError(
                f"{self.name}: a door {self.door_width[0]} m wide cannot pass a robot of radius "
                f"{r} m; door_width must be > {2 * r} m"
            )
        margin = r + 0.1
        inner = max(self.wall_clearance, margin)
        if inner >= half - margin:
            raise ScenarioError(
                f"{self.name}: a {self.world_size} m room leaves no room for robots {inner} m "
                f"from the dividing wall; world_size must be > {2 * (inner + margin)} m"
            )
        width = float(rng.uniform(*self.door_width))
        centre = float(rng.uniform(-self.door_offset, self.door_offset))
        y0 = max(-half + margin, centre - self.lane_half_width)
        y1 = min(half - margin, centre + self.lane_half_width)
        rooms = {-1: (np.array([-half + margin, y0]), np.array([-inner, y1])),
                 1: (np.array([inner, y0]), np.array([half - margin, y1]))}
        side = np.where(np.arange(self.n_robots) % 2 == 0, -1, 1)
        starts, goals = np.empty((self.n_robots, 2)), np.empty((self.n_robots, 2))
        for s in (-1, 1):
            mine = side == s
            starts[mine] = sample_points(rng, int(mine.sum()), *rooms[s], self.min_separation)
            goals[mine] = sample_points(rng, int(mine.sum()), *rooms[-s], self.min_separation,
                                        what="goals")
        headings = rng.uniform(-np.pi, np.pi, self.n_robots)
        lo, hi = centre - width / 2, centre + width / 2
        walls = rectangle_walls(-half, -half, half, half) + [
            Wall((0.0, -half), (0.0, lo)), Wall((0.0, hi), (0.0, half))]
        return Layout(
            starts=np.column_stack([starts, headings]),
            goals=goals,
            bounds=(-half, -half, half, half),
            walls=walls,
            max_cycles=self.max_cycles,
        )
