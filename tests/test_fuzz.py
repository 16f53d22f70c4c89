"""Property-based tests (hypothesis): every bad value of a scenario option, an env argument, a
wrapper argument, a policy argument or an action is refused by the project's own checks, with an
error that names it; none escapes as an error from inside numpy, Box2D or Python, and none is
accepted silently. Valid values over the whole valid range build, or fail with a
``ScenarioError`` (no room for the robots), and step.

Every scenario's options are read from its dataclass fields, so a new option or scenario is
fuzzed without editing this file (an option of a type no strategy knows fails the test).

Strategies (each draws values for one argument):

- ``bad_reals``: NaN, +-inf, negative numbers, huge numbers (1e6 .. 1e308, and integers beyond
  float's range), bools (numpy's too), numeric strings, None, complex numbers, lists, 0-d arrays.
- ``bad_ints``: non-integral reals, NaN, +-inf, bools, negative and huge integers (> 1e9),
  numeric strings, None.
- ``bad_bools``: 0, 1, 1.0, "yes", None, numpy's 1.
- ``bad_choices``: strings outside the choices, numbers, None, a list holding a valid choice.
- ``bad_pairs`` (``(min, max)`` options such as ``obstacle_size``): reversed pairs such as
  (0.6, 0.2), pairs holding a bad real, a zero size, one or three numbers, strings.
- ``bad_shape_lists`` (``obstacle_shapes``): a bare string, the empty tuple, unknown shapes.
- ``bad_weights`` / ``bad_member_options`` (``multi_scenario``): not mappings, bad weights
  (NaN, negative, an infinite sum), options that are not dicts.
- ``valid_options``: every option of a scenario at once, each from its valid range including the
  ends (0, 1e-3 .. the limits of :mod:`uncertain_crowd.validation`), with the robot radius.
- ``bad_actions``: NaN or infinite pairs, wrong sizes, strings, None, bools, complex numbers,
  objects, ragged lists; ``finite_actions``: any finite pair, huge ones included (clipped).

Examples per test are few (``max_examples`` 25-40, no deadline) so that the module runs in
about a minute on two busy cores; ``derandomize=True``: the same examples every run, so a failure
reproduces and the suite's time does not vary.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import uncertain_crowd
from uncertain_crowd.scenarios import ScenarioError, make_scenario
from uncertain_crowd.scenarios.base import scenario_class
from uncertain_crowd.scenarios.random_field import OBSTACLE_SHAPES
from uncertain_crowd.scenarios.uncertain_corridor import NOISY_SIDES
from uncertain_crowd.validation import MAX_LENGTH_M
from uncertain_crowd.wrappers import LidarNoise, ScanHistory, SensorMalfunction

FUZZ = settings(max_examples=40, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])
SCENARIOS = uncertain_crowd.list_scenarios()
SMALL = {"n_robots": 3}  # keeps each example cheap; n_robots itself is fuzzed too

# ----------------------------------------------------------------------------- strategies
not_numbers = st.sampled_from(["1.0", "3", "", None, [1.0], (1.0,), {"x": 1.0}, 1 + 1j,
                               np.array(1.0), object()])
bools = st.sampled_from([True, False, np.bool_(True)])
bad_reals = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, np.float64("nan"), np.float32("inf")]),
    st.floats(max_value=-1e-9, allow_nan=False),
    st.floats(min_value=1e6, allow_infinity=False),
    st.integers(min_value=10**400, max_value=10**401), st.integers(max_value=-1),
    bools, not_numbers,
)
# for arguments without an upper limit (weights, gains, horizons): huge finite values are valid
bad_unbounded_reals = bad_reals.filter(
    lambda v: not (isinstance(v, (int, float)) and not isinstance(v, bool) and 0 < v < math.inf))
bad_ints = st.one_of(
    st.floats(allow_nan=True).filter(lambda x: not (math.isfinite(x) and x.is_integer())),
    st.integers(max_value=-1), st.integers(min_value=10**9 + 1),
    bools, not_numbers,
)
bad_bools = st.sampled_from([0, 1, 1.0, "yes", "False", None, np.int64(1)])
VALID_CHOICES = {"flat", "dict", "human", "rgb_array", "remove", "park", "numba", "box2d",
                 *NOISY_SIDES, *uncertain_crowd.list_scenarios()}
bad_choices = st.one_of(st.text(max_size=8).filter(lambda s: s not in VALID_CHOICES),
                        st.integers(), st.sampled_from([None, ["left"]]))
bad_pairs = st.one_of(
    st.tuples(st.floats(0.3, 100.0), st.floats(0.011, 0.29)),  # reversed, e.g. (0.6, 0.2)
    st.tuples(bad_reals, st.floats(0.1, 1.0)), st.tuples(st.floats(0.1, 1.0), bad_reals),
    st.sampled_from([(0.0, 0.5), 0.3, (0.2,), (0.2, 0.4, 0.6), "0.2,0.6", None]),
)
bad_shape_lists = st.sampled_from(["box", (), [], ("star",), ("box", 5), None, 3])
bad_weights = st.one_of(
    st.sampled_from([3, None, "circle", {"circle": math.nan}, {"circle": -1.0},
                     {"circle": math.inf}, {"circle": 1e308, "random": 1e308}, {"circle": 0.0},
                     {"circle": "1"}, {"circle": True}, {"nowhere": 1.0}]),
    st.dictionaries(st.sampled_from(["circle", "random"]), bad_unbounded_reals, min_size=1),
)
bad_member_options = st.sampled_from([3, "circle", ["circle"], {"circle": 3},
                                      {"circle": "radius=3"}])
STRATEGY_BY_TYPE = {"float": bad_reals, "int": bad_ints, "bool": bad_bools,
                    "str": bad_choices, "tuple[float, float]": bad_pairs,
                    "tuple[str, ...]": bad_shape_lists}
STRATEGY_BY_NAME = {"weights": bad_weights, "member_options": bad_member_options}


def options_of(scenario: str) -> list[dataclasses.Field]:
    return list(dataclasses.fields(scenario_class(scenario)))


def bad_value_for(field: dataclasses.Field) -> st.SearchStrategy:
    strategy = STRATEGY_BY_NAME.get(field.name, STRATEGY_BY_TYPE.get(str(field.type)))
    assert strategy is not None, f"no strategy for option {field.name}: {field.type}"
    return strategy


def make(**kwargs) -> uncertain_crowd.UncertainCrowdEnv:
    env = uncertain_crowd.parallel_env(**kwargs)
    env.reset(seed=0)
    return env


# ------------------------------------------------------------------------- scenario options
@pytest.mark.parametrize("scenario", SCENARIOS)
@FUZZ
@given(data=st.data())
def test_every_bad_scenario_option_is_a_scenario_error_naming_it(scenario: str, data) -> None:
    field = data.draw(st.sampled_from(options_of(scenario)), label="option")
    value = data.draw(bad_value_for(field).filter(  # make_scenario's n_robots=None: the default
        lambda v: v is not None or field.name != "n_robots"), label="value")
    # make_scenario, not the env: n_robots and max_cycles are env arguments too (a test below)
    with pytest.raises(ScenarioError) as err:
        made = make_scenario(scenario, **{**SMALL, field.name: value})
        made.build(np.random.default_rng(0), 0.12)
    name = "member" if field.name == "member_options" else field.name
    assert name in str(err.value) or "obstacle shape" in str(err.value), err.value


def valid_value_for(field: dataclasses.Field) -> st.SearchStrategy:
    lengths = st.one_of(st.sampled_from([0.0, 1e-3, 0.01, 0.1, MAX_LENGTH_M]),
                        st.floats(0.0, 20.0))
    by_type = {
        "float": lengths, "int": st.integers(0, 30), "bool": st.booleans(),
        "str": st.sampled_from(NOISY_SIDES),
        "tuple[float, float]": st.tuples(st.floats(0.01, 3.0), st.floats(0.01, 3.0))
        .map(lambda p: tuple(sorted(p))),
        "tuple[str, ...]": st.lists(st.sampled_from(OBSTACLE_SHAPES), min_size=1, max_size=3)
        .map(tuple),
    }
    if field.name == "n_robots":
        return st.integers(1, 12)
    if field.name == "angle_jitter":
        return st.floats(0.0, math.pi)
    if field.name == "obstacle_speed":
        return st.floats(0.0, 10.0)
    if field.name == "weights":
        return st.dictionaries(st.sampled_from(["circle", "random", "crossing", "encounter"]),
                               st.floats(0.0, 5.0), min_size=1)
    if field.name == "member_options":
        return st.just({})
    return by_type[str(field.type)]


# valid env arguments, the ends of their ranges included
VALID_ENV_ARGUMENTS = {
    "robot_radius": st.sampled_from([0.12, 0.001, 0.01, 0.5, 2.0, 50.0, MAX_LENGTH_M]),
    "n_beams": st.sampled_from([180, 1, 2, 3600]),
    "fov_deg": st.sampled_from([180.0, 1e-9, 360.0]),
    "max_range": st.sampled_from([4.0, 1e-9, MAX_LENGTH_M]),
    "dt": st.sampled_from([0.1, 1e-9, 1.0]),
    "goal_tolerance": st.sampled_from([0.1, 1e-9, MAX_LENGTH_M]),
    "ended_robots": st.sampled_from(["remove", "park"]), "normalize_obs": st.booleans(),
    "obs_format": st.sampled_from(["flat", "dict"]), "infos": st.sampled_from(["full", "outcome"]),
}


@pytest.mark.parametrize("scenario", SCENARIOS)
@settings(FUZZ, max_examples=25)
@given(data=st.data())
def test_valid_scenario_options_build_or_say_why_not(scenario: str, data) -> None:
    """Any subset of the options and env arguments, each valid: the env builds and steps with
    observations inside their spaces, or a ScenarioError says why not (e.g. polygons too small
    for Box2D's float32 that far from the origin), never an error from inside."""
    fields = [f for f in options_of(scenario) if f.name != "max_cycles"]  # an env argument
    chosen = data.draw(st.lists(st.sampled_from(fields), max_size=len(fields),
                                unique_by=lambda f: f.name), label="options")
    options = {f.name: data.draw(valid_value_for(f), label=f.name) for f in chosen}
    names = data.draw(st.lists(st.sampled_from(sorted(VALID_ENV_ARGUMENTS)), unique=True),
                      label="env arguments")
    options.update({n: data.draw(VALID_ENV_ARGUMENTS[n], label=n) for n in names})
    try:
        env = make(scenario=scenario, **{**SMALL, **options})
    except ScenarioError:
        return  # no room for these robots, or options that contradict each other: said so
    for _ in range(3):
        if not env.agents:
            break
        obs, *_ = env.step({a: np.array([1.0, 0.5], np.float32) for a in env.agents})
        assert all(env.observation_space(a).contains(o) for a, o in obs.items())
    env.close()


# ---------------------------------------------------------------------- env constructor
ENV_ARGUMENTS = {
    "n_robots": bad_ints.filter(lambda v: v is not None),
    "max_cycles": bad_ints.filter(lambda v: v is not None),
    "robot_radius": bad_reals, "dt": st.one_of(bad_reals, st.floats(1.01, 1e5)),
    "n_beams": st.one_of(bad_ints, st.just(0)), "fov_deg": st.one_of(bad_reals, st.just(0.0)),
    "max_range": st.one_of(bad_reals, st.just(0.0)), "goal_tolerance": bad_reals,
    "max_goal_distance": st.one_of(bad_reals.filter(lambda v: v is not None), st.just(0.0)),
    "render_mode": bad_choices.filter(lambda v: v is not None), "obs_format": bad_choices,
    "ended_robots": bad_choices, "lidar_backend": bad_choices, "scenario": bad_choices,
    "rotation_penalty": bad_bools, "render_rays": bad_bools, "render_trails": bad_bools,
    "normalize_obs": bad_bools, "infos": bad_choices, "heading_shaping": bad_reals,
}


@FUZZ
@given(data=st.data())
def test_every_bad_env_argument_is_a_value_error_naming_it(data) -> None:
    name = data.draw(st.sampled_from(sorted(ENV_ARGUMENTS)), label="argument")
    value = data.draw(ENV_ARGUMENTS[name], label="value")
    with pytest.raises(ValueError) as err:
        make(**{"scenario": "circle", **SMALL, name: value})
    assert name in str(err.value), err.value


# ----------------------------------------------------------------------------- wrappers
WRAPPERS = {
    "effective_fov_deg": lambda env, v: SensorMalfunction(env, v),
    "fill_value": lambda env, v: SensorMalfunction(env, 90.0, fill_value=v),
    "std": lambda env, v: LidarNoise(env, v),
    "dropout": lambda env, v: LidarNoise(env, 0.1, dropout=v),
    "dropout_value": lambda env, v: LidarNoise(env, 0.1, dropout=0.5, dropout_value=v),
    "T": lambda env, v: ScanHistory(env, v),
}
WRAPPER_VALUES = {
    "effective_fov_deg": st.one_of(bad_reals, st.floats(360.001, 1e5), st.just(0.0)),
    "fill_value": st.one_of(bad_reals, st.floats(4.001, 1e5)),  # above max_range (4 m)
    "std": bad_reals, "dropout": st.one_of(bad_reals, st.floats(1.0001, 1e5)),
    "dropout_value": st.one_of(bad_reals.filter(lambda v: v is not None), st.floats(4.01, 1e5)),
    "T": st.one_of(bad_ints, st.just(0), st.integers(1001, 10**6)),
}


@pytest.fixture(scope="module")
def env() -> uncertain_crowd.UncertainCrowdEnv:
    return make(scenario="circle", **SMALL)


@FUZZ
@given(data=st.data())
def test_every_bad_wrapper_argument_is_a_value_error_naming_it(env, data) -> None:
    name = data.draw(st.sampled_from(sorted(WRAPPERS)), label="argument")
    value = data.draw(WRAPPER_VALUES[name], label="value")
    with pytest.raises(ValueError, match=rf"\b{name} must be"):
        WRAPPERS[name](env, value)


# ----------------------------------------------------------------------------- policies
@settings(FUZZ)
@given(name=st.sampled_from(["slow_distance", "stop_distance", "turn_gain", "avoid_gain"]),
       value=bad_unbounded_reals)
def test_every_bad_goal_seeker_argument_is_a_value_error_naming_it(name: str, value) -> None:
    from policies import GoalSeeker

    with pytest.raises(ValueError, match=rf"\b{name} must be"):
        GoalSeeker(**{name: value})


@settings(FUZZ)
@given(name=st.sampled_from(["safety_margin", "sensing_radius", "horizon", "time_horizon",
                             "static_time_horizon", "optimal_speed", "wheel_axis",
                             "bias_angle", "bias_radius"]),
       value=st.one_of(bad_unbounded_reals.filter(lambda v: v is not None), st.just(True)))
def test_every_bad_navground_argument_is_a_value_error_naming_it(name: str, value) -> None:
    """Negative, NaN, infinite, bool and non-numeric values (huge finite ones are valid here:
    a planner's horizon has no natural upper limit)."""
    from policies.classical import ORCA

    with pytest.raises(ValueError, match=rf"\b{name} must be"):
        ORCA(**{name: value})


# ------------------------------------------------------------------------------ actions
bad_actions = st.one_of(
    st.tuples(st.sampled_from([math.nan, math.inf, -math.inf]), st.floats(-1, 1)).map(list),
    st.tuples(st.floats(-1, 1), st.sampled_from([math.nan, math.inf])).map(np.array),
    st.lists(st.floats(0, 1), min_size=0, max_size=5).filter(lambda a: len(a) != 2),
    st.sampled_from(["go", ("0.5", "0.1"), None, [True, False], np.array([True, False]),
                     [0.5 + 1j, 0.0], [0.5, None], [[0.5], 0.1], {"v": 0.5}, object(),
                     np.array([[0.5, 0.1], [0.5, 0.1]])]),
)


@FUZZ
@given(action=bad_actions, who=st.integers(0, 2))
def test_every_bad_action_is_a_value_error_naming_the_robot(env, action, who: int) -> None:
    env.reset(seed=0)
    actions = {a: np.array([0.5, 0.0], np.float32) for a in env.agents}
    actions[f"robot_{who}"] = action
    before = env.unwrapped.world.robots.positions.copy()
    with pytest.raises(ValueError, match=rf"action for 'robot_{who}'"):
        env.step(actions)
    np.testing.assert_array_equal(env.unwrapped.world.robots.positions, before)  # nothing moved


@FUZZ
@given(v=st.floats(-1e308, 1e308), w=st.floats(-1e308, 1e308),
       dtype=st.sampled_from([np.float32, np.float64, list]))
def test_every_finite_action_is_clipped_to_the_bounds(env, v: float, w: float, dtype) -> None:
    env.reset(seed=0)
    with np.errstate(over="ignore"):
        act = [v, w] if dtype is list else np.array([v, w], dtype)
    if not np.isfinite(np.asarray(act, np.float64)).all():  # float32 overflowed: inf, refused
        with pytest.raises(ValueError, match="is not finite"):
            env.step({a: act for a in env.agents})
        return
    env.step({a: act for a in env.agents})
    commands = env.unwrapped.world_state().commands
    assert np.all((commands[:, 0] >= 0) & (commands[:, 0] <= 1))
    assert np.all(np.abs(commands[:, 1]) <= 1)
