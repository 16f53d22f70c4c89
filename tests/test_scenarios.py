"""The training scenarios (random_obstacles, crossing, corridor, multi_scenario) and the paper's
evaluation scenes (encounter, narrow_corridor, uncertain_corridor).

Geometry is checked with distance functions written here (point to segment, to disc, to convex
polygon), not with the scenarios' own bounding circles.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test
from pettingzoo.utils.conversions import parallel_to_aec

import uncertain_crowd
from uncertain_crowd.core.geometry import CircleObstacle, PolygonObstacle
from uncertain_crowd.core.layout import Layout
from uncertain_crowd.core.lidar import HitKind
from uncertain_crowd.env import outcome_name
from uncertain_crowd.scenarios import ScenarioError, make_scenario

R = 0.12  # the env's default robot radius
TRAINING = ["random_obstacles", "crossing", "corridor", "multi_scenario"]
EVALUATION = ["encounter", "narrow_corridor", "uncertain_corridor"]
GENERALISATION = ["pillar_room", "office", "cluttered_corridor"]  # evaluation only, drawn
NEW = TRAINING + EVALUATION + GENERALISATION
# options that make every new scenario draw something from the seed
RANDOM_OPTIONS = {
    "random_obstacles": {},
    "crossing": {},
    "corridor": {},
    "multi_scenario": {},
    "pillar_room": {},
    "office": {},
    "cluttered_corridor": {},
    "encounter": {"lateral_jitter": 0.1},
    "uncertain_corridor": {"noisy_side": "random"},
}
MULTI_MEMBERS = ["random", "random_obstacles", "circle", "crossing", "corridor"]

# api_test's advice that does not apply (the goal distance is unbounded by design); every other
# warning is a failure
pytestmark = [
    pytest.mark.filterwarnings("error"),
    pytest.mark.filterwarnings("ignore:Agent's maximum observation space value is infinity"),
]


# ---------------------------------------------------------------------------------- geometry
def segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab, ap = b - a, p - a
    t = np.clip(np.dot(ap, ab) / np.dot(ab, ab), 0.0, 1.0)
    return float(np.hypot(*(ap - t * ab)))


def obstacle_distance(p: np.ndarray, obs) -> float:
    """Signed distance from ``p`` to the obstacle's surface (negative inside)."""
    if isinstance(obs, CircleObstacle):
        return float(np.hypot(*(p - np.asarray(obs.center))) - obs.radius)
    assert isinstance(obs, PolygonObstacle)
    v = np.asarray(obs.vertices)
    w = np.roll(v, -1, axis=0)
    d = min(segment_distance(p, a, b) for a, b in zip(v, w))
    e, q = w - v, p - v
    inside = np.all(e[:, 0] * q[:, 1] - e[:, 1] * q[:, 0] > 0)  # counter-clockwise polygon
    return -d if inside else d


def check_clear(layout: Layout, radius: float = R) -> None:
    """Starts and goals: inside the bounds, clear of walls, obstacles, dynamic obstacles' starts
    and of each other (starts among starts, goals among goals)."""
    xmin, ymin, xmax, ymax = layout.bounds
    for what, pts in (("start", layout.starts[:, :2]), ("goal", layout.goals)):
        assert np.all((pts[:, 0] - radius > xmin) & (pts[:, 0] + radius < xmax)), what
        assert np.all((pts[:, 1] - radius > ymin) & (pts[:, 1] + radius < ymax)), what
        for i, p in enumerate(pts):
            for wall in layout.walls:
                d = segment_distance(p, np.asarray(wall.start), np.asarray(wall.end))
                assert d > radius, f"{what} {i} at {p} is {d:.3f} m from {wall}"
            for obs in layout.obstacles:
                d = obstacle_distance(p, obs)
                assert d > radius, f"{what} {i} at {p} is {d:.3f} m from {obs}"
            for dyn in layout.dynamic_obstacles:
                d = np.hypot(*(p - np.asarray(dyn.waypoints[0])))
                assert d > radius + dyn.radius, f"{what} {i} on dynamic obstacle {dyn}"
        if len(pts) > 1:
            gaps = np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1))
            gaps[np.diag_indices(len(pts))] = np.inf
            assert gaps.min() > 2 * radius, f"two {what}s {gaps.min():.3f} m apart"


def layout_key(layout: Layout) -> tuple:
    return (layout.starts.tobytes(), layout.goals.tobytes(), tuple(layout.bounds),
            tuple(layout.walls), tuple(layout.obstacles), tuple(layout.dynamic_obstacles),
            layout.max_cycles)


def build(name: str, seed: int, n_robots: int | None = None, **options) -> Layout:
    return make_scenario(name, n_robots, **options).build(np.random.default_rng(seed), R)


# ------------------------------------------------------------------------- every new scenario
@pytest.mark.parametrize("name", NEW)
def test_builds_clear_for_several_seeds(name: str) -> None:
    scenario = make_scenario(name, **RANDOM_OPTIONS.get(name, {}))
    for seed in range(5):
        layout = scenario.build(np.random.default_rng(seed), R)
        assert layout.n_robots == scenario.n_robots
        check_clear(layout)
        assert layout.max_cycles >= 1


@pytest.mark.parametrize("name", NEW)
def test_same_seed_same_layout(name: str) -> None:
    options = RANDOM_OPTIONS.get(name, {})
    for seed in (0, 7):
        assert layout_key(build(name, seed, **options)) == layout_key(build(name, seed, **options))


@pytest.mark.parametrize("name", list(RANDOM_OPTIONS))
def test_different_seeds_differ(name: str) -> None:
    keys = {layout_key(build(name, seed, **RANDOM_OPTIONS[name])) for seed in range(6)}
    # uncertain_corridor with a random side has two layouts, the others one per seed
    assert len(keys) == (2 if name == "uncertain_corridor" else 6)


@pytest.mark.parametrize("name", EVALUATION)
def test_evaluation_scenes_fixed_by_default(name: str) -> None:
    """With default options the evaluation scenes draw nothing: every seed gives one scene."""
    assert len({layout_key(build(name, seed)) for seed in range(4)}) == 1


# ----------------------------------------------------------------------- training scenarios
@pytest.mark.parametrize("name", TRAINING)
@pytest.mark.parametrize("n_robots", [1, 4, 20])
def test_training_scales_with_n_robots(name: str, n_robots: int) -> None:
    for seed in range(3):
        layout = build(name, seed, n_robots)
        assert layout.n_robots == n_robots
        assert layout.dynamic_obstacles == []  # dynamic obstacles are never in training
        check_clear(layout)


@pytest.mark.parametrize("name", ["crossing", "corridor"])
def test_group_worlds_grow_with_n_robots(name: str) -> None:
    def area(n: int) -> float:
        xmin, ymin, xmax, ymax = build(name, 0, n).bounds
        return (xmax - xmin) * (ymax - ymin)

    assert area(4) < area(20) < area(40)


def test_crossing_geometry() -> None:
    """Group A goes west -> east along its lane, group B south -> north, through the square."""
    layout = build("crossing", 3, 9, position_jitter=0.0)
    a, b = slice(0, 5), slice(5, 9)
    s, g = layout.starts, layout.goals
    assert np.all(s[a, 0] < -2.9) and np.all(g[a, 0] > 2.9) and np.all(np.abs(s[a, 1]) <= 1.5)
    assert np.all(s[b, 1] < -2.9) and np.all(g[b, 1] > 2.9) and np.all(np.abs(s[b, 0]) <= 1.5)
    np.testing.assert_allclose(g[a, 1], s[a, 1])  # straight across
    np.testing.assert_allclose(g[b, 0], s[b, 0])
    np.testing.assert_allclose(s[a, 2], 0.0)
    np.testing.assert_allclose(s[b, 2], np.pi / 2)
    travel = np.hypot(*(g - s[:, :2]).T)
    np.testing.assert_allclose(travel[a], travel[0])  # every robot of a group: the same distance


def test_corridor_geometry() -> None:
    """Both groups inside the corridor's walls, A at the left end heading right, B the reverse."""
    layout = build("corridor", 0, 12, width=2.5, position_jitter=0.0)
    xmin, ymin, xmax, ymax = layout.bounds
    assert ymax - ymin == pytest.approx(2.5)
    walls = {(w.start, w.end) for w in layout.walls}
    assert ((xmin, ymin), (xmax, ymin)) in walls and ((xmax, ymax), (xmin, ymax)) in walls
    s, g = layout.starts, layout.goals
    a, b = slice(0, 6), slice(6, 12)
    assert np.all(s[a, 0] < 0) and np.all(g[a, 0] > 0) and np.all(s[a, 2] == 0)
    assert np.all(s[b, 0] > 0) and np.all(g[b, 0] < 0) and np.all(s[b, 2] == np.pi)
    # the free stretch between the two groups is passing_length (default 4 m)
    assert s[b, 0].min() - s[a, 0].max() == pytest.approx(4.0)


@pytest.mark.parametrize(
    ("name", "options", "n_robots", "words"),
    [
        ("random_obstacles", {}, 200, ["cannot place 200 robots", "minimum separation 0.6"]),
        ("corridor", {"length": 5.0}, 20, ["5.0 m long", "20 robots", "length must be >="]),
        ("corridor", {"width": 0.4}, 4, ["0.4 m wide", "width must be >="]),
        ("crossing", {"spacing": 0.3, "position_jitter": 0.05}, 4, ["0.3 m", "touch"]),
        ("multi_scenario", {"member_options": {"random": {"world_size": 3.0}}}, 20,
         ["member 'random'", "cannot place 20"]),
    ],
)
def test_no_room_is_a_clear_error(name, options, n_robots, words) -> None:
    scenario = make_scenario(name, n_robots, **options)
    rng = np.random.default_rng(0)
    with pytest.raises(ScenarioError) as err:
        for _ in range(20):  # multi_scenario: until the member without room is drawn
            scenario.build(rng, R)
    for word in words:
        assert word in str(err.value), str(err.value)


def test_bad_options_are_clear_errors() -> None:
    with pytest.raises(ScenarioError, match=r"approach 1.0 m .* >= lane_width / 2 \+ spacing"):
        make_scenario("crossing", approach=1.0)
    with pytest.raises(ScenarioError, match="unknown noisy_side 'up'.*'left', 'right', 'random'"):
        make_scenario("uncertain_corridor", noisy_side="up")
    with pytest.raises(ScenarioError, match=r"0.2 m wide cannot pass a robot of radius 0.12"):
        build("narrow_corridor", 0, width=0.2)
    with pytest.raises(ScenarioError,
                       match=r"obstacle_speed must be a finite number in \[0, 10\] m/s, got -1"):
        make_scenario("encounter", obstacle_speed=-1)


# ----------------------------------------------------------------------------- multi_scenario
def test_multi_scenario_draws_every_member() -> None:
    scenario = make_scenario("multi_scenario", 4)
    rng = np.random.default_rng(0)
    drawn = []
    for _ in range(100):
        layout = scenario.build(rng, R)
        assert layout.n_robots == 4
        drawn.append(scenario.last_member)
    counts = {m: drawn.count(m) for m in MULTI_MEMBERS}
    assert set(drawn) == set(MULTI_MEMBERS), counts
    # equal weights: each member 20 of 100 draws (binomial std 4)
    assert all(4 <= c <= 36 for c in counts.values()), counts


def test_multi_scenario_respects_weights() -> None:
    weights = {"circle": 3.0, "corridor": 1.0, "crossing": 0.0}
    scenario = make_scenario("multi_scenario", 3, weights=weights)
    rng = np.random.default_rng(1)
    drawn = []
    for _ in range(400):
        scenario.build(rng, R)
        drawn.append(scenario.last_member)
    assert "crossing" not in drawn
    # P(circle) = 0.75; binomial std over 400 draws is 0.022
    assert drawn.count("circle") / 400 == pytest.approx(0.75, abs=0.08)
    # the same mix as (name, weight) pairs
    pairs = make_scenario("multi_scenario", 3, weights=tuple(weights.items()))
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    assert [layout_key(scenario.build(a, R)) for _ in range(5)] == \
        [layout_key(pairs.build(b, R)) for _ in range(5)]


def test_multi_scenario_builds_members_with_its_n_robots_and_options() -> None:
    multi = make_scenario("multi_scenario", 6, weights={"circle": 1.0},
                          member_options={"circle": {"radius": 3.0}})
    layout = multi.build(np.random.default_rng(0), R)
    alone = make_scenario("circle", 6, radius=3.0).build(np.random.default_rng(0), R)
    assert layout_key(layout) == layout_key(alone)
    assert np.allclose(np.hypot(*layout.starts[:, :2].T), 3.0)


def test_multi_scenario_bad_members() -> None:
    with pytest.raises(ScenarioError, match=r"unknown member scenario\(s\) \['rondom'\].*'circle'"):
        make_scenario("multi_scenario", weights={"rondom": 1.0})
    with pytest.raises(ScenarioError, match="not all 0"):
        make_scenario("multi_scenario", weights={"circle": 0.0})
    with pytest.raises(ScenarioError, match=">= 0"):
        make_scenario("multi_scenario", weights={"circle": -1.0, "random": 1.0})
    with pytest.raises(ScenarioError, match="sets n_robots"):
        make_scenario("multi_scenario", member_options={"circle": {"n_robots": 3}})
    with pytest.raises(ScenarioError, match=r"unknown option\(s\) \['radus'\]"):
        make_scenario("multi_scenario", member_options={"circle": {"radus": 3}})
    with pytest.raises(ScenarioError, match="'multi_scenario'"):
        make_scenario("multi_scenario", weights={"multi_scenario": 1.0})


def test_multi_scenario_env_keeps_its_agents_across_resets() -> None:
    env = uncertain_crowd.parallel_env(scenario="multi_scenario", n_robots=4)
    members = set()
    for seed in range(12):
        obs, _ = env.reset(seed=seed)
        assert list(obs) == env.possible_agents == [f"robot_{i}" for i in range(4)]
        members.add(env.scenario.last_member)
    assert len(members) >= 3


# ---------------------------------------------------------------------------------- encounter
def test_encounter_geometry() -> None:
    layout = build("encounter", 0)
    (dyn,) = layout.dynamic_obstacles
    np.testing.assert_allclose(layout.starts, [[0.0, 0.0, 0.0]])
    np.testing.assert_allclose(layout.goals, [[8.0, 0.0]])
    assert dyn.motion == "to_goal" and dyn.speed == 0.5 and dyn.radius == 0.2
    assert dyn.waypoints == ((6.0, 0.0), (-2.0, 0.0))  # ahead, on the line, goal past the robot


def test_encounter_obstacle_hits_a_robot_standing_still() -> None:
    """Contact when the centres are r + R = 0.32 m apart: after (6 - 0.32) / 0.5 = 11.36 s."""
    env = uncertain_crowd.parallel_env(scenario="encounter")
    env.reset(seed=0)
    steps, infos = 0, {}
    while env.agents:
        _, _, _, _, infos = env.step({"robot_0": np.zeros(2, np.float32)})
        steps += 1
    assert outcome_name(infos["robot_0"]["outcome_code"]) == "collision"
    assert env.world.robots.collided_with[0][0] == HitKind.DYNAMIC
    assert abs(steps * env.dt - (6.0 - 0.32) / 0.5) <= 2 * env.dt


def test_encounter_lateral_jitter_moves_the_obstacle_line_only() -> None:
    for seed in range(5):
        (dyn,) = build("encounter", seed, lateral_jitter=0.1).dynamic_obstacles
        (x0, y0), (x1, y1) = dyn.waypoints
        assert (x0, x1) == (6.0, -2.0) and y0 == y1 and 0 < abs(y0) <= 0.1


def test_encounter_lanes() -> None:
    layout = build("encounter", 0, 3)
    np.testing.assert_allclose(layout.starts[:, 1], [-4.0, 0.0, 4.0])
    np.testing.assert_allclose([d.waypoints[0][1] for d in layout.dynamic_obstacles], [-4, 0, 4])


# ---------------------------------------------------------------------------- narrow_corridor
def corridor_gap(layout: Layout, x: float) -> float:
    """Vertical gap around the axis y = 0 between the walls that cross the vertical line at x."""
    ys = []
    for w in layout.walls:
        (x1, y1), (x2, y2) = w.start, w.end
        if min(x1, x2) < x < max(x1, x2):
            ys.append(y1 + (y2 - y1) * (x - x1) / (x2 - x1))
    ys = np.asarray(ys)
    return float(ys[ys > 0].min() - ys[ys < 0].max())


@pytest.mark.parametrize(("width", "length"), [(0.4, 2.0), (0.55, 3.5)])
def test_narrow_corridor_width_is_the_option(width: float, length: float) -> None:
    layout = build("narrow_corridor", 0, width=width, length=length)
    for x in np.linspace(0.01, length - 0.01, 7):
        assert corridor_gap(layout, x) == pytest.approx(width, abs=1e-12)
    # outside the corridor the gap is the room's width: 3 m
    assert corridor_gap(layout, -0.5) == pytest.approx(3.0)
    assert corridor_gap(layout, length + 0.5) == pytest.approx(3.0)
    # start before the entrance (x = 0), goal beyond the exit (x = length)
    assert layout.starts[0, 0] == -1.5 and layout.goals[0, 0] == length + 1.5


def test_narrow_corridor_is_the_only_way_through() -> None:
    """The walls at the entrance and the exit close everything but the corridor's mouth."""
    layout = build("narrow_corridor", 0)
    for x in (0.0, 2.0):
        spans = sorted(sorted((w.start[1], w.end[1])) for w in layout.walls
                       if w.start[0] == w.end[0] == x)
        assert spans == [[-1.5, -0.2], [0.2, 1.5]]


def drive_straight(env, seed: int = 0) -> tuple[str, int]:
    """Reset, drive robot_0 straight at 1 m/s until it ends; its outcome and the step count."""
    env.reset(seed=seed)
    steps = 0
    while env.agents:
        _, _, _, _, infos = env.step({"robot_0": np.array([1.0, 0.0], np.float32)})
        steps += 1
    return outcome_name(infos["robot_0"]["outcome_code"]), steps


def test_narrow_corridor_robot_driving_straight_passes() -> None:
    """0.16 m clearance is enough on the axis: straight at 1 m/s arrives in about 5 s."""
    env = uncertain_crowd.parallel_env(scenario="narrow_corridor")
    outcome, steps = drive_straight(env)
    assert outcome == "success"
    assert steps == pytest.approx(50, abs=2)


def test_narrow_corridor_queue() -> None:
    layout = build("narrow_corridor", 0, 3)
    np.testing.assert_allclose(layout.starts[:, 0], [-1.5, -2.3, -3.1])
    np.testing.assert_allclose(layout.goals[:, 0], [5.1, 4.3, 3.5])
    check_clear(layout)


# ------------------------------------------------------------------------- uncertain_corridor
def mirrored(obs: PolygonObstacle) -> frozenset:
    return frozenset((round(-x, 9), round(y, 9)) for x, y in obs.vertices)


def shape(obs: PolygonObstacle) -> frozenset:
    return frozenset((round(x, 9), round(y, 9)) for x, y in obs.vertices)


def extent(obs: PolygonObstacle) -> tuple[float, float, float, float]:
    v = np.asarray(obs.vertices)
    return v[:, 0].min(), v[:, 1].min(), v[:, 0].max(), v[:, 1].max()


@pytest.mark.parametrize("side", ["left", "right"])
def test_uncertain_corridor_routes_mirror_each_other(side: str) -> None:
    layout = build("uncertain_corridor", 0, noisy_side=side)
    obs = layout.obstacles
    assert len(obs) == 10  # two rows of 5 pillars
    # the geometry maps onto itself under x -> -x, noisy pillars onto plain ones
    assert {shape(o) for o in obs} == {mirrored(o) for o in obs}
    by_shape = {shape(o): o for o in obs}
    for o in obs:
        assert by_shape[mirrored(o)].noise_std != o.noise_std
    for wall in layout.walls:
        assert any(sorted([(-wall.start[0], wall.start[1]), (-wall.end[0], wall.end[1])])
                   == sorted([w.start, w.end]) for w in layout.walls)
    # order: left pillars south to north, then right pillars south to north
    centres = np.asarray([o.center for o in obs])
    assert np.all(centres[:5, 0] < 0) and np.all(centres[5:, 0] > 0)
    assert np.all(np.diff(centres[:5, 1]) > 0) and np.all(np.diff(centres[5:, 1]) > 0)
    # the noisy pillars are those on the noisy side, with the option's std; the others have none
    for o in obs:
        on_left = o.center[0] < 0
        assert o.noise_std == (0.3 if on_left == (side == "left") else 0.0)
    # start and goal on the axis, 1.5 m (approach) beyond the corridor's ends at y = -3 and 3
    np.testing.assert_array_equal(layout.starts, [[0.0, -4.5, np.pi / 2]])
    np.testing.assert_array_equal(layout.goals, [[0.0, 4.5]])


@pytest.mark.parametrize(
    ("options", "width", "length", "n", "size", "clearance", "approach"),
    [
        ({}, 2.4, 6.0, 5, 0.4, 0.3, 1.5),
        ({"corridor_width": 3.0, "corridor_length": 4.0, "n_pillars": 3, "pillar_size": 0.5,
          "side_clearance": 0.6, "approach": 2.0}, 3.0, 4.0, 3, 0.5, 0.6, 2.0),
    ],
)
def test_uncertain_corridor_dimensions_are_the_options(options, width, length, n, size,
                                                       clearance, approach) -> None:
    """Pillars: squares of pillar_size, inner faces on x = +-width/2, the rows spanning the
    corridor's length with equal gaps; walls side_clearance beyond the pillars."""
    layout = build("uncertain_corridor", 0, **options)
    boxes = np.asarray([extent(o) for o in layout.obstacles])  # (xmin, ymin, xmax, ymax)
    assert len(boxes) == 2 * n
    np.testing.assert_allclose(boxes[:, 2] - boxes[:, 0], size)
    np.testing.assert_allclose(boxes[:, 3] - boxes[:, 1], size)
    left, right = boxes[:n], boxes[n:]
    np.testing.assert_allclose(left[:, 2], -width / 2)  # inner faces on the corridor's edges
    np.testing.assert_allclose(right[:, 0], width / 2)
    for row in (left, right):
        assert row[0, 1] == pytest.approx(-length / 2) and row[-1, 3] == pytest.approx(length / 2)
        gaps = row[1:, 1] - row[:-1, 3]
        np.testing.assert_allclose(gaps, (length - n * size) / (n - 1))
    # free-standing pillars: the side walls are side_clearance beyond their outer faces
    xmin, ymin, xmax, ymax = layout.bounds
    assert xmax == -xmin == pytest.approx(width / 2 + size + clearance)
    assert xmax - right[:, 2].max() == pytest.approx(clearance)
    assert ymax == -ymin == pytest.approx(length / 2 + approach + 1.0)  # room_margin 1 m
    assert {(w.start, w.end) for w in layout.walls} == {
        ((xmin, ymin), (xmax, ymin)), ((xmax, ymin), (xmax, ymax)),
        ((xmax, ymax), (xmin, ymax)), ((xmin, ymax), (xmin, ymin))}
    assert layout.goals[0, 1] == -layout.starts[0, 1] == pytest.approx(length / 2 + approach)


def test_uncertain_corridor_direct_path_is_open() -> None:
    """The straight line start -> goal keeps corridor_width / 2 = 1.2 m from every pillar, and a
    robot driving straight at 1 m/s covers the 9 m in about 90 steps."""
    layout = build("uncertain_corridor", 0)
    start, goal = layout.starts[0, :2], layout.goals[0]
    for t in np.linspace(0.0, 1.0, 181):
        p = start + t * (goal - start)
        assert min(obstacle_distance(p, o) for o in layout.obstacles) >= 1.2 - 1e-12
    env = uncertain_crowd.parallel_env(scenario="uncertain_corridor", noisy_side="random")
    outcome, steps = drive_straight(env)
    assert outcome == "success"
    assert steps == pytest.approx(90, abs=2)


def test_uncertain_corridor_queue() -> None:
    layout = build("uncertain_corridor", 0, 3)
    np.testing.assert_allclose(layout.starts[:, 1], [-4.5, -5.3, -6.1])
    np.testing.assert_allclose(layout.goals[:, 1], [6.1, 5.3, 4.5])
    assert np.all(layout.starts[:, 0] == 0) and np.all(layout.goals[:, 0] == 0)
    assert layout.bounds[3] == pytest.approx(7.1)
    check_clear(layout)


def test_uncertain_corridor_random_side_draws_both() -> None:
    sides = set()
    for seed in range(12):
        layout = build("uncertain_corridor", seed, noisy_side="random")
        sides.add(tuple(o.noise_std > 0 for o in layout.obstacles))
    assert sides == {(True,) * 5 + (False,) * 5, (False,) * 5 + (True,) * 5}


def test_uncertain_corridor_bad_options_are_clear_errors() -> None:
    for bad in (1, 2.5):
        with pytest.raises(ScenarioError,
                           match=rf"n_pillars must be an integer in \[2, 10000\], got {bad}"):
            make_scenario("uncertain_corridor", n_pillars=bad)
    with pytest.raises(ScenarioError, match=r"8 pillars of 0.8 m .* corridor_length must be > "
                                            r"n_pillars \* pillar_size = 6.4 m"):
        make_scenario("uncertain_corridor", n_pillars=8, pillar_size=0.8)
    with pytest.raises(ScenarioError,
                       match=r"side_clearance must be a finite number in \(0, 1000\] m, got 0"):
        make_scenario("uncertain_corridor", side_clearance=0)
    with pytest.raises(ScenarioError, match=r"0.4 m wide has lanes of 0.2 m .* radius 0.12 m; "
                                            r"corridor_width must be > 0.48 m"):
        build("uncertain_corridor", 0, corridor_width=0.4)


@pytest.mark.parametrize("side", ["left", "right"])
def test_uncertain_corridor_noisy_beams_vary_plain_beams_do_not(side: str) -> None:
    """Standing at the start for 200 steps, each beam's range against the noise-free scene: beams
    on noisy pillars differ by N(0, 0.3^2) draws, fresh every step; beams on plain ones never."""
    std, n_steps = 0.3, 200
    noisy_env = uncertain_crowd.parallel_env(scenario="uncertain_corridor", noisy_side=side)
    plain_env = uncertain_crowd.parallel_env(scenario="uncertain_corridor", noisy_side=side,
                                             noise_std=0.0)
    obs, _ = noisy_env.reset(seed=3)
    ref, _ = plain_env.reset(seed=3)
    scan = noisy_env.obs_layout["scan"]
    truth = ref["robot_0"][scan].astype(np.float64)
    state = noisy_env.world_state(scan=True)
    kind, owner = state.scan.kind[0], state.scan.owner[0]
    hit_obstacle = kind == HitKind.OBSTACLE
    beam_std = state.beam_noise_std()[0]
    noisy, plain = beam_std > 0, hit_obstacle & (beam_std == 0)
    # the start sees both rows alike (24 beams each on their first two pillars)
    assert noisy.sum() == plain.sum() >= 20
    # the noisy beams are on the noisy side: the robot faces north, its left is at angles > 0
    left_beams = noisy_env.lidar.angles > 0
    assert np.all(left_beams[noisy] == (side == "left"))

    residual = []
    for _ in range(n_steps):
        still = {"robot_0": np.zeros(2, np.float32)}
        obs, *_ = noisy_env.step(still)
        ref, *_ = plain_env.step(still)
        np.testing.assert_array_equal(noisy_env.world_state(scan=True).scan.owner[0], owner)
        residual.append(obs["robot_0"][scan].astype(np.float64) - ref["robot_0"][scan])
    residual = np.asarray(residual)  # (steps, beams)

    # plain pillars: the exact noise-free range at every step
    assert np.all(residual[:, plain] == 0.0)
    # noisy pillars, beams whose true range is 5 std from the clipping bounds 0 and 4 m
    usable = noisy & (truth > 5 * std) & (truth < 4.0 - 5 * std)
    res = residual[:, usable].ravel()
    n = res.size
    assert n >= 1000
    assert abs(res.mean()) < 4 * std / math.sqrt(n)
    assert res.std(ddof=1) == pytest.approx(std, rel=4 / math.sqrt(2 * n))
    assert np.mean(np.abs(res) < std) == pytest.approx(0.6827, abs=4 * math.sqrt(0.25 / n))
    # fresh draws every step: lag-1 correlation of each beam's residuals is 0
    r = residual[:, usable]
    lag1 = np.mean(r[1:] * r[:-1]) / np.mean(r * r)
    assert abs(lag1) < 4 / math.sqrt(r[1:].size)
    # every usable noisy beam varies over the steps
    assert np.all(r.std(axis=0) > 0.1)


def test_uncertain_corridor_orca_is_not_trapped() -> None:
    """The direct path is open: navground's ORCA (privileged state, default options) arrives on
    at least 4 of 5 seeds (measured: 20 of 20, each in 90 steps)."""
    from policies.classical import ORCA

    env = uncertain_crowd.parallel_env(scenario="uncertain_corridor", noisy_side="random")
    policy = ORCA()
    outcomes = []
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        policy.reset(env, seed)
        while env.agents:
            obs, _, _, _, infos = env.step(policy.act(obs, env))
        outcomes.append(outcome_name(infos["robot_0"]["outcome_code"]))
    assert outcomes.count("success") >= 4, outcomes


# --------------------------------------------------------------------- PettingZoo and seeding
# small robot counts; options that draw from the seed where the scenario has any
API_CASES = [
    ("random_obstacles", {"n_robots": 3}),
    ("crossing", {"n_robots": 3}),
    ("corridor", {"n_robots": 4}),
    ("multi_scenario", {"n_robots": 3}),
    ("encounter", {"lateral_jitter": 0.1}),
    ("narrow_corridor", {}),
    ("uncertain_corridor", {"noisy_side": "random"}),
]


@pytest.mark.parametrize(("name", "options"), API_CASES, ids=[c[0] for c in API_CASES])
def test_pettingzoo_api(name: str, options: dict) -> None:
    parallel_api_test(uncertain_crowd.parallel_env(scenario=name, **options), num_cycles=300)
    api_test(parallel_to_aec(uncertain_crowd.parallel_env(scenario=name, **options)),
             num_cycles=300)


def rollout(env, seed: int, n_steps: int = 100) -> list:
    rng = np.random.default_rng(seed + 1000)
    out = [env.reset(seed=seed)]
    for _ in range(n_steps):
        if not env.agents:
            out.append(env.reset())
            continue
        actions = {a: rng.uniform([0.0, -1.0], [1.0, 1.0]).astype(np.float32) for a in env.agents}
        out.append(env.step(actions))
    return out


def assert_identical(x, y) -> None:
    assert type(x) is type(y)
    if isinstance(x, dict):
        assert list(x) == list(y)
        for k in x:
            assert_identical(x[k], y[k])
    elif isinstance(x, (tuple, list)):
        assert len(x) == len(y)
        for a, b in zip(x, y):
            assert_identical(a, b)
    elif isinstance(x, np.ndarray):
        assert x.dtype == y.dtype and np.array_equal(x, y)
    else:
        assert x == y


@pytest.mark.parametrize(("name", "options"), API_CASES, ids=[c[0] for c in API_CASES])
def test_same_seed_same_episode(name: str, options: dict) -> None:
    """Two envs, one seed, 100 steps of seeded random actions: identical observations, rewards,
    terminations, truncations and infos."""
    a = rollout(uncertain_crowd.parallel_env(scenario=name, **options), seed=11)
    b = rollout(uncertain_crowd.parallel_env(scenario=name, **options), seed=11)
    assert_identical(a, b)
