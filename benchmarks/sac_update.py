"""Benchmark: SAC gradient updates per second of the paper-sized networks, ours vs a
straightforward CleanRL-style update on the same networks, in one run.

Networks: the Long et al. trunk (Conv1d(3->32, k5, s2), Conv1d(32->32, k3, s2), FC 256, FC 128)
over 180 beams for the actor and each of the twin critics. "ours" is
:class:`trainers.sac.learner.SoftActorCritic` (both critics in one module, the actor loss through
the critics' action-free features without gradients, the temperature loss from the actor step's
log-probabilities, fused target update); "reference" is
:class:`trainers.sac.reference.ReferenceSAC` (two separate critics, full critic forward and
backward in the actor loss, a further actor pass for the temperature, a Python loop for the target
update). ``tests/test_sac.py`` checks that the two compute the same update.

The two are timed in alternating rounds on the same batch, so a load that changes during the run
affects both alike; the table gives medians. FLOPs per update are counted with
``torch.utils.flop_counter.FlopCounterMode`` (matrix products and convolutions, forward and
backward), and GFLOP/s = FLOPs per update / median time.

The *ceiling* lines bound what any implementation of this update could gain on the machine: the
machine's matrix-product rate (the median GFLOP/s of a 2048 x 2048 fp32 ``torch.mm`` at the same
thread count, MKL's best case) applied to every FLOP of ours gives the least time ours could take,
and the reference's measured time over it the largest speed-up any kernel work could show. The
convolutions (32 channels, kernels 5 and 3) run well below that rate; the second, tighter
ceiling gives them the rate of the critics' two convolutions alone (forward and backward), and
still counts nothing for the element-wise work and Adam. ``--profile`` prints where ours spends
its time (torch profiler, operators by self time).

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
from policies.layouts import uncertainty_layout
from trainers.common.hardware import cpu_has_bf16, resolve_precision
from trainers.sac.learner import SoftActorCritic
from trainers.sac.reference import ReferenceSAC
from trainers.sac.schedules import TemperatureSchedule

N_BEAMS = 180


def make_batch(obs_dim: int, n: int, uncertainty: bool, g: torch.Generator) -> dict:
    obs = 4.0 * torch.rand(n, obs_dim, generator=g)
    if uncertainty:
        obs[:, uncertainty_layout(N_BEAMS)["uncertainty"]] *= 0.05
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
        o16 = SoftActorCritic(a16, c16, schedule, alpha_init=0.1, precision="bf16")
        out["ours (bf16 autocast)"] = lambda b, gen: o16.update(b, gen)
    return out, actor.obs_dim


def count_flops(update, batch, gen) -> tuple[float, float]:
    """(all FLOPs, convolution FLOPs) of one call of ``update``."""
    counter = FlopCounterMode(display=False)
    with counter:
        update(batch, gen)
    ops = counter.get_flop_counts().get("Global", {})
    conv = sum(v for op, v in ops.items() if "convolution" in str(op))
    return float(counter.get_total_flops()), float(conv)


def conv_rate(n: int, repeats: int = 5) -> float:
    """Median GFLOP/s of the twin critics' two convolutions, forward and backward (weights),
    on ``n`` scans: the rate the update's convolutions reach at best."""
    g = torch.Generator().manual_seed(0)
    x = torch.rand(n, 3, N_BEAMS, generator=g)
    w1 = torch.randn(64, 3, 5, generator=g, requires_grad=True)
    w2 = torch.randn(64, 32, 3, generator=g, requires_grad=True)

    def step():
        h = torch.relu(torch.conv1d(x, w1, stride=2))
        torch.conv1d(h, w2, stride=2, groups=2).sum().backward()

    counter = FlopCounterMode(display=False)
    with counter:
        step()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        step()
        times.append(time.perf_counter() - t)
    return counter.get_total_flops() / statistics.median(times) / 1e9


def gemm_rate(n: int = 2048, repeats: int = 5) -> float:
    """Median GFLOP/s of an ``n x n`` fp32 matrix product at the current thread count."""
    g = torch.Generator().manual_seed(0)
    a, b = torch.randn(n, n, generator=g), torch.randn(n, n, generator=g)
    a @ b
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        a @ b
        times.append(time.perf_counter() - t)
    return 2.0 * n ** 3 / statistics.median(times) / 1e9


def print_profile(update, batch, gen, rows: int = 15) -> None:
    """Operators of ``update`` by self CPU time (torch profiler, 5 updates)."""
    from torch.profiler import ProfilerActivity, profile

    update(batch, gen)
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(5):
            update(batch, gen)
    print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=rows))


def print_ceilings(ceilings: list[tuple], threads: int) -> None:
    """The fastest each batch's update could be here: every FLOP at the matrix-product rate,
    and with the convolutions at their own best rate."""
    rate = gemm_rate()
    print(f"\nceiling: matrix products run at {rate:.1f} GFLOP/s here ({threads} threads, "
          "2048 x 2048 fp32)")
    for n, f, conv, ref in ceilings:
        least = f / 1e9 / rate
        c_rate = conv_rate(n)
        tighter = (f - conv) / 1e9 / rate + conv / 1e9 / c_rate
        print(f"- batch {n}: every FLOP of ours at that rate: {1e3 * least:.1f} ms per update, "
              f"at most {ref / least:.2f}x the reference's {1e3 * ref:.1f} ms; with the "
              f"convolutions ({100 * conv / f:.0f} % of the FLOPs) at their own best rate "
              f"({c_rate:.1f} GFLOP/s, forward and backward) and nothing else costing time: "
              f"{1e3 * tighter:.1f} ms, at most {ref / tighter:.2f}x")


def parse_args() -> argparse.Namespace:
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
    parser.add_argument("--profile", action="store_true",
                        help="also print ours' operators by self time (torch profiler)")
    return parser.parse_args()


def main() -> None:
    args = parse_args()
    torch.set_num_threads(args.threads)
    print(f"# SAC update, {args.policy} networks, {N_BEAMS} beams; "
          f"{time.strftime('%Y-%m-%d')}, {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} CPUs, torch {torch.__version__}, {args.threads} threads, "
          f"load average {os.getloadavg()[0]:.1f}; bf16 units: "
          f"{'yes' if cpu_has_bf16() else 'no'} (--precision auto picks "
          f"{resolve_precision('auto', torch.device('cpu'))})\n")
    print("| batch | update | ms / update | updates / s | GFLOP / update | GFLOP/s | speed-up |")
    print("|---|---|---|---|---|---|---|")
    ceilings, profiles = [], []
    for n in args.batch:
        learners, obs_dim = make_learners(args.policy, args.bf16)
        g = torch.Generator().manual_seed(n)
        batch = make_batch(obs_dim, n, args.policy == "uncertainty", g)
        gens = {k: torch.Generator().manual_seed(1) for k in learners}
        counted = {k: count_flops(f, batch, gens[k]) for k, f in learners.items()}
        flops = {k: v[0] for k, v in counted.items()}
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
        ceilings.append((n, *counted["ours"], ref))
        if args.profile:
            profiles.append((n, learners["ours"], batch, gens["ours"]))
    print_ceilings(ceilings, args.threads)
    for n, update, batch, gen in profiles:
        print(f"\n# ours, batch {n}: operators by self time")
        print_profile(update, batch, gen)


if __name__ == "__main__":
    main()
