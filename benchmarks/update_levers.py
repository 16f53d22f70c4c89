"""Benchmark: what the field's levers give the SAC update at the sizes a study trains with, side
by side in one process.

The ``study`` preset's update (half-width trunk: 16 filters, FC 128 and 64; batch 128; one torch
thread) is timed as it is (``eager``) and with each lever, in alternating rounds on the same
batch so that a load that changes during the run affects all alike; the table gives medians and
the ratio to ``eager``:

- ``fused Adam``: ``torch.optim.Adam(fused=True)`` for the actor and the critics (one kernel per
  step instead of a loop of element-wise ones);
- ``torch.compile``: inductor (CPU, C++ code generation) over the actor's sampling pass and the
  critics' and target critics' passes, the optimiser steps left eager; its compile time is
  printed apart and not in the figure;
- ``im2col``: the two convolutions as window copies (``Tensor.unfold``) and matrix products
  (checked equal to ``conv1d`` here before timing);
- ``smaller trunk``: 8 filters, FC 64 and 32 (other networks: a policy trained with them is
  another policy, so a gain here is worth only what the success keeps).

Then the lever the issue lists for many seeds: S seeds' critics stacked in one trunk (members
``2 S``, each seed's own batch through a grouped convolution and batched products), one forward
and backward pass, reported per seed against one seed alone.

    python benchmarks/update_levers.py                  # the study preset's sizes
    python benchmarks/update_levers.py --batch 256 --rounds 12
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
import types
import warnings

import torch
import torch.nn.functional as F

from policies.actors import GaussianActor, UncertaintyAwareActor
from policies.critics import TwinQCritic
from policies.trunk import LongTrunk, conv_output_length
from trainers.sac.learner import SoftActorCritic
from trainers.sac.schedules import TemperatureSchedule

N_BEAMS = 180
STUDY = {"conv_channels": 16, "fc_sizes": (128, 64)}
SMALLER = {"conv_channels": 8, "fc_sizes": (64, 32)}


def learner(policy: str, widths: dict, fused: bool = False, device: str = "cpu"
            ) -> SoftActorCritic:
    g = torch.Generator().manual_seed(0)
    if policy == "uncertainty":
        actor = UncertaintyAwareActor(N_BEAMS, sigma_lo=0.01, sigma_hi=0.1, generator=g, **widths)
        schedule = TemperatureSchedule()
    else:
        actor = GaussianActor(N_BEAMS, generator=g, **widths)
        schedule = None
    critic = TwinQCritic.for_actor(actor, generator=g)
    sac = SoftActorCritic(actor.to(device), critic.to(device), schedule)
    if fused:
        sac.actor_opt = torch.optim.Adam(sac.actor_params, lr=1e-3, fused=True)
        sac.critic_opt = torch.optim.Adam(sac.critic_params, lr=1e-3, fused=True)
    return sac


def im2col_features(self: LongTrunk, x: torch.Tensor) -> torch.Tensor:
    """:meth:`LongTrunk.features` with both convolutions as window copies and matrix products."""
    b, c_in, _ = x.shape
    e, c = self.members, self.conv_channels
    windows = x.unfold(2, 5, 2).permute(0, 2, 1, 3).reshape(-1, c_in * 5)
    h = F.relu(torch.addmm(self.conv1_bias, windows, self.conv1_weight.reshape(e * c, -1).t()))
    h = h.reshape(b, -1, e, c).unfold(1, 3, 2)  # [b, l2, e, c, 3]
    l2 = h.shape[1]
    h = h.permute(2, 0, 1, 3, 4).reshape(e, b * l2, c * 3)
    w2 = self.conv2_weight.reshape(e, c, c * 3).transpose(1, 2)
    h = F.relu(torch.baddbmm(self.conv2_bias.reshape(e, 1, c), h, w2)).reshape(e, b, l2 * c)
    w1 = self.fc1_weight.reshape(e, c, l2, -1).transpose(1, 2).reshape(e, l2 * c, -1)
    return F.relu(torch.baddbmm(self.fc1_bias, h, w1))


def with_im2col(sac: SoftActorCritic) -> SoftActorCritic:
    for net in (sac.actor, sac.critic, sac.target):
        trunk = net.trunk
        x = torch.rand(5, trunk.in_channels, N_BEAMS, generator=torch.Generator().manual_seed(3))
        torch.testing.assert_close(im2col_features(trunk, x), trunk.features(x))
        trunk.features = types.MethodType(im2col_features, trunk)
    return sac


def compiled(sac: SoftActorCritic) -> SoftActorCritic:
    sac.actor.sample = torch.compile(sac.actor.sample, dynamic=False)
    for net in (sac.critic, sac.target):
        net.forward = torch.compile(net.forward, dynamic=False)
    sac.critic.features = torch.compile(sac.critic.features, dynamic=False)
    sac.critic.q_from_features = torch.compile(sac.critic.q_from_features, dynamic=False)
    return sac


def make_batch(obs_dim: int, n: int, g: torch.Generator) -> dict:
    obs = 4.0 * torch.rand(n, obs_dim, generator=g)
    return {"obs": obs, "action": torch.rand(n, 2, generator=g), "next_obs": obs.roll(1, 0),
            "reward": torch.randn(n, generator=g),
            "terminated": (torch.rand(n, generator=g) < 0.05).float()}


def alternate(fns: dict, rounds: int, reps: int) -> dict[str, float]:
    """Median seconds per call of each function, timed in alternating rounds."""
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(rounds):
        for k, f in fns.items():
            t = time.perf_counter()
            for _ in range(reps):
                f()
            times[k].append((time.perf_counter() - t) / reps)
    return {k: statistics.median(v) for k, v in times.items()}


def update_levers(policy: str, n: int, rounds: int) -> None:
    variants = {"eager": learner(policy, STUDY), "fused Adam": learner(policy, STUDY, True),
                "torch.compile": compiled(learner(policy, STUDY)),
                "im2col": with_im2col(learner(policy, STUDY)),
                "smaller trunk": learner(policy, SMALLER)}
    g = torch.Generator().manual_seed(1)
    batch = make_batch(variants["eager"].actor.obs_dim, n, g)
    for k, sac in variants.items():
        t = time.perf_counter()
        for _ in range(3):
            sac.update(batch, g)
        if k == "torch.compile":
            print(f"torch.compile: first 3 updates (compilation) {time.perf_counter() - t:.1f} s")
    med = alternate({k: (lambda s=s: s.update(batch, g)) for k, s in variants.items()}, rounds, 10)
    print(f"\n| {policy} update, batch {n} | ms / update | updates / s | vs eager |")
    print("|---|---|---|---|")
    for k, m in med.items():
        print(f"| {k} | {1e3 * m:.1f} | {1 / m:.1f} | {med['eager'] / m:.2f}x |")


def stacked_pass(seeds: int, n: int):
    """One forward and backward pass of ``seeds`` seeds' twin critics stacked in one trunk."""
    e, c, (h1, h2) = 2 * seeds, STUDY["conv_channels"], STUDY["fc_sizes"]
    trunk = LongTrunk(3 * seeds, N_BEAMS, 6, 1, e, c, (h1, h2))
    # every seed its own scans: the first convolution grouped by seed (the trunk shares it)
    w1 = torch.nn.Parameter(torch.randn(e * c, 3, 5))
    x = torch.rand(n, 3 * seeds, N_BEAMS)
    extras = torch.rand(e, n, 6)
    flat = c * conv_output_length(N_BEAMS)

    def step():
        h = F.relu(F.conv1d(x, w1, trunk.conv1_bias, stride=2, groups=seeds))
        h = F.relu(F.conv1d(h, trunk.conv2_weight, trunk.conv2_bias, stride=2, groups=e))
        h = F.relu(torch.baddbmm(trunk.fc1_bias, h.reshape(n, e, flat).transpose(0, 1),
                                 trunk.fc1_weight))
        trunk.head(h, extras).sum().backward()
    return step


def stacking(n: int, rounds: int) -> None:
    counts = (1, 2, 4, 8)
    med = alternate({s: stacked_pass(s, n) for s in counts}, rounds, 5)
    print(f"\n| seeds stacked (critics, batch {n} each) | ms / pass | ms per seed | "
          "throughput vs 1 seed |")
    print("|---|---|---|---|")
    for s in counts:
        print(f"| {s} | {1e3 * med[s]:.1f} | {1e3 * med[s] / s:.1f} | "
              f"{med[1] * s / med[s]:.2f}x |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--batch", type=int, default=128, help="batch size (default 128)")
    parser.add_argument("--rounds", type=int, default=8,
                        help="alternating timing rounds (default 8)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    warnings.filterwarnings("ignore")
    print(f"# update levers, {time.strftime('%Y-%m-%d %H:%M')}, "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, torch "
          f"{torch.__version__}, {args.threads} thread(s), load average "
          f"{os.getloadavg()[0]:.1f}")
    for policy in ("baseline", "uncertainty"):
        update_levers(policy, args.batch, args.rounds)
    stacking(args.batch, args.rounds)


if __name__ == "__main__":
    main()
