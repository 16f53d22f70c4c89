"""What each MARL client's wrapper costs on top of the env: 300 steps of 20 robots, raw and
through PettingZoo's AEC conversion, SuperSuit's vector env (with ``BlackDeath``), TorchRL's
``PettingZooWrapper`` rollout (with the env's full infos and with ``infos="outcome"``) and
RLlib's ``ParallelPettingZooEnv``.

Every client drives the same scene (``sensor_malfunction``, 20 robots) with the same constant
command, a slow turn (v 0.05 m/s, w 0.5 rad/s) in which no robot meets another or its goal, so
all 20 stay live for all steps and every client does the same simulation work. Per client: the
best of ``--repeats`` timings of ``--steps`` steps (after one warm-up run), the time per step and
the ratio to the raw env. A client whose library is not installed is skipped.

    .venv/bin/python benchmarks/interop_overhead.py                 # markdown table
    .venv/bin/python benchmarks/interop_overhead.py --steps 50 --repeats 1
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import tyro
from pettingzoo.utils.conversions import parallel_to_aec

import uncertain_crowd
from uncertain_crowd.wrappers import BlackDeath

COMMAND = np.array([0.05, 0.5], np.float32)


@dataclass
class Args:
    steps: int = 300
    """env steps per timing"""
    robots: int = 20
    repeats: int = 3
    """timings per client; the best is kept"""
    torch_threads: int = 1


def make_env(args: Args, infos: str = "full"):
    return uncertain_crowd.parallel_env(scenario="sensor_malfunction", n_robots=args.robots,
                                        max_cycles=args.steps + 10, infos=infos)


def raw(args: Args) -> Callable[[], None]:
    env = make_env(args)
    actions = {a: COMMAND for a in env.possible_agents}

    def run() -> None:
        env.reset(seed=0)
        for _ in range(args.steps):
            env.step(actions)
        assert len(env.agents) == args.robots
    return run


def aec(args: Args) -> Callable[[], None]:
    env = parallel_to_aec(make_env(args))

    def run() -> None:
        env.reset(seed=0)
        for _ in range(args.steps * args.robots):
            env.step(COMMAND)
    return run


def supersuit_vec(args: Args) -> Callable[[], None] | None:
    try:
        import supersuit as ss
    except ImportError:
        return None
    vec = ss.pettingzoo_env_to_vec_env_v1(BlackDeath(make_env(args)))
    actions = np.tile(COMMAND, (args.robots, 1))

    def run() -> None:
        vec.reset(seed=0)
        for _ in range(args.steps):
            vec.step(actions)
    return run


def torchrl_rollout(args: Args, infos: str = "full") -> Callable[[], None] | None:
    try:
        import torch
        from torchrl.envs.libs.pettingzoo import PettingZooWrapper
    except ImportError:
        return None
    torch.set_num_threads(args.torch_threads)
    env = PettingZooWrapper(make_env(args, infos), use_mask=True, done_on_any=False)
    command = torch.from_numpy(np.tile(COMMAND, (args.robots, 1)))

    def policy(td):
        td["robot", "action"] = command.clone()
        return td

    def run() -> None:
        env.set_seed(0)
        td = env.rollout(args.steps, policy, break_when_any_done=False)
        assert td["next", "robot", "mask"][-1].all()
    return run


def rllib_env(args: Args) -> Callable[[], None] | None:
    try:
        from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
    except ImportError:
        return None
    env = ParallelPettingZooEnv(make_env(args))
    actions = {a: COMMAND for a in env.par_env.possible_agents}

    def run() -> None:
        env.reset(seed=0)
        for _ in range(args.steps):
            env.step(actions)
    return run


CLIENTS = {"raw ParallelEnv": raw, "PettingZoo AEC (parallel_to_aec)": aec,
           "SuperSuit vector env (BlackDeath)": supersuit_vec,
           "TorchRL PettingZooWrapper.rollout": torchrl_rollout,
           "TorchRL PettingZooWrapper.rollout, infos='outcome'":
               lambda args: torchrl_rollout(args, infos="outcome"),
           "RLlib ParallelPettingZooEnv.step": rllib_env}


def main(args: Args) -> None:
    rows = []
    for name, make in CLIENTS.items():
        run = make(args)
        if run is None:
            print(f"{name}: not installed, skipped")
            continue
        run()  # warm-up: compiled kernels, first allocations
        best = min(_timed(run) for _ in range(args.repeats))
        rows.append((name, best / args.steps * 1e3))
    base = rows[0][1]
    print(f"{args.steps} steps of {args.robots} robots, best of {args.repeats}\n")
    print("| client | ms / step | x raw |\n|---|---|---|")
    for name, ms in rows:
        print(f"| {name} | {ms:.2f} | {ms / base:.2f} |")


def _timed(run: Callable[[], None]) -> float:
    start = time.perf_counter()
    run()
    return time.perf_counter() - start


if __name__ == "__main__":
    main(tyro.cli(Args))
