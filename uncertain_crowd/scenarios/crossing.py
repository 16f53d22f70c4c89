"""``crossing``: two groups crossing at right angles (training set)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uncertain_crowd.core.geometry import rectangle_walls
from uncertain_crowd.core.layout import Layout
from uncertain_crowd.scenarios.base import Scenario, ScenarioError, register_scenario
from uncertain_crowd.scenarios.checks import flags, lengths, time_limit
from uncertain_crowd.scenarios.formation import (
    check_jitter,
    default_time_limit,
    formation_depth,
    grid_formation,
    jitter,
    slots_across,
)


@register_scenario("crossing")
@dataclass
class Crossing(Scenario):
    """Two groups cross through a common square centred at the origin.

    Group A (the first ``ceil(N / 2)`` robots) starts west of the square and travels east;
    group B (the others) starts south and travels north. Each group stands on a grid of
    ``spacing`` m (default 0.6) in a lane whose robot centres span at most ``lane_width`` m
    (default 3.0) across the direction of travel, so ``floor(lane_width / spacing) + 1`` robots
    abreast; further robots take further rows, so the blocks grow with N. The front row is
    ``approach`` m (default 3.0) from the centre. Each goal is its start moved along the direction
    of travel by ``2 * approach + depth`` (depth: first to last row): the goal block is the start
    block's mirror image through the square, every robot of a group travels the same distance and
    the front row gets the farthest goals. Headings point along the direction of travel.

    ``position_jitter`` (default 0.05 m) moves every start and goal by a uniform offset in
    ``[-jitter, jitter]`` per axis from the env's generator. ``walls`` (default True) encloses the
    square world whose half-size is ``approach + depth + wall_margin`` (default 1.0 m).
    ``max_cycles`` 0 (default) gives the travel time at 0.5 m/s plus 10 s. No obstacles.
    """

    n_robots: int = 10
    lane_width: float = 3.0
    spacing: float = 0.6
    approach: float = 3.0
    position_jitter: float = 0.05
    walls: bool = True
    wall_margin: float = 1.0
    max_cycles: int = 0

    def __post_init__(self) -> None:
        super().__post_init__()
        lengths(self, "lane_width", "spacing", "approach", "wall_margin", positive=True)
        lengths(self, "position_jitter")
        flags(self, "walls")
        time_limit(self, zero_means_default=True)
        if self.approach < self.lane_width / 2 + self.spacing:
            raise ScenarioError(
                f"{self.name}: approach {self.approach} m puts the two groups' blocks into each "
                f"other; it must be >= lane_width / 2 + spacing = "
                f"{self.lane_width / 2 + self.spacing} m"
            )

    def build(self, rng: np.random.Generator, robot_radius: float) -> Layout:
        check_jitter(self.name, self.spacing, self.position_jitter, robot_radius)
        if self.wall_margin <= robot_radius + self.position_jitter:
            raise ScenarioError(
                f"{self.name}: wall_margin {self.wall_margin} m leaves no room between the last "
                f"row and the walls; it must be > robot radius + position_jitter = "
                f"{robot_radius + self.position_jitter} m"
            )
        n_a = (self.n_robots + 1) // 2
        n_b = self.n_robots - n_a
        across = slots_across(self.lane_width, self.spacing)
        starts, goals, headings, depths = [], [], [], []
        # direction of travel and the direction "across" for group A (east) and group B (north)
        for n, travel, side in ((n_a, (1.0, 0.0), (0.0, 1.0)), (n_b, (0.0, 1.0), (-1.0, 0.0))):
            along, off = grid_formation(n, across, self.spacing)
            depth = formation_depth(n, across, self.spacing)
            t, s = np.asarray(travel), np.asarray(side)
            start = -(self.approach + along)[:, None] * t + off[:, None] * s
            starts.append(start)
            goals.append(start + (2 * self.approach + depth) * t)
            headings.append(np.full(n, np.arctan2(t[1], t[0])))
            depths.append(depth)
        starts = np.concatenate(starts) + jitter(rng, self.n_robots, self.position_jitter)
        goals = np.concatenate(goals) + jitter(rng, self.n_robots, self.position_jitter)
        half = self.approach + max(depths) + self.wall_margin
        max_cycles = self.max_cycles or default_time_limit(2 * self.approach + max(depths))
        return Layout(
            starts=np.column_stack([starts, np.concatenate(headings)]),
            goals=goals,
            bounds=(-half, -half, half, half),
            walls=rectangle_walls(-half, -half, half, half) if self.walls else [],
            max_cycles=max_cycles,
        )
