"""Where the stuck robots of an evaluation are when their time runs out.

For every robot-episode that ended "stuck" in an ``uncertain-crowd evaluate`` folder (with its
``poses/``), over the last 5 s (50 steps): the mean speed v and |w| from the poses, the goal's
|bearing| in the robot's frame, the distance to the goal, and the closest the robot ever came to
its goal. A robot circling its goal has the goal at about 90 deg and a distance of about v / |w|.

    python results/quick_preset/stuck_orbits.py runs/<run>/eval_sensor_malfunction
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

DT_S, LAST = 0.1, 50


def stuck_robots(out: Path) -> dict[str, np.ndarray]:
    rows = [r for r in csv.DictReader(open(out / "robot_episodes.csv")) if r["outcome"] == "stuck"]
    found: dict[str, list[float]] = {k: [] for k in
                                     ("v", "|w|", "|bearing| deg", "distance", "v/|w|", "closest")}
    for r in rows:
        z = np.load(out / "poses" / f"seed_{r['seed']}.npz")
        i = int(r["agent"].split("_")[1])
        poses, goal = z["poses"][:, i], z["goals"][i]
        last = poses[-LAST - 1:]
        v = np.linalg.norm(np.diff(last[:, :2], axis=0), axis=1) / DT_S
        w = np.abs(np.angle(np.exp(1j * np.diff(last[:, 2])))) / DT_S
        rel = goal - last[:-1, :2]
        bearing = np.angle(np.exp(1j * (np.arctan2(rel[:, 1], rel[:, 0]) - last[:-1, 2])))
        found["v"].append(v.mean())
        found["|w|"].append(w.mean())
        found["|bearing| deg"].append(np.degrees(np.abs(bearing)).mean())
        found["distance"].append(np.linalg.norm(rel, axis=1).mean())
        found["v/|w|"].append(v.mean() / max(w.mean(), 1e-9))
        found["closest"].append(np.linalg.norm(goal - poses[:, :2], axis=1).min())
    return {k: np.array(v) for k, v in found.items()}


def main(out: Path) -> None:
    found = stuck_robots(out)
    print(f"{out}: {len(found['v'])} stuck robot-episodes; median [10th, 90th percentile]")
    for name, a in found.items():
        if len(a):
            print(f"  {name:14s} {np.median(a):7.3f} [{np.quantile(a, 0.1):.3f}, "
                  f"{np.quantile(a, 0.9):.3f}]")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
