"""Every controller of ``policies`` under every wrapper stack reads what it means to read.

A policy reads the observation it is given with the layout of the env it is given (the
outermost wrapper's): ``ScanHistory`` puts the history first, so a policy that sliced with the
raw env's layout read scan beams as its goal (``GoalSeeker`` did). The checks, per controller,
flat and dict observations:

- ``ScanHistory`` adds a history and changes nothing else: under ``ScanHistory(S)`` a policy
  acts exactly as under ``S``, for every stack ``S``;
- sensor wrappers set to change nothing (no noise, a field of view of 360 deg) give the actions
  of the raw env;
- privileged controllers (ORCA, social force) do not read the LiDAR: the same actions under
  every stack;
- the learned policies read every beam: noise and a narrower field of view do change their
  actions (so the stacks above do reach what they read).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

import uncertain_crowd
from policies import GoalSeeker, Policy
from policies.factory import CLASSICAL_POLICIES, make_classical_policy
from uncertain_crowd.wrappers import LidarNoise, ScanHistory, SensorMalfunction

N_STEPS = 30
ENV = {"scenario": "random_obstacles", "n_robots": 4, "n_obstacles": 4}


def _noise(env):
    return LidarNoise(env, std=0.05, dropout=0.1)


def _fov(env):
    return SensorMalfunction(env, 90.0)


STACKS: dict[str, Callable] = {
    "raw": lambda env: env,
    "SensorMalfunction": _fov,
    "LidarNoise": _noise,
    "SensorMalfunction(LidarNoise)": lambda env: _fov(_noise(env)),
    "ScanHistory": lambda env: ScanHistory(env, 3),
    "ScanHistory(SensorMalfunction(LidarNoise))": lambda env: ScanHistory(_fov(_noise(env)), 3),
    # sensor wrappers that change nothing
    "LidarNoise(std=0)": lambda env: LidarNoise(env, std=0.0),
    "SensorMalfunction(360)": lambda env: SensorMalfunction(env, 360.0),
}
INNER_OF_HISTORY = {"ScanHistory": "raw",
                    "ScanHistory(SensorMalfunction(LidarNoise))": "SensorMalfunction(LidarNoise)"}
UNCHANGED = ("LidarNoise(std=0)", "SensorMalfunction(360)")


def learned_policy(kind: str) -> Policy:
    """A small untrained SAC actor (seeded weights) behind ``LearnedPolicy``."""
    import torch

    from policies import LearnedPolicy
    from policies.actors import make_actor
    from policies.predictor import UncertaintyPredictor

    torch.manual_seed(0)
    config = {"conv_channels": 4, "fc_sizes": (16, 8)}
    if kind == "baseline":
        return LearnedPolicy(make_actor("baseline", **config))
    predictor = UncertaintyPredictor(hidden_size=8, num_layers=1)
    return LearnedPolicy(make_actor("uncertainty", sigma_lo=0.01, sigma_hi=0.5, **config),
                         predictor)


# every controller: the classical ones by their factory names, and both learned actors
CONTROLLERS: dict[str, Callable[[], Policy]] = {
    **{name: (lambda name=name: make_classical_policy(name)) for name in CLASSICAL_POLICIES},
    "learned_baseline": lambda: learned_policy("baseline"),
    "learned_uncertainty": lambda: learned_policy("uncertainty"),
}

# the controllers that read privileged state, not their observation (the learned ones never do)
PRIVILEGED = [name for name in CLASSICAL_POLICIES if make_classical_policy(name).privileged]


def actions_of(make_policy: Callable[[], Policy], stack: str, obs_format: str) -> list[dict]:
    """The actions of one seeded episode of ``N_STEPS`` steps (copies), step by step."""
    env = STACKS[stack](uncertain_crowd.parallel_env(**ENV, obs_format=obs_format))
    policy = make_policy()
    obs, _ = env.reset(seed=3)
    policy.reset(env, 3)
    trace = []
    for _ in range(N_STEPS):
        if not env.agents:
            break
        actions = policy.act(obs, env)
        assert sorted(actions) == sorted(env.agents), stack
        trace.append({a: np.array(v, copy=True) for a, v in actions.items()})
        obs, *_ = env.step(actions)
    return trace


def same(x: list[dict], y: list[dict]) -> bool:
    return len(x) == len(y) and all(
        list(a) == list(b) and all(np.array_equal(a[k], b[k]) for k in a) for a, b in zip(x, y))


def first_difference(x: list[dict], y: list[dict]) -> str:
    for t, (a, b) in enumerate(zip(x, y)):
        for k in a:
            if k not in b or not np.array_equal(a[k], b[k]):
                return f"step {t}, {k}: {a[k]} vs {b.get(k)}"
    return f"lengths {len(x)} vs {len(y)}"


@pytest.fixture(scope="module")
def traces() -> dict[tuple[str, str, str], list[dict]]:
    """Actions of every controller under every stack, flat and dict, computed once."""
    return {(c, s, f): actions_of(make, s, f) for c, make in CONTROLLERS.items()
            for s in STACKS for f in ("flat", "dict")}


@pytest.mark.parametrize("obs_format", ["flat", "dict"])
@pytest.mark.parametrize("controller", list(CONTROLLERS))
def test_scan_history_changes_no_action(traces, controller: str, obs_format: str) -> None:
    for stack, inner in INNER_OF_HISTORY.items():
        a, b = traces[controller, stack, obs_format], traces[controller, inner, obs_format]
        assert len(a) >= 10
        assert same(a, b), f"{controller} under {stack} vs {inner}: {first_difference(a, b)}"


@pytest.mark.parametrize("obs_format", ["flat", "dict"])
@pytest.mark.parametrize("controller", list(CONTROLLERS))
def test_wrappers_that_change_nothing_change_no_action(traces, controller: str,
                                                       obs_format: str) -> None:
    raw = traces[controller, "raw", obs_format]
    for stack in UNCHANGED:
        a = traces[controller, stack, obs_format]
        assert same(a, raw), f"{controller} under {stack}: {first_difference(a, raw)}"


@pytest.mark.parametrize("obs_format", ["flat", "dict"])
@pytest.mark.parametrize("controller", PRIVILEGED)
def test_privileged_controllers_act_alike_under_every_stack(traces, controller: str,
                                                            obs_format: str) -> None:
    raw = traces[controller, "raw", obs_format]
    for stack in STACKS:
        a = traces[controller, stack, obs_format]
        assert same(a, raw), f"{controller} under {stack}: {first_difference(a, raw)}"


@pytest.mark.parametrize("controller", ["learned_baseline", "learned_uncertainty"])
def test_sensor_wrappers_reach_what_the_learned_policies_read(traces, controller: str) -> None:
    raw = traces[controller, "raw", "flat"]
    for stack in ("SensorMalfunction", "LidarNoise", "ScanHistory(SensorMalfunction(LidarNoise))"):
        assert not same(traces[controller, stack, "flat"], raw), stack


def test_flat_and_dict_observations_give_the_same_actions(traces) -> None:
    for controller in CONTROLLERS:
        for stack in STACKS:
            a, b = traces[controller, stack, "flat"], traces[controller, stack, "dict"]
            assert same(a, b), f"{controller} under {stack}: {first_difference(a, b)}"


def test_goal_seeker_reads_the_goal_under_scan_history() -> None:
    """The worked case of the bug: one robot facing its goal 2 m ahead at a bearing of 0.5 rad
    turns towards it, w = turn_gain * bearing = 1.5 * 0.5 = 0.75 rad/s (nothing near), under
    ScanHistory too; read with the raw layout, the 'goal' was two beams of the oldest scan."""
    env = ScanHistory(uncertain_crowd.parallel_env(scenario="random", n_robots=1), 2)
    env.reset(seed=0)
    layout = env.obs_layout
    obs = np.zeros(max(s.stop for s in layout.values()), np.float32)
    obs[layout["scan_history"]] = 4.0
    obs[layout["scan"]] = 4.0
    obs[layout["goal"]] = (2.0, 0.5)
    action = GoalSeeker().act({"robot_0": obs}, env)["robot_0"]
    np.testing.assert_allclose(action, [np.cos(0.5), 0.75], rtol=1e-6)


def test_a_flat_observation_of_another_size_is_an_error() -> None:
    env = uncertain_crowd.parallel_env(scenario="random", n_robots=1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"do not match the env's obs_layout \(184 floats"):
        GoalSeeker().act({"robot_0": np.zeros(3 * 184, np.float32)}, env)
