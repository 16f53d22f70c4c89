"""Benchmark: env-steps/s and agent-steps/s of the full ``ParallelEnv.step``.

N = 5, 20, 50, 100 robots in a 12 x 12 m walled world with 10 static boxes and 180 beams;
observations, rewards and infos included. Each N runs with the project's LiDAR kernel and with
the Box2D ``RayCast`` reference side by side, in one process. Robots drive with seeded random
commands (v in [0, 0.3] m/s, w in [-1, 1] rad/s); an episode is reset (and the reset not timed)
when fewer than 80% of its robots are still live.

    python benchmarks/env_step.py            # all N, both backends
    python benchmarks/env_step.py --n 20 --seconds 3
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

import uncertain_crowd


def measure(n_robots: int, backend: str, seconds: float, seed: int = 0) -> tuple[float, float]:
    env = uncertain_crowd.parallel_env(
        scenario="random", n_robots=n_robots, world_size=12.0, n_obstacles=10,
        obstacle_shapes=("box",), max_cycles=10**9, lidar_backend=backend)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    steps = agent_steps = 0
    elapsed = 0.0
    warmup = 20
    while elapsed < seconds:
        if len(env.agents) < 0.8 * n_robots:
            env.reset(seed=int(rng.integers(2**31)))
        live = env.agents
        a = np.column_stack([rng.uniform(0, 0.3, len(live)), rng.uniform(-1, 1, len(live))])
        actions = dict(zip(live, a.astype(np.float32)))
        t = time.perf_counter()
        env.step(actions)
        if warmup:
            warmup -= 1
            continue
        elapsed += time.perf_counter() - t
        steps += 1
        agent_steps += len(live)
    return steps / elapsed, agent_steps / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, nargs="+", default=[5, 20, 50, 100],
                        help="robot counts (default: 5 20 50 100)")
    parser.add_argument("--seconds", type=float, default=3.0,
                        help="timed seconds per (N, backend) for the kernel (default 3)")
    parser.add_argument("--reference-seconds", type=float, default=3.0,
                        help="timed seconds per N for the Box2D reference (default 3)")
    args = parser.parse_args()
    print(f"# {time.strftime('%Y-%m-%d')}  {platform.processor() or platform.machine()}  "
          f"{os.cpu_count()} cores  Python {platform.python_version()}  numpy {np.__version__}")
    print("| N | kernel env-steps/s | kernel agent-steps/s | Box2D RayCast env-steps/s | "
          "Box2D agent-steps/s | speed-up |")
    print("|---|---|---|---|---|---|")
    measure(5, "numba", 0.2)  # compile / load the kernel outside the timings
    for n in args.n:
        k_env, k_agent = measure(n, "numba", args.seconds)
        r_env, r_agent = measure(n, "box2d", args.reference_seconds)
        print(f"| {n} | {k_env:,.0f} | {k_agent:,.0f} | {r_env:,.1f} | {r_agent:,.0f} | "
              f"{k_env / r_env:.1f}x |", flush=True)


if __name__ == "__main__":
    main()
