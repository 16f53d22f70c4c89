"""Robot-level aggregates of the fault evidence, faulty against healthy robot-steps (AUROC), on the
detector's development seeds 10000-10001 at FOV 90 (the lockstep protocol of `detect-faults`):
what a speed cap driven by the evidence could see, alone and combined with eq. 6's mapped
uncertainty of the fault-aware form.

    python results/fault_detection/aggregates.py > results/fault_detection/aggregates.md

Aggregates of the per-beam evidence e_i of a robot at a step: the sum over beams; its peak
memory ``m_t = max(lam m_{t-1}, sum_t)``; its exponential average; the largest e_i. Combined:
``max(A, kappa clip((m_t - F0) / K, 0, 1))`` with A eq. 6's sigma_bar_a of the fault-aware form
(`policies.fault_aware`, the committed predictor).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch

from policies.mapping import mapped_uncertainty
from policies.observers import PredictorObserver
from policies.predictor import UncertaintyPredictor
from trainers.common.hardware import cpu_model
from trainers.common.stats import auroc
from trainers.evaluation.fault_detection import (
    evidence_maker,
    lockstep_rollout,
    observer_input,
    run_online,
)
from uncertain_crowd.core.fault_detector import SUSPECT, FaultDetector

ROOT = Path(__file__).resolve().parents[2]
SEEDS = (10000, 10001)
MALFUNCTIONS = ("fill0.1", "fill0.4", "fill4", "noise", "dropout", "stuck")
COMBINED = ((30.0, 20.0, 1.0), (30.0, 60.0, 1.0), (40.0, 20.0, 1.0), (50.0, 20.0, 1.0))


def peak_memory(total: np.ndarray, lam: float) -> np.ndarray:
    """``m_t = max(lam m_{t-1}, total_t)`` per robot, (T, N) -> (T, N)."""
    peak, p = np.zeros_like(total), np.zeros(total.shape[1])
    for t in range(len(total)):
        p = np.maximum(lam * p, total[t])
        peak[t] = p
    return peak


def aggregates(evidence: np.ndarray) -> dict[str, np.ndarray]:
    """(T, N) per aggregate, from the evidence (T, N, B) of a rollout."""
    total = evidence.sum(-1)
    out = {"sum": total, "largest e_i": evidence.max(-1)}
    for lam in (0.9, 0.99):
        ema, e = np.zeros_like(total), np.zeros(total.shape[1])
        for t in range(len(total)):
            e = lam * e + (1 - lam) * total[t]
            ema[t] = e
        out[f"peak memory of the sum, lam {lam}"] = peak_memory(total, lam)
        out[f"exponential average of the sum, lam {lam}"] = ema
    for name, x in ((f"beams with e_i >= {SUSPECT}", evidence >= SUSPECT),
                    ("beams with e_i >= 0.3", evidence >= 0.3), ("sum of e_i^2", evidence ** 2)):
        out[name] = x.sum(-1).astype(float)
        out[f"peak memory of the {name}, lam 0.99"] = peak_memory(out[name], 0.99)
    return out


def fault_aware_uncertainty(run, scans: np.ndarray, predictor) -> np.ndarray:
    """(T, N) eq. 6's sigma_bar_a of the fault-aware form, NaN where a robot has ended."""
    n, b = scans.shape[1], scans.shape[2]
    observer = PredictorObserver(predictor, n, fault_detector=FaultDetector(
        n, run.angles, run.max_range, run.robot_radius))
    out = np.full(scans.shape[:2], np.nan)
    for t in range(len(scans)):
        live = np.flatnonzero(np.isfinite(scans[t, :, 0]))
        raw = observer_input(scans[t, live], run.velocity[t, live])
        x = observer.reset(live, raw) if t == 0 else observer.step(live, raw)
        out[t, live] = mapped_uncertainty(torch.as_tensor(x[:, :b] / run.max_range),
                                          torch.as_tensor(x[:, -b:]), predictor.sigma_lo,
                                          predictor.sigma_hi).numpy()
    return out


def main() -> None:
    torch.set_num_threads(1)
    predictor = UncertaintyPredictor.load(ROOT / "results" / "predictor" / "predictor.pt")
    table: dict[str, dict[str, float]] = {}
    levels: dict[str, list] = {}  # healthy robot-steps' aggregates (the same in every cell)
    for m in MALFUNCTIONS:
        healthy: dict[str, list] = {}
        faulty: dict[str, list] = {}
        for seed in SEEDS:
            run = lockstep_rollout(seed, m, 90.0)
            live = np.isfinite(run.healthy[:, :, 0])
            for scans, acc in ((run.healthy, healthy), (run.faulty, faulty)):
                ev = np.nan_to_num(run_online(evidence_maker(run), scans, run.velocity))
                agg = aggregates(ev)
                a = fault_aware_uncertainty(run, scans, predictor)
                if scans is run.healthy and m == MALFUNCTIONS[0]:  # one cell's healthy copy
                    for name, v in agg.items():
                        levels.setdefault(name, []).append(v[live])
                peak = agg["peak memory of the sum, lam 0.99"]
                agg["eq. 6 (fault-aware form)"] = a
                for f0, k, kappa in COMBINED:
                    agg[f"max(eq. 6, clip((peak - {f0:g}) / {k:g}))"] = np.maximum(
                        a, kappa * np.clip((peak - f0) / k, 0.0, 1.0))
                for name, v in agg.items():
                    acc.setdefault(name, []).append(v[live])
        table[m] = {name: auroc(np.concatenate(faulty[name]), np.concatenate(healthy[name]))
                    for name in healthy}
    print(f"<!-- {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {cpu_model()}, "
          f"one torch thread; seeds {SEEDS[0]}-{SEEDS[-1]}, FOV 90 -->\n")
    print("| aggregate | " + " | ".join(MALFUNCTIONS) + " |")
    print("|---|" + "---|" * len(MALFUNCTIONS))
    for name in table[MALFUNCTIONS[0]]:
        print(f"| {name} | " + " | ".join(f"{table[m][name]:.3f}" for m in MALFUNCTIONS) + " |")
    print("\nOn healthy robot-steps (the healthy copy, the same trajectories in every cell): the "
          "level a cap driven by the aggregate would have to lie above to leave healthy robots "
          "alone.\n")
    print("| aggregate | median | 95th percentile | 99th percentile |\n|---|---|---|---|")
    for name, parts in levels.items():
        q = np.percentile(np.concatenate(parts), [50, 95, 99])
        print(f"| {name} | " + " | ".join(f"{x:.3g}" for x in q) + " |")


if __name__ == "__main__":
    main()
