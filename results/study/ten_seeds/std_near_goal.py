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
from policies.base import observation_fields
from policies.learned import LearnedPolicy
from trainers.common.hardware import cpu_model

HERE = Path(__file__).resolve().parent

def run(path: Path, seeds: tuple[int, ...] = (0, 1, 2)) -> tuple[float, float, int]:
    """Median log-std (of v) within 0.5 m of the goal and beyond 2 m, and the robot-steps near."""
    pol = LearnedPolicy.load(path)
    rows = []
    for s in seeds:
        env = uncertain_crowd.parallel_env(scenario="sensor_malfunction", n_robots=20)
        obs, _ = env.reset(seed=s)
        pol.reset(env, s)
        observer, index = pol._observer, pol._index[0]  # noqa: SLF001  (its perception state)
        advance = observer.reset
        while env.agents:
            live = list(env.agents)
            f = observation_fields(obs, live, env)
            raw = np.concatenate([f["scan"], f["goal"], f["velocity"]], axis=1)
            x = torch.from_numpy(advance(np.array([index[a] for a in live]), raw))
            advance = observer.step
            with torch.no_grad():
                log_std = pol.actor.policy(x)[1].reshape(len(live), -1)[:, 0].numpy()
                a = pol.actor.act(x, True, None).numpy()
            rows += list(zip(f["goal"][:, 0], log_std))
            obs = env.step(dict(zip(live, a)))[0]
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
