"""``narrow_corridor``: the paper's section V static corridor barely wider than the robot."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uncertain_crowd.core.geometry import Wall
from uncertain_crowd.core.layout import Layout
from uncertain_crowd.scenarios.base import Scenario, ScenarioError, register_scenario
from uncertain_crowd.scenarios.checks import lengths, require_room_for_robots, time_limit


@register_scenario("narrow_corridor")
@dataclass
class NarrowCorridor(Scenario):
    """A room, a narrow corridor, a second room; the robot must pass the corridor to its goal.

    All geometry is walls (line segments), symmetric about the x axis. The corridor runs along
    +x from its entrance at x = 0 to its exit at x = ``length`` (default 2.0 m) and is ``width`` m
    wide between its two walls (default 0.4 m: for the default 0.12 m robot a clearance of
    0.4 - 0.24 = 0.16 m in all, 0.08 m a side; Box2D's 1 cm wall skin leaves 0.14 m before contact).
    A room ``room_width`` m wide (default 3.0) lies before the entrance and another beyond the exit,
    their only connection being the corridor.

    The robot starts ``start_distance`` m before the entrance (default 1.5), on the corridor's
    axis, facing it; its goal is on the axis ``goal_distance`` m beyond the exit (default 1.5).
    With ``n_robots`` > 1 (default 1) robots queue on the axis ``spacing`` m apart (default 0.8),
    the first nearest the entrance, and the goals line up beyond the exit, the first robot's
    farthest. Each room reaches ``room_margin`` m (default 1.0) past the last start or goal.
    ``max_cycles`` default 400 (40 s at dt 0.1 s). No randomness: every seed gives this scene.
    """

    n_robots: int = 1
    width: float = 0.4
    length: float = 2.0
    room_width: float = 3.0
    start_distance: float = 1.5
    goal_distance: float = 1.5
    spacing: float = 0.8
    room_margin: float = 1.0
    max_cycles: int = 400

    def __post_init__(self) -> None:
        super().__post_init__()
        lengths(self, "width", "length", "room_width", "start_distance", "goal_distance",
                "spacing", "room_margin", positive=True)
        time_limit(self, zero_means_default=False)
        if self.room_width <= self.width:
            raise ScenarioError(
                f"{self.name}: room_width {self.room_width} m must exceed the corridor width "
                f"{self.width} m"
            )

    def build(self, rng: np.random.Generator, robot_radius: float) -> Layout:
        r = robot_radius
        if self.width <= 2 * r:
            raise ScenarioError(
                f"{self.name}: a corridor {self.width} m wide cannot pass a robot of radius {r} m; "
                f"width must be > {2 * r} m"
            )
        require_room_for_robots(self.name, r, self.n_robots, self.spacing,
                                start_distance=self.start_distance,
                                goal_distance=self.goal_distance, room_margin=self.room_margin)
        if self.room_width / 2 <= r:
            raise ScenarioError(
                f"{self.name}: room_width {self.room_width} m cannot hold a robot of radius {r} m"
            )
        n, L, hw, hr = self.n_robots, self.length, self.width / 2, self.room_width / 2
        queue = (n - 1) * self.spacing
        x0 = -(self.start_distance + queue + self.room_margin)  # far end of the first room
        x1 = L + self.goal_distance + queue + self.room_margin  # far end of the second room
        walls = [
            # first room: far end, sides, and the front wall with the entrance
            Wall((x0, -hr), (x0, hr)), Wall((x0, -hr), (0.0, -hr)), Wall((x0, hr), (0.0, hr)),
            Wall((0.0, -hr), (0.0, -hw)), Wall((0.0, hw), (0.0, hr)),
            # the corridor
            Wall((0.0, -hw), (L, -hw)), Wall((0.0, hw), (L, hw)),
            # second room: the wall with the exit, sides, far end
            Wall((L, -hr), (L, -hw)), Wall((L, hw), (L, hr)),
            Wall((L, -hr), (x1, -hr)), Wall((L, hr), (x1, hr)), Wall((x1, -hr), (x1, hr)),
        ]
        k = np.arange(n)
        starts = np.column_stack([-(self.start_distance + k * self.spacing), np.zeros(n),
                                  np.zeros(n)])
        goals = np.column_stack([L + self.goal_distance + (n - 1 - k) * self.spacing, np.zeros(n)])
        return Layout(
            starts=starts,
            goals=goals,
            bounds=(x0, -hr, x1, hr),
            walls=walls,
            max_cycles=self.max_cycles,
        )
