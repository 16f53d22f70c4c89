"""Run a policy on an env for whole episodes and record what happened to each robot."""

from __future__ import annotations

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


def run_episode(env: Any, policy: Policy, seed: int, record_frames: bool = False,
                record_poses: bool = False) -> EpisodeResult:
    """Reset ``env`` with ``seed``, act with ``policy`` until every robot has ended.

    With ``record_poses``, after the reset and after every step: the robots' poses (an ended
    robot keeps its last one), which robots are still in their episode, and the dynamic
    obstacles' positions.
    """
    base = env.unwrapped
    observations, _ = env.reset(seed=seed)
    policy.reset(env, seed)
    totals = dict.fromkeys(base.possible_agents, 0.0)
    robots: list[RobotOutcome] = []
    frames, poses, active, dynamic = [], [], [], []

    def snapshot() -> None:
        if record_frames:
            frames.append(env.render())
        if record_poses:
            w = base.world_state()  # read-only copies: kept as they are
            poses.append(np.column_stack([w.positions, w.headings]))
            active.append(w.active)
            dynamic.append(w.dynamic_positions)

    snapshot()
    while base.agents:
        actions = policy.act(observations, env)
        observations, rewards, terms, truncs, infos = env.step(actions)
        for agent, r in rewards.items():
            totals[agent] += r
            if terms[agent] or truncs[agent]:
                outcome = outcome_name(infos[agent]["outcome_code"])
                robots.append(RobotOutcome(agent, outcome, base.num_cycles,
                                           base.num_cycles * base.dt, totals[agent]))
        snapshot()
    robots.sort(key=lambda r: base.possible_agents.index(r.agent))
    return EpisodeResult(seed, base.scenario_name, robots, frames, poses, active, dynamic)
