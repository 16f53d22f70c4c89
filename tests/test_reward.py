"""The reward of paper eq. (3), its parts in infos, the optional rotation penalty and the
optional heading shaping."""

from __future__ import annotations

import numpy as np
import pytest

from uncertain_crowd.core.geometry import Wall
from uncertain_crowd.core.layout import Layout
from uncertain_crowd.env import UncertainCrowdEnv, outcome_name

PARTS = ("reward_arrival", "reward_collision", "reward_progress", "reward_rotation",
         "reward_heading", "reward_time")
BOUNDS = (-6.0, -6.0, 6.0, 6.0)


def _act(v: float, w: float) -> np.ndarray:
    return np.array([v, w], dtype=np.float32)


def _assert_parts_sum(rewards: dict, infos: dict) -> None:
    for agent, reward in rewards.items():
        assert sum(infos[agent][p] for p in PARTS) == pytest.approx(reward, abs=1e-12), agent


def test_arrival_is_exactly_plus_20(layout_env):
    # 0.15 m from the goal, facing it: one step at 1 m/s ends 0.05 m away (< 0.1 m)
    layout = Layout(starts=[(1.0, 1.0, 0.0)], goals=[(1.15, 1.0)], bounds=BOUNDS)
    env = layout_env(layout)
    _, rewards, terms, truncs, infos = env.step({"robot_0": _act(1.0, 0.0)})
    assert np.hypot(*(env.world.goals[0] - env.world.positions[0])) < 0.1
    assert rewards["robot_0"] == 20.0
    assert infos["robot_0"]["reward_arrival"] == 20.0
    assert infos["robot_0"]["reward_progress"] == 0.0
    assert outcome_name(infos["robot_0"]["outcome_code"]) == "success"
    assert terms["robot_0"] and not truncs["robot_0"] and env.agents == []
    _assert_parts_sum(rewards, infos)


def test_just_outside_tolerance_is_progress_not_arrival(layout_env):
    layout = Layout(starts=[(1.0, 1.0, 0.0)], goals=[(1.25, 1.0)], bounds=BOUNDS)
    env = layout_env(layout)
    _, rewards, terms, _, infos = env.step({"robot_0": _act(1.0, 0.0)})
    assert not terms["robot_0"] and infos["robot_0"]["outcome_code"] == 0
    assert rewards["robot_0"] == pytest.approx(2.5 * 0.1, abs=1e-6)  # moved 0.1 m closer


def test_collision_is_exactly_minus_20(layout_env):
    layout = Layout(starts=[(-0.5, 0.0, 0.0), (0.5, 0.0, np.pi)],
                    goals=[(5.0, 0.0), (-5.0, 0.0)], bounds=BOUNDS)
    env = layout_env(layout)
    for _ in range(20):
        _, rewards, terms, _, infos = env.step({a: _act(1.0, 0.0) for a in env.agents})
        _assert_parts_sum(rewards, infos)
        if any(terms.values()):
            break
    assert rewards == {"robot_0": -20.0, "robot_1": -20.0}
    for agent in rewards:
        assert infos[agent]["reward_collision"] == -20.0
        assert infos[agent]["reward_progress"] == 0.0
        assert outcome_name(infos[agent]["outcome_code"]) == "collision"


def test_collision_takes_precedence_over_arrival(layout_env):
    # The goal lies 0.15 m from a wall. One step ends with the disc against the wall (touching)
    # and within 0.1 m of the goal: the robot collided, it did not arrive.
    wall_x = 2.0
    layout = Layout(starts=[(wall_x - 0.21, 0.0, 0.0)], goals=[(wall_x - 0.15, 0.0)],
                    bounds=BOUNDS, walls=[Wall((wall_x, -5.0), (wall_x, 5.0))])
    env = layout_env(layout)
    _, rewards, _, _, infos = env.step({"robot_0": _act(1.0, 0.0)})
    assert np.hypot(*(env.world.goals[0] - env.world.positions[0])) < 0.1
    assert rewards["robot_0"] == -20.0
    assert infos["robot_0"]["reward_arrival"] == 0.0
    assert outcome_name(infos["robot_0"]["outcome_code"]) == "collision"


def test_progress_is_2_5_times_distance_decrease(layout_env):
    layout = Layout(starts=[(-2.0, -1.0, 0.4), (2.0, 1.0, -2.0)], goals=[(3.0, 2.0), (-3.0, 0.0)],
                    bounds=BOUNDS)
    env = layout_env(layout)
    rng = np.random.default_rng(7)
    world = env.world

    def distances() -> np.ndarray:
        return np.hypot(*(world.goals - world.positions).T)

    d_prev = distances()
    for _ in range(25):
        actions = {a: _act(rng.uniform(0, 1), rng.uniform(-1, 1)) for a in env.agents}
        _, rewards, terms, truncs, infos = env.step(actions)
        d = distances()
        for agent, reward in rewards.items():
            i = int(agent.split("_")[1])
            assert reward == pytest.approx(2.5 * (d_prev[i] - d[i]), abs=1e-9)
            assert infos[agent]["reward_progress"] == reward
            assert infos[agent]["distance_to_goal"] == pytest.approx(d[i], abs=1e-12)
            assert infos[agent]["reward_rotation"] == 0.0  # the penalty is off by default
        _assert_parts_sum(rewards, infos)
        assert not any(terms.values()) and not any(truncs.values())
        d_prev = d


@pytest.mark.parametrize("w, penalty", [(1.0, -0.1), (-0.9, -0.09), (0.7, 0.0), (-0.5, 0.0),
                                        (0.0, 0.0), (3.0, -0.1)])
def test_rotation_penalty(layout_env, w, penalty):
    layout = Layout(starts=[(0.0, 0.0, 0.0)], goals=[(4.0, 0.0)], bounds=BOUNDS)
    env = layout_env(layout, rotation_penalty=True)
    d_prev = np.hypot(*(env.world.goals[0] - env.world.positions[0]))
    _, rewards, _, _, infos = env.step({"robot_0": _act(0.5, w)})
    d = np.hypot(*(env.world.goals[0] - env.world.positions[0]))
    # -0.1 |w| when |w| > 0.7 (Long et al. 2018), on the clipped command
    assert infos["robot_0"]["reward_rotation"] == pytest.approx(penalty, abs=1e-7)
    assert rewards["robot_0"] == pytest.approx(2.5 * (d_prev - d) + penalty, abs=1e-7)
    _assert_parts_sum(rewards, infos)


def test_parts_sum_to_reward_in_a_crowded_run():
    # Robots steer straight at their goals in a small walled field, so that arrivals and
    # collisions both happen, and progress in between.
    env = UncertainCrowdEnv("random", n_robots=10, world_size=4.0, min_separation=0.4,
                            min_start_goal_distance=1.0, rotation_penalty=True, max_cycles=80)
    obs, _ = env.reset(seed=3)
    goal = env.obs_layout["goal"]
    outcomes = set()
    while env.agents:
        actions = {}
        for a in env.agents:
            bearing = float(obs[a][goal][1])
            actions[a] = _act(1.0 if abs(bearing) < 0.5 else 0.1, np.clip(2 * bearing, -1, 1))
        obs, rewards, _, _, infos = env.step(actions)
        _assert_parts_sum(rewards, infos)
        for agent, info in infos.items():
            if info["outcome_code"]:
                outcome = outcome_name(info["outcome_code"])
                outcomes.add(outcome)
                expected = {"success": 20.0, "collision": -20.0}.get(outcome)
                if expected is not None:
                    assert rewards[agent] == pytest.approx(expected + info["reward_rotation"])
    assert {"success", "collision"} <= outcomes, outcomes


# ------------------------------------------------------------------ the pure function (eq. 3)
def test_navigation_reward_worked_example():
    from uncertain_crowd.reward import (
        ARRIVAL_REWARD,
        COLLISION_REWARD,
        PROGRESS_GAIN,
        navigation_reward,
    )

    # robot 0: 3.0 -> 2.5 m, progress 2.5 * 0.5 = 1.25; robot 1 arrives; robot 2 collides; robot 3
    # arrives and collides in one step: the collision counts, the arrival does not
    parts = navigation_reward(np.array([3.0, 0.15, 1.0, 0.12]), np.array([2.5, 0.05, 0.9, 0.05]),
                              arrived=np.array([False, True, False, False]),
                              collided=np.array([False, False, True, True]))
    assert (ARRIVAL_REWARD, COLLISION_REWARD, PROGRESS_GAIN) == (20.0, -20.0, 2.5)
    assert parts.progress.tolist() == [1.25, 0.0, 0.0, 0.0]
    assert parts.arrival.tolist() == [0.0, 20.0, 0.0, 0.0]
    assert parts.collision.tolist() == [0.0, 0.0, -20.0, -20.0]
    assert parts.rotation.tolist() == [0.0] * 4
    assert parts.total.tolist() == [1.25, 20.0, -20.0, -20.0]
    # Long et al.'s rotation penalty: -0.1 |w| above 0.7 rad/s, off by default
    w = np.array([0.7, -0.8, 1.0, 0.0])
    rotation = navigation_reward(np.ones(4), np.ones(4), np.zeros(4), np.zeros(4), w,
                                 rotation_penalty=True).rotation
    np.testing.assert_allclose(rotation, [0.0, -0.08, -0.1, 0.0], rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match="needs angular_speed"):
        navigation_reward(np.ones(1), np.ones(1), np.zeros(1), np.zeros(1), rotation_penalty=True)


def test_the_env_reward_is_the_pure_function():
    """A crowded run: every step's infos are what navigation_reward gives for the distances."""
    from uncertain_crowd.reward import navigation_reward

    env = UncertainCrowdEnv(scenario="circle", n_robots=6, radius=1.0, min_separation=0.3,
                            rotation_penalty=True)
    _, infos = env.reset(seed=0)
    rng = np.random.default_rng(0)
    while env.agents:
        live = list(env.agents)
        before = np.array([infos[a]["distance_to_goal"] for a in live])
        actions = {a: rng.uniform([0, -1], [1, 1]).astype(np.float32) for a in live}
        _, rewards, _, _, infos = env.step(actions)
        outcome = np.array([outcome_name(infos[a]["outcome_code"]) for a in live])
        parts = navigation_reward(before, np.array([infos[a]["distance_to_goal"] for a in live]),
                                  outcome == "success", outcome == "collision",
                                  np.array([actions[a][1] for a in live]), rotation_penalty=True)
        for k, a in enumerate(live):
            assert rewards[a] == parts.total[k]
            assert [infos[a][p] for p in PARTS] == [parts.arrival[k], parts.collision[k],
                                                    parts.progress[k], parts.rotation[k], 0.0, 0.0]


# ------------------------------------------------------------------ heading shaping (an option)
def _bearing(world, i: int) -> float:
    """The goal's bearing in robot ``i``'s frame, from the world's poses (rad, in (-pi, pi])."""
    dx, dy = world.goals[i] - world.positions[i]
    return float(np.angle(np.exp(1j * (np.arctan2(dy, dx) - world.headings[i]))))


def test_heading_shaping_pays_a_turn_towards_the_goal(layout_env):
    # the goal 2 m to the left (bearing +90 deg); turning left in place for one step at 1 rad/s
    # turns the robot by 0.1 rad: the bearing falls to pi/2 - 0.1, no progress
    layout = Layout(starts=[(0.0, 0.0, 0.0)], goals=[(0.0, 2.0)], bounds=BOUNDS)
    env = layout_env(layout, heading_shaping=0.5)
    _, rewards, _, _, infos = env.step({"robot_0": _act(0.0, 1.0)})
    b = _bearing(env.world, 0)
    assert b == pytest.approx(np.pi / 2 - 0.1, abs=1e-3)
    assert infos["robot_0"]["reward_heading"] == pytest.approx(0.5 * (np.pi / 2 - b), abs=1e-9)
    assert rewards["robot_0"] == pytest.approx(0.05, abs=1e-3)
    _assert_parts_sum(rewards, infos)
    # turning away pays the same amount back
    _, rewards, _, _, infos = env.step({"robot_0": _act(0.0, -1.0)})
    assert infos["robot_0"]["reward_heading"] == pytest.approx(0.5 * (b - _bearing(env.world, 0)),
                                                               abs=1e-9)
    assert infos["robot_0"]["reward_heading"] < 0


def test_heading_shaping_sums_to_the_potential_difference_and_is_off_by_default():
    """Potential-based: over a run the heading parts add up to k (|b_0| - |b_last|) of each
    robot (its last step before it ends, whose arrival or collision replaces the term); without
    the option every heading part is 0 and the other parts are unchanged."""
    def run(**kwargs):
        env = UncertainCrowdEnv("random", n_robots=8, world_size=5.0, min_separation=0.4,
                                min_start_goal_distance=1.0, max_cycles=120, **kwargs)
        env.reset(seed=4)
        rng = np.random.default_rng(4)
        first = {a: _bearing(env.world, i) for i, a in enumerate(env.agents)}
        before, sums, steps = dict(first), dict.fromkeys(env.agents, 0.0), []
        while env.agents:
            actions = {a: rng.uniform([0, -1], [1, 1]).astype(np.float32) for a in env.agents}
            _, rewards, terms, _, infos = env.step(actions)
            for a in rewards:
                i = int(a.split("_")[1])
                sums[a] += infos[a]["reward_heading"]
                if not terms[a]:  # the last bearing that shaping paid for
                    before[a] = _bearing(env.world, i)
            steps.append((rewards, {a: {p: infos[a][p] for p in PARTS[:4]} for a in infos}))
        return first, before, sums, steps

    k = 0.7
    first, last, sums, shaped = run(heading_shaping=k)
    for a, total in sums.items():
        assert total == pytest.approx(k * (abs(first[a]) - abs(last[a])), abs=1e-9), a
    _, _, plain_sums, plain = run()
    assert set(plain_sums.values()) == {0.0}
    # the trajectories are the same (the same actions), so eq. (3)'s parts are too
    assert [p for _, p in plain] == [p for _, p in shaped]


def test_navigation_reward_heading_shaping_worked_example():
    from uncertain_crowd.reward import navigation_reward

    # bearings 1.0 -> 0.5 rad (+0.5 * k), -0.2 -> -0.4 (-0.2 * k), an arrival, a collision
    parts = navigation_reward(np.ones(4), np.ones(4), np.array([False, False, True, False]),
                              np.array([False, False, False, True]),
                              previous_bearing=np.array([1.0, -0.2, 1.0, 1.0]),
                              bearing=np.array([0.5, -0.4, 0.0, 0.0]), heading_shaping=2.0)
    np.testing.assert_allclose(parts.heading, [1.0, -0.4, 0.0, 0.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(parts.total, [1.0, -0.4, 20.0, -20.0], rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match="needs previous_bearing and bearing"):
        navigation_reward(np.ones(1), np.ones(1), np.zeros(1), np.zeros(1), heading_shaping=1.0)


@pytest.mark.parametrize("bad", [-0.1, float("nan"), 1e9, "1"])
def test_heading_shaping_rejects_bad_gains(bad):
    with pytest.raises((ValueError, TypeError), match="heading_shaping"):
        UncertainCrowdEnv("random", heading_shaping=bad)


# ----------------------------------------------------------------------- time cost (an option)
def test_navigation_reward_time_cost_worked_example():
    from uncertain_crowd.reward import navigation_reward

    # 0.1 m of progress (+0.25), standing still (0), an arrival, a collision; c = 0.01 per step
    parts = navigation_reward(np.array([1.0, 1.0, 0.15, 1.0]), np.array([0.9, 1.0, 0.05, 1.0]),
                              np.array([False, False, True, False]),
                              np.array([False, False, False, True]), time_cost=0.01)
    np.testing.assert_allclose(parts.time, [-0.01, -0.01, 0.0, 0.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(parts.total, [0.24, -0.01, 20.0, -20.0], rtol=0, atol=1e-12)
    off = navigation_reward(np.ones(2), np.ones(2), np.zeros(2), np.zeros(2))
    assert off.time.tolist() == [0.0, 0.0]


def test_time_cost_is_off_by_default_and_changes_no_other_part():
    def run(**kwargs):
        env = UncertainCrowdEnv("random", n_robots=6, world_size=5.0, min_separation=0.4,
                                min_start_goal_distance=1.0, max_cycles=60, **kwargs)
        env.reset(seed=2)
        rng = np.random.default_rng(2)
        steps = []
        while env.agents:
            actions = {a: rng.uniform([0, -1], [1, 1]).astype(np.float32) for a in env.agents}
            _, rewards, _, _, infos = env.step(actions)
            steps.append({a: (rewards[a], {p: infos[a][p] for p in PARTS}) for a in rewards})
        return steps

    plain, costly = run(), run(time_cost=0.02)
    assert len(plain) == len(costly)
    for a_step, b_step in zip(plain, costly):
        for agent, (r, parts) in a_step.items():
            r_cost, parts_cost = b_step[agent]
            assert parts["reward_time"] == 0.0
            assert {k: v for k, v in parts.items() if k != "reward_time"} == \
                {k: v for k, v in parts_cost.items() if k != "reward_time"}
            ended = parts["reward_arrival"] != 0 or parts["reward_collision"] != 0
            assert parts_cost["reward_time"] == (0.0 if ended else -0.02)
            assert r_cost == pytest.approx(r + parts_cost["reward_time"], abs=1e-12)


@pytest.mark.parametrize("bad", [-0.01, float("nan"), 2.0, "1"])
def test_time_cost_rejects_bad_values(bad):
    with pytest.raises((ValueError, TypeError), match="time_cost"):
        UncertainCrowdEnv("random", time_cost=bad)
