"""Static geometry of a world: walls and obstacles, and their reduction to ray-casting primitives.

Every shape reduces to two kinds of primitive that the LiDAR kernel understands: line segments
(walls, the edges of boxes and convex polygons) and circles (circular obstacles, robots, dynamic
obstacles). Each obstacle carries a perception-noise level (``noise_std``, metres): a beam that hits
it gets Gaussian range noise of that standard deviation. Plain obstacles have none.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

Point = tuple[float, float]


class GeometryError(ValueError):
    """A shape that Box2D cannot simulate (it checks polygons in float32)."""


@dataclass(frozen=True)
class Wall:
    """A wall as a line segment from ``start`` to ``end`` (metres)."""

    start: Point
    end: Point

    def segments(self) -> np.ndarray:
        return np.array([[*self.start, *self.end]], dtype=np.float64)


@dataclass(frozen=True)
class CircleObstacle:
    """A static disc."""

    center: Point
    radius: float
    noise_std: float = 0.0

    def __post_init__(self) -> None:
        _check_positive("radius", self.radius)
        _check_noise(self.noise_std)

    def bounding_radius(self) -> float:
        return self.radius


@dataclass(frozen=True)
class PolygonObstacle:
    """A static convex polygon, vertices in counter-clockwise order (metres, world frame)."""

    vertices: tuple[Point, ...]
    noise_std: float = 0.0

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, dtype=np.float64)
        if v.ndim != 2 or v.shape[1] != 2 or not 3 <= len(v) <= 8:
            raise ValueError(
                f"a polygon needs 3 to 8 (x, y) vertices (Box2D's limit), got shape {v.shape}"
            )
        edges = np.roll(v, -1, axis=0) - v
        nxt = np.roll(edges, -1, axis=0)
        cross = edges[:, 0] * nxt[:, 1] - edges[:, 1] * nxt[:, 0]
        if not np.all(cross > 0):
            raise ValueError(
                f"polygon vertices must be convex and counter-clockwise, got {self.vertices}"
            )
        _check_noise(self.noise_std)

    @property
    def center(self) -> Point:
        c = np.asarray(self.vertices).mean(axis=0)
        return float(c[0]), float(c[1])

    def bounding_radius(self) -> float:
        v = np.asarray(self.vertices) - np.asarray(self.center)
        return float(np.sqrt((v**2).sum(axis=1)).max())

    def segments(self) -> np.ndarray:
        v = np.asarray(self.vertices, dtype=np.float64)
        return np.concatenate([v, np.roll(v, -1, axis=0)], axis=1)


def box_obstacle(
    center: Point, half_extents: Point, angle: float = 0.0, noise_std: float = 0.0
) -> PolygonObstacle:
    """A rectangle as a :class:`PolygonObstacle` (``angle`` in radians, counter-clockwise)."""
    hx, hy = half_extents
    _check_positive("half_extents", min(hx, hy))
    corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    c, s = np.cos(angle), np.sin(angle)
    rotated = corners @ np.array([[c, s], [-s, c]]) + np.asarray(center)
    return PolygonObstacle(tuple((float(x), float(y)) for x, y in rotated), noise_std)


def regular_polygon(
    center: Point, radius: float, n_sides: int, angle: float = 0.0, noise_std: float = 0.0
) -> PolygonObstacle:
    """A regular convex polygon inscribed in a circle of ``radius``."""
    a = angle + 2 * np.pi * np.arange(n_sides) / n_sides
    pts = np.stack([np.cos(a), np.sin(a)], axis=1) * radius + np.asarray(center)
    return PolygonObstacle(tuple((float(x), float(y)) for x, y in pts), noise_std)


Obstacle = CircleObstacle | PolygonObstacle


def rectangle_walls(xmin: float, ymin: float, xmax: float, ymax: float) -> list[Wall]:
    """Four walls enclosing the axis-aligned rectangle."""
    corners = [(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)]
    return [Wall(corners[i], corners[(i + 1) % 4]) for i in range(4)]


@dataclass
class StaticPrimitives:
    """Static geometry flattened for the LiDAR kernel.

    ``segments`` is (M, 4) ``[x1, y1, x2, y2]``; ``circles`` is (K, 3) ``[x, y, r]``. ``*_kind`` is
    the :class:`~uncertain_crowd.core.lidar.HitKind` of the owner and ``*_owner`` its index among
    walls or obstacles.
    """

    segments: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    segment_kind: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int8))
    segment_owner: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32))
    circles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    circle_kind: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int8))
    circle_owner: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32))


def static_primitives(walls: list[Wall], obstacles: list[Obstacle]) -> StaticPrimitives:
    """Reduce walls and obstacles to segments and circles."""
    from uncertain_crowd.core.lidar import HitKind

    segs, seg_kind, seg_owner = [np.zeros((0, 4))], [], []
    circles, circ_kind, circ_owner = [], [], []
    for i, wall in enumerate(walls):
        segs.append(wall.segments())
        seg_kind.append(HitKind.WALL)
        seg_owner.append(i)
    for i, obs in enumerate(obstacles):
        if isinstance(obs, CircleObstacle):
            circles.append([*obs.center, obs.radius])
            circ_kind.append(HitKind.OBSTACLE)
            circ_owner.append(i)
        else:
            s = obs.segments()
            segs.append(s)
            seg_kind += [HitKind.OBSTACLE] * len(s)
            seg_owner += [i] * len(s)
    return StaticPrimitives(
        segments=np.ascontiguousarray(np.concatenate(segs, axis=0), dtype=np.float64),
        segment_kind=np.asarray(seg_kind, dtype=np.int8),
        segment_owner=np.asarray(seg_owner, dtype=np.int32),
        circles=np.asarray(circles, dtype=np.float64).reshape(-1, 3),
        circle_kind=np.asarray(circ_kind, dtype=np.int8),
        circle_owner=np.asarray(circ_owner, dtype=np.int32),
    )


def _check_positive(name: str, value: float) -> None:
    if not np.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")


def _check_noise(noise_std: float) -> None:
    if not np.isfinite(noise_std) or noise_std < 0:
        raise ValueError(f"noise_std must be a finite number >= 0, got {noise_std!r}")
