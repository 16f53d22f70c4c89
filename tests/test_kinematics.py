"""Differential-drive kinematics of the robots against the closed form, and action clipping."""

from __future__ import annotations

import numpy as np
import pytest

from uncertain_crowd.core.layout import Layout

DT = 0.1
STEPS = 10  # 1 s


def _open_plane(heading: float, start=(0.5, -1.0)) -> Layout:
    # one robot in an open plane, goal far away so that the episode does not end
    return Layout(starts=[(*start, heading)], goals=[(50.0, 50.0)], bounds=(-60, -60, 60, 60))


def _drive(env, action, steps: int = STEPS) -> tuple[np.ndarray, np.ndarray]:
    """Apply one action for ``steps`` steps; returns positions (steps+1, 2) and headings."""
    w = env.world
    pos, head = [w.robots.positions[0].copy()], [w.robots.headings[0]]
    for _ in range(steps):
        env.step({"robot_0": np.asarray(action, dtype=np.float32)})
        pos.append(w.robots.positions[0].copy())
        head.append(w.robots.headings[0])
    assert env.agents == ["robot_0"]
    return np.array(pos), np.array(head)


def _wrap(a):
    return np.arctan2(np.sin(a), np.cos(a))


@pytest.mark.parametrize("heading", [0.0, np.pi / 3, -2.0, np.pi])
@pytest.mark.parametrize("v", [0.3, 1.0])
def test_straight_line(layout_env, heading, v):
    env = layout_env(_open_plane(heading), dt=DT)
    pos, head = _drive(env, (v, 0.0))
    fwd = np.array([np.cos(heading), np.sin(heading)])
    delta = pos[-1] - pos[0]
    along = delta @ fwd
    across = delta @ np.array([-fwd[1], fwd[0]])
    assert along == pytest.approx(v * STEPS * DT, rel=0.02)
    assert abs(across) < 1e-4
    assert np.all(np.abs(_wrap(head - heading)) < 1e-5)


@pytest.mark.parametrize("w", [1.0, -0.4, 0.75])
@pytest.mark.parametrize("heading", [0.0, 2.5])
def test_turn_in_place(layout_env, w, heading):
    env = layout_env(_open_plane(heading), dt=DT)
    pos, head = _drive(env, (0.0, w))
    assert _wrap(head[-1] - heading) == pytest.approx(w * STEPS * DT, abs=1e-4)
    np.testing.assert_allclose(_wrap(np.diff(head)), w * DT, atol=1e-5)
    assert np.abs(pos - pos[0]).max() < 1e-6


@pytest.mark.parametrize("v, w, heading", [(1.0, 1.0, 0.0), (0.6, -0.8, 1.2), (0.4, 0.3, -2.9)])
def test_arc(layout_env, v, w, heading):
    steps = 30
    env = layout_env(_open_plane(heading), dt=DT)
    pos, head = _drive(env, (v, w), steps)
    # Box2D applies the command as a velocity held for the step: explicit Euler,
    # p_{k+1} = p_k + v dt (cos th_k, sin th_k), th_{k+1} = th_k + w dt.
    th = heading + w * DT * np.arange(steps + 1)
    euler = pos[0] + np.vstack([[0, 0], np.cumsum(
        v * DT * np.column_stack([np.cos(th[:-1]), np.sin(th[:-1])]), axis=0)])
    np.testing.assert_allclose(pos, euler, atol=1e-4)
    np.testing.assert_allclose(_wrap(head - th), 0.0, atol=1e-4)
    # The closed-form arc of radius v / w. Euler uses the heading at the start of each step,
    # which lags the arc's mean heading over the step by w dt / 2, so after time T the two differ
    # by at most v |w| dt T / 2 (first order in dt).
    t = DT * np.arange(steps + 1)
    arc = pos[0] + (v / w) * np.column_stack([
        np.sin(heading + w * t) - np.sin(heading), np.cos(heading) - np.cos(heading + w * t)])
    tolerance = v * abs(w) * DT * t / 2 + 1e-4
    gap = np.hypot(*(pos - arc).T)
    assert np.all(gap <= tolerance), (gap, tolerance)
    assert gap[-1] > 0.25 * tolerance[-1]  # the bound is first-order tight, not vacuous


@pytest.mark.parametrize("action, like", [
    ((5.0, 0.0), (1.0, 0.0)),
    ((-1.0, 0.0), (0.0, 0.0)),
    ((0.5, 3.0), (0.5, 1.0)),
    ((0.5, -7.0), (0.5, -1.0)),
    ((1e6, -1e6), (1.0, -1.0)),
])
def test_out_of_range_actions_are_clipped(layout_env, action, like):
    clipped = layout_env(_open_plane(0.3), dt=DT)
    pos, head = _drive(clipped, action)
    reference = layout_env(_open_plane(0.3), dt=DT)
    ref_pos, ref_head = _drive(reference, like)
    np.testing.assert_allclose(pos, ref_pos, atol=1e-9)
    np.testing.assert_allclose(head, ref_head, atol=1e-9)
    # the velocity part of the observation reports the clipped command
    obs, *_ = clipped.step({"robot_0": np.asarray(action, dtype=np.float32)})
    vel = obs["robot_0"][clipped.obs_layout["velocity"]]
    np.testing.assert_allclose(vel, like, atol=1e-6)


def test_clipped_speed_distance(layout_env):
    env = layout_env(_open_plane(0.0), dt=DT)
    pos, _ = _drive(env, (5.0, 0.0))
    assert pos[-1, 0] - pos[0, 0] == pytest.approx(1.0, rel=0.02)  # v = 5 moves as v = 1
    env = layout_env(_open_plane(0.0), dt=DT)
    pos, _ = _drive(env, (-1.0, 0.0))
    assert np.abs(pos - pos[0]).max() < 1e-9  # v = -1 does not move
