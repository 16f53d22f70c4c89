"""Evaluation-only scenes from families that no training set holds (``multi_scenario`` draws none
of them): ``pillar_room``, ``office`` and ``cluttered_corridor``.

Each is solvable by a local planner (every straight line from start to goal passes the
structure's openings), and each draws its size and clutter per episode, so that a policy that only
fits the training scenes shows it. The study's generalisation set (``trainers/study/config.py``)
evaluates them with fixed test seeds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uncertain_crowd.core.geometry import (
    CircleObstacle,
    Obstacle,
    Wall,
    box_obstacle,
    rectangle_walls,
)
from uncertain_crowd.core.layout import Layout
from uncertain_crowd.scenarios.base import Scenario, ScenarioError, register_scenario, sample_points
from uncertain_crowd.scenarios.checks import counts, lengths, time_limit
from uncertain_crowd.validation import MAX_LENGTH_M, check_interval

MAX_PILLARS = 400  # a pillar room's grid beyond this is an option error, not a slow build


def _interval(scenario: Scenario, name: str, positive: bool = True) -> None:
    setattr(scenario, name, check_interval(name, getattr(scenario, name), 0.0, MAX_LENGTH_M,
                                           low_open=positive, unit="m", error=ScenarioError,
                                           context=scenario.name))


@register_scenario("pillar_room")
@dataclass
class PillarRoom(Scenario):
    """A walled room ``W x H`` m (each drawn from ``room_size``, default 6-10 m) with round
    pillars on a jittered grid (spacing drawn from ``pillar_spacing``, default 1.4-2.0 m; radius
    from ``pillar_radius``, 0.1-0.3 m; each moved by up to ``pillar_jitter`` m, 0.3). Robots
    alternate between the west and the east strip (``strip`` m wide, default 1.0) and cross the
    room to a goal in the other strip, ``min_separation`` m apart (default 0.6). ``max_cycles``
    default 600 (60 s)."""

    n_robots: int = 8
    room_size: tuple[float, float] = (6.0, 10.0)
    pillar_spacing: tuple[float, float] = (1.4, 2.0)
    pillar_radius: tuple[float, float] = (0.1, 0.3)
    pillar_jitter: float = 0.3
    strip: float = 1.0
    min_separation: float = 0.6
    max_cycles: int = 600

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("room_size", "pillar_spacing", "pillar_radius"):
            _interval(self, name)
        lengths(self, "pillar_jitter", "min_separation")
        lengths(self, "strip", positive=True)
        time_limit(self, zero_means_default=False)

    def extent(self, robot_radius: float) -> tuple[float, float, float, float]:
        half = self.room_size[1] / 2
        return (-half, -half, half, half)

    def build(self, rng: np.random.Generator, robot_radius: float) -> Layout:
        margin = robot_radius + 0.1
        if self.room_size[0] <= 2 * (2 * margin + self.strip) or \
                self.room_size[0] <= 2 * margin + self.min_separation:
            raise ScenarioError(f"{self.name}: a room_size from {self.room_size[0]} m leaves no "
                                f"room for two strips of {self.strip} m and robots of radius "
                                f"{robot_radius} m")
        w, h = (float(rng.uniform(*self.room_size)) for _ in range(2))
        spacing = float(rng.uniform(*self.pillar_spacing))
        # pillars keep 0.2 m more than a robot's margin from the strips
        x0, x1 = -w / 2 + 2 * margin + self.strip, w / 2 - 2 * margin - self.strip
        if x1 - x0 < spacing:
            raise ScenarioError(f"{self.name}: a {w:.2f} m room leaves no room for pillars "
                                f"between strips of {self.strip} m")
        grid = int(np.ceil((x1 - x0) / spacing)) * int(np.ceil(h / spacing))
        if grid > MAX_PILLARS:
            raise ScenarioError(f"{self.name}: pillar_spacing {spacing:.3f} m in a {w:.1f} x "
                                f"{h:.1f} m room gives {grid} pillars; at most {MAX_PILLARS}")
        pillars: list[Obstacle] = []
        for x in np.arange(x0 + spacing / 2, x1, spacing):
            for y in np.arange(-h / 2 + spacing / 2, h / 2 - spacing / 4, spacing):
                c = np.array([x, y]) + rng.uniform(-self.pillar_jitter, self.pillar_jitter, 2)
                pillars.append(CircleObstacle((float(c[0]), float(c[1])),
                                              float(rng.uniform(*self.pillar_radius))))
        side = np.where(np.arange(self.n_robots) % 2 == 0, -1, 1)
        strips = {-1: (np.array([-w / 2 + margin, -h / 2 + margin]),
                       np.array([-w / 2 + margin + self.strip, h / 2 - margin])),
                  1: (np.array([w / 2 - margin - self.strip, -h / 2 + margin]),
                      np.array([w / 2 - margin, h / 2 - margin]))}
        starts, goals = np.empty((self.n_robots, 2)), np.empty((self.n_robots, 2))
        for s in (-1, 1):
            mine = side == s
            starts[mine] = sample_points(rng, int(mine.sum()), *strips[s], self.min_separation)
            goals[mine] = sample_points(rng, int(mine.sum()), *strips[-s], self.min_separation,
                                        what="goals")
        headings = np.where(side < 0, 0.0, np.pi) + rng.uniform(-0.5, 0.5, self.n_robots)
        half = self.room_size[1] / 2
        return Layout(starts=np.column_stack([starts, headings]), goals=goals,
                      bounds=(-half, -half, half, half),
                      walls=rectangle_walls(-w / 2, -h / 2, w / 2, h / 2), obstacles=pillars,
                      max_cycles=self.max_cycles)


@register_scenario("office")
@dataclass
class Office(Scenario):
    """Offices on both sides of a corridor along the x axis: the corridor is ``corridor_width``
    m wide (drawn from the interval, default 1.6-2.4 m), each office ``room_depth`` m deep
    (default 3.0) and ``room_width`` m wide (default 3.0), ``n_rooms`` (default 3) per side, each
    with a door ``door_width`` m wide (drawn per door from the interval, default 0.8-1.2 m) in the
    corridor wall, the doors of facing offices aligned. Robot k starts in an office on one side
    and goes to the office across the corridor (alternating sides and offices); starts and goals
    lie within 0.4 m of the door's axis, so the straight line passes both doors. ``max_cycles``
    default 500."""

    n_robots: int = 6
    n_rooms: int = 3
    corridor_width: tuple[float, float] = (1.6, 2.4)
    room_depth: float = 3.0
    room_width: float = 3.0
    door_width: tuple[float, float] = (0.8, 1.2)
    max_cycles: int = 500

    def __post_init__(self) -> None:
        super().__post_init__()
        _interval(self, "corridor_width")
        _interval(self, "door_width")
        lengths(self, "room_depth", "room_width", positive=True)
        counts(self, "n_rooms", low=1, high=20)
        if self.door_width[1] >= self.room_width:
            raise ScenarioError(f"{self.name}: a door up to {self.door_width[1]} m wide does not "
                                f"fit a room {self.room_width} m wide")
        time_limit(self, zero_means_default=False)

    def extent(self, robot_radius: float) -> tuple[float, float, float, float]:
        half_x = self.n_rooms * self.room_width / 2
        half_y = self.corridor_width[1] / 2 + self.room_depth
        return (-half_x, -half_y, half_x, half_y)

    def build(self, rng: np.random.Generator, robot_radius: float) -> Layout:
        if self.room_depth < 1.0 + robot_radius or self.door_width[0] <= 2 * robot_radius \
                or self.room_width < 1.0 + 2 * robot_radius:
            raise ScenarioError(f"{self.name}: offices of room_depth {self.room_depth} m and "
                                f"room_width {self.room_width} m with doors from door_width "
                                f"{self.door_width[0]} m leave no room for a robot of radius "
                                f"{robot_radius} m")
        if self.corridor_width[0] <= 2 * robot_radius:
            raise ScenarioError(f"{self.name}: a corridor_width from {self.corridor_width[0]} m "
                                f"cannot pass a robot of radius {robot_radius} m")
        if self.n_robots > 4 * int(self.n_rooms):
            raise ScenarioError(f"{self.name}: {self.n_robots} robots do not fit {self.n_rooms} "
                                f"office pairs (at most 4 * n_rooms)")
        c = float(rng.uniform(*self.corridor_width)) / 2
        d, rw, n = self.room_depth, self.room_width, int(self.n_rooms)
        half_x = n * rw / 2
        walls = rectangle_walls(-half_x, -c - d, half_x, c + d)
        doors = []
        for k in range(n):
            left, right = -half_x + k * rw, -half_x + (k + 1) * rw
            width = float(rng.uniform(*self.door_width))
            centre = (left + right) / 2 + float(rng.uniform(-1, 1)) * (rw - width) / 4
            doors.append(centre)
            for y in (-c, c):  # the corridor walls, one door each per office
                walls += [Wall((left, y), (centre - width / 2, y)),
                          Wall((centre + width / 2, y), (right, y))]
            if k:  # walls between neighbouring offices
                walls += [Wall((left, c), (left, c + d)), Wall((left, -c - d), (left, -c))]
        starts, goals = np.empty((self.n_robots, 3)), np.empty((self.n_robots, 2))
        depth = rng.uniform(0.6, max(0.7, d - robot_radius - 0.3), self.n_robots)
        for i in range(self.n_robots):
            room, side = (i // 2) % n, 1 if i % 2 else -1
            x = doors[room] + float(rng.uniform(-0.4, 0.4))
            starts[i] = (x, side * (c + depth[i]), -side * np.pi / 2)
            goals[i] = (doors[room] + float(rng.uniform(-0.4, 0.4)),
                        -side * (c + float(rng.uniform(0.6, max(0.7, d - robot_radius - 0.3)))))
        if self.n_robots > 2 * n:
            # more robots than office sides: the extra ones share offices a robot length apart
            extra = np.arange(2 * n, self.n_robots)
            starts[extra, 1] = np.sign(starts[extra, 1]) * np.minimum(
                np.abs(starts[extra, 1]) + 0.6, c + d - robot_radius - 0.1)
            starts[extra, 0] += np.where(extra % 4 < 2, 0.5, -0.5)
        return Layout(starts=starts, goals=goals, bounds=self.extent(robot_radius), walls=walls,
                      max_cycles=self.max_cycles)


@register_scenario("cluttered_corridor")
@dataclass
class ClutteredCorridor(Scenario):
    """Two groups pass each other in a walled corridor ``length`` m long (default 14) and
    ``width`` m wide (drawn from the interval, default 2.4-3.2 m), cluttered with ``n_boxes``
    boxes (default 8; sides drawn from 0.2-0.6 m, any rotation) placed at random along it, away
    from the start and goal zones (the first and last ``zone`` m, default 2.5). Group A starts at
    the west end and goes east, group B the reverse; starts and goals are drawn in the zones,
    ``min_separation`` m apart (default 0.6). ``max_cycles`` default 600."""

    n_robots: int = 8
    length: float = 14.0
    width: tuple[float, float] = (2.4, 3.2)
    n_boxes: int = 8
    box_size: tuple[float, float] = (0.2, 0.6)
    zone: float = 2.5
    min_separation: float = 0.6
    max_cycles: int = 600

    def __post_init__(self) -> None:
        super().__post_init__()
        _interval(self, "width")
        _interval(self, "box_size")
        lengths(self, "length", "zone", positive=True)
        lengths(self, "min_separation")
        counts(self, "n_boxes", low=0, high=100)
        if 2 * self.zone >= self.length:
            raise ScenarioError(f"{self.name}: two zones of {self.zone} m leave nothing of a "
                                f"{self.length} m corridor")
        time_limit(self, zero_means_default=False)

    def extent(self, robot_radius: float) -> tuple[float, float, float, float]:
        return (-self.length / 2, -self.width[1] / 2, self.length / 2, self.width[1] / 2)

    def build(self, rng: np.random.Generator, robot_radius: float) -> Layout:
        margin = robot_radius + 0.1
        reach_max = self.box_size[1] / np.sqrt(2.0)
        if self.width[0] <= 2 * margin or self.zone <= 2 * margin or \
                self.length - 2 * self.zone <= 2 * reach_max:
            raise ScenarioError(f"{self.name}: a corridor of width from {self.width[0]} m, "
                                f"length {self.length} m and zones of {self.zone} m leaves no "
                                f"room for robots of radius {robot_radius} m and boxes up to "
                                f"box_size {self.box_size[1]} m")
        half_l, half_w = self.length / 2, float(rng.uniform(*self.width)) / 2
        reach = self.box_size[1] / np.sqrt(2.0)  # a box's farthest corner from its centre
        centres = sample_points(rng, int(self.n_boxes),
                                np.array([-half_l + self.zone + reach, -half_w]),
                                np.array([half_l - self.zone - reach, half_w]), 1.0,
                                what="boxes")
        boxes: list[Obstacle] = []
        for x, y in centres:
            sx, sy = rng.uniform(*self.box_size, 2)
            boxes.append(box_obstacle((float(x), float(y)), (float(sx) / 2, float(sy) / 2),
                                      float(rng.uniform(0, np.pi))))
        west = (np.array([-half_l + margin, -half_w + margin]),
                np.array([-half_l + self.zone - margin, half_w - margin]))
        east = (np.array([half_l - self.zone + margin, -half_w + margin]),
                np.array([half_l - margin, half_w - margin]))
        a = (self.n_robots + 1) // 2
        starts = np.concatenate([sample_points(rng, a, *west, self.min_separation),
                                 sample_points(rng, self.n_robots - a, *east,
                                               self.min_separation)])
        goals = np.concatenate([sample_points(rng, a, *east, self.min_separation, what="goals"),
                                sample_points(rng, self.n_robots - a, *west, self.min_separation,
                                              what="goals")])
        headings = np.where(np.arange(self.n_robots) < a, 0.0, np.pi)
        return Layout(starts=np.column_stack([starts, headings]), goals=goals,
                      bounds=self.extent(robot_radius),
                      walls=rectangle_walls(-half_l, -half_w, half_l, half_w), obstacles=boxes,
                      max_cycles=self.max_cycles)
