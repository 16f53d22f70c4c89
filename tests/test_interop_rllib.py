"""RLlib over the env, unmodified: ``ParallelPettingZooEnv``, and one PPO training iteration on
the new API stack with one module shared by every robot.

``ParallelPettingZooEnv`` sets ``"__all__"`` to ``all(...)`` of the dict it gets: when the last
robots end in one step, some terminated and some truncated, both are False and RLlib steps once
more with ``{}``; the env then returns five empty dicts, and ``all([])`` ends the episode.
"""

from __future__ import annotations

import numpy as np
import pytest
import ray
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
from ray.tune.registry import register_env

import uncertain_crowd

ENV_NAME = "uncertain_crowd_test"


def make_env(config: dict | None = None) -> ParallelPettingZooEnv:
    kwargs = {"scenario": "random", "n_robots": 3, "max_cycles": 25, "normalize_obs": True,
              **(config or {})}
    return ParallelPettingZooEnv(uncertain_crowd.parallel_env(**kwargs))


def test_a_mixed_last_step_then_the_extra_empty_step() -> None:
    """On a 2 m circle robot_0 drives at 1 m/s to its goal 4 m away and arrives in step 39
    (terminated); with a 39-step limit the two others, standing still, are truncated in that
    same step. Neither flag of ``__all__`` is set; RLlib's extra ``step({})`` ends the episode."""
    env = make_env({"scenario": "circle", "max_cycles": 39, "normalize_obs": False})
    env.reset(seed=0)
    speeds = {"robot_0": [1.0, 0.0], "robot_1": [0.0, 0.0], "robot_2": [0.0, 0.0]}
    for _ in range(39):
        live = list(env.par_env.agents)
        obs, rewards, terms, truncs, infos = env.step(
            {a: np.array(speeds[a], np.float32) for a in live})
        assert set(obs) == set(live) and set(terms) == set(live) | {"__all__"}
    assert env.par_env.agents == []
    assert terms == {"robot_0": True, "robot_1": False, "robot_2": False, "__all__": False}
    assert truncs == {"robot_0": False, "robot_1": True, "robot_2": True, "__all__": False}
    obs, rewards, terms, truncs, infos = env.step({})
    assert obs == rewards == infos == {} and terms["__all__"] and truncs["__all__"]


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_ppo_one_iteration_with_one_shared_module(local_ray) -> None:
    register_env(ENV_NAME, make_env)
    config = (
        PPOConfig()
        .environment(ENV_NAME)
        .multi_agent(policies={"shared"},
                     policy_mapping_fn=lambda agent_id, episode, **kwargs: "shared")
        .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={
            "shared": RLModuleSpec(model_config={"fcnet_hiddens": [16]})}))
        .env_runners(num_env_runners=0, rollout_fragment_length=60)
        .training(train_batch_size_per_learner=60, minibatch_size=30, num_epochs=1)
        .debugging(seed=0)
    )
    algo = config.build_algo()
    try:
        before = algo.get_module("shared").get_state()
        result = algo.train()
        after = algo.get_module("shared").get_state()
    finally:
        algo.stop()
    assert result["env_runners"]["num_env_steps_sampled"] >= 60
    assert result["env_runners"]["num_episodes"] >= 1  # 25-step episodes: at least two ended
    assert set(result["env_runners"]["agent_episode_returns_mean"]) <= {
        "robot_0", "robot_1", "robot_2"}
    assert "shared" in result["learners"]
    changed = [k for k in before if not np.array_equal(before[k], after[k])]
    assert changed  # the shared module was updated
    assert all(np.all(np.isfinite(after[k])) for k in after)
