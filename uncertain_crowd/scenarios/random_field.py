"""``random`` and ``sensor_malfunction``: random starts and goals in a square plane."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uncertain_crowd.core.dynamic import DynamicObstacle
from uncertain_crowd.core.geometry import (
    CircleObstacle,
    Obstacle,
    box_obstacle,
    rectangle_walls,
    regular_polygon,
)
from uncertain_crowd.core.layout import Layout
from uncertain_crowd.scenarios.base import Scenario, ScenarioError, register_scenario, sample_points
from uncertain_crowd.scenarios.checks import angles, counts, flags, lengths, speeds, time_limit
from uncertain_crowd.validation import MAX_LENGTH_M, MIN_SIZE_M, check_choices, check_interval

OBSTACLE_SHAPES = ("box", "circle", "polygon")
OBSTACLE_MARGIN = 0.5  # m: obstacle centres keep this much more from the edge than robots


@register_scenario("random")
@dataclass
class RandomField(Scenario):
    """N robots in a ``world_size`` x ``world_size`` m plane with random starts and goals.

    Starts keep ``min_separation`` from each other, goals too, and each goal is at least
    ``min_start_goal_distance`` from its start. ``n_obstacles`` static obstacles (shapes drawn from
    ``obstacle_shapes``, sizes in ``obstacle_size`` (min, max) half-extent metres) are placed first;
    starts and goals keep ``obstacle_clearance`` from them. ``walls`` encloses the plane.

    ``n_walkers`` (default 0) adds non-reactive random walkers (dynamic obstacles that
    do not give way): discs of ``walker_radius`` m (0.25) at ``walker_speed`` m/s (0.5) whose
    heading changes every step by a Gaussian of ``walker_jitter`` rad (0.3) and which bounce off
    the plane's edges (:mod:`uncertain_crowd.core.dynamic`, motion ``random_walk``); their LiDAR
    echoes carry ``walker_noise_std`` m of perception noise (0). They start at least
    ``min_separation`` + both radii from every robot's start and never react to anyone. They are
    drawn after the robots, so ``n_walkers=0`` gives the same episodes as before the option.
    """

    n_robots: int = 10
    world_size: float = 10.0
    min_separation: float = 0.6
    min_start_goal_distance: float = 3.0
    n_obstacles: int = 0
    obstacle_shapes: tuple[str, ...] = ("box",)
    obstacle_size: tuple[float, float] = (0.2, 0.6)
    obstacle_clearance: float = 0.4
    obstacle_noise_std: float = 0.0
    walls: bool = True
    max_cycles: int = 400
    n_walkers: int = 0
    walker_radius: float = 0.25
    walker_speed: float = 0.5
    walker_jitter: float = 0.3
    walker_noise_std: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        self.obstacle_shapes = check_choices("obstacle_shapes", self.obstacle_shapes,
                                             OBSTACLE_SHAPES, item="obstacle shape",
                                             error=ScenarioError, context=self.name)
        self.obstacle_size = check_interval("obstacle_size", self.obstacle_size, MIN_SIZE_M,
                                            MAX_LENGTH_M, unit="m (half-extents)",
                                            error=ScenarioError, context=self.name)
        lengths(self, "world_size", positive=True)
        lengths(self, "min_separation", "min_start_goal_distance", "obstacle_clearance",
                "obstacle_noise_std")
        counts(self, "n_obstacles", "n_walkers")
        lengths(self, "walker_radius", positive=True)
        lengths(self, "walker_noise_std")
        speeds(self, "walker_speed")
        angles(self, "walker_jitter")
        flags(self, "walls")
        time_limit(self, zero_means_default=False)
        if self.min_start_goal_distance > self.world_size * np.sqrt(2):
            raise ScenarioError(
                f"min_start_goal_distance {self.min_start_goal_distance} cannot fit in a "
                f"{self.world_size} m world"
            )

    def extent(self, robot_radius: float) -> tuple[float, float, float, float]:
        half = self.world_size / 2  # without a draw: placing robots may fail for some draws
        return (-half, -half, half, half)

    def build(self, rng: np.random.Generator, robot_radius: float) -> Layout:
        half = self.world_size / 2
        margin = robot_radius + 0.1
        low, high = np.array([-half + margin] * 2), np.array([half - margin] * 2)
        inset = OBSTACLE_MARGIN if self.n_obstacles else 0.0  # obstacle centres: farther in
        if low[0] + inset > high[0] - inset:
            raise ScenarioError(
                f"{self.name}: a {self.world_size} m world leaves no room for robots of radius "
                f"{robot_radius} m{' and obstacles' if self.n_obstacles else ''}; world_size "
                f"must be >= {2 * (margin + inset)} m"
            )
        obstacles: list[Obstacle] = []
        centres, reach = [], []
        if self.n_obstacles:
            oc = sample_points(
                rng, self.n_obstacles, low + OBSTACLE_MARGIN, high - OBSTACLE_MARGIN,
                2 * self.obstacle_size[1],
                what="obstacles",
            )
            for c in oc:
                size = float(rng.uniform(*self.obstacle_size))
                shape = self.obstacle_shapes[int(rng.integers(len(self.obstacle_shapes)))]
                c = (float(c[0]), float(c[1]))
                obs: Obstacle
                if shape == "box":
                    hy = float(rng.uniform(self.obstacle_size[0], size))
                    obs = box_obstacle(c, (size, hy), float(rng.uniform(0, np.pi)),
                                       self.obstacle_noise_std)
                elif shape == "circle":
                    obs = CircleObstacle(c, size, self.obstacle_noise_std)
                else:
                    obs = regular_polygon(c, size, int(rng.integers(3, 7)),
                                          float(rng.uniform(0, np.pi)), self.obstacle_noise_std)
                obstacles.append(obs)
                centres.append(c)
                reach.append(obs.bounding_radius())
        avoid = []
        if obstacles:
            clear = max(reach) + robot_radius + self.obstacle_clearance
            avoid = [(np.asarray(centres), clear)]
        starts = sample_points(rng, self.n_robots, low, high, self.min_separation, avoid)

        def far_from_start(i, p):
            return np.hypot(*(p - starts[i])) >= self.min_start_goal_distance

        goals = sample_points(rng, self.n_robots, low, high, self.min_separation, avoid,
                              accept=far_from_start, what="goals")
        headings = rng.uniform(-np.pi, np.pi, self.n_robots)
        walkers = self.walkers(rng, starts, avoid, robot_radius) if self.n_walkers else []
        return Layout(
            starts=np.column_stack([starts, headings]),
            goals=goals,
            bounds=(-half, -half, half, half),
            walls=rectangle_walls(-half, -half, half, half) if self.walls else [],
            obstacles=obstacles,
            dynamic_obstacles=walkers,
            max_cycles=self.max_cycles,
        )

    def walkers(self, rng: np.random.Generator, starts: np.ndarray,
                avoid: list[tuple[np.ndarray, float]], robot_radius: float
                ) -> list[DynamicObstacle]:
        """``n_walkers`` random walkers placed clear of the starts, the obstacles and each other."""
        half, r = self.world_size / 2, self.walker_radius
        margin = r + 0.1
        if half - margin <= -half + margin:
            raise ScenarioError(
                f"{self.name}: a {self.world_size} m world has no room for walkers of radius "
                f"{r} m; world_size must be > {2 * margin} m"
            )
        clear = [(starts, robot_radius + r + self.min_separation)]
        clear += [(c, d - robot_radius + r) for c, d in avoid]
        points = sample_points(rng, self.n_walkers, np.array([-half + margin] * 2),
                               np.array([half - margin] * 2), 2 * r + 0.1, clear,
                               what="walkers")
        return [DynamicObstacle(waypoints=((float(x), float(y)),), radius=r,
                                speed=self.walker_speed, motion="random_walk",
                                jitter=self.walker_jitter, bounds=(-half, -half, half, half),
                                noise_std=self.walker_noise_std)
                for x, y in points]


@register_scenario("sensor_malfunction")
@dataclass
class SensorMalfunctionScene(RandomField):
    """The paper's section V-D scene: 20 robots, random starts and goals in a 12 x 12 m plane.

    No walls and no obstacles: the plane is open, as in the paper. Evaluate it under
    :class:`~uncertain_crowd.wrappers.SensorMalfunction` to shrink the effective field of view.
    """

    n_robots: int = 20
    world_size: float = 12.0
    walls: bool = False
    max_cycles: int = 500
