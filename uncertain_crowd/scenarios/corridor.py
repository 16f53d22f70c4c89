"""``corridor``: two groups passing each other in a corridor (training set)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uncertain_crowd.core.geometry import rectangle_walls
from uncertain_crowd.core.layout import Layout
from uncertain_crowd.scenarios.base import Scenario, ScenarioError, register_scenario
from uncertain_crowd.scenarios.checks import lengths, time_limit
from uncertain_crowd.scenarios.formation import (
    check_jitter,
    default_time_limit,
    formation_depth,
    grid_formation,
    jitter,
    slots_across,
)


@register_scenario("corridor")
@dataclass
class Corridor(Scenario):
    """Two groups pass each other in a closed corridor along the x axis, centred at the origin.

    The corridor is ``width`` m wide (default 2.0) and ``length`` m long, walled on all four sides.
    Group A (the first ``ceil(N / 2)`` robots) starts at the left (west) end and goes right; group B
    (the others) starts at the right end and goes left. Each group stands on a grid of ``spacing``
    m (default 0.8), as many abreast as fit with ``wall_clearance`` m (default 0.15) plus
    ``position_jitter`` between robot and wall, filling columns from the end wall inwards; the
    goals are the starts moved to the far end (the goal block of A is where B starts, and the
    reverse), so every robot of a group travels the same distance. ``length`` 0 (default) sizes
    the corridor for N: both blocks plus ``passing_length`` m (default 4.0) of free corridor
    between them; a given ``length`` too short for the blocks plus one spacing between them is a
    ``ScenarioError``.

    ``position_jitter`` (default 0.05 m) moves every start and goal by a uniform offset in
    ``[-jitter, jitter]`` per axis from the env's generator. ``max_cycles`` 0 (default) gives the
    travel time at 0.5 m/s plus 10 s. No obstacles.
    """

    n_robots: int = 10
    width: float = 2.0
    length: float = 0.0
    spacing: float = 0.8
    passing_length: float = 4.0
    wall_clearance: float = 0.15
    position_jitter: float = 0.05
    max_cycles: int = 0

    def __post_init__(self) -> None:
        super().__post_init__()
        lengths(self, "width", "spacing", "passing_length", positive=True)
        lengths(self, "length", "wall_clearance", "position_jitter")
        time_limit(self, zero_means_default=True)

    def build(self, rng: np.random.Generator, robot_radius: float) -> Layout:
        check_jitter(self.name, self.spacing, self.position_jitter, robot_radius)
        edge = robot_radius + self.wall_clearance + self.position_jitter  # wall to nearest centre
        if self.width < 2 * edge:
            raise ScenarioError(
                f"{self.name}: a corridor {self.width} m wide cannot hold a robot of radius "
                f"{robot_radius} m with wall_clearance {self.wall_clearance} m and "
                f"position_jitter {self.position_jitter} m; width must be >= {2 * edge} m"
            )
        across = slots_across(self.width - 2 * edge, self.spacing)
        n_a = (self.n_robots + 1) // 2
        n_b = self.n_robots - n_a
        depth_a = formation_depth(n_a, across, self.spacing)
        depth_b = formation_depth(n_b, across, self.spacing)
        blocks = 2 * edge + depth_a + depth_b
        if self.length == 0:
            length = blocks + self.passing_length
        elif self.length < blocks + self.spacing:
            raise ScenarioError(
                f"{self.name}: a corridor {self.length} m long cannot hold {self.n_robots} robots "
                f"({across} abreast in a {self.width} m corridor, spacing {self.spacing} m); "
                f"length must be >= {blocks + self.spacing:.3f} m, or 0 to size it for N"
            )
        else:
            length = float(self.length)
        half_l, half_w = length / 2, self.width / 2
        starts, goals, headings = [], [], []
        for n, sign, depth in ((n_a, 1.0, depth_a), (n_b, -1.0, depth_b)):
            along, off = grid_formation(n, across, self.spacing)
            x = sign * (-half_l + edge + along)
            start = np.column_stack([x, off])
            starts.append(start)
            goals.append(start + [sign * (length - 2 * edge - depth), 0.0])
            headings.append(np.full(n, 0.0 if sign > 0 else np.pi))
        starts = np.concatenate(starts) + jitter(rng, self.n_robots, self.position_jitter)
        goals = np.concatenate(goals) + jitter(rng, self.n_robots, self.position_jitter)
        longest = length - 2 * edge - min(depth_a, depth_b)  # the larger group's travel
        max_cycles = self.max_cycles or default_time_limit(longest)
        return Layout(
            starts=np.column_stack([starts, np.concatenate(headings)]),
            goals=goals,
            bounds=(-half_l, -half_w, half_l, half_w),
            walls=rectangle_walls(-half_l, -half_w, half_l, half_w),
            max_cycles=max_cycles,
        )
