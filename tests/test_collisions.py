"""Collisions: reported in the step of contact (closed-form contact step), for walls, robots and
dynamic obstacles, with the episode bookkeeping that goes with them."""

from __future__ import annotations

import numpy as np
import pytest
from Box2D import b2_polygonRadius

from uncertain_crowd.core.dynamic import DynamicObstacle
from uncertain_crowd.core.geometry import Wall
from uncertain_crowd.core.layout import Layout
from uncertain_crowd.core.lidar import HitKind
from uncertain_crowd.env import outcome_name

RADIUS = 0.12
DT = 0.1
WALL_X = 2.0
# A wall's Box2D skin: a disc touches it when its centre comes within RADIUS + SKIN of the line.
SKIN = b2_polygonRadius
# Starts are chosen so that the centre is at least MARGIN outside the skin one step before the
# closed-form contact step k*, and at least MARGIN inside the disc's own radius at k*: the skin
# cannot shift the contact by a step.
MARGIN = 0.005


def _run_until_collision(env, actions, max_steps: int = 200) -> tuple[int, dict, dict]:
    """Step with fixed actions until some robot ends; returns (step, rewards, infos)."""
    for k in range(1, max_steps + 1):
        _, rewards, terms, truncs, infos = env.step(
            {a: np.asarray(actions[a], dtype=np.float32) for a in env.agents})
        if any(terms.values()) or any(truncs.values()):
            return k, rewards, infos
    raise AssertionError(f"no robot ended within {max_steps} steps")


@pytest.mark.parametrize("x0, heading, v", [
    (0.0, 0.0, 1.0),
    (0.31, 0.0, 0.5),
    (-0.4, 0.5, 0.8),
    (1.0, -1.0, 1.0),
])
def test_robot_into_wall_collides_on_contact_step(layout_env, x0, heading, v):
    wall = Wall((WALL_X, -20.0), (WALL_X, 20.0))
    layout = Layout(starts=[(x0, 0.0, heading)], goals=[(-5.0, 0.0)], bounds=(-6, -6, 6, 6),
                    walls=[wall])
    env = layout_env(layout, robot_radius=RADIUS, dt=DT)
    approach = v * DT * np.cos(heading)  # metres per step towards the wall

    def gap(k):  # closed form: centre-to-wall distance after k steps, before any contact
        return WALL_X - (x0 + k * approach)

    k_star = int(np.ceil((gap(0) - RADIUS - SKIN) / approach))
    assert gap(k_star - 1) > RADIUS + SKIN + MARGIN and gap(k_star) < RADIUS - MARGIN, (
        "ambiguous start: the skin decides the step")
    k, rewards, infos = _run_until_collision(env, {"robot_0": (v, 0.0)})
    assert k in (k_star, k_star + 1), (k, k_star)
    assert outcome_name(infos["robot_0"]["outcome_code"]) == "collision"
    assert rewards["robot_0"] == -20.0
    assert env.world.robots.collided_with[0] == (HitKind.WALL, 0)
    assert env.agents == []


def test_head_on_robots_collide_together(layout_env):
    # 0 and 1 drive head-on at 1 m/s; 2 stands aside. Discs touch at 2 RADIUS: closed form
    # centre distance 1.0 - 0.2 k, so k* = 4 (0.40 m after 3 steps, 0.20 m after 4).
    layout = Layout(starts=[(-0.5, 0.0, 0.0), (0.5, 0.0, np.pi), (0.0, 3.0, 0.0)],
                    goals=[(5.0, 0.0), (-5.0, 0.0), (0.0, -5.0)], bounds=(-6, -6, 6, 6))
    env = layout_env(layout, robot_radius=RADIUS, dt=DT)
    k, rewards, infos = _run_until_collision(
        env, {"robot_0": (1.0, 0.0), "robot_1": (1.0, 0.0), "robot_2": (0.0, 0.0)})
    assert k in (4, 5)
    assert outcome_name(infos["robot_0"]["outcome_code"]) == "collision"
    assert outcome_name(infos["robot_1"]["outcome_code"]) == "collision"
    assert rewards["robot_0"] == rewards["robot_1"] == -20.0
    assert infos["robot_2"]["outcome_code"] == 0 and rewards["robot_2"] == 0.0
    assert env.agents == ["robot_2"]
    assert env.world.robots.collided_with[0] == (HitKind.ROBOT, 1)
    assert env.world.robots.collided_with[1] == (HitKind.ROBOT, 0)
    present = env.world.robots.present
    assert not present[0] and not present[1]  # bodies removed ("remove")


@pytest.mark.parametrize("speed", [1.0, 0.5])
def test_standing_robot_hit_by_dynamic_obstacle(layout_env, speed):
    r_dyn = 0.15
    contact = RADIUS + r_dyn  # discs have no skin
    start = contact + 20.5 * speed * DT  # contact falls half-way through step 21
    mover = DynamicObstacle(waypoints=((start, 0.0), (-5.0, 0.0)), radius=r_dyn, speed=speed)
    layout = Layout(starts=[(0.0, 0.0, 0.3)], goals=[(0.0, 5.0)], bounds=(-6, -6, 6, 6),
                    dynamic_obstacles=[mover])
    env = layout_env(layout, robot_radius=RADIUS, dt=DT)

    def gap(k):  # centre distance after k steps, closed form
        return start - k * speed * DT

    k_star = int(np.ceil((gap(0) - contact) / (speed * DT)))
    assert gap(k_star - 1) > contact + MARGIN and gap(k_star) < contact - MARGIN
    k, rewards, infos = _run_until_collision(env, {"robot_0": (0.0, 0.0)})
    assert k in (k_star, k_star + 1), (k, k_star)
    assert outcome_name(infos["robot_0"]["outcome_code"]) == "collision"
    assert rewards["robot_0"] == -20.0
    assert env.world.robots.collided_with[0] == (HitKind.DYNAMIC, 0)


def test_no_collision_while_clear(layout_env):
    # driving parallel to a wall 0.2 m away (outside RADIUS + SKIN) never collides
    wall = Wall((-10.0, 0.2), (10.0, 0.2))
    layout = Layout(starts=[(-3.0, 0.0, 0.0)], goals=[(30.0, 0.0)], bounds=(-6, -6, 6, 6),
                    walls=[wall])
    env = layout_env(layout, robot_radius=RADIUS, dt=DT)
    for _ in range(50):
        _, rewards, terms, _, infos = env.step({"robot_0": np.array([1.0, 0.0], np.float32)})
        assert not terms["robot_0"] and infos["robot_0"]["reward_collision"] == 0.0
        assert rewards["robot_0"] == pytest.approx(2.5 * 0.1, abs=1e-5)  # progress only
    assert env.world.robots.positions[0, 0] == pytest.approx(2.0, abs=1e-3)


@pytest.mark.parametrize("final_gap, collides",
                         [(RADIUS + SKIN / 2, True), (RADIUS + 2 * SKIN, False)])
def test_wall_skin_counts_as_contact(layout_env, final_gap, collides):
    # world.py documents Box2D's polygon skin: a disc within SKIN of a wall touches it
    x0 = WALL_X - final_gap - 0.1
    layout = Layout(starts=[(x0, 0.0, 0.0)], goals=[(-5.0, 0.0)], bounds=(-6, -6, 6, 6),
                    walls=[Wall((WALL_X, -20.0), (WALL_X, 20.0))])
    env = layout_env(layout, robot_radius=RADIUS, dt=DT)
    _, _, terms, _, infos = env.step({"robot_0": np.array([1.0, 0.0], np.float32)})
    assert WALL_X - env.world.robots.positions[0, 0] == pytest.approx(final_gap, abs=1e-5)
    assert terms["robot_0"] is collides
    assert (outcome_name(infos["robot_0"]["outcome_code"]) == "collision") is collides
