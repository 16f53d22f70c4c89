"""The log-std of each actor's action distribution near its goal and far from it, on scenes 0-2
of the `full` cell (sensor_malfunction, 20 robots, deterministic actions), for seeds 0-3 of every
variant (the runs' last actors).

    python results/study/ten_seeds/std_near_goal.py > results/study/ten_seeds/std_near_goal.md
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch

import uncertain_crowd
from policies.learned import LearnedPolicy
from trainers.common.hardware import cpu_model
from trainers.evaluation.episodes import run_episode

HERE = Path(__file__).resolve().parent

def run(path: Path, seeds: tuple[int, ...] = (0, 1, 2)) -> tuple[float, float, int]:
    """Median log-std (of v) within 0.5 m of the goal and beyond 2 m, and the robot-steps near:
    the episodes of :func:`run_episode`, each actor call's inputs read on the way."""
    pol = LearnedPolicy.load(path)
    actor, act = pol.actor, pol.actor.act
    goal = actor.inputs.layout["goal"]
    rows: list[tuple[float, float]] = []

    def recording_act(x: torch.Tensor, *args, **kwargs) -> torch.Tensor:
        with torch.no_grad():
            log_std = actor.policy(x)[1].reshape(len(x), -1)[:, 0]
        rows.extend(zip(x[:, goal][:, 0].tolist(), log_std.tolist()))
        return act(x, *args, **kwargs)

    actor.act = recording_act  # the actor's own call, with its inputs recorded
    env = uncertain_crowd.parallel_env(scenario="sensor_malfunction", n_robots=20)
    for s in seeds:
        run_episode(env, pol, s)
    r = np.array(rows)
    near, far = r[r[:, 0] < 0.5, 1], r[r[:, 0] > 2.0, 1]
    return float(np.median(near)), float(np.median(far)), len(near)


def main() -> None:
    torch.set_num_threads(1)
    print(f"<!-- {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {cpu_model()}, "
          "one torch thread -->\n")
    print("| run | median log-std within 0.5 m of the goal | robot-steps there | "
          "median log-std beyond 2 m |")
    print("|---|---|---|---|")
    for v in ("baseline", "baseline_aug", "uncertainty_fault_aug"):
        for s in range(4):
            near, far, k = run(HERE / f"{v}-seed{s}" / "policy.pt")
            print(f"| {v}-seed{s} | {near:+.2f} | {k} | {far:+.2f} |", flush=True)


if __name__ == "__main__":
    main()
