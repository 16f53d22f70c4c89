"""The training hazards: random walkers that do not give way, the doorway, and the
``hazards`` training set of ``multi_scenario`` (with ``paper``, the plain set, as its ablation).

Geometry is checked with the point-to-segment distance of ``tests/test_scenarios.py``, not with
the scenario's own placement code."""

from __future__ import annotations

import numpy as np
import pytest
from test_scenarios import segment_distance

import uncertain_crowd
from uncertain_crowd.core.lidar import HitKind
from uncertain_crowd.scenarios import ScenarioError, make_scenario
from uncertain_crowd.scenarios.multi_scenario import TRAINING_SCENARIOS

R = 0.12  # the env's default robot radius


def door_of(layout) -> tuple[float, float]:
    """The gap (y_lo, y_hi) the walls on x = 0 leave, from the walls alone."""
    inner = [w for w in layout.walls if w.start[0] == 0.0 and w.end[0] == 0.0]
    assert len(inner) == 2
    (a, b) = sorted(inner, key=lambda w: min(w.start[1], w.end[1]))
    return max(a.start[1], a.end[1]), min(b.start[1], b.end[1])


# ----------------------------------------------------------------------------------- doorway
@pytest.mark.parametrize("seed", range(8))
def test_doorway_geometry(seed: int) -> None:
    scene = make_scenario("doorway", 10)
    layout = scene.build(np.random.default_rng(seed), R)
    lo, hi = door_of(layout)
    assert 0.5 <= hi - lo <= 1.0 and -1.5 <= (lo + hi) / 2 <= 1.5
    centre = (lo + hi) / 2
    sides = np.sign(layout.starts[:, 0])
    np.testing.assert_array_equal(sides, [-1, 1] * 5)  # robot 0 on the left, then alternating
    np.testing.assert_array_equal(np.sign(layout.goals[:, 0]), -sides)  # goal in the other room
    for pts in (layout.starts[:, :2], layout.goals):
        assert np.all(np.abs(pts[:, 0]) >= 0.5)
        assert np.all(np.abs(pts[:, 1] - centre) <= 1.0 + 1e-12)
        gaps = np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1))
        assert np.all(gaps[~np.eye(10, dtype=bool)] >= 0.6)
        for p in pts:
            assert min(segment_distance(p, np.asarray(w.start), np.asarray(w.end))
                       for w in layout.walls) > R


def test_doorway_draws_the_whole_width_range() -> None:
    scene = make_scenario("doorway", 2)
    rng = np.random.default_rng(0)
    widths = [np.subtract(*door_of(scene.build(rng, R))[::-1]) for _ in range(200)]
    assert min(widths) < 0.55 and max(widths) > 0.95  # uniform on [0.5, 1.0]


def drive_through_door(env, waypoints: list[np.ndarray]) -> str:
    """A hand-made controller: turn to the next waypoint and go; the door first, then the goal."""
    k = 0
    while env.agents:
        s = env.unwrapped.world_state()
        p, h = s.positions[0], s.headings[0]
        if k < len(waypoints) - 1 and np.hypot(*(waypoints[k] - p)) < 0.15:
            k += 1
        d = waypoints[k] - p
        err = (np.arctan2(d[1], d[0]) - h + np.pi) % (2 * np.pi) - np.pi
        v = 0.6 if abs(err) < 0.3 else 0.0
        _, _, _, _, infos = env.step({"robot_0": np.array([v, 2.0 * err], np.float32)})
    return uncertain_crowd.outcome_name(infos["robot_0"]["outcome_code"])


def test_doorway_is_passable_through_the_door_and_walled_elsewhere() -> None:
    env = uncertain_crowd.parallel_env(scenario="doorway", n_robots=1, door_width=(0.5, 0.5))
    env.reset(seed=3)
    layout = env.unwrapped.layout
    lo, hi = door_of(layout)
    start, goal = layout.starts[0, :2], layout.goals[0]
    door = [np.array([-0.4, (lo + hi) / 2]), np.array([0.4, (lo + hi) / 2]), goal]
    assert drive_through_door(env, door) == "success"
    env.reset(seed=3)  # straight at a point of the wall 1 m beside the door: a collision
    wall = np.array([0.0, hi + 1.0 if hi + 1.0 < 4 else lo - 1.0])
    assert drive_through_door(env, [wall, goal]) == "collision"
    assert start[0] < 0 < goal[0]


def test_doorway_bad_options() -> None:
    with pytest.raises(ScenarioError, match=r"doorway.*door_width must be > 0.24 m"):
        make_scenario("doorway", door_width=(0.2, 0.6)).build(np.random.default_rng(0), R)
    with pytest.raises(ScenarioError, match=r"doorway.*door_offset \+ door_width\[1\] / 2"):
        make_scenario("doorway", door_offset=3.8)
    with pytest.raises(ScenarioError, match=r"doorway.*door_width"):
        make_scenario("doorway", door_width=(0.9, 0.6))
    with pytest.raises(ScenarioError, match=r"doorway.*lane_half_width"):
        make_scenario("doorway", lane_half_width=0.0)


# ----------------------------------------------------------------------------------- walkers
def test_walkers_leave_the_robots_draw_unchanged() -> None:
    plain = make_scenario("random", 6).build(np.random.default_rng(4), R)
    walked = make_scenario("random", 6, n_walkers=4).build(np.random.default_rng(4), R)
    np.testing.assert_array_equal(plain.starts, walked.starts)
    np.testing.assert_array_equal(plain.goals, walked.goals)
    assert plain.dynamic_obstacles == []
    assert len(walked.dynamic_obstacles) == 4
    for w in walked.dynamic_obstacles:
        assert (w.motion, w.radius, w.speed, w.jitter) == ("random_walk", 0.25, 0.5, 0.3)
        p = np.asarray(w.waypoints[0])
        assert np.all(np.abs(p) <= 5.0 - 0.25)
        assert np.min(np.hypot(*(walked.starts[:, :2] - p).T)) >= R + 0.25 + 0.6


def walker_track(robots_move: bool, steps: int = 60) -> np.ndarray:
    env = uncertain_crowd.parallel_env(scenario="random", n_robots=6, n_walkers=4)
    env.reset(seed=2)
    track = []
    for _ in range(steps):
        if not env.agents:
            break
        v = 1.0 if robots_move else 0.0
        env.step({a: np.array([v, 0.5], np.float32) for a in env.agents})
        track.append(env.unwrapped.world_state().dynamic_positions.copy())
    return np.array(track)


def test_walkers_do_not_react_and_do_not_walk_straight() -> None:
    still, moving = walker_track(False), walker_track(True)
    n = min(len(still), len(moving))
    np.testing.assert_array_equal(still[:n], moving[:n])  # what the robots do changes nothing
    steps = np.diff(still, axis=0)
    speed = np.hypot(*steps.transpose(2, 0, 1)) / 0.1
    assert np.allclose(speed, 0.5, atol=1e-6)
    heading = np.arctan2(steps[..., 1], steps[..., 0])
    turn = np.abs((np.diff(heading, axis=0) + np.pi) % (2 * np.pi) - np.pi)
    assert np.median(turn) > 0.1  # jitter 0.3 rad per step: |N(0, 0.3)| has median 0.2
    assert np.all(np.abs(still) <= 5.0 - 0.25 + 1e-6)  # they bounce off the plane's edges


def test_lidar_sees_walkers() -> None:
    env = uncertain_crowd.parallel_env(scenario="random", n_robots=10, n_walkers=4)
    env.reset(seed=0)
    seen = 0
    for _ in range(30):
        env.step({a: np.zeros(2, np.float32) for a in env.agents})
        seen += int(np.sum(env.unwrapped.world_state(scan=True).scan.kind == HitKind.DYNAMIC))
    assert seen > 0


def test_walker_bad_options() -> None:
    for opts, name in [({"n_walkers": -1}, "n_walkers"), ({"walker_radius": 0.0}, "walker_radius"),
                       ({"walker_speed": -0.5}, "walker_speed"),
                       ({"walker_jitter": 4.0}, "walker_jitter"),
                       ({"walker_noise_std": float("nan")}, "walker_noise_std")]:
        with pytest.raises(ScenarioError, match=rf"random.*{name}"):
            make_scenario("random", **opts)


# ------------------------------------------------------------------------------ training sets
def members_drawn(scenario, draws: int, seed: int = 0) -> dict[str, list]:
    rng, out = np.random.default_rng(seed), {}
    for _ in range(draws):
        layout = scenario.build(rng, R)
        out.setdefault(scenario.last_member, []).append(layout)
    return out


def test_paper_training_set_is_the_plain_default() -> None:
    default = make_scenario("multi_scenario", 4)
    explicit = make_scenario("multi_scenario", 4, training_set="paper",
                             weights={name: 1.0 for name in TRAINING_SCENARIOS})
    a, b = members_drawn(default, 30, seed=1), members_drawn(explicit, 30, seed=1)
    assert sorted(a) == sorted(TRAINING_SCENARIOS)
    for name in a:
        assert [(x.starts.tolist(), x.goals.tolist()) for x in a[name]] == \
            [(x.starts.tolist(), x.goals.tolist()) for x in b[name]]
    assert all(not x.dynamic_obstacles for layouts in a.values() for x in layouts)


def test_hazards_training_set() -> None:
    drawn = members_drawn(make_scenario("multi_scenario", 6, training_set="hazards"), 120)
    assert sorted(drawn) == sorted([*TRAINING_SCENARIOS, "doorway"])
    assert all(8 <= len(v) <= 32 for v in drawn.values())  # equal parts: 20 each, std 4.1
    assert all(len(x.dynamic_obstacles) == 4 and x.dynamic_obstacles[0].motion == "random_walk"
               for x in drawn["random"])
    assert all(o.noise_std == 0.3 for x in drawn["random_obstacles"] for o in x.obstacles)
    # no straight-line mover (the encounter's obstacle) anywhere in the set
    assert all(d.motion != "to_goal" for v in drawn.values() for x in v
               for d in x.dynamic_obstacles)
    # member_options on top of the set's options
    two = make_scenario("multi_scenario", 6, training_set="hazards", weights={"random": 1.0},
                        member_options={"random": {"n_walkers": 2}})
    assert len(two.build(np.random.default_rng(0), R).dynamic_obstacles) == 2


def test_bad_training_set_names_the_choices() -> None:
    with pytest.raises(ScenarioError, match=r"training_set 'papr'; valid choices: "
                                            r"\['paper', 'hazards', 'broad'\]"):
        make_scenario("multi_scenario", training_set="papr")


@pytest.mark.parametrize("training_set", ["hazards", "broad"])
def test_training_set_env_runs_in_its_spaces(training_set: str) -> None:
    env = uncertain_crowd.parallel_env(scenario="multi_scenario", training_set=training_set)
    for seed in range(6):
        obs, _ = env.reset(seed=seed)
        for _ in range(20):
            if not env.agents:
                break
            obs, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
            assert all(env.observation_space(a).contains(o) for a, o in obs.items())


def test_a_run_on_the_hazards_set_evaluates_in_another_scene(tmp_path) -> None:
    """The in-training evaluation scene gets the env's options, not the training set's."""
    from trainers.sac.config import resolve_config
    from trainers.sac.trainer import train

    cfg = resolve_config(
        "quick", policy="baseline", scenario="multi_scenario", n_robots=3, max_cycles=25,
        episodes=2, env_options={"n_beams": 24, "training_set": "hazards"}, buffer_size=5000,
        batch_size=16, utd=0.2, learning_starts=30, random_transitions=30, conv_channels=4,
        fc_sizes=(16, 8), eval_every=1, eval_episodes=1, eval_scenario="circle",
        checkpoint_every=1, torch_threads=1)
    shaping = {"heading_shaping": 0.5}  # the quick preset's, an env option: in both scenes
    assert cfg.env_spec().options() == {"n_beams": 24, "training_set": "hazards", **shaping}
    assert cfg.env_spec("circle").options() == {"n_beams": 24, **shaping}
    assert cfg.env_spec("multi_scenario").options() == cfg.env_spec().options()
    train(cfg, tmp_path / "run", progress=False)
    rows = (tmp_path / "run" / "eval.csv").read_text().strip().splitlines()
    assert len(rows) == 3  # the header and the evaluations after episodes 1 and 2
