"""The LiDAR kernel against Box2D's ``RayCast`` (``reference_scan``) and against hand geometry."""

from __future__ import annotations

import numpy as np
import pytest

from uncertain_crowd.core.dynamic import DynamicObstacle
from uncertain_crowd.core.geometry import CircleObstacle, Wall, box_obstacle, rectangle_walls
from uncertain_crowd.core.layout import Layout
from uncertain_crowd.core.lidar import HitKind, LidarConfig, reference_scan
from uncertain_crowd.core.world import World
from uncertain_crowd.scenarios import make_scenario

RADIUS = 0.12
MAX_RANGE = 4.0
# Beams whose line passes within this distance of a circle's rim are "grazing" (see _grazing).
GRAZE_TOL = 1e-3
# (n_beams, fov_deg) cycled over the random scenes.
LIDAR_CONFIGS = [(180, 180.0), (360, 360.0), (90, 270.0), (45, 120.0), (61, 360.0), (1, 180.0)]
N_SCENES = 24


def _world(layout: Layout, lidar: LidarConfig, ended_robots: str = "remove",
           seed: int = 0) -> World:
    return World(layout, RADIUS, lidar, 0.1, ended_robots, np.random.default_rng(seed))


def _single(start: tuple[float, float, float], **layout_kwargs) -> Layout:
    return Layout(starts=[start], goals=[start[:2]], bounds=(-10, -10, 10, 10), **layout_kwargs)


def _scan(world: World, robots) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return world.scan(np.asarray(robots, dtype=np.int64))


def _reference(world: World, robots) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Box2D ranges, hit kinds and owners for ``robots`` (each ignoring its own body)."""
    robots = np.asarray(robots, dtype=np.int64)
    ranges, hits = reference_scan(
        world.b2, world.robots.positions[robots], world.robots.headings[robots], world.lidar.angles,
        world.lidar.max_range, ignore=[world.robot_bodies[i] for i in robots],
    )
    kind = np.array([[HitKind.NONE if h is None else h[0] for h in row] for row in hits])
    owner = np.array([[-1 if h is None else h[1] for h in row] for row in hits])
    return ranges, kind.reshape(ranges.shape), owner.reshape(ranges.shape)


def _grazing(world: World, robots) -> np.ndarray:
    """(n, B) bool: beams that graze a circle in front of the robot.

    A beam grazes a circle when the distance from the circle's centre to the beam's line is
    within GRAZE_TOL of the radius. There the hit distance depends on the square root of a
    near-zero number, which Box2D computes in float32, so Box2D and the float64 kernel may
    disagree by more than 1e-4 m, or even on hit versus miss. Only these beams are excluded from
    the comparison with the reference.
    """
    robots = np.asarray(robots, dtype=np.int64)
    mask = np.zeros((len(robots), world.lidar.n_beams), dtype=bool)
    for k, i in enumerate(robots):
        a = world.robots.headings[i] + world.lidar.angles
        d = np.stack([np.cos(a), np.sin(a)], axis=1)  # (B, 2)
        for cx, cy, r in world.circles():
            rel = np.array([cx, cy]) - world.robots.positions[i]
            if np.hypot(*rel) <= r:  # contains the origin (the robot's own disc): never hit
                continue
            along = d @ rel
            perp = np.abs(d[:, 0] * rel[1] - d[:, 1] * rel[0])
            mask[k] |= (np.abs(perp - r) < GRAZE_TOL) & (along > 0) & (along < MAX_RANGE + r)
    return mask


def _random_scene(seed: int) -> tuple[World, np.ndarray]:
    """A random scene: the ``random`` scenario with boxes, circles and polygons, plus interior
    walls and dynamic obstacles of every motion, advanced a few steps with random commands, and
    in some scenes one robot ended (removed or parked). Returns the world and the robots to scan.
    """
    rng = np.random.default_rng(1000 + seed)
    scenario = make_scenario(
        "random", n_robots=6, world_size=7.0, n_obstacles=8, min_start_goal_distance=2.0,
        obstacle_shapes=("box", "circle", "polygon"), obstacle_size=(0.15, 0.5),
    )
    layout = scenario.build(rng, RADIUS)
    starts = layout.starts[:, :2]

    def clear_of_robots(p: np.ndarray, clearance: float) -> bool:
        return bool(np.min(np.hypot(*(starts - p).T)) > clearance)

    walls = list(layout.walls)
    while len(walls) < len(layout.walls) + 3:
        a = rng.uniform(-3.2, 3.2, 2)
        b = a + rng.uniform(-2.0, 2.0, 2)
        t = np.linspace(0, 1, 50)[:, None]
        pts = a + t * (b - a)
        if all(clear_of_robots(p, RADIUS + 0.1) for p in pts):
            walls.append(Wall((float(a[0]), float(a[1])), (float(b[0]), float(b[1]))))
    dynamic = []
    for motion in ("to_goal", "back_and_forth", "random_walk"):
        r = float(rng.uniform(0.1, 0.3))
        p = rng.uniform(-3.0, 3.0, 2)
        if not clear_of_robots(p, r + RADIUS + 0.3):
            continue
        q = rng.uniform(-3.0, 3.0, 2)
        dynamic.append(DynamicObstacle(
            waypoints=((float(p[0]), float(p[1])), (float(q[0]), float(q[1]))), radius=r,
            speed=float(rng.uniform(0.2, 0.8)), motion=motion, bounds=layout.bounds,
        ))
    layout.walls = walls
    layout.dynamic_obstacles = dynamic
    n_beams, fov = LIDAR_CONFIGS[seed % len(LIDAR_CONFIGS)]
    ended = "park" if seed % 3 == 2 else "remove"
    world = _world(layout, LidarConfig(n_beams, fov, MAX_RANGE), ended, seed)
    for _ in range(seed % 5):
        commands = np.column_stack([rng.uniform(0, 1, 6), rng.uniform(-1, 1, 6)])
        world.step(commands)
    if seed % 3:
        world.end_robot(0)
    return world, np.flatnonzero(world.robots.active)


def test_kernel_matches_box2d_raycast_on_random_scenes():
    n_beams = n_grazing = 0
    kinds_seen: set[int] = set()
    shapes_seen: set[str] = set()
    failures = []
    for seed in range(N_SCENES):
        world, robots = _random_scene(seed)
        ranges, kind, owner = _scan(world, robots)
        ref_ranges, ref_kind, ref_owner = _reference(world, robots)
        graze = _grazing(world, robots)
        ok = ~graze
        n_beams += ranges.size
        n_grazing += int(graze.sum())
        err = np.abs(ranges - ref_ranges)
        if err[ok].max(initial=0.0) > 1e-4:
            k, i = np.argwhere(ok & (err > 1e-4))[0]
            failures.append(
                f"scene {seed}: robot {robots[k]} beam {i}: kernel {ranges[k, i]} "
                f"({HitKind(kind[k, i]).name}, {owner[k, i]}), Box2D {ref_ranges[k, i]} "
                f"({HitKind(ref_kind[k, i]).name}, {ref_owner[k, i]})")
        id_bad = ok & ((kind != ref_kind) | (owner != ref_owner))
        if id_bad.any():
            k, i = np.argwhere(id_bad)[0]
            failures.append(f"scene {seed}: robot {robots[k]} beam {i}: kernel hit "
                            f"({kind[k, i]}, {owner[k, i]}), Box2D ({ref_kind[k, i]}, "
                            f"{ref_owner[k, i]})")
        # a robot never sees itself
        assert not np.any((kind == HitKind.ROBOT) & (owner == robots[:, None])), seed
        kinds_seen |= set(np.unique(kind[ok]).tolist())
        hit_obstacles = np.unique(owner[ok & (kind == HitKind.OBSTACLE)])
        shapes_seen |= {type(world.layout.obstacles[j]).__name__ for j in hit_obstacles}
    assert not failures, "\n".join(failures)
    # the comparison exercised every kind of thing a beam can hit, and both obstacle shapes
    assert kinds_seen == {int(k) for k in HitKind}, kinds_seen
    assert shapes_seen == {"CircleObstacle", "PolygonObstacle"}, shapes_seen
    assert n_grazing <= 0.005 * n_beams, f"{n_grazing} of {n_beams} beams graze a circle"


@pytest.mark.parametrize("heading", [0.0, 0.9, -2.2, np.pi])
def test_wall_at_known_distance(heading):
    d = 1.5
    origin = np.array([0.3, -0.2])
    fwd = np.array([np.cos(heading), np.sin(heading)])
    side = np.array([-fwd[1], fwd[0]])
    foot = origin + d * fwd
    a, b = foot - 20 * side, foot + 20 * side
    layout = _single((*origin, heading), walls=[Wall(tuple(a), tuple(b))])
    lidar = LidarConfig(181, 180.0, MAX_RANGE)
    ranges, kind, owner = _scan(_world(layout, lidar), [0])
    cos = np.cos(lidar.angles)
    reach = np.zeros_like(cos)
    np.divide(d, cos, out=reach, where=cos > 1e-12)
    hit = (cos > 1e-12) & (reach <= MAX_RANGE)
    expected = np.where(hit, reach, MAX_RANGE)  # d / cos(angle) where within range
    np.testing.assert_allclose(ranges[0], expected, atol=1e-5)
    assert ranges[0, 90] == pytest.approx(d, abs=1e-6)
    assert np.all(kind[0][hit] == HitKind.WALL) and np.all(owner[0][hit] == 0)
    assert np.all(kind[0][~hit] == HitKind.NONE) and np.all(owner[0][~hit] == -1)
    assert 0 < hit.sum() < lidar.n_beams


@pytest.mark.parametrize("heading", [0.0, 0.7, -2.0])
def test_robots_see_each_other(heading):
    gap = 2.3
    a = np.array([0.5, 0.5])
    b = a + gap * np.array([np.cos(heading), np.sin(heading)])
    layout = Layout(starts=[(*a, heading), (*b, heading + np.pi)], goals=[a, b],
                    bounds=(-10, -10, 10, 10))
    world = _world(layout, LidarConfig(181, 180.0, MAX_RANGE))
    ranges, kind, owner = _scan(world, [0, 1])
    # beam 90 of 181 over 180 deg looks straight ahead
    np.testing.assert_allclose(ranges[:, 90], gap - RADIUS, atol=1e-5)
    assert list(kind[:, 90]) == [HitKind.ROBOT, HitKind.ROBOT]
    assert list(owner[:, 90]) == [1, 0]


def test_ranges_bounded_and_misses_read_max_range():
    worlds = [_random_scene(seed) for seed in range(6)]
    for world, robots in worlds:
        ranges, kind, owner = _scan(world, robots)
        assert np.all(ranges >= 0) and np.all(ranges <= world.lidar.max_range)
        none = kind == HitKind.NONE
        assert np.all(ranges[none] == np.float32(world.lidar.max_range))
        assert np.all(owner[none] == -1)
        assert np.all(ranges[~none] < world.lidar.max_range)
    # open plane, one robot: nothing to hit, and a robot never sees itself
    world = _world(_single((1.0, 2.0, 0.3)), LidarConfig(360, 360.0, 2.5))
    ranges, kind, owner = _scan(world, [0])
    assert np.all(ranges == np.float32(2.5)) and np.all(kind == HitKind.NONE)
    assert np.all(owner == -1)


@pytest.mark.parametrize("heading", [0.0, 2.5])
def test_beam_zero_looks_right(heading):
    origin = np.array([0.2, 0.1])
    right = np.array([np.cos(heading - np.pi / 2), np.sin(heading - np.pi / 2)])
    box = box_obstacle(tuple(origin + 1.0 * right), (0.2, 0.2), angle=heading)
    layout = _single((*origin, heading), obstacles=[box])
    ranges, kind, _ = _scan(_world(layout, LidarConfig(180, 180.0, MAX_RANGE)), [0])
    assert ranges[0, 0] == pytest.approx(0.8, abs=1e-5)
    seen = np.flatnonzero(kind[0] == HitKind.OBSTACLE)
    assert seen.min() == 0 and seen.max() < 30  # only the right-hand beams see it
    assert kind[0, -1] == HitKind.NONE and ranges[0, -1] == np.float32(MAX_RANGE)


@pytest.mark.parametrize("n_beams, fov", [(1, 180.0), (1, 360.0), (5, 360.0), (8, 360.0),
                                          (360, 360.0), (7, 90.0), (271, 270.0)])
@pytest.mark.parametrize("heading", [0.0, 1.1, -3.0])
def test_square_room_any_beam_count(n_beams, fov, heading):
    half = 2.0
    lidar = LidarConfig(n_beams, fov, MAX_RANGE)
    layout = _single((0.0, 0.0, heading), walls=rectangle_walls(-half, -half, half, half))
    ranges, kind, _ = _scan(_world(layout, lidar), [0])
    a = heading + lidar.angles
    expected = half / np.maximum(np.abs(np.cos(a)), np.abs(np.sin(a)))
    np.testing.assert_allclose(ranges[0], expected, atol=1e-5)
    assert np.all(kind == HitKind.WALL)
    if fov == 360.0:  # beams start behind the robot and stop one step short of +180 deg
        assert lidar.angles[0] == pytest.approx(-np.pi)
        assert lidar.angles[-1] == pytest.approx(np.pi - 2 * np.pi / n_beams)


@pytest.mark.parametrize("n_beams", [360, 90, 37])
@pytest.mark.parametrize("heading", [0.0, np.pi, 1e-12, -1e-12, np.pi - 1e-12, 2.0])
def test_circle_behind_with_full_fov(n_beams, heading):
    # The circle subtends the +-180 deg seam of a 360 deg scan: the beam window must wrap.
    dist, r = 1.0, 0.25
    origin = np.array([0.4, -0.3])
    back = -np.array([np.cos(heading), np.sin(heading)])
    obstacle = CircleObstacle(tuple(origin + dist * back), r)
    lidar = LidarConfig(n_beams, 360.0, MAX_RANGE)
    ranges, kind, owner = _scan(_world(_single((*origin, heading), obstacles=[obstacle]), lidar),
                                [0])
    phi = lidar.angles - np.pi  # angle from the backward direction
    perp = dist * np.abs(np.sin(phi))
    hit = (np.cos(phi) > 0) & (perp < r)
    assert np.all(np.abs(perp - r) > 1e-6)  # no grazing beam in these cases
    expected = np.where(hit, dist * np.cos(phi) - np.sqrt(np.maximum(r**2 - perp**2, 0)),
                        MAX_RANGE)
    np.testing.assert_allclose(ranges[0], expected, atol=1e-5)
    assert ranges[0, 0] == pytest.approx(dist - r, abs=1e-5)  # beam 0 looks straight back
    assert hit[-1] and hit[1]  # the hit beams lie on both sides of the seam
    assert np.all(kind[0][hit] == HitKind.OBSTACLE) and np.all(owner[0][hit] == 0)
    assert np.all(kind[0][~hit] == HitKind.NONE)


def _cast(world: World, robots, grid_pairs: int) -> tuple[np.ndarray, np.ndarray]:
    from uncertain_crowd.core.lidar import cast_rays

    robots = np.asarray(robots, dtype=np.int64)
    b = world.lidar.n_beams
    ranges, prim = np.empty((len(robots), b)), np.empty((len(robots), b), np.int64)
    state = world.robots
    cast_rays(state.positions[robots], state.headings[robots], float(world._angles[0]),
              world._da, b, float(world.lidar.max_range), world.static.segments,
              world.circles(), world._circle_of_robot[robots], ranges, prim, grid_pairs)
    return ranges, prim


def test_the_grid_broad_phase_gives_the_all_pairs_scan_bit_for_bit():
    # every random scene, and a 60 m crowd of 400 robots with long walls crossing many cells
    worlds = [_random_scene(seed) for seed in range(N_SCENES)]
    crowd = make_scenario("random", n_robots=400, world_size=40.0, n_obstacles=60)
    layout = crowd.build(np.random.default_rng(3), RADIUS)
    worlds.append((_world(layout, LidarConfig()), np.arange(400)))
    for world, robots in worlds:
        grid = _cast(world, robots, grid_pairs=0)           # always the grid
        pairs = _cast(world, robots, grid_pairs=10**12)     # never
        np.testing.assert_array_equal(grid[0], pairs[0])
        np.testing.assert_array_equal(grid[1], pairs[1])
    # the crowd's scans see robots, walls and obstacles: the grid found them all
    hit = set(np.unique(grid[1]).tolist())
    n_seg = world.static.segments.shape[0]
    assert -1 in hit and any(0 <= p < n_seg for p in hit) and any(p >= n_seg for p in hit)


def test_the_grid_lists_each_primitive_in_every_cell_it_overlaps():
    from uncertain_crowd.core.lidar import build_grid

    segments = np.array([[0.0, 0.0, 9.0, 0.0]])   # a 9 m wall along the x axis
    circles = np.array([[4.1, 4.1, 0.2], [8.9, 8.9, 0.1]])
    x0, y0, cell, nx, ny, start, items = build_grid(segments, circles, 4.0)
    assert (x0, y0, cell, nx, ny) == (0.0, 0.0, 4.0, 3, 3)

    def cell_items(ix, iy):
        k = iy * nx + ix
        return items[start[k]:start[k + 1]].tolist()

    # the wall in the 3 cells of row 0; the first circle (index 1) straddles x = y = 4, so the
    # cells (0..1) x (0..1) hold it; the second only its corner cell
    assert [cell_items(ix, 0) for ix in range(3)] == [[0, 1], [0, 1], [0]]
    assert cell_items(0, 1) == cell_items(1, 1) == [1] and cell_items(2, 1) == []
    assert cell_items(2, 2) == [2]


def test_ten_thousand_robots_at_crowd_density_are_placed_and_scanned():
    # 0.25 robots per m^2 in a 200 m plane: the spawner places them, every robot gets a scan
    env = make_scenario("random", n_robots=10_000, world_size=200.0)
    layout = env.build(np.random.default_rng(0), RADIUS)
    world = _world(layout, LidarConfig())
    ranges, kind, _ = _scan(world, np.arange(0, 10_000, 97))
    assert ranges.shape == (104, 180) and (kind == HitKind.ROBOT).any()
    start = np.asarray(layout.starts)[:, :2]
    assert len(start) == 10_000
