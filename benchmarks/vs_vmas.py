"""Benchmark: agent-steps/s of this env and of VMAS's ``navigation`` scenario side by side, on
one CPU core, at the same number of agents with 180 LiDAR rays of 4 m.

VMAS (the Vectorized Multi-Agent Simulator, ``pip install vmas``; it is not a dependency of
this project: ``bash scripts/setup.sh vmas`` adds it) steps a batch of worlds at once in
PyTorch; it is what a user who wants speed picks. Each N is measured for VMAS at every batch
size of ``--batches`` (VMAS's best is reported with the others) and for this env (one world of
N robots), in alternating rounds so that a load that changes during the run affects both.

What one step does:

- **VMAS navigation**: its own force-based physics with 2 substeps (agents as discs, collisions
  resolved by penalty forces), a 180-ray LiDAR per agent against the other agents (VMAS's
  vectorised ray casting), observations and rewards; agents spawn in a square of side
  ``sqrt(N / 0.25)`` m (``world_spawning_x/y``, the same density as ours), unbounded world,
  random actions in [-1, 1].
- **this env**: Box2D rigid bodies (contacts detected and resolved), the numba LiDAR against
  walls and every robot, observations, rewards and infos of the PettingZoo ``step``; ``random``
  in a walled square of the same side, random (v, w) commands.

    python benchmarks/vs_vmas.py                      # N = 4, 20, 100
    python benchmarks/vs_vmas.py --n 20 --batches 1 32 512 --seconds 2
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))  # its sibling modules, as a script
from env_step import CROWD_DENSITY as DENSITY  # noqa: E402
from env_step import density_env, random_steps, side_of  # noqa: E402

RAYS, RANGE = 180, 4.0


def vmas_rate(n: int, batch: int, seconds: float) -> float:
    """Agent-steps/s of VMAS navigation with ``n`` agents in ``batch`` worlds."""
    import vmas

    half = side_of(n) / 2
    env = vmas.make_env("navigation", num_envs=batch, device="cpu", continuous_actions=True,
                        seed=0, n_agents=n, n_lidar_rays=RAYS, lidar_range=RANGE,
                        agent_radius=0.12, world_spawning_x=half, world_spawning_y=half)
    env.reset()
    g = torch.Generator().manual_seed(0)
    steps, elapsed = 0, 0.0
    while elapsed < seconds or steps < 3:
        actions = [torch.rand(batch, 2, generator=g) * 2 - 1 for _ in range(n)]
        t = time.perf_counter()
        env.step(actions)
        if steps >= 2:  # warm-up
            elapsed += time.perf_counter() - t
        steps += 1
    return n * batch * (steps - 2) / elapsed


def our_rate(n: int, seconds: float) -> float:
    """Agent-steps/s of this env's ``step`` with ``n`` robots in one world."""
    return random_steps(density_env(n), n, seconds, seed=0, warmup=2)[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, nargs="+", default=[4, 20, 100],
                        help="agents per world (default: 4 20 100)")
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 32, 512],
                        help="VMAS worlds per step (default: 1 32 512)")
    parser.add_argument("--seconds", type=float, default=2.0,
                        help="timed seconds per measurement (default 2)")
    parser.add_argument("--rounds", type=int, default=2,
                        help="alternating rounds; the table gives medians (default 2)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    import vmas

    print(f"# {time.strftime('%Y-%m-%d %H:%M')}  {platform.processor() or platform.machine()}  "
          f"one torch thread  load {os.getloadavg()[0]:.1f}  VMAS {vmas.__version__}  "
          f"{RAYS} rays of {RANGE:g} m, {DENSITY} agents per m^2\n")
    print("| N | ours (1 world) | " + " | ".join(f"VMAS, {b} worlds" for b in args.batches)
          + " | ours / VMAS's best |")
    print("|---|---|" + "---|" * len(args.batches) + "---|")
    our_rate(4, 0.2)  # compile / load the kernel outside the timings
    for n in args.n:
        ours, theirs = [], {b: [] for b in args.batches}
        for _ in range(args.rounds):
            ours.append(our_rate(n, args.seconds))
            for b in args.batches:
                theirs[b].append(vmas_rate(n, b, args.seconds))
        o = statistics.median(ours)
        t = {b: statistics.median(v) for b, v in theirs.items()}
        print(f"| {n} | {o:,.0f} | " + " | ".join(f"{t[b]:,.0f}" for b in args.batches)
              + f" | {o / max(t.values()):.1f}x |", flush=True)


if __name__ == "__main__":
    main()
