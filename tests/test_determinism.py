"""Multi-step seeding: the env's generator alone decides an episode.

PettingZoo 1.27's ``parallel_seed_test`` steps only once, so this is the project's own check over
many steps and several episodes.
"""

from __future__ import annotations

import numpy as np
import pytest

import uncertain_crowd
from uncertain_crowd.scenarios import ScenarioError, make_scenario

N_STEPS = 200
# the registered scenarios a user can pick (tests register private ones named "_...")
SCENARIOS = [s for s in uncertain_crowd.list_scenarios() if not s.startswith("_")]


def small_robot_count(scenario: str, n: int = 4) -> dict:
    """``{"n_robots": n}`` where the scenario accepts ``n`` robots, else ``{}`` (its default)."""
    try:
        make_scenario(scenario, n)
    except ScenarioError:
        return {}
    return {"n_robots": n}


def rollout(env, seed: int, action_seed: int, n_steps: int = N_STEPS,
            render: bool = False) -> list:
    """Reset with ``seed``, then ``n_steps`` steps (resetting unseeded when every robot has ended)
    with actions from ``np.random.default_rng(action_seed)``; every output, in order.

    ``render=True`` calls ``env.render()`` after the reset and after every step, and asserts that
    the call left the env's generator where it was."""
    rng = np.random.default_rng(action_seed)

    def rendered() -> None:
        if render:
            before = env.unwrapped.np_random.bit_generator.state
            env.render()
            assert env.unwrapped.np_random.bit_generator.state == before, \
                "render() drew from the env's generator"

    obs, infos = env.reset(seed=seed)
    rendered()
    trace = [("reset", obs, infos)]
    for _ in range(n_steps):
        if not env.agents:
            obs, infos = env.reset()
            rendered()
            trace.append(("reset", obs, infos))
            continue
        actions = {a: rng.uniform([0.0, -1.0], [1.0, 1.0]).astype(np.float32) for a in env.agents}
        trace.append(("step", *env.step(actions)))
        rendered()
    return trace


def assert_same(x, y, path: str = "") -> None:
    """Exact equality of nested dicts / tuples / arrays / scalars, naming the first difference."""
    assert type(x) is type(y), f"{path}: {type(x).__name__} != {type(y).__name__}"
    if isinstance(x, dict):
        assert list(x) == list(y), f"{path}: keys {list(x)} != {list(y)}"
        for k in x:
            assert_same(x[k], y[k], f"{path}/{k}")
    elif isinstance(x, (list, tuple)):
        assert len(x) == len(y), f"{path}: length {len(x)} != {len(y)}"
        for k, (a, b) in enumerate(zip(x, y)):
            assert_same(a, b, f"{path}[{k}]")
    elif isinstance(x, np.ndarray):
        assert x.dtype == y.dtype and x.shape == y.shape, path
        assert np.array_equal(x, y), f"{path}: arrays differ"
    else:
        assert x == y, f"{path}: {x!r} != {y!r}"


def n_step_records(trace: list) -> int:
    return sum(1 for rec in trace if rec[0] == "step")


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_same_seed_two_envs_identical(scenario: str) -> None:
    kwargs = {"scenario": scenario, **small_robot_count(scenario)}
    a = rollout(uncertain_crowd.parallel_env(**kwargs), seed=7, action_seed=99)
    b = rollout(uncertain_crowd.parallel_env(**kwargs), seed=7, action_seed=99)
    assert n_step_records(a) > 100
    assert_same(a, b)


def test_same_seed_identical_with_obstacle_noise_and_dict_obs() -> None:
    """Sensor noise draws from the env's generator too (no global RNG)."""
    kwargs = {"scenario": "random", "n_robots": 4, "n_obstacles": 4, "obstacle_noise_std": 0.05,
              "obs_format": "dict"}
    a = rollout(uncertain_crowd.parallel_env(**kwargs), seed=3, action_seed=1)
    np.random.seed(12345)  # a global RNG in use must change nothing
    b = rollout(uncertain_crowd.parallel_env(**kwargs), seed=3, action_seed=1)
    assert_same(a, b)


@pytest.mark.parametrize("scenario", ["random", "sensor_malfunction"])
def test_other_seed_differs(scenario: str) -> None:
    kwargs = {"scenario": scenario, "n_robots": 4}
    a = rollout(uncertain_crowd.parallel_env(**kwargs), seed=7, action_seed=99, n_steps=20)
    b = rollout(uncertain_crowd.parallel_env(**kwargs), seed=8, action_seed=99, n_steps=20)
    _, obs_a, _ = a[0]
    _, obs_b, _ = b[0]
    assert not np.array_equal(obs_a["robot_0"], obs_b["robot_0"])
    with pytest.raises(AssertionError):
        assert_same(a, b)


def test_circle_jitter_seed_differs() -> None:
    """Without jitter the circle is the same for every seed; with jitter the seed matters."""
    plain = uncertain_crowd.parallel_env(scenario="circle", n_robots=4)
    o1, _ = plain.reset(seed=1)
    o2, _ = plain.reset(seed=2)
    assert_same(o1, o2)
    jitter = uncertain_crowd.parallel_env(scenario="circle", n_robots=4, position_jitter=0.05)
    o1, _ = jitter.reset(seed=1)
    o2, _ = jitter.reset(seed=2)
    assert not np.array_equal(o1["robot_0"], o2["robot_0"])


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_reset_seed_twice_same_env_reproduces(scenario: str) -> None:
    env = uncertain_crowd.parallel_env(scenario=scenario, **small_robot_count(scenario))
    first = rollout(env, seed=21, action_seed=5)
    second = rollout(env, seed=21, action_seed=5)
    assert_same(first, second)


def test_unseeded_reset_continues_the_generator() -> None:
    """``reset()`` after ``reset(seed)`` draws the next episode from the same generator:
    reproducible, and a different episode from the seeded one."""
    env = uncertain_crowd.parallel_env(scenario="random", n_robots=4)
    env.reset(seed=4)
    second_a, _ = env.reset()
    env.reset(seed=4)
    second_b, _ = env.reset()
    assert_same(second_a, second_b)
    first, _ = env.reset(seed=4)
    assert not np.array_equal(first["robot_0"], second_a["robot_0"])


# (scenario, extra env options): every scenario, plus perception noise on a scenario without it
RENDER_CASES = [(s, {}) for s in SCENARIOS] + [
    ("random", {"n_obstacles": 4, "obstacle_noise_std": 0.2, "obs_format": "dict"})]


@pytest.mark.parametrize(("scenario", "options"), RENDER_CASES,
                         ids=[c[0] + ("-noisy_dict" if c[1] else "") for c in RENDER_CASES])
def test_rendering_with_rays_does_not_change_the_episode(scenario: str, options: dict) -> None:
    """Drawing every frame with rays gives the episode of an env that never renders.

    The rays are the scan the robots observed (``world.last_scan``); a renderer that scanned
    again drew perception noise from the env's generator, so noisy obstacles (the pillars of
    ``uncertain_corridor``) made the two episodes part."""
    kwargs = {"scenario": scenario, **small_robot_count(scenario), **options}
    plain = rollout(uncertain_crowd.parallel_env(**kwargs), seed=5, action_seed=3, n_steps=30)
    env = uncertain_crowd.parallel_env(**kwargs, render_mode="rgb_array", render_rays=True)
    drawn = rollout(env, seed=5, action_seed=3, n_steps=30, render=True)
    env.close()
    assert_same(plain, drawn)


def test_human_rendering_with_rays_does_not_change_the_episode(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """In ``human`` mode the env renders inside ``reset`` and ``step``; same episode."""
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    plain = rollout(uncertain_crowd.parallel_env(scenario="uncertain_corridor"), seed=5,
                    action_seed=3, n_steps=10)
    env = uncertain_crowd.parallel_env(scenario="uncertain_corridor", render_mode="human",
                                       render_rays=True)
    drawn = rollout(env, seed=5, action_seed=3, n_steps=10)
    env.close()
    assert_same(plain, drawn)


def test_rays_are_drawn_from_the_observed_scan() -> None:
    """The rays change the frame, and the scan they are drawn from is the observation's."""
    kwargs = {"scenario": "uncertain_corridor", "render_mode": "rgb_array"}
    frames = []
    for rays in (False, True):
        env = uncertain_crowd.parallel_env(**kwargs, render_rays=rays)
        obs, _ = env.reset(seed=5)
        obs, *_ = env.step({"robot_0": np.array([0.5, 0.1], np.float32)})
        frames.append(env.render())
        scan = env.world.last_scan
        np.testing.assert_array_equal(scan.robots, [0])
        np.testing.assert_array_equal(scan.ranges[0], obs["robot_0"][env.obs_layout["scan"]])
        env.close()
    assert not np.array_equal(*frames)
