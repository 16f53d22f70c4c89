"""What the robots that time out at the full FOV command in their last 100 steps, against how
far the run's training got: on scenes 0-4 of the `full` cell (sensor_malfunction, 20 robots,
deterministic actions), the runs' last actors.

Per run: the timed-out ("stuck") robot-episodes; over their last 100 steps the median distance
to the goal, the median absolute bearing of the goal (rad; pi/2: abeam), and the median turning
radius v / |w| of the commands (m): a robot whose radius matches its distance with the goal
abeam circles the goal. Beside them the run's in-training evaluations (5 episodes of
sensor_malfunction after episodes 49 and 99, `eval.csv`) and its `full` cell (20 repeats).

    python results/study/ten_seeds/approach.py > results/study/ten_seeds/approach.md
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

import uncertain_crowd
from policies.base import observation_fields
from policies.learned import LearnedPolicy
from trainers.common.hardware import cpu_model
from trainers.evaluation.episodes import run_episode

HERE = Path(__file__).resolve().parent
VARIANTS = ("baseline", "baseline_aug", "uncertainty_fault_aug")
LAST = 100


def last_steps(path: Path, seeds: range = range(5)) -> tuple[int, np.ndarray]:
    """The robot-episodes and, for each timed-out one, the median distance, |bearing| and
    turning radius over its last ``LAST`` steps (:func:`run_episode`, each policy call's goals
    and commands read on the way)."""
    pol = LearnedPolicy.load(path)
    act = pol.act
    trace: dict[str, list[tuple[float, float, float]]] = {}

    def recording_act(observations: dict[str, Any], env: Any) -> dict[str, np.ndarray]:
        out = act(observations, env)
        if out:
            goal = observation_fields(observations, list(out), env)["goal"]
            for (d, b), (a, u) in zip(goal, out.items()):
                trace[a].append((float(d), abs(float(b)), float(u[0]) / max(abs(float(u[1])),
                                                                               1e-3)))
        return out

    pol.act = recording_act  # type: ignore[method-assign]  # the policy's own call, recorded
    env = uncertain_crowd.parallel_env(scenario="sensor_malfunction", n_robots=20)
    rows, total = [], 0
    for s in seeds:
        trace = {a: [] for a in env.possible_agents}
        result = run_episode(env, pol, s)
        total += len(result.robots)
        rows += [np.median(np.array(trace[r.agent][-LAST:]), axis=0)
                 for r in result.robots if r.outcome == "stuck"]
    return total, np.array(rows).reshape(-1, 3)


def in_training(run: Path) -> dict[int, float]:
    """Success of the in-training evaluations by episode (``eval.csv``)."""
    with open(run / "eval.csv", newline="") as f:
        return {int(r["episode"]): float(r["success_rate"]) for r in csv.DictReader(f)}


def main() -> None:
    torch.set_num_threads(1)
    print(f"<!-- {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {cpu_model()}, "
          "one torch thread -->\n")
    print("| run | `full` cell success | in training, ep 49 / 99 | timed out / robot-episodes | "
          "their distance (m) | their goal bearing (rad) | their turning radius (m) |")
    print("|---|---|---|---|---|---|---|")
    for v in VARIANTS:
        for run in sorted(HERE.glob(f"{v}-seed*"), key=lambda p: int(p.name.rsplit("d", 1)[1])):
            cell = HERE / "cells" / run.name / "full" / "summary.json"
            full = json.loads(cell.read_text())["rates"]["success"]["rate"]
            ev = in_training(run)
            n, m = last_steps(run / "policy.pt")
            med = (" | ".join(f"{x:.2f}" for x in np.median(m, axis=0)) if len(m)
                   else "- | - | -")
            print(f"| {run.name} | {full:.1%} | {ev[49]:.0%} / {ev[99]:.0%} | {len(m)} / {n} | "
                  f"{med} |", flush=True)


if __name__ == "__main__":
    main()
