"""``encounter``: the paper's section V encounter scene, a non-reactive obstacle coming head-on."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uncertain_crowd.core.dynamic import DynamicObstacle
from uncertain_crowd.core.geometry import rectangle_walls
from uncertain_crowd.core.layout import Layout
from uncertain_crowd.scenarios.base import Scenario, ScenarioError, register_scenario
from uncertain_crowd.scenarios.checks import flags, lengths, speeds, time_limit


@register_scenario("encounter")
@dataclass
class Encounter(Scenario):
    """One robot, its goal straight ahead, and a dynamic obstacle coming head-on.

    The paper's section V "Encounter" (its figure of the robot, the goal and the oncoming obstacle).

    The robot starts at the origin facing +x; its goal is ``goal_distance`` m ahead (default 8.0).
    A non-reactive dynamic obstacle (motion ``"to_goal"``: straight to its goal, no avoidance) of
    radius ``obstacle_radius`` m (default 0.2) starts ``obstacle_start_distance`` m ahead (default
    6.0) on the same line and moves at ``obstacle_speed`` m/s (default 0.5) to a goal
    ``obstacle_overshoot`` m behind the robot's start (default 2.0), so it runs into a robot that
    stands still. ``lateral_jitter`` (default 0 m) shifts the obstacle's line sideways by a
    uniform offset in ``[-jitter, jitter]`` from the env's generator; with jitter 0 every seed gives
    the same scene, and an offset above robot radius + ``obstacle_radius`` makes the obstacle miss
    a still robot.

    ``n_robots`` > 1 (default 1) repeats the scene in parallel lanes ``lane_spacing`` m apart
    (default 4.0), each with its own obstacle; robots see neighbouring lanes within LiDAR range.
    The drawn region reaches ``margin`` m (default 2.0) beyond the scene, enclosed by walls if
    ``walls`` (default False: an open plane). ``max_cycles`` default 300 (30 s at dt 0.1 s).
    """

    n_robots: int = 1
    goal_distance: float = 8.0
    obstacle_start_distance: float = 6.0
    obstacle_overshoot: float = 2.0
    obstacle_speed: float = 0.5
    obstacle_radius: float = 0.2
    lateral_jitter: float = 0.0
    lane_spacing: float = 4.0
    margin: float = 2.0
    walls: bool = False
    max_cycles: int = 300

    def __post_init__(self) -> None:
        super().__post_init__()
        lengths(self, "goal_distance", "obstacle_start_distance", "obstacle_radius",
                "lane_spacing", "margin", positive=True)
        lengths(self, "obstacle_overshoot", "lateral_jitter")
        speeds(self, "obstacle_speed")
        flags(self, "walls")
        time_limit(self, zero_means_default=False)

    def build(self, rng: np.random.Generator, robot_radius: float) -> Layout:
        contact = robot_radius + self.obstacle_radius
        if self.obstacle_start_distance <= contact + self.lateral_jitter:
            raise ScenarioError(
                f"{self.name}: obstacle_start_distance {self.obstacle_start_distance} m puts the "
                f"obstacle on the robot; it must be > robot radius + obstacle_radius + "
                f"lateral_jitter = {contact + self.lateral_jitter} m"
            )
        n = self.n_robots
        if n > 1 and self.lane_spacing <= 2 * (contact + self.lateral_jitter):
            raise ScenarioError(
                f"{self.name}: lanes {self.lane_spacing} m apart let one lane's obstacle touch "
                f"the next lane's robot; lane_spacing must be > "
                f"{2 * (contact + self.lateral_jitter)} m for {n} robots"
            )
        lanes = (np.arange(n) - (n - 1) / 2) * self.lane_spacing
        if self.lateral_jitter:
            offsets = rng.uniform(-self.lateral_jitter, self.lateral_jitter, n)
        else:
            offsets = np.zeros(n)
        obstacles = [
            DynamicObstacle(
                waypoints=((self.obstacle_start_distance, float(y + off)),
                           (-self.obstacle_overshoot, float(y + off))),
                radius=self.obstacle_radius, speed=self.obstacle_speed, motion="to_goal",
            )
            for y, off in zip(lanes, offsets)
        ]
        xmin = -self.obstacle_overshoot - self.margin
        xmax = max(self.goal_distance, self.obstacle_start_distance) + self.margin
        ymin, ymax = float(lanes[0]) - self.margin, float(lanes[-1]) + self.margin
        return Layout(
            starts=np.column_stack([np.zeros(n), lanes, np.zeros(n)]),
            goals=np.column_stack([np.full(n, self.goal_distance), lanes]),
            bounds=(xmin, ymin, xmax, ymax),
            walls=rectangle_walls(xmin, ymin, xmax, ymax) if self.walls else [],
            dynamic_obstacles=obstacles,
            max_cycles=self.max_cycles,
        )
