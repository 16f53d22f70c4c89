"""Bad input raises an error that names the bad value and, where there is a list, the choices.

Finite actions outside the action box are not errors: they are clipped.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import uncertain_crowd
from uncertain_crowd.scenarios import ScenarioError, make_scenario


def reset_env(**kwargs) -> uncertain_crowd.UncertainCrowdEnv:
    env = uncertain_crowd.parallel_env(**{"scenario": "circle", "n_robots": 3, **kwargs})
    env.reset(seed=0)
    return env


def go(env, **override) -> dict:
    actions = {a: np.array([0.5, 0.0], np.float32) for a in env.agents}
    actions.update(override)
    return actions


# --------------------------------------------------------------------------------- construction
def test_unknown_scenario_lists_the_registered_ones() -> None:
    with pytest.raises(ScenarioError, match=r"unknown scenario 'no_such_world'") as err:
        uncertain_crowd.parallel_env(scenario="no_such_world")
    for name in uncertain_crowd.list_scenarios():
        assert repr(name) in str(err.value)
    assert isinstance(err.value, ValueError)  # catchable as the standard bad-value error


@pytest.mark.parametrize("n_robots", [0, -3])
def test_n_robots_below_one(n_robots: int) -> None:
    with pytest.raises(ValueError,
                       match=rf"n_robots must be an integer in \[1, 10000\].*got {n_robots}"):
        uncertain_crowd.parallel_env(scenario="random", n_robots=n_robots)


@pytest.mark.parametrize("n_robots", [2.5, True, "3"])
def test_n_robots_not_an_integer(n_robots) -> None:
    with pytest.raises((ValueError, TypeError), match=r"n_robots"):
        uncertain_crowd.parallel_env(scenario="random", n_robots=n_robots)


def test_random_scenario_without_room_for_its_robots() -> None:
    env = uncertain_crowd.parallel_env(scenario="random", n_robots=200, world_size=2.0,
                                       min_start_goal_distance=1.0)
    with pytest.raises(ScenarioError, match=r"cannot place 200 robots without overlap"):
        env.reset(seed=0)


def test_random_scenario_goal_distance_cannot_fit() -> None:
    """200 robots in a 2 m world with the default 3 m start-goal distance: the distance is
    impossible before any robot is placed, and that is the error."""
    with pytest.raises(ScenarioError, match=r"min_start_goal_distance 3.0 cannot fit in a 2.0 m "
                                            r"world"):
        uncertain_crowd.parallel_env(scenario="random", n_robots=200, world_size=2.0)


def test_circle_scenario_without_room_for_its_robots() -> None:
    with pytest.raises(ScenarioError, match=r"cannot place 50 robots on a circle of radius 1"):
        uncertain_crowd.parallel_env(scenario="circle", n_robots=50, radius=1.0).reset(seed=0)


@pytest.mark.parametrize(("scenario", "option", "value", "expected"), [
    # the escapes a fuzzing review found: errors from inside numpy, or silent acceptance
    ("circle", "radius", float("nan"), r"circle: radius must be a finite number in \[0, 1000\] m, "
                                       r"got nan"),
    ("random", "world_size", float("inf"),
     r"random: world_size must be a finite number in \(0, 1000\] m, got inf"),
    ("random", "obstacle_size", (0.6, 0.2),
     r"random: obstacle_size must be a \(min, max\) pair .* with min <= max, got \(0.6, 0.2\)"),
    ("random", "min_separation", float("nan"), r"random: min_separation must be .*got nan"),
    ("random", "min_separation", -1, r"random: min_separation must be .*got -1"),
    ("circle", "n_robots", True, r"n_robots must be an integer in \[1, 10000\].*got True"),
    ("random", "walls", "no", r"random: walls must be True or False, got 'no'"),
    ("random", "max_cycles", 0, r"random: max_cycles must be an integer in \[1, 1000000000\]"),
])
def test_bad_option_values_are_scenario_errors(scenario, option, value, expected) -> None:
    with pytest.raises(ScenarioError, match=expected):
        make_scenario(scenario, **{option: value})


def test_a_world_too_small_for_its_robots() -> None:
    env = uncertain_crowd.parallel_env(scenario="random", world_size=0.3, n_robots=1,
                                       min_start_goal_distance=0.0)
    with pytest.raises(ScenarioError, match=r"a 0.3 m world leaves no room for robots of radius "
                                            r"0.12 m; world_size must be >= 0.44 m"):
        env.reset(seed=0)


def test_a_polygon_too_small_for_box2d_far_from_the_origin() -> None:
    """Box2D checks a polygon's area in float32 from the world origin: 1 cm pillars 500 m out
    fail there (an AssertionError inside Box2D before); the env says so."""
    env = uncertain_crowd.parallel_env(scenario="uncertain_corridor", corridor_width=1000.0,
                                       pillar_size=0.01, n_pillars=27)
    with pytest.raises(ScenarioError, match=r"too small for Box2D so far from the origin"):
        env.reset(seed=0)


def test_unknown_scenario_option_lists_the_valid_ones() -> None:
    with pytest.raises(ScenarioError, match=r"unknown option\(s\) \['wrold_size'\] for scenario "
                                            r"'random'; valid options: .*'world_size'"):
        uncertain_crowd.parallel_env(scenario="random", wrold_size=5.0)


def test_bad_scenario_option_value() -> None:
    with pytest.raises(ScenarioError, match=r"unknown obstacle shape\(s\) \['star'\]; valid "
                                            r"obstacle shapes: \['box', 'circle', 'polygon'\]"):
        uncertain_crowd.parallel_env(scenario="random", obstacle_shapes=("box", "star"))


@pytest.mark.parametrize(("argument", "value", "choices"), [
    ("obs_format", "image", ["flat", "dict"]),
    ("render_mode", "rgb", ["human", "rgb_array"]),
    ("ended_robots", "vanish", ["remove", "park"]),
])
def test_unknown_choice(argument: str, value: str, choices: list[str]) -> None:
    expected = re.escape(f"unknown {argument} {value!r}; valid choices: {choices}")
    with pytest.raises(ValueError, match=expected):
        uncertain_crowd.parallel_env(scenario="circle", n_robots=3, **{argument: value})


def test_normalize_obs_must_be_a_bool() -> None:
    with pytest.raises(ValueError, match=r"normalize_obs must be True or False, got 'yes'"):
        uncertain_crowd.parallel_env(scenario="circle", n_robots=3, normalize_obs="yes")


@pytest.mark.parametrize("bad", [0.0, -3.0, float("inf"), float("nan"), "far", True])
def test_max_goal_distance_must_be_positive_and_finite(bad) -> None:
    with pytest.raises(ValueError, match=r"max_goal_distance must be a finite number in \(0, "
                                         r"30000\] m or None .*, got " + re.escape(repr(bad))):
        uncertain_crowd.parallel_env(scenario="circle", n_robots=3, max_goal_distance=bad)


def test_a_layout_outside_the_declared_extent() -> None:
    """A scenario whose bounds change with the draw must say so (override ``extent``)."""
    from uncertain_crowd.scenarios.circle import Circle

    env = uncertain_crowd.parallel_env(scenario="circle", n_robots=3)
    env.scenario = Circle(n_robots=3, radius=5.0)  # its layouts are larger than the extent
    with pytest.raises(ValueError, match=r"scenario 'circle' built a layout with bounds .* outside "
                                         r"its extent .*override Scenario.extent"):
        env.reset(seed=0)


# ------------------------------------------------------------------------------------- stepping
def test_step_before_reset() -> None:
    env = uncertain_crowd.parallel_env(scenario="circle", n_robots=3)
    with pytest.raises(RuntimeError, match=r"step\(\) called before reset\(\)"):
        env.step({a: np.zeros(2) for a in env.possible_agents})


@pytest.mark.parametrize("bad", [[np.nan, 0.0], [0.5, np.nan]])
def test_nan_action(bad: list[float]) -> None:
    env = reset_env()
    with pytest.raises(ValueError, match=r"action for 'robot_1' is not finite: \[.*nan.*\]"):
        env.step(go(env, robot_1=np.array(bad, np.float32)))
    assert env.num_cycles == 0  # nothing moved


@pytest.mark.parametrize("bad", [[np.inf, 0.0], [0.5, -np.inf]])
def test_infinite_action(bad: list[float]) -> None:
    env = reset_env()
    with pytest.raises(ValueError, match=r"action for 'robot_2' is not finite: \[.*inf.*\]"):
        env.step(go(env, robot_2=np.array(bad)))


@pytest.mark.parametrize("bad", [[0.5], [0.5, 0.0, 0.1], np.zeros((2, 2)), 0.5])
def test_wrong_action_shape(bad) -> None:
    env = reset_env()
    shape = re.escape(str(np.shape(bad)))
    with pytest.raises(ValueError, match=rf"action for 'robot_0' must have shape \(2,\).*got shape "
                                         rf"{shape}"):
        env.step(go(env, robot_0=bad))


def test_non_numeric_action() -> None:
    env = reset_env()
    with pytest.raises(ValueError, match=r"action for 'robot_0' is not a numeric \(v, w\) pair"):
        env.step(go(env, robot_0="fast"))


def test_action_for_a_robot_that_does_not_exist() -> None:
    env = reset_env()
    with pytest.raises(KeyError, match=r"'robot_7'.*does not exist; valid agents: .*'robot_2'"):
        env.step(go(env, robot_7=np.array([0.5, 0.0])))


def test_action_for_a_robot_that_has_ended_is_ignored() -> None:
    # robot_0 faces the centre of a 2 m circle and its goal is 4 m away: at 1 m/s it arrives in
    # ~40 steps, the others stand still and stay live
    env, twin = reset_env(goal_tolerance=0.3), reset_env(goal_tolerance=0.3)
    for _ in range(60):
        actions = go(env, robot_0=np.array([1.0, 0.0]), robot_1=np.zeros(2), robot_2=np.zeros(2))
        _, _, terms, _, _ = env.step(actions)
        twin.step(actions)
        if "robot_0" not in env.agents:
            break
    assert terms["robot_0"] and env.agents == ["robot_1", "robot_2"]
    # accepted and ignored, whatever it holds (TorchRL sends one for every robot of a group) ...
    stop = {a: np.zeros(2) for a in env.agents}
    with_ended = env.step({**stop, "robot_0": np.array([np.nan, 7.0, 1.0])})
    assert env.agents == ["robot_1", "robot_2"] and set(with_ended[0]) == set(env.agents)
    # ... the step is the one without it; a live robot's bad action and unknown names still raise
    np.testing.assert_equal(with_ended, twin.step(stop))
    with pytest.raises(ValueError, match=r"action for 'robot_1' is not finite"):
        env.step({**stop, "robot_0": np.zeros(2), "robot_1": np.array([np.nan, 0.0])})
    with pytest.raises(KeyError, match=r"no action for live agent\(s\) \['robot_2'\]"):
        env.step({"robot_0": np.zeros(2), "robot_1": np.zeros(2)})
    with pytest.raises(KeyError, match=r"'robot_9'.*does not exist"):
        env.step({**stop, "robot_9": np.zeros(2)})


def test_no_live_robot_takes_an_empty_action_dict() -> None:
    """After the last robot ended, ``step({})`` (RLlib's extra call, SuperSuit's phantom step) or a
    step with the ended robots' actions returns five empty dicts and moves nothing."""
    env = reset_env(max_cycles=2)
    for _ in range(2):
        env.step({a: np.zeros(2) for a in env.agents})
    assert env.agents == [] and env.num_cycles == 2
    assert env.step({}) == ({}, {}, {}, {}, {})
    assert env.step({a: np.zeros(2) for a in env.possible_agents}) == ({}, {}, {}, {}, {})
    assert env.num_cycles == 2
    with pytest.raises(KeyError, match=r"'pilot'.*does not exist"):
        env.step({"pilot": np.zeros(2)})


def test_missing_action_for_a_live_robot() -> None:
    env = reset_env()
    with pytest.raises(KeyError, match=r"no action for live agent\(s\) \['robot_1'\]"):
        env.step({"robot_0": np.zeros(2), "robot_2": np.zeros(2)})


def test_actions_not_a_dict() -> None:
    env = reset_env()
    with pytest.raises(TypeError, match=r"actions must be a dict.*got list"):
        env.step([np.zeros(2)] * 3)


def test_spaces_of_an_unknown_agent() -> None:
    env = reset_env()
    with pytest.raises(KeyError, match=r"'robot_3' does not exist; valid agents: robot_0 … "
                                       r"robot_2"):
        env.observation_space("robot_3")
    with pytest.raises(KeyError, match=r"'pilot' does not exist"):
        env.action_space("pilot")


# --------------------------------------------------------------------------------------- clipping
def test_finite_out_of_range_actions_are_clipped() -> None:
    """(5, -3) behaves exactly as (1, -1), the corner of the action box; (-2, 4) as (0, 1)."""
    wild = reset_env()
    corner = reset_env()
    wild_act = {"robot_0": np.array([5.0, -3.0]), "robot_1": np.array([-2.0, 4.0]),
                "robot_2": np.array([1e6, 0.2])}
    box_act = {"robot_0": np.array([1.0, -1.0]), "robot_1": np.array([0.0, 1.0]),
               "robot_2": np.array([1.0, 0.2])}
    for _ in range(5):
        out_wild = wild.step(wild_act)
        out_box = corner.step(box_act)
        for a in wild.agents:
            np.testing.assert_array_equal(out_wild[0][a], out_box[0][a])
            assert out_wild[1][a] == out_box[1][a]
    v_w = wild.obs_layout["velocity"]
    np.testing.assert_array_equal(out_wild[0]["robot_0"][v_w], [1.0, -1.0])
    np.testing.assert_array_equal(out_wild[0]["robot_1"][v_w], [0.0, 1.0])
    # robot_1 had v clipped to 0: it turned on the spot
    start = uncertain_crowd.parallel_env(scenario="circle", n_robots=3)
    start.reset(seed=0)
    np.testing.assert_allclose(wild.world.robots.positions[1], start.world.robots.positions[1],
                               atol=1e-9)
    # robot_0 moved at most v_max * dt per step
    travelled = np.hypot(*(wild.world.robots.positions[0] - start.world.robots.positions[0]))
    assert 0.0 < travelled <= 5 * 1.0 * wild.dt + 1e-9
