"""Benchmark: agent-steps/s of this env and of navground-learning's PettingZoo ``ParallelEnv``
side by side, on one CPU core, at the same number of agents, density and LiDAR.

navground-learning (``pip install navground-learning``; ``bash scripts/setup.sh navground`` adds
it) is the closest peer: a PettingZoo ``ParallelEnv`` over the navground simulator, which a user
who wants a multi-robot navigation env with a LiDAR would otherwise pick. Both sides are timed
the same way: only the ``step`` call, the same random actions made outside the timing, in
alternating rounds so that a load that changes during the run affects both.

What one step does:

- **navground-learning**: navground's ``Cross`` scenario (agents travel between way-points on a
  square of side ``sqrt(N / 0.25)`` m, crossing in the middle; no walls), two-wheel
  differential-drive kinematics of 1 m/s, a 180-beam ``Lidar`` state estimation of 4 m over the
  front 180 deg (C++, against the other agents), ``ControlActionConfig`` velocity actions, the
  flat default observation (LiDAR, target direction and distance, velocity), a zero reward (the
  default) and navground's world step (kinematic: collisions are detected, agents do not bounce).
- **this env**: ``random`` in a walled square of the same side: Box2D rigid bodies (contacts
  detected and resolved), the numba LiDAR of 180 beams and 4 m against walls and every robot,
  observations, rewards and infos.

    python benchmarks/vs_navground.py                 # N = 20, 100
    python benchmarks/vs_navground.py --n 20 --rounds 5 --seconds 3
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # its sibling modules, as a script
from env_step import random_steps  # noqa: E402
from vs_vmas import our_rate, side_of  # noqa: E402

RAYS, RANGE = 180, 4.0


def navground_env(n: int):
    """navground-learning's shared ``ParallelEnv`` of ``n`` agents (module docstring)."""
    try:
        from navground import sim
        from navground.learning.config import ControlActionConfig, DefaultObservationConfig
        from navground.learning.parallel_env import shared_parallel_env
    except ImportError as e:
        raise SystemExit("benchmarks/vs_navground.py needs navground-learning: "
                         "bash scripts/setup.sh navground") from e
    scenario = sim.load_scenario(f"""
type: Cross
side: {side_of(n):.4f}
agent_margin: 0.1
target_margin: 0.1
tolerance: 0.5
groups:
  - type: thymio
    number: {n}
    radius: 0.12
    control_period: 0.1
    kinematics: {{type: 2WDiff, wheel_axis: 0.23, max_speed: 1.0}}
    behavior: {{type: Dummy}}
""")
    lidar = sim.load_state_estimation(f"""
type: Lidar
resolution: {RAYS}
range: {RANGE}
start_angle: {-np.pi / 2:.7f}
field_of_view: {np.pi:.7f}
""")
    observation = DefaultObservationConfig(flat=True, include_target_direction=True,
                                           include_target_distance=True, include_velocity=True)
    return shared_parallel_env(scenario=scenario, sensor=lidar, action=ControlActionConfig(),
                               observation=observation, time_step=0.1,
                               terminate_if_idle=False)


def navground_rate(n: int, seconds: float) -> float:
    """Agent-steps/s of navground-learning's ``step`` with ``n`` agents: the same timing loop
    and random actions as ours (:func:`env_step.random_steps`; navground-learning's actions are
    normalised to [-1, 1] as ours are in m/s and rad/s)."""
    return random_steps(navground_env(n), n, seconds, seed=0, warmup=2)[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, nargs="+", default=[20, 100],
                        help="agents per world (default: 20 100)")
    parser.add_argument("--seconds", type=float, default=2.0,
                        help="timed seconds per measurement (default 2)")
    parser.add_argument("--rounds", type=int, default=3,
                        help="alternating rounds; the table gives medians (default 3)")
    args = parser.parse_args()
    from importlib.metadata import version

    print(f"# {time.strftime('%Y-%m-%d %H:%M')}  {platform.processor() or platform.machine()}  "
          f"load {os.getloadavg()[0]:.1f}  navground {version('navground')}  "
          f"navground-learning {version('navground-learning')}  {RAYS} beams of {RANGE:g} m\n")
    print("| N | ours | navground-learning | ours / navground-learning | per-round ratios |")
    print("|---|---|---|---|---|")
    our_rate(4, 0.2)  # compile / load the kernel outside the timings
    for n in args.n:
        ours, theirs = [], []
        for _ in range(args.rounds):
            ours.append(our_rate(n, args.seconds))
            theirs.append(navground_rate(n, args.seconds))
        o, t = statistics.median(ours), statistics.median(theirs)
        ratios = ", ".join(f"{a / b:.2f}" for a, b in zip(ours, theirs))
        print(f"| {n} | {o:,.0f} | {t:,.0f} | {o / t:.2f}x | {ratios} |", flush=True)


if __name__ == "__main__":
    main()
