"""``env.world_state()``: the documented, read-only snapshot of the privileged state, and the
hit kinds of the last scan by opt-in (``scan=True``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import uncertain_crowd
from uncertain_crowd.core.lidar import HitKind
from uncertain_crowd.core.state import WorldState


def stepped(steps: int = 5, **kwargs) -> uncertain_crowd.UncertainCrowdEnv:
    env = uncertain_crowd.parallel_env(**{"scenario": "random_obstacles", "n_robots": 4,
                                          **kwargs})
    env.reset(seed=1)
    for _ in range(steps):
        env.step({a: np.array([0.6, 0.3], np.float32) for a in env.agents})
    return env


def test_the_snapshot_is_the_world_and_cannot_change():
    env = stepped()
    w = env.unwrapped.world
    s = env.world_state()
    assert s.agents == tuple(env.possible_agents) and s.num_cycles == 5 and s.episode == 1
    assert s.dt == 0.1 and s.scenario == "random_obstacles"
    np.testing.assert_array_equal(s.positions, w.robots.positions)
    np.testing.assert_array_equal(s.headings, w.robots.headings)
    np.testing.assert_array_equal(s.goals, w.robots.goals)
    np.testing.assert_array_equal(s.commands, w.robots.commands)
    # the command's velocity in the world frame: v (cos heading, sin heading)
    np.testing.assert_allclose(s.velocities[:, 0], 0.6 * np.cos(w.robots.headings))
    np.testing.assert_allclose(s.velocities[:, 1], 0.6 * np.sin(w.robots.headings))
    np.testing.assert_array_equal(s.radii, np.full(4, env.unwrapped.robot_radius))
    np.testing.assert_array_equal(s.segments, w.static.segments)
    assert s.obstacle_centers.shape == (8, 2) and s.obstacle_noise_std.shape == (8,)
    assert np.all(s.obstacle_radii > 0)
    for f in dataclasses.fields(s):
        value = getattr(s, f.name)
        if isinstance(value, np.ndarray):
            assert not value.flags.writeable, f.name
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.positions = np.zeros((4, 2))  # type: ignore[misc]
    before = s.positions.copy()
    env.step({a: np.array([1.0, 0.0], np.float32) for a in env.agents})
    np.testing.assert_array_equal(s.positions, before)  # a copy: stepping changes only the world
    assert not np.array_equal(env.world_state().positions, before)


def test_dynamic_obstacles_and_ended_robots():
    env = uncertain_crowd.parallel_env(scenario="encounter", n_robots=2)
    env.reset(seed=0)
    env.step({a: np.array([0.0, 0.0], np.float32) for a in env.agents})
    s = env.world_state()
    np.testing.assert_array_equal(s.dynamic_positions, env.unwrapped.world.dynamic_positions)
    np.testing.assert_allclose(s.dynamic_velocities, [[-0.5, 0.0], [-0.5, 0.0]])
    np.testing.assert_array_equal(s.dynamic_radii, [0.2, 0.2])
    assert s.active.all() and s.present.all()
    while env.agents:  # the robots stand still: the obstacles run into them
        env.step({a: np.array([0.0, 0.0], np.float32) for a in env.agents})
    s = env.world_state()
    assert not s.active.any() and not s.present.any()  # ended_robots="remove"
    assert np.all(s.commands == 0)


def test_hit_kinds_by_opt_in():
    env = uncertain_crowd.parallel_env(scenario="uncertain_corridor")
    obs, _ = env.reset(seed=0)
    assert env.world_state().scan is None  # not asked for
    s = env.world_state(scan=True)
    layout = env.unwrapped.obs_layout
    np.testing.assert_array_equal(s.scan.robots, [0])
    np.testing.assert_array_equal(s.scan.ranges[0], obs["robot_0"][layout["scan"]])
    kinds = set(np.unique(s.scan.kind).tolist())
    assert {HitKind.WALL, HitKind.OBSTACLE} <= kinds
    # beams that hit a noisy (left) pillar get its noise level, the others 0
    std = s.beam_noise_std()
    hit_obstacle = s.scan.kind[0] == HitKind.OBSTACLE
    noisy_owner = s.obstacle_noise_std[s.scan.owner[0]] > 0
    np.testing.assert_array_equal(std[0] > 0, hit_obstacle & noisy_owner)
    assert np.all(std[0][std[0] > 0] == 0.3) and (std[0] > 0).any()
    assert not s.scan.ranges.flags.writeable
    # the scan's rows are the robots that observed it (here all of them, in order)
    np.testing.assert_array_equal(s.scan.robots, np.arange(len(s.agents)))
    with pytest.raises(ValueError, match=r"world_state\(scan=True\)"):
        env.world_state().beam_noise_std()


def test_multi_scenario_names_the_member_and_resets_count():
    env = uncertain_crowd.parallel_env(scenario="multi_scenario", n_robots=4)
    members = set()
    for k in range(1, 7):
        env.reset(seed=k)
        s = env.world_state()
        assert s.episode == k and s.num_cycles == 0
        assert s.scenario == env.unwrapped.scenario.last_member
        members.add(s.scenario)
    assert len(members) > 1


def test_before_reset_and_the_repr():
    env = uncertain_crowd.parallel_env(scenario="circle", n_robots=3)
    with pytest.raises(RuntimeError, match=r"call env.reset\(\) first"):
        env.world_state()
    assert env.unwrapped.layout is None and env.unwrapped.time_limit is None
    env.reset(seed=0)
    assert isinstance(env.world_state(), WorldState)
    assert "positions=(3, 2)" in repr(env.world_state())
