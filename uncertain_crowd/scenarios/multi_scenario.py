"""``multi_scenario``: Long et al. 2018's multi-scenario training mix, one member per reset."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uncertain_crowd.core.layout import Layout
from uncertain_crowd.scenarios.base import (
    Scenario,
    ScenarioError,
    list_scenarios,
    make_scenario,
    register_scenario,
)
from uncertain_crowd.validation import check_choice, check_real, shown

TRAINING_SCENARIOS = ("random", "random_obstacles", "circle", "crossing", "corridor")
#: named training sets: member -> its options (members in equal parts)
TRAINING_SETS: dict[str, dict[str, dict[str, Any]]] = {
    # Long et al. 2018's set, the paper's (section V-A): the ablation of "hazards"
    "paper": {name: {} for name in TRAINING_SCENARIOS},
    # training in which uncertainty goes with danger
    "hazards": {
        "random": {"n_walkers": 4},  # non-reactive random walkers (0.25 m, 0.5 m/s, 0.3 rad)
        "random_obstacles": {"obstacle_noise_std": 0.3},  # obstacles with perception noise
        "circle": {},
        "crossing": {},
        "corridor": {},
        "doorway": {},  # one door 0.5-1.0 m wide, crossed from both sides
    },
    # a broader set: more kinds of place (a doorway, a narrower corridor, twice the clutter, a
    # few walkers), none of the generalisation set's families (pillar rooms, offices, cluttered
    # corridors, five times the robot density)
    "broad": {
        "random": {"n_walkers": 2},
        "random_obstacles": {"n_obstacles": 14},
        "circle": {},
        "crossing": {},
        "corridor": {"width": 1.5},
        "doorway": {},
    },
}


@register_scenario("multi_scenario")
@dataclass
class MultiScenario(Scenario):
    """Each reset draws one member scenario from the env's generator and builds it.

    ``training_set`` names the members and their options (:data:`TRAINING_SETS`): ``"paper"``
    (default) is the training set of Long et al. 2018 that the paper uses, in equal parts:
    ``random``, ``random_obstacles``, ``circle``, ``crossing``, ``corridor`` (no dynamic obstacle,
    no perception noise). ``"hazards"`` is a set in which uncertainty goes with danger (issue
    11): ``random`` with 4 non-reactive random walkers, ``random_obstacles`` with perception
    noise (std 0.3 m), ``circle``, ``crossing``, ``corridor`` and ``doorway`` (a door 0.5-1.0 m
    wide), in equal parts. Neither holds the encounter's straight-line obstacle, so the
    encounter stays unseen in training.

    ``weights`` (default None: the set's members in equal parts) maps member names to
    non-negative weights (a dict, or a tuple of (name, weight) pairs) and replaces the set's
    members. A member of weight 0 is never drawn. Any registered scenario but
    ``multi_scenario`` may be a member. Every member is built with the same ``n_robots``
    (default 10), since the env's agent list is fixed; ``member_options`` gives options to
    members by name, e.g. ``{"circle": {"radius": 4.0}}``, on top of the set's (an option named
    in both takes ``member_options``'s value). The time limit is the drawn member's.

    After each build, ``last_member`` holds the name of the member drawn.
    """

    n_robots: int = 10
    training_set: str = "paper"
    weights: Mapping[str, float] | tuple[tuple[str, float], ...] | None = None
    member_options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        super().__post_init__()
        self.training_set = check_choice("training_set", self.training_set, tuple(TRAINING_SETS),
                                         error=ScenarioError, context=self.name)
        members = TRAINING_SETS[self.training_set]
        if self.weights is None:
            self.weights = tuple((name, 1.0) for name in members)
        valid = [s for s in list_scenarios() if s != self.name]
        try:
            pairs = list(self.weights.items() if isinstance(self.weights, Mapping)
                         else self.weights)
            pairs = [(str(name), weight) for name, weight in pairs]
        except (TypeError, ValueError):
            raise ScenarioError(
                f"{self.name}: weights must be a dict name -> weight or (name, weight) pairs, "
                f"got {shown(self.weights)}"
            ) from None
        names = [name for name, _ in pairs]
        unknown = sorted(set(names) - set(valid))
        if unknown:
            raise ScenarioError(
                f"{self.name}: unknown member scenario(s) {unknown} in weights; valid members: "
                f"{valid}"
            )
        if len(set(names)) != len(names):
            raise ScenarioError(f"{self.name}: a member is named twice in weights: {names}")
        w = np.array([check_real(f"weights[{name!r}]", weight, 0.0, error=ScenarioError,
                                 context=self.name) for name, weight in pairs])
        if not len(w) or not 0 < w.sum() < np.inf:
            raise ScenarioError(
                f"{self.name}: weights must be >= 0, not all 0, with a finite sum, got "
                f"{shown(dict(pairs))}"
            )
        if not isinstance(self.member_options, Mapping) or not all(
                isinstance(o, Mapping) for o in self.member_options.values()):
            raise ScenarioError(
                f"{self.name}: member_options must be a dict member name -> dict of options, "
                f"got {shown(self.member_options)}"
            )
        stray = sorted(set(self.member_options) - set(names))
        if stray:
            raise ScenarioError(
                f"{self.name}: member_options for {stray}, which are not members; members: {names}"
            )
        self.member_names = names
        self.probabilities = w / w.sum()
        self.members: dict[str, Scenario] = {}
        for name in names:
            opts = {**members.get(name, {}), **self.member_options.get(name, {})}
            if "n_robots" in opts:
                raise ScenarioError(
                    f"{self.name}: member_options[{name!r}] sets n_robots; every member has "
                    f"multi_scenario's n_robots ({self.n_robots})"
                )
            try:
                self.members[name] = make_scenario(name, self.n_robots, **opts)
            except ScenarioError as err:
                raise ScenarioError(f"{self.name}: member {name!r}: {err}") from None
        self.last_member: str | None = None

    def extent(self, robot_radius: float) -> tuple[float, float, float, float]:
        """The smallest region that holds every member's extent."""
        boxes = np.array([self.members[name].extent(robot_radius) for name in self.member_names
                          if self.probabilities[self.member_names.index(name)] > 0])
        return (float(boxes[:, 0].min()), float(boxes[:, 1].min()), float(boxes[:, 2].max()),
                float(boxes[:, 3].max()))

    def build(self, rng: np.random.Generator, robot_radius: float) -> Layout:
        name = self.member_names[int(rng.choice(len(self.member_names), p=self.probabilities))]
        self.last_member = name
        try:
            return self.members[name].build(rng, robot_radius)
        except ScenarioError as err:
            raise ScenarioError(f"{self.name}: member {name!r}: {err}") from None
