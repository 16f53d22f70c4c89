"""Benchmark: env-steps/s and agent-steps/s of the full ``ParallelEnv.step``.

N = 5, 20, 50, 100 robots in a 12 x 12 m walled world with 10 static boxes and 180 beams;
observations, rewards and infos included. Each N runs with the project's LiDAR kernel and with
the Box2D ``RayCast`` reference side by side, in one process. Robots drive with seeded random
commands (v in [0, 0.3] m/s, w in [-1, 1] rad/s); an episode is reset (and the reset not timed)
when fewer than 80% of its robots are still live.

    python benchmarks/env_step.py            # all N, both backends
    python benchmarks/env_step.py --n 20 --seconds 3

``--crowd`` measures how the per-agent cost scales at constant density instead: ``random`` with
``world_size`` = sqrt(N / 0.25) m (0.25 robots per m^2, walls around), N = 20, 100, 1,000 and
10,000, every robot spinning in place (w = 1 rad/s, v = 0, so the density stays put), the
project's kernel only; the last column is the agent-steps/s over N = 100's. Each N gets a few
steps of warm-up; the reset (placing the robots) is timed apart.

    python benchmarks/env_step.py --crowd

``--fixed-steps K`` times a fixed amount of work instead, for timing whole processes of two
versions side by side (``farm-bench --vs``, the other version's package on ``PYTHONPATH``): K
steps per N of ``random`` at the crowd's density with the seeded random commands above (the
scene of ``benchmarks/vs_vmas.py``), the resets included; it prints agent-steps/s.

    python benchmarks/env_step.py --fixed-steps 30000 --n 4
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
    return random_steps(env, n_robots, seconds, seed, warmup=20)


def random_steps(env, n_robots: int, seconds: float, seed: int = 0,
                 warmup: int = 20, max_steps: int | None = None) -> tuple[float, float]:
    """(env-steps/s, agent-steps/s) of ``env.step`` with random slow actions for ``seconds`` of
    timed steps (or, with ``max_steps``, that many) after ``warmup`` untimed ones; a reset
    whenever fewer than 80 % of the robots are live."""
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    steps = agent_steps = 0
    elapsed = 0.0
    while elapsed < seconds if max_steps is None else steps < max_steps:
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


CROWD_DENSITY = 0.25  # robots per m^2
DEFAULT_N = [5, 20, 50, 100]


def side_of(n_robots: int) -> float:
    """The side (m) of the square that holds ``n_robots`` at CROWD_DENSITY."""
    return float(np.sqrt(n_robots / CROWD_DENSITY))


def density_env(n_robots: int):
    """``random`` with ``n_robots`` in a walled square at CROWD_DENSITY, goals at least
    min(3 m, half the side) from the starts (the scene of ``benchmarks/vs_vmas.py``)."""
    side = side_of(n_robots)
    return uncertain_crowd.parallel_env(scenario="random", n_robots=n_robots, world_size=side,
                                        min_start_goal_distance=min(3.0, side / 2),
                                        max_cycles=10**9)


def crowd(n_robots: int, seconds: float, max_steps: int = 300) -> tuple[float, float]:
    """(agent-steps/s, reset seconds) of N spinning robots at CROWD_DENSITY."""
    env = uncertain_crowd.parallel_env(scenario="random", n_robots=n_robots,
                                       world_size=side_of(n_robots),
                                       max_cycles=10**9)
    t = time.perf_counter()
    env.reset(seed=0)
    reset_s = time.perf_counter() - t
    spin = np.array([0.0, 1.0], np.float32)
    agent_steps, elapsed, steps = 0, 0.0, 0
    while (elapsed < seconds and steps < max_steps) or steps < 6:
        actions = {a: spin for a in env.agents}
        t = time.perf_counter()
        env.step(actions)
        if steps >= 3:  # warm-up
            elapsed += time.perf_counter() - t
            agent_steps += len(actions)
        steps += 1
    return agent_steps / elapsed, reset_s


def crowd_table(ns: list[int], seconds: float) -> None:
    print("| N | world (m) | agent-steps/s | vs N = 100 | reset (s) |")
    print("|---|---|---|---|---|")
    crowd(20, 0.2)  # compile / load the kernel outside the timings
    rates = {n: crowd(n, seconds) for n in ns}
    ref = rates.get(100, rates[ns[0]])[0]
    for n, (rate, reset_s) in rates.items():
        print(f"| {n:,} | {side_of(n):.0f} | {rate:,.0f} | {rate / ref:.2f} | "
              f"{reset_s:.2f} |", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, nargs="+", default=DEFAULT_N,
                        help="robot counts (default: 5 20 50 100)")
    parser.add_argument("--seconds", type=float, default=3.0,
                        help="timed seconds per (N, backend) for the kernel (default 3)")
    parser.add_argument("--reference-seconds", type=float, default=3.0,
                        help="timed seconds per N for the Box2D reference (default 3)")
    parser.add_argument("--crowd", action="store_true",
                        help="per-agent cost at constant density for N = 20 .. 10,000 instead")
    parser.add_argument("--fixed-steps", type=int, metavar="K",
                        help="K steps per N of the crowd-density scene, resets included, for "
                             "whole-process timing of two versions (see above)")
    args = parser.parse_args()
    if args.fixed_steps:
        for n in args.n:
            t = time.perf_counter()
            steps = random_steps(density_env(n), n, 0.0, warmup=0, max_steps=args.fixed_steps)
            print(f"N = {n}: {steps[1]:,.0f} agent-steps/s ({time.perf_counter() - t:.2f} s "
                  f"with the resets)", flush=True)
        return
    if args.crowd:
        print(f"# {time.strftime('%Y-%m-%d %H:%M')}  {platform.processor() or platform.machine()}"
              f"  load {os.getloadavg()[0]:.1f}  crowd at {CROWD_DENSITY} robots / m^2")
        crowd_table(args.n if args.n != DEFAULT_N else [20, 100, 1000, 10000], args.seconds)
        return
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
