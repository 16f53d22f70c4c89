"""PettingZoo's own API tests on every registered scenario, plus the registry and the spaces.

PettingZoo's checkers report some failures only as warnings ("Live agent was not given
observation", ...), so these tests turn warnings into errors.
"""

from __future__ import annotations

import functools
import types
import warnings

import numpy as np
import pettingzoo
import pytest
from pettingzoo.test import api_test, max_cycles_test, parallel_api_test, render_test
from pettingzoo.utils.conversions import parallel_to_aec

import uncertain_crowd
from uncertain_crowd.env import INFO_KEYS, OUTCOME_NAMES
from uncertain_crowd.scenarios import ScenarioError, make_scenario

# the registered scenarios a user can pick (tests register private ones named "_...")
SCENARIOS = [s for s in uncertain_crowd.list_scenarios() if not s.startswith("_")]
SMALL = 3  # robots per scenario, to keep the checks fast
# every scenario with flat observations; the dict format on one (the format is scenario-blind)
FORMAT_CASES = [(s, "flat") for s in SCENARIOS] + [("circle", "dict")]

# max_cycles_test resets and samples actions unseeded and asserts that at least half of the robots
# live through its 4 steps. These options make an early end impossible rather than unlikely: in 4
# steps of 0.1 s at <= 1 m/s two robots close by at most 0.8 m, so starts 1.2 m apart cannot touch
# (contact at 0.24 m), no wall is within reach, and goals are >= 3 m away.
MAX_CYCLES_SAFE = {
    "random": {"min_separation": 1.2, "walls": False},
    "sensor_malfunction": {"min_separation": 1.2, "walls": False},
}

pytestmark = pytest.mark.filterwarnings("error")


def small_robot_count(scenario: str, n: int = SMALL) -> dict:
    """``{"n_robots": n}`` where the scenario accepts ``n`` robots, else ``{}`` (its default)."""
    try:
        make_scenario(scenario, n)
    except ScenarioError:
        return {}
    return {"n_robots": n}


def make_env(scenario: str, **kwargs) -> uncertain_crowd.UncertainCrowdEnv:
    return uncertain_crowd.parallel_env(scenario=scenario, **{**small_robot_count(scenario),
                                                              **kwargs})


def run_random_steps(env, seed: int, n_steps: int):
    """Reset with ``seed`` and step with actions from a seeded Generator; yield each step's obs."""
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    yield obs
    for _ in range(n_steps):
        if not env.agents:
            obs, _ = env.reset()
            yield obs
            continue
        actions = {a: rng.uniform([0.0, -1.0], [1.0, 1.0]).astype(np.float32) for a in env.agents}
        obs, *_ = env.step(actions)
        yield obs


# ------------------------------------------------------------------------ PettingZoo's checkers
@pytest.mark.parametrize(("scenario", "obs_format"), FORMAT_CASES)
def test_parallel_api(scenario: str, obs_format: str) -> None:
    parallel_api_test(make_env(scenario, obs_format=obs_format), num_cycles=1000)


def test_parallel_api_sensor_malfunction_default_robot_count() -> None:
    env = uncertain_crowd.parallel_env(scenario="sensor_malfunction")
    assert env.num_agents == 0 and len(env.possible_agents) == 20
    parallel_api_test(env, num_cycles=1000)


# api_test's advice that does not apply here: a Dict observation is by definition not one array.
# Every other warning of api_test is a failure (the bounds are finite: no "infinity" warning).
API_TEST_ADVICE = {
    "flat": set(),
    "dict": {"Observation is not a NumPy array",
             "Observation space for each agent probably should be gymnasium.spaces.box or "
             "gymnasium.spaces.discrete"},
}


@pytest.mark.parametrize(("scenario", "obs_format"), FORMAT_CASES)
def test_aec_api(scenario: str, obs_format: str) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        api_test(parallel_to_aec(make_env(scenario, obs_format=obs_format)), num_cycles=1000)
    unexpected = {str(w.message) for w in caught} - API_TEST_ADVICE[obs_format]
    assert not unexpected


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_render(scenario: str, monkeypatch: pytest.MonkeyPatch) -> None:
    # render_test also runs "human" mode; the dummy video driver needs no display
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    frames = []

    def rgb_frame_ok(frame) -> bool:
        frames.append(frame)
        return (isinstance(frame, np.ndarray) and frame.ndim == 3 and frame.shape[2] == 3
                and frame.dtype == np.uint8)

    def env_fn(render_mode=None):
        return parallel_to_aec(make_env(scenario, render_mode=render_mode))

    render_test(env_fn, custom_tests={"rgb_array": rgb_frame_ok})
    assert len(frames) == 5
    # the robots move between frames, and a frame is not one flat colour
    assert all(f.std() > 0 for f in frames)
    assert any(not np.array_equal(frames[0], f) for f in frames[1:])


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_max_cycles(scenario: str) -> None:
    kwargs = {"scenario": scenario, **small_robot_count(scenario),
              **MAX_CYCLES_SAFE.get(scenario, {})}
    module = types.SimpleNamespace(
        parallel_env=functools.partial(uncertain_crowd.parallel_env, **kwargs),
        env=functools.partial(uncertain_crowd.env, **kwargs),
    )
    max_cycles_test(module)


# ---------------------------------------------------------------------------------- registry
def test_registry_parallel() -> None:
    env = pettingzoo.make("parallel", uncertain_crowd.ENV_ID, scenario="circle", n_robots=4)
    assert isinstance(env, uncertain_crowd.UncertainCrowdEnv)
    assert env.scenario_name == "circle" and len(env.possible_agents) == 4
    obs, _ = env.reset(seed=1)
    assert set(obs) == set(env.possible_agents)
    _, rewards, *_ = env.step({a: np.array([0.5, 0.0], np.float32) for a in env.agents})
    assert set(rewards) == set(env.possible_agents)


def test_registry_aec() -> None:
    env = pettingzoo.make("aec", uncertain_crowd.ENV_ID, scenario="random", n_robots=3,
                          max_cycles=5)
    assert isinstance(env, pettingzoo.AECEnv)
    assert isinstance(env.unwrapped, uncertain_crowd.UncertainCrowdEnv)
    env.reset(seed=2)
    turns = 0
    for agent in env.agent_iter():
        _, _, terminated, truncated, _ = env.last()
        env.step(None if terminated or truncated else env.action_space(agent).sample())
        turns += 1
    # 3 robots for at most 5 cycles, each removed with one last None step
    assert 3 < turns <= 3 * 5 + 3
    assert 1 <= env.unwrapped.num_cycles <= 5 and env.agents == []


def test_metadata() -> None:
    env = make_env("random")
    assert env.metadata["name"] == "uncertain_crowd_v0"
    assert set(env.metadata["render_modes"]) == {"human", "rgb_array"}
    assert env.metadata["render_fps"] == round(1 / env.dt) == 10
    assert env.render_mode is None


# ------------------------------------------------------------------------------------ spaces
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_obs_layout_slices_match_dict_observation(scenario: str) -> None:
    """The flat vector cut by ``obs_layout`` equals the dict observation of the same episode."""
    flat_env = make_env(scenario, obs_format="flat")
    dict_env = make_env(scenario, obs_format="dict")
    layout = flat_env.unwrapped.obs_layout
    b = flat_env.lidar.n_beams
    assert [layout[k] for k in ("scan", "goal", "velocity")] == [
        slice(0, b), slice(b, b + 2), slice(b + 2, b + 4)]
    assert flat_env.observation_space("robot_0").shape == (b + 4,)
    steps = zip(run_random_steps(flat_env, 5, 30), run_random_steps(dict_env, 5, 30))
    for flat_obs, dict_obs in steps:
        assert set(flat_obs) == set(dict_obs)
        for a in flat_obs:
            assert set(dict_obs[a]) == set(layout)
            for key, sl in layout.items():
                np.testing.assert_array_equal(flat_obs[a][sl], dict_obs[a][key])


def test_obs_layout_against_world_state() -> None:
    """Each slice holds what it names, computed here from the world's state."""
    env = make_env("random", n_robots=4)
    obs, infos = env.reset(seed=3)
    layout = env.obs_layout
    actions = {a: np.array([0.3 + 0.1 * k, -0.5 + 0.3 * k], np.float32)
               for k, a in enumerate(env.agents)}
    obs, _, _, _, infos = env.step(actions)
    w = env.world
    for a, o in obs.items():
        i = env.possible_agents.index(a)
        delta = w.robots.goals[i] - w.robots.positions[i]
        bearing = np.arctan2(delta[1], delta[0]) - w.robots.headings[i]
        bearing = (bearing + np.pi) % (2 * np.pi) - np.pi
        np.testing.assert_allclose(o[layout["goal"]], [np.hypot(*delta), bearing], atol=1e-5)
        assert o[layout["goal"]][0] == pytest.approx(infos[a]["distance_to_goal"], abs=1e-5)
        np.testing.assert_allclose(o[layout["velocity"]], actions[a], atol=1e-6)
        scan = o[layout["scan"]]
        assert scan.shape == (env.lidar.n_beams,)
        assert np.all((scan >= 0) & (scan <= env.lidar.max_range))


@pytest.mark.parametrize("obs_format", ["flat", "dict"])
def test_spaces_are_the_same_object_every_call(obs_format: str) -> None:
    env = make_env("circle", obs_format=obs_format)
    for a in env.possible_agents:
        assert env.observation_space(a) is env.observation_space(a)
        assert env.action_space(a) is env.action_space(a)
        assert env.observation_space(a) is env.observation_spaces[a]
        assert env.action_space(a) is env.action_spaces[a]
    env.reset(seed=0)
    space = env.observation_space("robot_0")
    env.step({a: env.action_space(a).sample() for a in env.agents})
    env.reset(seed=1)
    assert env.observation_space("robot_0") is space


@pytest.mark.parametrize(("scenario", "obs_format"), FORMAT_CASES)
def test_observations_in_space_float32(scenario: str, obs_format: str) -> None:
    env = make_env(scenario, obs_format=obs_format)
    space = env.observation_space("robot_0")
    for obs in run_random_steps(env, 11, 120):
        for a, o in obs.items():
            assert env.observation_space(a).contains(o), (a, o)
            parts = o.values() if obs_format == "dict" else [o]
            assert all(p.dtype == np.float32 for p in parts)
    leaves = space.values() if obs_format == "dict" else [space]
    assert all(s.dtype == np.float32 for s in leaves)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_bounds_are_finite_and_hold_every_layout(scenario: str) -> None:
    """The goal distance's bound is the diagonal of the scenario's extent, which contains the
    bounds (and so the starts and goals) of every layout drawn."""
    env = make_env(scenario)
    for space in (env.observation_space("robot_0"), make_env(scenario, obs_format="dict")
                  .observation_space("robot_0")["goal"]):
        assert np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))
    xmin, ymin, xmax, ymax = env.extent
    assert env.max_goal_distance == pytest.approx(np.hypot(xmax - xmin, ymax - ymin))
    assert env.observation_space("robot_0").high[env.obs_layout["goal"]][0] == \
        np.float32(env.max_goal_distance)
    for seed in range(5):
        env.reset(seed=seed)
        bx0, by0, bx1, by1 = env.layout.bounds
        assert xmin <= bx0 and ymin <= by0 and bx1 <= xmax and by1 <= ymax
        d = np.hypot(*(env.world.robots.goals - env.world.robots.positions).T)
        assert np.all(d <= env.max_goal_distance)


def test_goal_distance_reads_the_cap_outside_an_open_region() -> None:
    """In an open scene a robot can drive away from its goal past the region's diagonal: the
    observation reads the cap (inside the space), rewards and infos the true distance."""
    # an open plane; the region runs x -4..10, y -2..2 (14 x 4 m)
    env = make_env("encounter", n_robots=1)
    obs, _ = env.reset(seed=0)
    cap = env.max_goal_distance
    assert cap == pytest.approx(np.hypot(14.0, 4.0))
    robots = env.world.robots
    robots.positions[0] = robots.goals[0] - [cap + 2.0, 0.0]  # put it past the cap
    obs = env._observe(np.array([0]), env.world.robots.goal_polar(np.array([0])))
    assert obs["robot_0"][env.obs_layout["goal"]][0] == np.float32(cap)
    assert env.observation_space("robot_0").contains(obs["robot_0"])


@pytest.mark.parametrize("obs_format", ["flat", "dict"])
def test_normalized_observations(obs_format: str) -> None:
    """``normalize_obs=True``: the same episode, scan / max_range, distance / max_goal_distance,
    bearing / pi, velocity unchanged; inside the normalised space."""
    raw = make_env("random_obstacles", obs_format=obs_format)
    unit = make_env("random_obstacles", obs_format=obs_format, normalize_obs=True)
    space = unit.observation_space("robot_0")
    leaves = space.spaces if obs_format == "dict" else {"all": space}
    for leaf in leaves.values():
        assert np.all(leaf.low >= -1.0) and np.all(leaf.high <= 1.0)
    scale = {"scan": raw.lidar.max_range,
             "goal": np.array([raw.max_goal_distance, np.pi]), "velocity": 1.0}
    n_obs = 0
    for obs_raw, obs_unit in zip(run_random_steps(raw, 2, 80), run_random_steps(unit, 2, 80)):
        assert set(obs_raw) == set(obs_unit)
        for a in obs_raw:
            assert unit.observation_space(a).contains(obs_unit[a])
            for key, sl in raw.obs_layout.items():
                r = obs_raw[a][key] if obs_format == "dict" else obs_raw[a][sl]
                u = obs_unit[a][key] if obs_format == "dict" else obs_unit[a][sl]
                np.testing.assert_allclose(u, r / scale[key], rtol=1e-6, atol=1e-7)
            n_obs += 1
    assert n_obs > 80


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_one_numeric_info_schema_from_reset_on(scenario: str) -> None:
    """Every robot's infos have the same keys, numbers only, at reset and in every step (TorchRL
    fixes the layout at the first reset and rejects strings); the outcome code is set in the
    step a robot ends, 0 before."""
    env = make_env(scenario, max_cycles=60)
    _, infos = env.reset(seed=1)
    rng = np.random.default_rng(1)
    seen = [infos]
    ended = set()
    while env.agents:
        actions = {a: rng.uniform([0.0, -1.0], [1.0, 1.0]) for a in env.agents}
        _, _, terms, truncs, infos = env.step(actions)
        seen.append(infos)
        for a, info in infos.items():
            assert (info["outcome_code"] != 0) == (terms[a] or truncs[a])
            if info["outcome_code"]:
                ended.add(a)
                assert uncertain_crowd.outcome_name(info["outcome_code"]) in (
                    "success", "collision", "stuck")
    assert ended == set(env.possible_agents)
    for infos in seen:
        for info in infos.values():
            assert tuple(info) == INFO_KEYS
            assert type(info["outcome_code"]) is int
            assert all(type(info[k]) is float for k in INFO_KEYS if k != "outcome_code")


def test_outcome_infos_hold_the_full_schemas_outcome_codes_only() -> None:
    """``infos="outcome"``: every robot's info is ``{"outcome_code": int}`` from reset on, with
    the codes of the full schema, step for step; the episode itself is unchanged."""
    envs = [make_env("random", max_cycles=60, infos=schema) for schema in ("full", "outcome")]
    first = [env.reset(seed=3) for env in envs]
    assert all(list(i) == ["outcome_code"] and i["outcome_code"] == 0
               for i in first[1][1].values())
    rng = np.random.default_rng(3)
    while envs[0].agents:
        actions = {a: rng.uniform([0.0, -1.0], [1.0, 1.0]) for a in envs[0].agents}
        (o0, r0, t0, _, full), (o1, r1, t1, _, slim) = (env.step(actions) for env in envs)
        assert r0 == r1 and t0 == t1 and all(np.array_equal(o0[a], o1[a]) for a in o0)
        assert {a: {"outcome_code": i["outcome_code"]} for a, i in full.items()} == slim
        assert all(type(i["outcome_code"]) is int for i in slim.values())
    assert not envs[1].agents


def test_outcome_name() -> None:
    assert [uncertain_crowd.outcome_name(c) for c in range(4)] == list(OUTCOME_NAMES)
    assert uncertain_crowd.outcome_name(np.int64(2)) == "collision"
    for bad in (4, -1, 1.5, "success", True, None):
        with pytest.raises(ValueError, match=r"unknown outcome code .*valid codes: 0 \(running\)"):
            uncertain_crowd.outcome_name(bad)


def test_max_goal_distance_sets_the_cap_and_the_scale() -> None:
    """One ``max_goal_distance`` for scenes of different sizes: the same observation scale."""
    for scenario in ("circle", "sensor_malfunction"):
        env = make_env(scenario, normalize_obs=True, max_goal_distance=17.0)
        raw = make_env(scenario, max_goal_distance=17.0)
        assert env.max_goal_distance == raw.max_goal_distance == 17.0
        assert raw.observation_space("robot_0").high[raw.obs_layout["goal"]][0] == 17.0
        obs, _ = env.reset(seed=0)
        obs_raw, _ = raw.reset(seed=0)
        goal = env.obs_layout["goal"]
        for a in obs:
            assert obs[a][goal][0] == pytest.approx(obs_raw[a][goal][0] / 17.0, rel=1e-6)
