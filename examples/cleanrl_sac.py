"""A CleanRL-style single-file SAC over the raw ``ParallelEnv``: one actor and one pair of critics
shared by every robot, every live robot's transition into one replay buffer.

Read it top to bottom. Differences from CleanRL's ``sac_continuous_action.py``: the env is
PettingZoo's parallel API (a dict per robot, robots leave ``env.agents`` when they end), so the
loop acts for the live robots at once and stores only their transitions (an ended robot stores
nothing); ``terminated`` (arrival, collision) stops bootstrapping, the time limit (``truncated``)
does not; observations are normalised by the env (``normalize_obs=True``) with one goal-distance
scale for the training and the evaluation scenes.

Measured (results/examples/cleanrl_seed0.json): 93.8 % success in sensor_malfunction after 30 min
of training (seed 0, the defaults, 20 robots, full FOV, 1,000 robot-episodes; 1.4 % collision),
on one thread of a 2-core Intel Xeon shared with other jobs; snapshots of 100 robot-episodes
every 5 min: 0, 90, 47, 98, 96 % (results/examples/README.md).

    .venv/bin/python examples/cleanrl_sac.py --minutes 30 --total-steps 10000000 \
        --snapshot-every-min 5 --eval-episodes 50 --curve cleanrl_seed0.json  # the run above
    .venv/bin/python examples/cleanrl_sac.py                      # 50,000 env steps (~20 min)
    .venv/bin/python examples/cleanrl_sac.py --total-steps 60 --learning-starts 30 --eval-episodes 1
"""

from __future__ import annotations

import json
import random
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
import tyro

import uncertain_crowd

GOAL_SCALE_M = 17.0  # one goal-distance scale for every scene (sensor_malfunction: 16.97 m)


@dataclass
class Args:
    seed: int = 0
    scenario: str = "multi_scenario"
    """training scenario"""
    n_robots: int = 10
    total_steps: int = 50_000
    """env steps (each gives one transition per live robot)"""
    minutes: float = 0.0
    """stop after this many minutes of training (the clock stops while snapshots are
    evaluated); 0: no time limit, train for --total-steps"""
    snapshot_every_min: float = 0.0
    """evaluate the policy every this many minutes of training (0: only at the end)"""
    snapshot_episodes: int = 5
    """seeded sensor_malfunction episodes per snapshot"""
    curve: str | None = None
    """where to write the snapshots' and the final success against training minutes (.json)"""
    buffer_size: int = 500_000
    gamma: float = 0.99
    tau: float = 0.005
    batch_size: int = 256
    learning_starts: int = 1_000
    """env steps of uniform random actions before learning"""
    policy_lr: float = 3e-4
    q_lr: float = 1e-3
    updates_per_step: int = 1
    alpha: float = 0.2
    autotune: bool = True
    """automatic entropy tuning (target entropy -|A|)"""
    hidden: int = 256
    eval_episodes: int = 10
    """seeded episodes of sensor_malfunction after training"""
    torch_threads: int = 1


def make_env(scenario: str, n_robots: int | None = None):
    kwargs = {} if n_robots is None else {"n_robots": n_robots}
    return uncertain_crowd.parallel_env(scenario=scenario, normalize_obs=True,
                                        max_goal_distance=GOAL_SCALE_M, **kwargs)


class QNetwork(nn.Module):
    def __init__(self, obs_dim: int, act_dim: int, hidden: int):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(obs_dim + act_dim, hidden), nn.ReLU(),
                                 nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, 1))

    def forward(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([x, a], 1))


class Actor(nn.Module):
    LOG_STD_MIN, LOG_STD_MAX = -5, 2

    def __init__(self, obs_dim: int, act_dim: int, hidden: int, low: np.ndarray,
                 high: np.ndarray):
        super().__init__()
        self.trunk = nn.Sequential(nn.Linear(obs_dim, hidden), nn.ReLU(),
                                   nn.Linear(hidden, hidden), nn.ReLU())
        self.mean = nn.Linear(hidden, act_dim)
        self.log_std = nn.Linear(hidden, act_dim)
        self.register_buffer("scale", torch.tensor((high - low) / 2, dtype=torch.float32))
        self.register_buffer("bias", torch.tensor((high + low) / 2, dtype=torch.float32))

    def get_action(self, x: torch.Tensor):
        h = self.trunk(x)
        mean = self.mean(h)
        log_std = torch.tanh(self.log_std(h))
        log_std = self.LOG_STD_MIN + 0.5 * (self.LOG_STD_MAX - self.LOG_STD_MIN) * (log_std + 1)
        normal = torch.distributions.Normal(mean, log_std.exp())
        u = normal.rsample()
        y = torch.tanh(u)
        action = y * self.scale + self.bias
        log_prob = normal.log_prob(u) - torch.log(self.scale * (1 - y.pow(2)) + 1e-6)
        return action, log_prob.sum(1, keepdim=True), torch.tanh(mean) * self.scale + self.bias


class ReplayBuffer:
    def __init__(self, size: int, obs_dim: int, act_dim: int):
        self.obs = np.zeros((size, obs_dim), np.float32)
        self.next_obs = np.zeros((size, obs_dim), np.float32)
        self.actions = np.zeros((size, act_dim), np.float32)
        self.rewards = np.zeros(size, np.float32)
        self.terminated = np.zeros(size, np.float32)
        self.size, self.pos, self.full = size, 0, False

    def add(self, obs, actions, rewards, next_obs, terminated) -> None:
        """One row per robot."""
        idx = (self.pos + np.arange(len(obs))) % self.size
        self.obs[idx], self.actions[idx], self.next_obs[idx] = obs, actions, next_obs
        self.rewards[idx], self.terminated[idx] = rewards, terminated
        self.full = self.full or self.pos + len(obs) >= self.size
        self.pos = int((idx[-1] + 1) % self.size)

    def sample(self, n: int, rng: np.random.Generator):
        idx = rng.integers(0, self.size if self.full else self.pos, n)
        return [torch.from_numpy(a[idx]) for a in
                (self.obs, self.actions, self.rewards, self.next_obs, self.terminated)]


def evaluate(actor: Actor, episodes: int, seed: int) -> Counter:
    """Outcomes of every robot-episode of ``sensor_malfunction``, deterministic (mean) actions."""
    env = make_env("sensor_malfunction")
    counts: Counter = Counter()
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        while env.agents:
            names = list(obs)
            with torch.no_grad():
                _, _, mean = actor.get_action(torch.from_numpy(np.stack([obs[a] for a in names])))
            obs, _, _, _, infos = env.step(dict(zip(names, mean.numpy())))
            counts.update(uncertain_crowd.outcome_name(i["outcome_code"]) for i in infos.values()
                          if i["outcome_code"])
    return counts




def make_agent(obs_dim: int, act_dim: int, space: Any, args: Args) -> tuple[tuple, Any, float]:
    """The actor, twin critics, their targets and optimisers; the temperature's (log alpha, its
    optimiser, the target entropy) with --autotune, else None; the initial temperature."""
    actor = Actor(obs_dim, act_dim, args.hidden, space.low, space.high)
    qf1, qf2 = (QNetwork(obs_dim, act_dim, args.hidden) for _ in range(2))
    qf1_target, qf2_target = (QNetwork(obs_dim, act_dim, args.hidden) for _ in range(2))
    qf1_target.load_state_dict(qf1.state_dict())
    qf2_target.load_state_dict(qf2.state_dict())
    q_optimizer = torch.optim.Adam(list(qf1.parameters()) + list(qf2.parameters()), lr=args.q_lr)
    actor_optimizer = torch.optim.Adam(actor.parameters(), lr=args.policy_lr)
    nets = (actor, qf1, qf2, qf1_target, qf2_target, q_optimizer, actor_optimizer)
    if not args.autotune:
        return nets, None, args.alpha
    log_alpha = torch.zeros(1, requires_grad=True)
    tune = (log_alpha, torch.optim.Adam([log_alpha], lr=args.q_lr), -float(act_dim))
    return nets, tune, log_alpha.exp().item()


def update(nets: tuple, batch: tuple, alpha: float, tune: tuple | None, args: Args) -> float:
    """One SAC gradient update of the critics, the actor and (with ``tune``: log alpha, its
    optimiser, the target entropy) the temperature; returns the temperature."""
    actor, qf1, qf2, qf1_target, qf2_target, q_optimizer, actor_optimizer = nets
    b_obs, b_act, b_rew, b_next, b_term = batch
    with torch.no_grad():
        next_a, next_logp, _ = actor.get_action(b_next)
        q_next = torch.min(qf1_target(b_next, next_a), qf2_target(b_next, next_a))
        q_next = q_next - alpha * next_logp
        target = b_rew + (1 - b_term) * args.gamma * q_next.view(-1)
    q1, q2 = qf1(b_obs, b_act).view(-1), qf2(b_obs, b_act).view(-1)
    qf_loss = F.mse_loss(q1, target) + F.mse_loss(q2, target)
    q_optimizer.zero_grad()
    qf_loss.backward()
    q_optimizer.step()

    pi, log_pi, _ = actor.get_action(b_obs)
    actor_loss = (alpha * log_pi - torch.min(qf1(b_obs, pi), qf2(b_obs, pi))).mean()
    actor_optimizer.zero_grad()
    actor_loss.backward()
    actor_optimizer.step()
    if tune is not None:
        log_alpha, a_optimizer, target_entropy = tune
        with torch.no_grad():
            _, log_pi, _ = actor.get_action(b_obs)
        alpha_loss = (-log_alpha.exp() * (log_pi + target_entropy)).mean()
        a_optimizer.zero_grad()
        alpha_loss.backward()
        a_optimizer.step()
        alpha = log_alpha.exp().item()

    for net, tgt in ((qf1, qf1_target), (qf2, qf2_target)):
        for p, tp in zip(net.parameters(), tgt.parameters()):
            tp.data.copy_(args.tau * p.data + (1 - args.tau) * tp.data)
    return alpha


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
    counts = evaluate(policy, args.snapshot_episodes, seed=10_000 + args.seed)
    curve.append({"minutes": round(t, 2), **where, **rates(counts)})
    clock.paused += time.perf_counter() - began
    print(f"{t:5.1f} min, " + ", ".join(f"{k} {v}" for k, v in where.items())
          + f": success {curve[-1]['success']:.1%}", flush=True)


def save_curve(path: str, args: Args, curve: list[dict]) -> None:
    Path(path).write_text(json.dumps({"args": vars(args), "snapshots": curve}, indent=1))


def main(args: Args) -> None:
    random.seed(args.seed)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.torch_threads)
    rng = np.random.default_rng(args.seed)

    env = make_env(args.scenario, args.n_robots)
    space = env.action_space(env.possible_agents[0])
    obs_dim = env.observation_space(env.possible_agents[0]).shape[0]
    act_dim = space.shape[0]
    nets, tune, alpha = make_agent(obs_dim, act_dim, space, args)
    actor = nets[0]
    rb = ReplayBuffer(args.buffer_size, obs_dim, act_dim)

    clock, curve = Clock(), []
    obs, _ = env.reset(seed=args.seed)
    episode, episode_outcomes, steps = 0, Counter(), 0
    for step in range(args.total_steps):
        if args.minutes and clock.minutes() >= args.minutes:
            break
        maybe_snapshot(actor, args, clock, curve, env_steps=step)
        names = list(env.agents)
        x = np.stack([obs[a] for a in names])
        if step < args.learning_starts:
            actions = rng.uniform(space.low, space.high, (len(names), act_dim)).astype(np.float32)
        else:
            with torch.no_grad():
                actions = actor.get_action(torch.from_numpy(x))[0].numpy()
        next_obs, rewards, terms, truncs, infos = env.step(dict(zip(names, actions)))
        # every robot that acted has a next observation, also in the step it ends
        rb.add(x, actions, [rewards[a] for a in names], np.stack([next_obs[a] for a in names]),
               [terms[a] for a in names])  # truncation is not terminal: bootstrap through it
        episode_outcomes.update(uncertain_crowd.outcome_name(i["outcome_code"])
                                for i in infos.values() if i["outcome_code"])
        obs = next_obs
        if not env.agents:
            episode += 1
            n = sum(episode_outcomes.values())
            print(f"episode {episode} step {step + 1}: success {episode_outcomes['success']}/{n}, "
                  f"SPS {int((step + 1) / (60 * clock.minutes()))}")
            episode_outcomes.clear()
            obs, _ = env.reset()

        if step >= args.learning_starts:
            for _ in range(args.updates_per_step):
                alpha = update(nets, rb.sample(args.batch_size, rng), alpha, tune, args)
        steps = step + 1

    trained = clock.minutes()
    counts = evaluate(actor, args.eval_episodes, seed=10_000 + args.seed)
    if args.curve:
        save_curve(args.curve, args, [*curve, {"minutes": round(trained, 2), "env_steps": steps,
                                               "final": True, **rates(counts)}])
    print(f"trained {steps} env steps in {trained:.1f} min; {outcome_line(counts)}")


if __name__ == "__main__":
    main(tyro.cli(Args))
