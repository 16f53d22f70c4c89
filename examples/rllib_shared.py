"""RLlib PPO or SAC on uncertain-crowd: the new API stack, ``ParallelPettingZooEnv``, one module
shared by every robot.

The env goes in unmodified (``ParallelPettingZooEnv`` from ``ray.rllib.env.wrappers``); every
robot maps to the module ``"shared"``. Robots end at different times; when the last ones end in
one step, some terminated and some truncated, RLlib steps the env once more with ``{}``, which
the env accepts. Observations are normalised by the env (``normalize_obs=True``) with one
goal-distance scale for the training and the evaluation scenes.

``--algo sac`` trains RLlib's SAC instead (``SACConfig``, the same ``multi_agent`` mapping onto
``"shared"``, the same ``--hidden`` layers for the actor and both critics). Every robot's
transitions go into one ``MultiAgentEpisodeReplayBuffer`` (uniform replay, ``--replay-capacity``
env steps); the buffer indexes them by module, so each gradient step draws ``--sac-batch-size``
robot-transitions from all robots alike. RLlib's SAC samples one env step (per env runner) and
makes one gradient step after it, once ``--learning-starts`` env steps have been sampled; an
iteration is ``--sac-steps-per-iteration`` env steps. ``--lr`` (3e-4, SB3's and CleanRL's
value) replaces RLlib's default learning rates for PPO (5e-5) and for SAC's actor (3e-5). The
evaluation takes SAC's deterministic action as tanh of the Gaussian's mean (RLlib's
``TorchSquashedGaussian.to_deterministic()`` returns the mean before tanh).

SAC, seed 0, the defaults, 20 robots, full FOV, 1,000 robot-episodes, one thread of a 2-core
Intel Xeon shared with other jobs:
Repeatability: ``ParallelPettingZooEnv`` orders the robots through a ``set``, whose order
changes with Python's hash seed, so runs of one ``--seed`` differ from the first env step unless
``PYTHONHASHSEED`` is fixed too (e.g. ``PYTHONHASHSEED=0``); with it fixed the sampling repeats,
and two tiny runs still drifted apart in training (not investigated). The runs below were made
without it.

Measured (results/examples/rllib_sac_seed0.json): 13.9 % success in sensor_malfunction after 42 min
(61.1 % collision), and with ``--minutes 70`` (another run of seed 0; RLlib's runs do not repeat
exactly):
Measured (results/examples/rllib_sac70_seed0.json): 76.7 % success in
sensor_malfunction after 70 min (23.3 % collision). RLlib's SAC makes the same env and
gradient steps as CleanRL's (``examples/cleanrl_sac.py``: 93.8 % after 30 min) at about a sixth
of its speed (18,000 env steps in 42 min), most of it in RLlib's learner and episode replay
buffer (results/examples/README.md). PPO, the same set-up:
Measured (results/examples/rllib_ppo_seed0.json): 3.4 % success in sensor_malfunction after 40 min
(82.8 % stuck), while the return of its stochastic training episodes (10 robots, summed) rose
from -179 to about +100: the stochastic policy arrives, its mean (the deterministic action,
clipped to the action box) mostly stops short.
That run used RLlib's GAE lambda 1.0 and its clip of 10 on each squared value error (which
leaves errors above 3.2 without gradient, with returns of +-20 here); the example's PPO now
uses lambda 0.95 and no clipping, as SB3 and CleanRL do. A run with these (``PYTHONHASHSEED=0``,
``--eval-sampled``) read 2 / 0 / 0 % deterministic and 1 / 0 / 0 % sampled at 5, 10 and 15 min
and was stopped there to free the core. What stopped PPO is the robots circling beside their
goals (results/quick_preset/README.md); with the env's heading shaping (``--heading-shaping
0.5``, a reward term that pays turns towards the goal; ``PYTHONHASHSEED=0 ... --minutes 30
--eval-episodes 20 --eval-sampled``, 400 robot-episodes):
Measured (results/examples/rllib_ppo_hs05_seed0.json): 93.5 % success in
sensor_malfunction after 30 min (6.5 % collision, 0 % stuck; 90.5 % with sampled actions;
snapshots 65, 82, 5, 90, 96 %).

    .venv/bin/python examples/rllib_shared.py --heading-shaping 0.5            # PPO that learns
    .venv/bin/python examples/rllib_shared.py                                  # the paper's reward
    .venv/bin/python examples/rllib_shared.py --iterations 1 --batch-size 60 --eval-episodes 1
    .venv/bin/python examples/rllib_shared.py --algo sac                       # SAC instead
    .venv/bin/python examples/rllib_shared.py --algo sac --iterations 1 \
        --sac-steps-per-iteration 40 --learning-starts 20 --sac-batch-size 32 --eval-episodes 1
"""

from __future__ import annotations

import json
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import ray
import torch
import tyro
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.algorithms.sac import SACConfig
from ray.rllib.core.distribution.torch.torch_distribution import (
    MAX_LOG_NN_OUTPUT,
    MIN_LOG_NN_OUTPUT,
    TorchSquashedGaussian,
)
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
from ray.rllib.utils.spaces.space_utils import unsquash_action
from ray.tune.registry import register_env

import uncertain_crowd

GOAL_SCALE_M = 17.0  # one goal-distance scale for every scene (sensor_malfunction: 16.97 m)


@dataclass
class Args:
    algo: Literal["ppo", "sac"] = "ppo"
    """ppo: on-policy PPO; sac: off-policy SAC, every robot's transitions in one replay buffer"""
    seed: int = 0
    scenario: str = "multi_scenario"
    n_robots: int = 10
    heading_shaping: float = 0.0
    """the env's heading shaping in training (a reward term paying turns towards the goal, not in
    the paper; 0: the paper's reward, as in the measured runs)"""
    iterations: int = 200
    """training iterations (algo.train() calls; SAC: --sac-steps-per-iteration env steps each)"""
    batch_size: int = 4_000
    """PPO: robot-transitions per iteration"""
    minibatch_size: int = 512
    """PPO: robot-transitions per gradient step"""
    epochs: int = 4
    """PPO: passes over each iteration's batch"""
    gae_lambda: float = 0.95
    """PPO: GAE's lambda (SB3's and CleanRL's 0.95; RLlib's default is 1.0)"""
    vf_clip: float = float("inf")
    """PPO: RLlib clips each value-function squared error at this (its default 10, which gives
    no gradient to errors above 3.2 while returns here reach +-20; inf: no clipping, as SB3's
    and CleanRL's defaults)"""
    hidden: int = 256
    """units in each of the two hidden layers (PPO: policy and value nets; SAC: actor, critics)"""
    lr: float = 3e-4
    """learning rate (PPO: RLlib's default is 5e-5; SAC: the actor's, the critics' and the
    temperature's, RLlib's defaults 3e-5, 3e-4, 3e-4), as in SB3 and CleanRL"""
    sac_batch_size: int = 256
    """SAC: robot-transitions drawn from the replay buffer per gradient step"""
    replay_capacity: int = 100_000
    """SAC: replay buffer size in env steps (each holds one transition per live robot)"""
    learning_starts: int = 1_500
    """SAC: env steps sampled (the module's stochastic actions) before the first gradient step"""
    sac_steps_per_iteration: int = 1_000
    """SAC: env steps sampled per iteration (one gradient step after each)"""
    minutes: float = 0.0
    """stop after the first iteration that ends past this many minutes of training (the clock
    stops while snapshots are evaluated); 0: no time limit, train for --iterations"""
    snapshot_every_min: float = 0.0
    """evaluate the policy every this many minutes of training (0: only at the end)"""
    snapshot_episodes: int = 5
    """seeded sensor_malfunction episodes per snapshot"""
    curve: str | None = None
    """where to write the snapshots' and the final success against training minutes (.json)"""
    env_runners: int = 0
    """sampling processes (0: sample in this process)"""
    num_cpus: int = 2
    """CPUs ray may use"""
    eval_episodes: int = 10
    """seeded episodes of sensor_malfunction after training"""
    eval_sampled: bool = False
    """also evaluate every snapshot and the final policy with actions sampled from the policy
    (seeded), next to the deterministic ones; written into --curve as sampled_success etc."""


def make_env(scenario: str, n_robots: int | None = None,
             heading_shaping: float = 0.0) -> uncertain_crowd.UncertainCrowdEnv:
    kwargs = {} if n_robots is None else {"n_robots": n_robots}
    return uncertain_crowd.parallel_env(scenario=scenario, normalize_obs=True,
                                        max_goal_distance=GOAL_SCALE_M,
                                        heading_shaping=heading_shaping, **kwargs)


def evaluate(module, episodes: int, seed: int, sampled: bool = False) -> Counter:
    """Outcomes of every robot-episode of ``sensor_malfunction``: deterministic actions (the
    module's mean, through tanh for SAC's squashed Gaussian) or, with ``sampled``, actions drawn
    from the module's Gaussian with noise seeded here; either mapped onto the action box as
    RLlib's env runner does (clipped to [-1, 1], then rescaled)."""
    env = make_env("sensor_malfunction")
    space = env.action_space("robot_0")
    dist_cls = module.get_inference_action_dist_cls()
    squashed = issubclass(dist_cls, TorchSquashedGaussian)
    noise = np.random.default_rng(seed)
    counts: Counter = Counter()
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        while env.agents:
            names = list(obs)
            with torch.no_grad():
                out = module.forward_inference({"obs": torch.from_numpy(
                    np.stack([obs[a] for a in names]))})
            mean, log_std = out["action_dist_inputs"].chunk(2, dim=-1)  # as from_logits reads
            action = mean.numpy()
            if sampled:
                if squashed:  # TorchSquashedGaussian.from_logits clips the log-std
                    log_std = log_std.clamp(MIN_LOG_NN_OUTPUT, MAX_LOG_NN_OUTPUT)
                action = action + log_std.exp().numpy() * noise.standard_normal(action.shape)
            if squashed:  # SAC's mode (or sample): tanh of the Gaussian's, in [-1, 1]
                action = np.tanh(action)
            actions = [unsquash_action(a, space) for a in action.astype(np.float32)]
            obs, _, _, _, infos = env.step(dict(zip(names, actions)))
            counts.update(uncertain_crowd.outcome_name(i["outcome_code"]) for i in infos.values()
                          if i["outcome_code"])
    return counts




def rates(counts: Counter) -> dict[str, float]:
    n = max(sum(counts.values()), 1)
    return {k: counts[k] / n for k in ("success", "collision", "stuck")}


def outcome_line(counts: Counter) -> str:
    return (f"sensor_malfunction over {sum(counts.values())} robot-episodes: "
            + ", ".join(f"{k} {v:.1%}" for k, v in rates(counts).items()))


class Clock:
    """Minutes of training: the clock stops while a snapshot is evaluated."""

    def __init__(self) -> None:
        self.start, self.paused = time.perf_counter(), 0.0

    def minutes(self) -> float:
        return (time.perf_counter() - self.start - self.paused) / 60


def maybe_snapshot(policy, args: Args, clock: Clock, curve: list[dict], **where: int) -> None:
    """Every --snapshot-every-min minutes of training: evaluates ``policy`` on
    --snapshot-episodes and appends the result to ``curve``."""
    if not args.snapshot_every_min or clock.minutes() < args.snapshot_every_min * (len(curve) + 1):
        return
    t, began = clock.minutes(), time.perf_counter()
    curve.append({"minutes": round(t, 2), **where,
                  **evaluations(policy, args.snapshot_episodes, args)[0]})
    clock.paused += time.perf_counter() - began
    print(f"{t:5.1f} min, " + ", ".join(f"{k} {v}" for k, v in where.items())
          + f": success {curve[-1]['success']:.1%}"
          + (f" (sampled {curve[-1]['sampled_success']:.1%})" if args.eval_sampled else ""),
          flush=True)


def evaluations(module, episodes: int, args: Args) -> tuple[dict[str, float], list[str]]:
    """Rates of the deterministic policy and, with --eval-sampled, of the sampled one
    (``sampled_success``, ...), with their outcome lines."""
    counts = evaluate(module, episodes, seed=10_000 + args.seed)
    found, lines = rates(counts), [outcome_line(counts)]
    if args.eval_sampled:
        sampled = evaluate(module, episodes, seed=10_000 + args.seed, sampled=True)
        found |= {f"sampled_{k}": v for k, v in rates(sampled).items()}
        lines.append(f"sampled actions: {outcome_line(sampled)}")
    return found, lines


def save_curve(path: str, args: Args, curve: list[dict]) -> None:
    Path(path).write_text(json.dumps({"args": vars(args), "snapshots": curve}, indent=1))


def main(args: Args) -> None:
    ray.init(address="local", num_cpus=args.num_cpus, include_dashboard=False, log_to_driver=False)
    register_env("uncertain_crowd",
                 lambda cfg: ParallelPettingZooEnv(make_env(args.scenario, args.n_robots,
                                                            args.heading_shaping)))
    config = (
        (PPOConfig() if args.algo == "ppo" else SACConfig())
        .environment("uncertain_crowd")
        .multi_agent(policies={"shared"},
                     policy_mapping_fn=lambda agent_id, episode, **kwargs: "shared")
        .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={
            "shared": RLModuleSpec(model_config={"fcnet_hiddens": [args.hidden, args.hidden]})}))
        .env_runners(num_env_runners=args.env_runners)
        .debugging(seed=args.seed)
    )
    if args.algo == "ppo":
        config.training(train_batch_size_per_learner=args.batch_size, lr=args.lr,
                        minibatch_size=args.minibatch_size, num_epochs=args.epochs,
                        lambda_=args.gae_lambda, vf_clip_param=args.vf_clip)
    else:
        config.training(train_batch_size_per_learner=args.sac_batch_size, actor_lr=args.lr,
                        critic_lr=args.lr, alpha_lr=args.lr,
                        replay_buffer_config={"type": "MultiAgentEpisodeReplayBuffer",
                                              "capacity": args.replay_capacity},
                        num_steps_sampled_before_learning_starts=args.learning_starts)
        config.reporting(min_sample_timesteps_per_iteration=args.sac_steps_per_iteration,
                         min_time_s_per_iteration=0)
    algo = config.build_algo()
    clock, curve = Clock(), []
    for it in range(args.iterations):
        result = algo.train()
        runners = result["env_runners"]
        replay = ("" if args.algo == "ppo" else  # every robot's transitions, all for "shared"
                  f"replay buffer {algo.local_replay_buffer.get_num_agent_timesteps()} "
                  "robot-transitions, ")
        print(f"iteration {it + 1}: {runners.get('num_env_steps_sampled_lifetime', 0)} env steps, "
              f"episode return {runners.get('episode_return_mean', float('nan')):.1f}, {replay}"
              f"{60 * clock.minutes():.0f} s")
        maybe_snapshot(algo.get_module("shared"), args, clock, curve, iterations=it + 1)
        if args.minutes and clock.minutes() >= args.minutes:
            break
    trained = clock.minutes()
    final, lines = evaluations(algo.get_module("shared"), args.eval_episodes, args)
    print(f"trained {it + 1} iterations in {trained:.1f} min; " + "\n".join(lines))
    algo.stop()
    ray.shutdown()
    if args.curve:
        save_curve(args.curve, args, [*curve, {"minutes": round(trained, 2), "iterations": it + 1,
                                               "final": True, **final}])


if __name__ == "__main__":
    main(tyro.cli(Args))
