"""Benchmark: SAC gradient updates per second of the paper-sized networks, ours vs a
straightforward CleanRL-style update on the same networks, in one run.

Networks: the Long et al. trunk (Conv1d(3->32, k5, s2), Conv1d(32->32, k3, s2), FC 256, FC 128)
over 180 beams for the actor and each of the twin critics. "ours" is
:class:`trainers.sac.SoftActorCritic` (both critics in one module, the actor loss through the
critics' action-free features without gradients, the temperature loss from the actor step's
log-probabilities, fused target update); "reference" is :class:`trainers.sac_reference.ReferenceSAC`
(two separate critics, full critic forward and backward in the actor loss, a further actor pass
for the temperature, a Python loop for the target update). ``tests/test_sac.py`` checks that the
two compute the same update.

The two are timed in alternating rounds on the same batch, so a load that changes during the run
affects both alike; the table gives medians. FLOPs per update are counted with
``torch.utils.flop_counter.FlopCounterMode`` (matrix products and convolutions, forward and
backward), and GFLOP/s = FLOPs per update / median time.

    python benchmarks/sac_update.py                    # batch 256 and 1024, 2 threads
    python benchmarks/sac_update.py --threads 1 --batch 256 --rounds 9
    python benchmarks/sac_update.py --bf16             # also ours under CPU bf16 autocast

On a machine shared with other jobs, run it with ``OMP_WAIT_POLICY=PASSIVE`` (or ``--threads
1``): OpenMP threads that spin-wait for a core someone else holds make every multi-threaded
kernel many times slower (measured: 1.2 s instead of 0.2 s per update at batch 256).
"""

from __future__ import annotations

import argparse
import copy
import os
import platform
import statistics
import time

import torch
from torch.utils.flop_counter import FlopCounterMode

from policies.actors import GaussianActor, UncertaintyAwareActor
from policies.critics import TwinQCritic
from trainers.sac import SoftActorCritic
from trainers.sac_reference import ReferenceSAC
from trainers.schedules import TemperatureSchedule

N_BEAMS = 180


def make_batch(obs_dim: int, n: int, uncertainty: bool, g: torch.Generator) -> dict:
    obs = 4.0 * torch.rand(n, obs_dim, generator=g)
    if uncertainty:
        obs[:, 2 * N_BEAMS + 4:] *= 0.05
    return {"obs": obs, "action": torch.rand(n, 2, generator=g) * torch.tensor([1.0, 2.0])
            - torch.tensor([0.0, 1.0]), "reward": torch.randn(n, generator=g),
            "next_obs": obs.roll(1, 0), "terminated": (torch.rand(n, generator=g) < 0.05).float()}


def make_learners(policy: str, bf16: bool, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    if policy == "uncertainty":
        actor = UncertaintyAwareActor(N_BEAMS, sigma_lo=0.01, sigma_hi=0.1, generator=g)
        schedule = TemperatureSchedule()
    else:
        actor = GaussianActor(N_BEAMS, generator=g)
        schedule = None
    critic = TwinQCritic.for_actor(actor, generator=g)
    ref = ReferenceSAC(copy.deepcopy(actor), critic, alpha=0.1, autotune=schedule is None)
    ours = SoftActorCritic(actor, critic, schedule, alpha_init=0.1)
    out = {"ours": (lambda b, gen: ours.update(b, gen)),
           "reference": (lambda b, gen: ref.update(
               b, gen, alpha=ours.alpha if schedule is not None else None))}
    if bf16:
        a16, c16 = copy.deepcopy(actor), copy.deepcopy(critic)
        o16 = SoftActorCritic(a16, c16, schedule, alpha_init=0.1, autocast_bf16=True)
        out["ours (bf16 autocast)"] = lambda b, gen: o16.update(b, gen)
    return out, actor.obs_dim


def count_flops(update, batch, gen) -> float:
    counter = FlopCounterMode(display=False)
    with counter:
        update(batch, gen)
    return float(counter.get_total_flops())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--batch", type=int, nargs="+", default=[256, 1024],
                        help="batch sizes (default: 256 1024)")
    parser.add_argument("--threads", type=int, default=2, help="torch threads (default 2)")
    parser.add_argument("--policy", choices=["baseline", "uncertainty"], default="baseline",
                        help="actor (and temperature) of the update (default: baseline, with "
                             "automatic temperature)")
    parser.add_argument("--rounds", type=int, default=5,
                        help="alternating timing rounds per variant (default 5)")
    parser.add_argument("--updates", type=int, default=3,
                        help="updates timed per round (default 3)")
    parser.add_argument("--bf16", action="store_true",
                        help="also time ours under CPU bf16 autocast")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(f"# SAC update, {args.policy} networks, {N_BEAMS} beams; "
          f"{time.strftime('%Y-%m-%d')}, {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} CPUs, torch {torch.__version__}, {args.threads} threads, "
          f"load average {os.getloadavg()[0]:.1f}\n")
    print("| batch | update | ms / update | updates / s | GFLOP / update | GFLOP/s | speed-up |")
    print("|---|---|---|---|---|---|---|")
    for n in args.batch:
        learners, obs_dim = make_learners(args.policy, args.bf16)
        g = torch.Generator().manual_seed(n)
        batch = make_batch(obs_dim, n, args.policy == "uncertainty", g)
        gens = {k: torch.Generator().manual_seed(1) for k in learners}
        flops = {k: count_flops(f, batch, gens[k]) for k, f in learners.items()}
        for k, f in learners.items():  # warm-up
            f(batch, gens[k])
        times: dict[str, list[float]] = {k: [] for k in learners}
        for _ in range(args.rounds):
            for k, f in learners.items():
                t = time.perf_counter()
                for _ in range(args.updates):
                    f(batch, gens[k])
                times[k].append((time.perf_counter() - t) / args.updates)
        ref = statistics.median(times["reference"])
        for k in learners:
            m = statistics.median(times[k])
            print(f"| {n} | {k} | {1e3 * m:.1f} | {1 / m:.2f} | {flops[k] / 1e9:.2f} | "
                  f"{flops[k] / 1e9 / m:.1f} | {ref / m:.2f}x |")


if __name__ == "__main__":
    main()
