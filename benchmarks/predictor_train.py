"""Benchmark: training throughput of the uncertainty predictor (paper-sized: 2 GRU layers of 256,
180 beams) at T = 10, on CPU threads.

Measures, each after one warm-up step:

- training windows/s (forward on the last step's heads, eq. 5 loss, backward, Adam step) at the
  given batch sizes (default 4096, the paper's, and 1024, 512);
- inference windows/s (window mode, no gradient), what evaluation and calibration cost;
- one recurrent step for a team of robots (``PredictorRunner``, 20 robots), what the observation
  wrapper adds to every env step;
- with ``--data``: batches/s of reading windows from a collected dataset (memory maps).

Data are random (the cost does not depend on them), except with ``--data``.

    python benchmarks/predictor_train.py                    # about a minute on 2 cores
    python benchmarks/predictor_train.py --threads 2 --batch 4096 --steps 5
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
import torch

from policies.predictor import PredictorRunner, UncertaintyPredictor, heteroscedastic_loss


def train_rate(model: UncertaintyPredictor, batch: int, T: int, steps: int) -> float:
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    g = torch.Generator().manual_seed(0)
    scans = torch.rand(batch, T, model.n_beams, generator=g) * model.max_range
    vels = torch.rand(batch, T, 2, generator=g)
    target = torch.rand(batch, model.n_beams, generator=g)
    times = []
    for _ in range(steps + 1):
        t = time.perf_counter()
        pred, s, _ = model(scans, vels, last_only=True)
        loss = heteroscedastic_loss(pred[:, -1], target, s[:, -1])
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        times.append(time.perf_counter() - t)
    return batch / float(np.median(times[1:]))


@torch.no_grad()
def inference_rate(model: UncertaintyPredictor, batch: int, T: int, steps: int) -> float:
    scans = torch.rand(batch, T, model.n_beams) * model.max_range
    vels = torch.rand(batch, T, 2)
    times = []
    for _ in range(steps + 1):
        t = time.perf_counter()
        model(scans, vels, last_only=True)
        times.append(time.perf_counter() - t)
    return batch / float(np.median(times[1:]))


def runner_step_ms(model: UncertaintyPredictor, n_robots: int, steps: int = 50) -> float:
    runner = PredictorRunner(model, n_robots)
    robots = np.arange(n_robots)
    scans = np.random.default_rng(0).uniform(0, model.max_range, (n_robots, model.n_beams))
    vels = np.zeros((n_robots, 2), np.float32)
    runner(robots, scans, vels)
    t = time.perf_counter()
    for _ in range(steps):
        runner(robots, scans, vels)
    return 1000 * (time.perf_counter() - t) / steps


def gather_rate(data: str, batch: int, T: int, steps: int = 10) -> float:
    from trainers.predictor.dataset import ScanWindows, TrajectoryDataset

    windows = ScanWindows(TrajectoryDataset(data), "train", T)
    rng = np.random.default_rng(0)
    t = time.perf_counter()
    for _ in range(steps):
        windows.batch(rng.choice(len(windows), min(batch, len(windows)), replace=False))
    return steps * batch / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--batch", type=int, nargs="+", default=[4096, 1024, 512])
    ap.add_argument("--T", type=int, default=10)
    ap.add_argument("--steps", type=int, default=3, help="timed steps per batch size")
    ap.add_argument("--hidden", type=int, default=256)
    ap.add_argument("--data", default=None, help="a collected dataset, to time window reads")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    model = UncertaintyPredictor(hidden_size=args.hidden)
    print(f"# predictor benchmark: torch {torch.__version__}, {args.threads} threads "
          f"({os.cpu_count()} CPUs, {platform.processor() or platform.machine()}), "
          f"hidden {args.hidden}, T {args.T}, 180 beams")
    print("| batch | train windows/s | inference windows/s |")
    print("|---|---|---|")
    for b in args.batch:
        try:
            tr = train_rate(model, b, args.T, args.steps)
            inf = inference_rate(model, b, args.T, args.steps)
        except RuntimeError as err:  # out of memory on a small machine
            print(f"| {b} | failed: {err} | |")
            continue
        print(f"| {b} | {tr:.0f} | {inf:.0f} |", flush=True)
    print(f"\nPredictorRunner, 20 robots, one recurrent step: {runner_step_ms(model, 20):.2f} ms")
    if args.data:
        rate = gather_rate(args.data, 4096, args.T)
        print(f"window reads from {args.data}: {rate:.0f} windows/s")


if __name__ == "__main__":
    main()
