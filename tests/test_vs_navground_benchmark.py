"""``benchmarks/vs_navground.py``: both sides of the comparison build the configuration they
claim (the same number of agents, density and LiDAR) and step it (navground-learning is in the
``test`` extra)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from script_loading import load_script

ROOT = Path(__file__).resolve().parents[1]
vs_navground = load_script(ROOT / "benchmarks" / "vs_navground.py")


@pytest.mark.parametrize("n", [4, 20])
def test_navground_side_has_n_agents_and_a_180_beam_lidar_of_4_m(n):
    env = vs_navground.navground_env(n)
    obs, _ = env.reset(seed=0)
    assert len(env.agents) == n
    agent = env._agents[env.agents[0]]  # navground-learning's record of an agent
    (lidar,) = agent.sensors
    assert (lidar.resolution, lidar.range) == (vs_navground.RAYS, pytest.approx(vs_navground.RANGE))
    assert (lidar.start_angle, lidar.field_of_view) == (pytest.approx(-np.pi / 2, abs=1e-6),
                                                        pytest.approx(np.pi, abs=1e-6))
    assert agent.navground.radius == pytest.approx(0.12)
    assert agent.navground.kinematics.max_speed == pytest.approx(1.0)
    # the flat observation: the 180 beams, the target's direction and distance, the velocity
    assert env.observation_space(env.agents[0]).shape[0] >= vs_navground.RAYS + 3
    assert all(np.all(np.isfinite(o)) for o in obs.values())


def test_navground_side_steps_and_counts_agent_steps():
    assert vs_navground.navground_rate(4, seconds=0.05) > 0
