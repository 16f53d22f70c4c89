"""RLlib PPO on uncertain-crowd: the new API stack, ``ParallelPettingZooEnv``, one module shared by
every robot.

The env goes in unmodified (``ParallelPettingZooEnv`` from ``ray.rllib.env.wrappers``); every
robot maps to the module ``"shared"``. Robots end at different times; when the last ones end in
one step, some terminated and some truncated, RLlib steps the env once more with ``{}``, which
the env accepts. Observations are normalised by the env (``normalize_obs=True``) with one
goal-distance scale for the training and the evaluation scenes.

Success in ``sensor_malfunction`` (20 robots, full FOV) after the default budget: not yet
measured (no learning run has been made with this script yet).

    .venv/bin/python examples/rllib_shared.py                                  # train, evaluate
    .venv/bin/python examples/rllib_shared.py --iterations 1 --batch-size 60 --eval-episodes 1
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass

import numpy as np
import ray
import torch
import tyro
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
from ray.rllib.utils.spaces.space_utils import unsquash_action
from ray.tune.registry import register_env

import uncertain_crowd

GOAL_SCALE_M = 17.0  # one goal-distance scale for every scene (sensor_malfunction: 16.97 m)


@dataclass
class Args:
    seed: int = 0
    scenario: str = "multi_scenario"
    n_robots: int = 10
    iterations: int = 200
    """PPO training iterations"""
    batch_size: int = 4_000
    """robot-transitions per iteration"""
    minibatch_size: int = 512
    epochs: int = 4
    hidden: int = 256
    env_runners: int = 0
    """sampling processes (0: sample in this process)"""
    num_cpus: int = 2
    """CPUs ray may use"""
    eval_episodes: int = 10
    """seeded episodes of sensor_malfunction after training"""


def make_env(scenario: str, n_robots: int | None = None) -> uncertain_crowd.UncertainCrowdEnv:
    kwargs = {} if n_robots is None else {"n_robots": n_robots}
    return uncertain_crowd.parallel_env(scenario=scenario, normalize_obs=True,
                                        max_goal_distance=GOAL_SCALE_M, **kwargs)


def evaluate(module, episodes: int, seed: int) -> Counter:
    """Outcomes of every robot-episode of ``sensor_malfunction``, deterministic actions (the
    module's mean, mapped onto the action box as RLlib's env runner does)."""
    env = make_env("sensor_malfunction")
    space = env.action_space("robot_0")
    dist_cls = module.get_inference_action_dist_cls()
    counts: Counter = Counter()
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        while env.agents:
            names = list(obs)
            with torch.no_grad():
                out = module.forward_inference({"obs": torch.from_numpy(
                    np.stack([obs[a] for a in names]))})
            mean = dist_cls.from_logits(out["action_dist_inputs"]).to_deterministic().sample()
            actions = [unsquash_action(a, space) for a in mean.numpy()]
            obs, _, _, _, infos = env.step(dict(zip(names, actions)))
            counts.update(uncertain_crowd.outcome_name(i["outcome_code"]) for i in infos.values()
                          if i["outcome_code"])
    return counts


def main(args: Args) -> None:
    ray.init(num_cpus=args.num_cpus, include_dashboard=False, log_to_driver=False)
    register_env("uncertain_crowd",
                 lambda cfg: ParallelPettingZooEnv(make_env(args.scenario, args.n_robots)))
    config = (
        PPOConfig()
        .environment("uncertain_crowd")
        .multi_agent(policies={"shared"},
                     policy_mapping_fn=lambda agent_id, episode, **kwargs: "shared")
        .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={
            "shared": RLModuleSpec(model_config={"fcnet_hiddens": [args.hidden, args.hidden]})}))
        .env_runners(num_env_runners=args.env_runners)
        .training(train_batch_size_per_learner=args.batch_size,
                  minibatch_size=args.minibatch_size, num_epochs=args.epochs)
        .debugging(seed=args.seed)
    )
    algo = config.build_algo()
    start = time.perf_counter()
    for it in range(args.iterations):
        result = algo.train()
        runners = result["env_runners"]
        print(f"iteration {it + 1}: {runners.get('num_env_steps_sampled_lifetime', 0)} env steps, "
              f"episode return {runners.get('episode_return_mean', float('nan')):.1f}, "
              f"{time.perf_counter() - start:.0f} s")
    minutes = (time.perf_counter() - start) / 60
    counts = evaluate(algo.get_module("shared"), args.eval_episodes, seed=10_000 + args.seed)
    algo.stop()
    ray.shutdown()
    n = max(sum(counts.values()), 1)
    print(f"trained {args.iterations} iterations in {minutes:.1f} min; sensor_malfunction over "
          f"{n} robot-episodes: " + ", ".join(f"{k} {counts[k] / n:.1%}"
                                              for k in ("success", "collision", "stuck")))


if __name__ == "__main__":
    main(tyro.cli(Args))
