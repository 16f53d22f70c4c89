"""TorchRL's ``PettingZooWrapper`` over the env, unmodified: specs, a long rollout in which robots
end at different times, the reset after all have ended, and a collector.

``use_mask=True, done_on_any=False`` is the set-up for robots that end one by one:
TorchRL keeps every robot in its ``"robot"`` group, marks ended ones in
``("robot", "mask")``, sends them actions anyway (the env ignores those), and resets the env only
when every robot has ended. The info layout is fixed at the first reset, so the env's infos must
be one numeric schema (``outcome_code``, no strings).
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest
import torch
from tensordict.nn import TensorDictModule
from torchrl.collectors import Collector
from torchrl.envs.libs.pettingzoo import PettingZooWrapper
from torchrl.envs.utils import check_env_specs

import uncertain_crowd
from uncertain_crowd.env import INFO_KEYS, OUTCOME_CODES

# TorchRL 0.15 registers the policy's transforms on the env unless told not to; 0.11
# (BenchMARL's) has no such option
COLLECTOR_OPTIONS = ({"auto_register_policy_transforms": False}
                     if "auto_register_policy_transforms" in inspect.signature(Collector).parameters
                     else {})

# three robots on a 2 m circle, goals antipodal, no robot on another's path: robot_0 drives at
# 1 m/s and arrives after ~4 m (step 39), robot_1 at 0.5 m/s (step 79), robot_2 stands still and
# is truncated at the time limit (step 120)
CIRCLE = {"scenario": "circle", "n_robots": 3, "max_cycles": 120}
SPEEDS = torch.tensor([[1.0, 0.0], [0.5, 0.0], [0.0, 0.0]])


pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py


def make_env(**kwargs) -> PettingZooWrapper:
    env = uncertain_crowd.parallel_env(**{**CIRCLE, **kwargs})
    return PettingZooWrapper(env, use_mask=True, done_on_any=False)


def fixed_speeds(td):
    """A policy: every robot of the group, ended ones included, gets its row of SPEEDS."""
    td["robot", "action"] = SPEEDS.clone()
    return td


def test_check_env_specs() -> None:
    env = make_env()
    assert env.group_map == {"robot": ["robot_0", "robot_1", "robot_2"]}
    check_env_specs(env, seed=0)
    obs_spec = env.observation_spec["robot", "observation"]
    assert obs_spec.shape == (3, 184)
    assert torch.isfinite(obs_spec.space.high).all()  # finite bounds (the goal distance too)
    assert set(env.observation_spec["robot", "info"].keys()) == set(INFO_KEYS)


def test_rollout_of_300_steps_robots_ending_one_by_one() -> None:
    """Robots end at steps 39, 79 and 120, the env resets once all have ended (twice in 300
    steps), and every output matches the raw env stepped with the same actions."""
    env = make_env()
    env.set_seed(0)
    td = env.rollout(300, fixed_speeds, break_when_any_done=False)
    assert td.batch_size == (300,)
    alive = td["next", "robot", "mask"]  # (300, 3): still in its episode after the step
    done = td["next", "robot", "done"].squeeze(-1)
    # each robot's last step, in the first episode: three different steps
    first = alive[:120]
    ends = [int(first[:, i].long().argmin()) for i in range(3)]
    assert ends[0] < ends[1] < ends[2] == 119
    for i, end in enumerate(ends):
        assert done[end, i] and first[:end, i].all() and not first[end:, i].any()
    codes = td["next", "robot", "info", "outcome_code"]
    assert [int(codes[end, i]) for i, end in enumerate(ends)] == [
        OUTCOME_CODES["success"], OUTCOME_CODES["success"], OUTCOME_CODES["stuck"]]
    # the whole env is done when the last robot ended, then a reset brings every robot back
    env_done = td["next", "done"].squeeze(-1).nonzero().squeeze(-1).tolist()
    assert env_done == [119, 239]
    assert td["robot", "mask"][120].all() and td["robot", "mask"][240].all()
    # the same as the raw env (ended robots get no action there)
    raw = uncertain_crowd.parallel_env(**CIRCLE)
    obs, _ = raw.reset(seed=0)
    first = np.stack(list(obs.values()))
    np.testing.assert_array_equal(td["robot", "observation"][0].numpy(), first)
    for t in range(120):
        obs, rewards, *_ = raw.step({a: SPEEDS[int(a[-1])].numpy() for a in raw.agents})
        for a in obs:
            i = int(a[-1])
            assert td["next", "robot", "reward"][t, i, 0].item() == pytest.approx(rewards[a])
            np.testing.assert_array_equal(td["next", "robot", "observation"][t, i].numpy(), obs[a])


def test_outcome_infos_rollout() -> None:
    """``infos="outcome"`` (the leaner schema for TorchRL): the info spec holds the outcome code
    only, and the 300-step rollout gives the same outcomes, rewards and masks as the full one."""
    full, slim = (make_env(infos=schema) for schema in ("full", "outcome"))
    assert set(slim.observation_spec["robot", "info"].keys()) == {"outcome_code"}
    tds = []
    for env in (full, slim):
        env.set_seed(0)
        tds.append(env.rollout(300, fixed_speeds, break_when_any_done=False))
    for key in (("next", "robot", "info", "outcome_code"), ("next", "robot", "reward"),
                ("next", "robot", "mask"), ("next", "robot", "observation")):
        assert torch.equal(tds[0][key], tds[1][key]), key


def test_collector_with_a_shared_policy() -> None:
    """A ``Collector`` over a shared MLP policy (one network for every robot) runs across the
    ends of robots and episodes."""
    env = make_env(scenario="random", n_robots=4, max_cycles=40)
    net = torch.nn.Sequential(torch.nn.Linear(184, 16), torch.nn.Tanh(), torch.nn.Linear(16, 2),
                              torch.nn.Sigmoid())
    policy = TensorDictModule(net, in_keys=[("robot", "observation")],
                              out_keys=[("robot", "action")])
    collector = Collector(env, policy, frames_per_batch=50, total_frames=150,
                          **COLLECTOR_OPTIONS)
    batches = list(collector)
    collector.shutdown()
    assert len(batches) == 3
    for batch in batches:
        assert batch["robot", "action"].shape == (50, 4, 2)
        assert torch.isfinite(batch["next", "robot", "observation"]).all()
    episodes = torch.cat([b["next", "done"].flatten() for b in batches]).sum()
    assert episodes >= 3  # 150 steps of a 40-step limit: the collector reset the env
