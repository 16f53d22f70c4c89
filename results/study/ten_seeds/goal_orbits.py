"""Where the robots that time out ("stuck") at the full FOV end: for each finished run's last
actor (`<run>/policy.pt`), 5 repeats of `sensor_malfunction` (20 robots, scene seeds 0-4, the
`full` cell's first five), deterministic actions; per run the stuck robot-episodes, the share of
them that came within 0.25 m of their goal (the goal tolerance is 0.1 m) and that end within
0.5 m of it, the median closest approach, and the mean commanded speed over their last 100
steps.

    python results/study/ten_seeds/goal_orbits.py > results/study/ten_seeds/goal_orbits.md
    python results/study/ten_seeds/goal_orbits.py results/study/time_cost   # another folder's runs
    python results/study/ten_seeds/goal_orbits.py results/study/broad uncertainty_fault_aug_broad
                                                     # only the runs of one variant
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import torch

import uncertain_crowd
from policies.learned import LearnedPolicy
from trainers.common.hardware import cpu_model
from uncertain_crowd.outcomes import OUTCOME_CODES

HERE = Path(__file__).resolve().parent
STUCK = OUTCOME_CODES["stuck"]


def orbits(policy_file: Path, seeds=range(5)) -> dict[str, float]:
    policy = LearnedPolicy.load(policy_file)
    env = uncertain_crowd.parallel_env(scenario="sensor_malfunction")
    closest, last, speed, total = [], [], [], 0
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        policy.reset(env)
        dist: dict[str, list[float]] = {a: [] for a in env.possible_agents}
        v: dict[str, list[float]] = {a: [] for a in env.possible_agents}
        outcome = {}
        while env.agents:
            act = policy.act(obs, env)
            for a, u in act.items():
                v[a].append(float(u[0]))
            obs, _, term, trunc, info = env.step(act)
            for a in info:
                dist[a].append(info[a]["distance_to_goal"])
                if term[a] or trunc[a]:
                    outcome[a] = info[a]["outcome_code"]
        total += len(env.possible_agents)
        for a, code in outcome.items():
            if code == STUCK:
                closest.append(min(dist[a]))
                last.append(dist[a][-1])
                speed.append(float(np.mean(v[a][-100:])))
    c, e = np.array(closest), np.array(last)
    return {"robot_episodes": total, "stuck": len(c),
            "came_within_0.25": float(np.mean(c < 0.25)) if len(c) else float("nan"),
            "end_within_0.5": float(np.mean(e < 0.5)) if len(c) else float("nan"),
            "median_closest": float(np.median(c)) if len(c) else float("nan"),
            "speed_last_100": float(np.mean(speed)) if len(c) else float("nan")}


def main() -> None:
    torch.set_num_threads(1)
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else HERE
    variant = sys.argv[2] if len(sys.argv) > 2 else "*"
    runs = sorted(p.parent for p in folder.glob(f"{variant}-seed*/policy.pt"))
    if not runs:
        raise SystemExit(f"no {variant}-seed*/policy.pt in {folder}")
    print(f"<!-- {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {cpu_model()}, "
          f"one torch thread -->\n")
    print("| run | stuck / robot-episodes | of the stuck: came within 0.25 m | end within 0.5 m "
          "| median closest approach (m) | mean speed, last 100 steps (m/s) |")
    print("|---|---|---|---|---|---|")
    for run in runs:
        r = orbits(run / "policy.pt")
        if not r["stuck"]:
            print(f"| {run.name} | 0 / {r['robot_episodes']} | - | - | - | - |", flush=True)
            continue
        print(f"| {run.name} | {r['stuck']} / {r['robot_episodes']} | "
              f"{100 * r['came_within_0.25']:.0f} % | {100 * r['end_within_0.5']:.0f} % | "
              f"{r['median_closest']:.2f} | {r['speed_last_100']:.2f} |", flush=True)


if __name__ == "__main__":
    main()
