"""Where the robots that time out in the generalisation set are when their time runs out: at
their goal, circling it, or somewhere else (blocked, trapped), per variant and scene.

The generalisation set's healthy cells (`pillar_room`, `office`, `cluttered_corridor`, `crowd`;
deterministic actions) are replayed for the first REPEATS of their fixed test seeds (900000 + r)
with the runs' last actors, each policy call's goal observation and command recorded. The
outcomes must be the study's: every replayed robot-episode's outcome and length is checked against
the cell's `robot_episodes.csv` (the script stops on a difference). A timed-out ("stuck") robot
is put in one class by its last LAST steps:

- circling its goal: median distance to the goal under 1 m and the goal abeam (median |bearing|
  within 0.35 rad of pi/2), the fixed point of `approach.md`;
- stopped near its goal: otherwise under 1 m from it, median commanded speed under 0.05 m/s;
- moving near its goal: otherwise under 1 m from it;
- stopped far from it: median commanded speed under 0.05 m/s, 1 m or more from the goal;
- moving far from it: the rest.

Beside the classes: for the robots stopped near their goal, the median |bearing| of the goal
(pi: behind them) and of their closest LiDAR return over the last LAST steps (the smallest beam
reading, m: how close to a wall, an obstacle or another robot they stand).

Run it with the code the actors trained with (the study's, for the fault-aware actors' detector):

    cd <checkout of the study's commit 4903aa9> && PYTHONPATH=. python \
        <this repository>/results/study/ten_seeds/gen_timeouts.py > gen_timeouts.md

(from that checkout's root, so that its packages come first: the current fault detector is not
the one the fault-aware actors trained with, and their replays would differ from the study's).
"""

from __future__ import annotations

import csv
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import torch

import uncertain_crowd
from policies.base import observation_fields
from policies.learned import LearnedPolicy

try:  # the current layout, then the study's (commit 4903aa9)
    from trainers.common.hardware import cpu_model
    from trainers.evaluation.episodes import run_episode
except ImportError:
    from trainers.rollout import run_episode  # type: ignore[no-redef]
    from trainers.study_report import cpu_model  # type: ignore[no-redef]

HERE = Path(__file__).resolve().parent
VARIANTS = ("baseline", "baseline_aug", "uncertainty_fault_aug")
#: the study's generalisation scenes: scenario, options (trainers/study/config.py)
SCENES: dict[str, tuple[str, dict[str, Any]]] = {
    "pillar_room": ("pillar_room", {}),
    "office": ("office", {}),
    "cluttered_corridor": ("cluttered_corridor", {}),
    "crowd": ("random", {"n_robots": 24, "world_size": 7.0}),
}
SEED, REPEATS, LAST = 900_000, 3, 100
CLASSES = ("circling its goal", "stopped near its goal", "moving near its goal",
           "stopped far from it", "moving far from it")
STOPPED = 0.05  # m/s


def classify(trace: np.ndarray) -> str:
    """The class of a timed-out robot from its last steps: rows (distance, |bearing|, v, closest
    return)."""
    dist, bearing, speed, _ = np.median(trace[-LAST:], axis=0)
    if dist < 1.0:
        if abs(bearing - np.pi / 2) < 0.35:
            return CLASSES[0]
        return CLASSES[1] if speed < STOPPED else CLASSES[2]
    return CLASSES[3] if speed < STOPPED else CLASSES[4]


def replay(policy_file: Path, scene: str, cell: Path
           ) -> tuple[int, Counter[str], list[tuple[float, float]]]:
    """Robot-episodes, the classes of the timed-out ones and, for those stopped near their goal,
    the median |bearing| and closest return, over the first REPEATS repeats, each checked
    against the study's cell."""
    with open(cell / "robot_episodes.csv", newline="") as f:
        study = {(int(r["seed"]), r["agent"]): (r["outcome"], int(r["steps"]))
                 for r in csv.DictReader(f)}
    pol = LearnedPolicy.load(policy_file)
    act = pol.act
    trace: dict[str, list[tuple[float, float, float, float]]] = {}

    def recording_act(observations: dict[str, Any], env: Any) -> dict[str, np.ndarray]:
        out = act(observations, env)
        if out:
            fields = observation_fields(observations, list(out), env, ("goal", "scan"))
            for (d, b), scan, (a, u) in zip(fields["goal"], fields["scan"], out.items()):
                trace[a].append((float(d), abs(float(b)), float(u[0]), float(np.min(scan))))
        return out

    pol.act = recording_act  # type: ignore[method-assign]  # the policy's own call, recorded
    scenario, options = SCENES[scene]
    env = uncertain_crowd.parallel_env(scenario=scenario, **options)
    total, classes, closest = 0, Counter[str](), []
    for seed in range(SEED, SEED + REPEATS):
        trace = {a: [] for a in env.possible_agents}
        for r in run_episode(env, pol, seed).robots:
            if study[(seed, r.agent)] != (r.outcome, r.steps):
                sys.exit(f"{cell} seed {seed} {r.agent}: replayed {(r.outcome, r.steps)}, the "
                         f"study's {study[(seed, r.agent)]}: not the code the actor trained with")
            total += 1
            if r.outcome == "stuck":
                rows = np.array(trace[r.agent])
                kind = classify(rows)
                classes[kind] += 1
                if kind == CLASSES[1]:
                    closest.append((float(np.median(rows[-LAST:, 1])),
                                    float(np.median(rows[-LAST:, 3]))))
    return total, classes, closest


def main() -> None:
    torch.set_num_threads(1)
    print(f"<!-- {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {cpu_model()}, one torch "
          f"thread; repeats 0-{REPEATS - 1} of each healthy generalisation cell, the runs' last "
          f"actors; every outcome equal to the study's -->\n")
    print("| variant | scene | runs | robot-episodes | timed out | " + " | ".join(CLASSES) +
          " | stopped near: goal bearing (rad) | stopped near: closest return (m) |")
    print("|---|---|---|---|---|" + "---|" * (len(CLASSES) + 2))
    for v in VARIANTS:
        runs = sorted(HERE.glob(f"{v}-seed*"), key=lambda p: int(p.name.rsplit("d", 1)[1]))
        for scene in SCENES:
            total, classes, closest = 0, Counter[str](), []
            for run in runs:
                n, c, m = replay(run / "policy.pt", scene,
                                 HERE / "cells" / run.name / f"gen-{scene}")
                total, classes, closest = total + n, classes + c, closest + m
            stuck = sum(classes.values())
            shares = " | ".join(f"{classes[k]} ({classes[k] / max(stuck, 1):.0%})"
                                for k in CLASSES)
            near = (" | ".join(f"{x:.2f}" for x in np.median(np.array(closest), axis=0))
                    if closest else "- | -")
            print(f"| {v} | {scene} | {len(runs)} | {total} | {stuck} ({stuck / total:.0%}) | "
                  f"{shares} | {near} |", flush=True)


if __name__ == "__main__":
    main()
