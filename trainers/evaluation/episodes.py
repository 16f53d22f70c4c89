"""Run a policy on an env for whole episodes and record what happened to each robot."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from policies.base import Policy
from uncertain_crowd.env import outcome_name


@dataclass
class RobotOutcome:
    """One robot-episode: how it ended and when (steps and seconds)."""

    agent: str
    outcome: str
    steps: int
    time_s: float
    total_reward: float


@dataclass
class EpisodeResult:
    """Everything recorded about one episode."""

    seed: int
    scenario: str
    robots: list[RobotOutcome]
    frames: list[np.ndarray] = field(default_factory=list)
    poses: list[np.ndarray] = field(default_factory=list)  # per step (N, 3) x, y, heading
    active: list[np.ndarray] = field(default_factory=list)  # per step (N,) still in its episode
    dynamic_positions: list[np.ndarray] = field(default_factory=list)  # per step (M, 2)

    def counts(self) -> dict[str, int]:
        out = {"success": 0, "collision": 0, "stuck": 0}
        for r in self.robots:
            out[r.outcome] += 1
        return out


class _Recorder:
    """What one env's episode has given so far: each robot's reward and outcome, the logs."""

    def __init__(self, env: Any, seed: int, record_frames: bool, record_poses: bool):
        self.env, self.base, self.seed = env, env.unwrapped, seed
        self.record_frames, self.record_poses = record_frames, record_poses
        self.totals = dict.fromkeys(self.base.possible_agents, 0.0)
        self.robots: list[RobotOutcome] = []
        self.frames: list[np.ndarray] = []
        self.poses: list[np.ndarray] = []
        self.active: list[np.ndarray] = []
        self.dynamic: list[np.ndarray] = []
        self.snapshot()

    def snapshot(self) -> None:
        if self.record_frames:
            self.frames.append(self.env.render())
        if self.record_poses:
            w = self.base.world_state()  # read-only copies: kept as they are
            self.poses.append(np.column_stack([w.positions, w.headings]))
            self.active.append(w.active)
            self.dynamic.append(w.dynamic_positions)

    def step(self, actions: dict[str, np.ndarray]) -> dict[str, Any]:
        """Step the env with ``actions``; its new observations."""
        observations, rewards, terms, truncs, infos = self.env.step(actions)
        base = self.base
        for agent, r in rewards.items():
            self.totals[agent] += r
            if terms[agent] or truncs[agent]:
                outcome = outcome_name(infos[agent]["outcome_code"])
                self.robots.append(RobotOutcome(agent, outcome, base.num_cycles,
                                                base.num_cycles * base.dt, self.totals[agent]))
        self.snapshot()
        return observations

    def result(self) -> EpisodeResult:
        order = self.base.possible_agents.index
        return EpisodeResult(self.seed, self.base.scenario_name,
                             sorted(self.robots, key=lambda r: order(r.agent)), self.frames,
                             self.poses, self.active, self.dynamic)


def run_episode(env: Any, policy: Policy, seed: int, record_frames: bool = False,
                record_poses: bool = False) -> EpisodeResult:
    """Reset ``env`` with ``seed``, act with ``policy`` until every robot has ended.

    With ``record_poses``, after the reset and after every step: the robots' poses (an ended
    robot keeps its last one), which robots are still in their episode, and the dynamic
    obstacles' positions.
    """
    observations, _ = env.reset(seed=seed)
    policy.reset(env, seed)
    rec = _Recorder(env, seed, record_frames, record_poses)
    while rec.base.agents:
        observations = rec.step(policy.act(observations, env))
    return rec.result()


def run_episodes(envs: Sequence[Any], policy: Any, seeds: Sequence[int],
                 record_poses: bool = False) -> list[EpisodeResult]:
    """The episodes of ``envs[i]`` with ``seeds[i]``, stepped in lockstep: each step, one call
    of ``policy.act_many`` for the live robots of every env (one forward pass of a learned
    policy's networks over all of them, :meth:`policies.learned.LearnedPolicy.act_many`),
    until every robot of every env has ended. Each episode is what :func:`run_episode` gives
    for it alone, where the policy's arithmetic does not depend on the batch (the tests check
    it for the learned policies, deterministic actions).
    """
    if len(envs) != len(seeds) or not len(envs):
        raise ValueError(f"one seed per env, at least one env: got {len(envs)} envs and "
                         f"{len(seeds)} seeds")
    if not (hasattr(policy, "reset_many") and hasattr(policy, "act_many")):
        raise TypeError(f"run_episodes needs a policy that acts for several envs at once "
                        f"(reset_many, act_many: a LearnedPolicy); {type(policy).__name__} acts "
                        f"for one: use run_episode")
    observations = [env.reset(seed=seed)[0] for env, seed in zip(envs, seeds)]
    policy.reset_many(envs, seeds)
    recs = [_Recorder(env, seed, False, record_poses) for env, seed in zip(envs, seeds)]
    while any(rec.base.agents for rec in recs):
        actions = policy.act_many(observations, envs)
        observations = [rec.step(a) if rec.base.agents else obs
                        for rec, a, obs in zip(recs, actions, observations)]
    return [rec.result() for rec in recs]
