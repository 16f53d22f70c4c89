"""The classical baselines (navground ORCA and social force, fed privileged state)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import uncertain_crowd
from policies import ORCA, NavgroundPolicy, Policy, SocialForce
from trainers.evaluation import episodes as rollout
from uncertain_crowd.env import outcome_name
from uncertain_crowd.wrappers import SensorMalfunction


def run_episode(env, policy: Policy, seed: int, check=None) -> dict[str, str]:
    """One episode; returns each robot's outcome. ``check(actions, env)`` runs every step."""
    obs, _ = env.reset(seed=seed)
    policy.reset(env, seed)
    outcomes = {}
    while env.agents:
        actions = policy.act(obs, env)
        if check is not None:
            check(actions, env)
        obs, _, _, _, infos = env.step(actions)
        outcomes.update({a: outcome_name(i["outcome_code"]) for a, i in infos.items()
                         if i["outcome_code"]})
    return outcomes


def rates(env, policy: Policy, seeds) -> dict[str, float]:
    counts = [rollout.run_episode(env, policy, s).counts() for s in seeds]
    n = sum(sum(c.values()) for c in counts)
    return {k: sum(c[k] for c in counts) / n for k in ("success", "collision", "stuck")}


@pytest.mark.parametrize("policy_class", [ORCA, SocialForce])
@pytest.mark.parametrize("obs_format", ["flat", "dict"])
def test_actions_are_finite_in_bounds_and_for_exactly_the_live_agents(policy_class, obs_format):
    env = uncertain_crowd.parallel_env(scenario="random", n_robots=6, n_obstacles=4,
                                       obstacle_shapes=("box", "circle", "polygon"),
                                       obs_format=obs_format, max_cycles=60)
    space = env.action_space("robot_0")
    seen = []

    def check(actions, env):
        assert sorted(actions) == sorted(env.agents)
        for a in actions.values():
            assert a.shape == (2,) and a.dtype == np.float32
            assert np.all(np.isfinite(a)) and space.contains(a)
        seen.append(len(actions))

    policy = policy_class()
    assert policy.privileged is True
    run_episode(env, policy, seed=2, check=check)
    assert len(seen) >= 20


def test_orca_brings_one_robot_to_its_goal_about_as_fast_as_a_straight_line() -> None:
    env = uncertain_crowd.parallel_env(scenario="random", n_robots=1)
    policy = ORCA()
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        policy.reset(env, seed)
        world = env.unwrapped.world
        distance = float(np.hypot(*(world.robots.goals[0] - world.robots.positions[0])))
        steps = 0
        while env.agents:
            obs, _, _, _, infos = env.step(policy.act(obs, env))
            steps += 1
        assert outcome_name(infos["robot_0"]["outcome_code"]) == "success"
        # reference: the straight line at 1 m/s, plus turning on the spot (at most pi rad at
        # 1 rad/s) and slowing down at the goal
        assert steps * env.unwrapped.dt <= distance / 1.0 + np.pi + 2.0


def test_orca_avoids_the_oncoming_dynamic_obstacle_of_the_encounter() -> None:
    env = uncertain_crowd.parallel_env(scenario="encounter")  # exactly head-on, non-reactive
    assert run_episode(env, ORCA(), seed=0) == {"robot_0": "success"}
    # references: a robot that senses nothing within reach drives into it, and navground's
    # ORCA without the symmetry breaking stops on the line and is run over
    assert run_episode(env, ORCA(sensing_radius=0.05), seed=0) == {"robot_0": "collision"}
    assert run_episode(env, ORCA(bias_angle=0.0), seed=0) == {"robot_0": "collision"}


def test_dynamic_obstacles_are_neighbours_with_their_velocity() -> None:
    env = uncertain_crowd.parallel_env(scenario="encounter")
    obs, _ = env.reset(seed=0)
    policy = ORCA(sensing_radius=10.0)  # they start 6 m apart
    policy.reset(env)
    for _ in range(3):
        obs, *_ = env.step(policy.act(obs, env))
    policy.act(obs, env)
    (n,) = policy._behaviors[0].environment_state.neighbors
    world = env.unwrapped.world
    np.testing.assert_allclose(n.position, world.dynamic_positions[0], atol=1e-5)
    np.testing.assert_allclose(n.velocity, [-0.5, 0.0], atol=1e-5)  # the scenario's 0.5 m/s
    assert n.radius == pytest.approx(0.2)


def test_privileged_baselines_ignore_the_sensor_wrappers() -> None:
    def actions(env):
        obs, _ = env.reset(seed=4)
        policy = ORCA()
        policy.reset(env)
        out = []
        for _ in range(15):
            act = policy.act(obs, env)
            out.append(np.stack([act[a] for a in sorted(act)]))
            obs, *_ = env.step(act)
        return np.array(out)

    def make():
        return uncertain_crowd.parallel_env(scenario="sensor_malfunction", n_robots=6)

    np.testing.assert_array_equal(actions(make()), actions(SensorMalfunction(make(), 60.0)))


def test_orca_success_rates_on_sensor_malfunction_and_circle() -> None:
    # measured over 20 seeds (policies.classical): sensor_malfunction 1.00 success, circle with
    # 5 cm jitter 0.92 success and 0.04 collisions; 10 seeds here, with room for the spread
    crowd = uncertain_crowd.parallel_env(scenario="sensor_malfunction")
    r = rates(crowd, ORCA(), range(10))
    assert r["success"] >= 0.9 and r["collision"] <= 0.05, r
    # without jitter the circle is the same for every seed and perfectly symmetric: ORCA
    # deadlocks there (see policies.classical); the jitter makes each seed a different circle
    circle = uncertain_crowd.parallel_env(scenario="circle", position_jitter=0.05)
    r = rates(circle, ORCA(), range(10))
    assert r["success"] >= 0.75 and r["collision"] <= 0.15, r


def test_orca_passes_the_narrow_corridor_with_a_margin_that_fits() -> None:
    # the corridor is 0.4 m wide: the default 0.15 m margin makes ORCA's disc 0.54 m across,
    # wider than the corridor, so it waits at the entrance; 0.05 m (disc 0.34 m) fits.
    env = uncertain_crowd.parallel_env(scenario="narrow_corridor")
    assert rates(env, ORCA(safety_margin=0.05), range(3))["success"] == 1.0
    assert rates(env, ORCA(), range(1))["stuck"] == 1.0


def test_bad_arguments_and_misuse_are_clear_errors() -> None:
    with pytest.raises(ValueError, match=r"unknown behavior 'RVO'; valid choices: \['ORCA'"):
        NavgroundPolicy("RVO")
    with pytest.raises(ValueError, match=r"safety_margin must be a finite number >= 0, got -0.1"):
        ORCA(safety_margin=-0.1)
    with pytest.raises(ValueError, match=r"time_horizon must be a finite number > 0, got 0"):
        ORCA(time_horizon=0)
    with pytest.raises(ValueError, match=r"optimal_speed must be a finite number in \(0, 1\] m/s, "
                                         r"got 2"):
        SocialForce(optimal_speed=2)
    with pytest.raises(ValueError, match=r"horizon must be a finite number > 0, got True"):
        ORCA(horizon=True)  # a bool is not a number
    env = uncertain_crowd.parallel_env(scenario="random", n_robots=2)
    with pytest.raises(RuntimeError, match=r"call env.reset\(\) first"):
        ORCA().reset(env)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match=r"unknown option 'tua' for navground SocialForce; "
                                         r"valid options: \[.*'tau'"):
        SocialForce(options={"tua": 0.5})
    policy = ORCA()
    policy.reset(env)
    obs, _ = env.reset(seed=1)
    with pytest.raises(RuntimeError, match=r"call policy.reset\(env\) after every env.reset"):
        policy.act(obs, env)


def test_classical_baselines_import_without_torch() -> None:
    code = "import sys, policies.classical; assert 'torch' not in sys.modules, 'torch loaded'"
    subprocess.run([sys.executable, "-c", code], check=True, cwd=Path(__file__).parents[1])
