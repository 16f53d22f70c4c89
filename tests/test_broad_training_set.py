"""``multi_scenario``'s ``broad`` training set: its six members with their options, none of the
study's generalisation families, and the study's ``*_broad`` variants paired with each other
(its env runs in its spaces: ``test_hazards``)."""

from __future__ import annotations

import numpy as np
from test_hazards import members_drawn

from trainers.study.config import GENERALISATION, VARIANTS, baseline_for
from uncertain_crowd.scenarios import make_scenario
from uncertain_crowd.scenarios.multi_scenario import TRAINING_SETS


def test_broad_set_draws_its_members_with_their_options() -> None:
    drawn = members_drawn(make_scenario("multi_scenario", 10, training_set="broad"), 180)
    assert sorted(drawn) == sorted(["random", "random_obstacles", "circle", "crossing",
                                    "corridor", "doorway"])
    assert all(15 <= len(v) <= 45 for v in drawn.values())  # equal parts: 30 each, std 5.0
    assert all(len(x.dynamic_obstacles) == 2 and x.dynamic_obstacles[0].motion == "random_walk"
               for x in drawn["random"])
    assert all(len(x.obstacles) == 14 for x in drawn["random_obstacles"])
    for x in drawn["corridor"]:  # 1.5 m wide: walls at y = +-0.75 m
        ys = [abs(p[1]) for w in x.walls for p in (w.start, w.end)]
        assert np.isclose(max(ys), 0.75) and np.isclose(min(ys), 0.75)
    # no member has a dynamic obstacle but the walkers of `random`
    assert all(not x.dynamic_obstacles for name, v in drawn.items() if name != "random"
               for x in v)
    for layouts in drawn.values():  # every start inside the layout's bounds
        for x in layouts:
            x0, y0, x1, y1 = x.bounds
            assert ((x.starts[:, 0] > x0) & (x.starts[:, 0] < x1) & (x.starts[:, 1] > y0)
                    & (x.starts[:, 1] < y1)).all()


def test_broad_set_holds_no_generalisation_family() -> None:
    held_out = {scenario for scenario, _ in GENERALISATION.values()} - {"random"}
    assert held_out and not held_out & set(TRAINING_SETS["broad"])
    # the generalisation set's crowd is `random` at five times the training density; the broad
    # set's `random` keeps the env's density (10 robots in 10 m)
    crowd = GENERALISATION["crowd"][1]
    density = crowd["n_robots"] / crowd["world_size"] ** 2
    options = TRAINING_SETS["broad"]["random"]
    assert "n_robots" not in options and "world_size" not in options
    assert density >= 4 * 10 / 10.0 ** 2


def test_broad_variants_pair_with_each_other() -> None:
    assert VARIANTS["baseline_broad"]["env_options"] == {"training_set": "broad"}
    assert baseline_for("uncertainty_fault_aug_broad") == "baseline_broad"
    assert VARIANTS["baseline_aug_broad"]["fault_augmentation"] == ("fill", "noise")
    fault_aware = {k: v for k, v in VARIANTS["uncertainty_fault_aug_broad"].items()
                   if k != "env_options"}
    assert fault_aware == VARIANTS["uncertainty_fault_aug"]

