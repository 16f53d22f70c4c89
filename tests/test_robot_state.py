"""The robots' typed state (``uncertain_crowd.core.robots``) against hand calculations, and the
frame rendered after an episode, which draws every robot where it ended."""

from __future__ import annotations

import re

import numpy as np
import pytest

import uncertain_crowd as uc
from uncertain_crowd.core.robots import RobotState
from uncertain_crowd.rendering import PALETTE


def _state(n: int = 2) -> RobotState:
    return RobotState(radius=0.12, positions=np.zeros((n, 2)), headings=np.zeros(n),
                      goals=np.ones((n, 2)), commands=np.zeros((n, 2)),
                      active=np.ones(n, bool), present=np.ones(n, bool))


def test_goal_polar_and_velocity_by_hand() -> None:
    s = _state(3)
    s.positions[:] = [(0.0, 0.0), (1.0, 1.0), (-2.0, 0.5)]
    s.headings[:] = [0.0, np.pi / 2, np.pi]
    s.goals[:] = [(3.0, 4.0), (1.0, 3.0), (-2.0, -1.5)]
    s.commands[:] = [(0.5, 0.0), (1.0, 0.3), (0.2, -1.0)]
    distance, bearing = s.goal_polar(np.array([0, 1, 2]))
    np.testing.assert_allclose(distance, [5.0, 2.0, 2.0])
    # robot 0 faces +x, goal at atan2(4, 3); robot 1 faces the goal; robot 2 faces -x, goal
    # straight down: a quarter turn to its left (bearing +pi/2)
    np.testing.assert_allclose(bearing, [np.arctan2(4, 3), 0.0, np.pi / 2], atol=1e-12)
    np.testing.assert_allclose(s.velocities(), [(0.5, 0.0), (0.0, 1.0), (-0.2, 0.0)],
                               atol=1e-12)


def test_end_zeroes_the_command_and_deactivates() -> None:
    s = _state()
    s.commands[:] = 0.7
    s.end(1)
    assert s.active.tolist() == [True, False]
    assert s.commands.tolist() == [[0.7, 0.7], [0.0, 0.0]]
    assert len(s) == 2 and s.collided_with == [None, None]


@pytest.mark.parametrize("name, value, shape", [
    ("headings", np.zeros(3), "(2,)"), ("goals", np.zeros((2, 3)), "(2, 2)"),
    ("active", np.ones(1, bool), "(2,)"),
])
def test_a_wrong_shape_is_named(name: str, value: np.ndarray, shape: str) -> None:
    fields = {"radius": 0.1, "positions": np.zeros((2, 2)), "headings": np.zeros(2),
              "goals": np.zeros((2, 2)), "commands": np.zeros((2, 2)),
              "active": np.ones(2, bool), "present": np.ones(2, bool), name: value}
    with pytest.raises(ValueError, match=re.escape(f"RobotState.{name} must have shape {shape}")):
        RobotState(**fields)


def test_the_world_keeps_its_robot_state_with_the_bodies() -> None:
    env = uc.parallel_env(scenario="random", n_robots=3)
    env.reset(seed=4)
    for _ in range(5):
        env.step({a: np.array([0.8, 0.3], np.float32) for a in env.agents})
    robots, bodies = env.world.robots, env.world.robot_bodies
    for i, body in enumerate(bodies):
        if body is not None:
            np.testing.assert_allclose(robots.positions[i], (body.position.x, body.position.y))
            assert robots.headings[i] == pytest.approx(body.angle)


def test_a_frame_after_the_episode_shows_where_each_robot_ended() -> None:
    """Removed robots are drawn as rings in their colour where they ended (not only goals)."""
    env = uc.parallel_env(scenario="random", n_robots=2, max_cycles=3, render_mode="rgb_array",
                          render_trails=False)
    env.reset(seed=0)
    while env.agents:
        env.step({a: np.array([1.0, 0.0], np.float32) for a in env.agents})
    assert not env.world.robots.present.any()  # every body removed
    frame = env.render()
    renderer = env._renderer
    for i in range(2):
        cx, cy = renderer.px(env.world.robots.positions[i])
        r = max(2, int(env.robot_radius * renderer.scale))
        patch = frame[cy - r - 1:cy + r + 2, cx - r - 1:cx + r + 2]
        assert (patch == PALETTE[i]).all(axis=-1).sum() > 4 * r  # a ring of the robot's colour
        assert not (frame[cy, cx] == PALETTE[i]).all()  # hollow: the end is not a live disc
