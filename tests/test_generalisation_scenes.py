"""The generalisation set's scenes: placements clear for many seeds, a straight route through
each office's doors, no training set drawing them, clear errors for bad options."""

from __future__ import annotations

import numpy as np
import pytest

from uncertain_crowd.scenarios import ScenarioError, make_scenario
from uncertain_crowd.scenarios.multi_scenario import TRAINING_SETS

R = 0.12
SCENES = ("pillar_room", "office", "cluttered_corridor")


def crosses(p, q, a, b) -> bool:
    # segments pq and ab intersect (proper crossing)
    def side(u, v, w):
        return np.sign((v[0] - u[0]) * (w[1] - u[1]) - (v[1] - u[1]) * (w[0] - u[0]))
    return side(p, q, a) != side(p, q, b) and side(a, b, p) != side(a, b, q)


@pytest.mark.parametrize("name", SCENES)
def test_starts_and_goals_are_clear_for_many_seeds(name):
    from test_scenarios import check_clear

    scene = make_scenario(name)
    for seed in range(40):
        check_clear(scene.build(np.random.default_rng(seed), R))


def test_every_office_route_passes_both_doors_in_a_straight_line():
    scene = make_scenario("office")
    for seed in range(20):
        layout = scene.build(np.random.default_rng(seed), R)
        for start, goal in zip(layout.starts[:, :2], layout.goals):
            hit = [w for w in layout.walls if crosses(start, goal, w.start, w.end)]
            assert hit == [], f"seed {seed}: {start} -> {goal} crosses {hit}"
            assert np.sign(start[1]) == -np.sign(goal[1])  # across the corridor


def test_no_training_set_draws_them():
    for members in TRAINING_SETS.values():
        assert not set(SCENES) & set(members)


def test_bad_options_are_named():
    with pytest.raises(ScenarioError, match="door up to 3.5 m wide does not fit a room 3.0 m"):
        make_scenario("office", door_width=(1.0, 3.5))
    with pytest.raises(ScenarioError, match="two zones of 8.0 m leave nothing"):
        make_scenario("cluttered_corridor", zone=8.0)
    with pytest.raises(ScenarioError, match="room_size"):
        make_scenario("pillar_room", room_size=(-1.0, 5.0))
