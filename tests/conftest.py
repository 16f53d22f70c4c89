"""Shared fixtures: an env over a hand-made :class:`~uncertain_crowd.core.layout.Layout`."""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from uncertain_crowd.core.layout import Layout
from uncertain_crowd.env import UncertainCrowdEnv
from uncertain_crowd.scenarios import Scenario, ScenarioError, register_scenario

FIXED_LAYOUT_SCENARIO = "_test_fixed_layout"


@register_scenario(FIXED_LAYOUT_SCENARIO)
@dataclass
class FixedLayout(Scenario):
    """A test scenario that builds the same given layout for every seed."""

    layout: Layout | None = None

    def __post_init__(self) -> None:
        if self.layout is None:
            raise ScenarioError(f"scenario {FIXED_LAYOUT_SCENARIO!r} needs layout=Layout(...)")
        self.n_robots = self.layout.n_robots
        super().__post_init__()

    def build(self, rng: np.random.Generator, robot_radius: float) -> Layout:
        return copy.deepcopy(self.layout)


@pytest.fixture
def layout_env() -> Iterator[Callable[..., UncertainCrowdEnv]]:
    """Factory: ``layout_env(layout, **env_kwargs)`` gives an env over ``layout``, already reset."""
    envs: list[UncertainCrowdEnv] = []

    def make(layout: Layout, **kwargs: Any) -> UncertainCrowdEnv:
        env = UncertainCrowdEnv(FIXED_LAYOUT_SCENARIO, layout=layout, **kwargs)
        env.reset(seed=0)
        envs.append(env)
        return env

    yield make
    for env in envs:
        env.close()


@pytest.fixture
def one_torch_thread():
    """torch on one thread for the test, as the MARL clients are run (restored after)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
