"""Benchmark: the prepared check for a GPU machine (under 5 minutes): SAC updates per second on
the GPU against this machine's CPU, and a short `quick`-preset training on the GPU with its
success.

1. **Updates**: the ``study`` preset's update (16 filters, FC 128 and 64, batch 128) and the
   ``paper`` preset's (32 filters, FC 256 and 128, batch 256), baseline and uncertainty-aware
   actors, timed on the CPU (one torch thread, as the study trains) and on ``--device``
   (``cuda``), alternating, ``--rounds`` rounds of ``--updates`` updates (medians; the GPU's
   timings synchronise before the clock is read).
2. **Training**: ``uncertain-crowd train --policy baseline --preset quick --device DEVICE
   --max-minutes M``, then ``uncertain-crowd evaluate`` of its ``policy.pt`` on
   ``sensor_malfunction`` (20 robots, ``--eval-repeats`` repeats from seed 0, ``--batch`` of
   them in lockstep) on the same device: its updates per second (``metrics.csv``), episodes and
   success.

Writes ``gpu_check.json`` and ``gpu_check.md`` (the lines for BENCHMARKS.md) to ``--out``. On a
machine without a GPU, ``--device cpu`` runs the same steps (the tests do, on a tiny budget).

    python benchmarks/gpu_check.py --out "$OUT"          # on the GPU machine: about 4 minutes
    python benchmarks/gpu_check.py --device cpu --train-minutes 0.1 --rounds 1 --updates 2 \\
        --eval-repeats 1 --out /tmp/gpu_check            # a smoke run
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import torch

from trainers.common.hardware import cpu_model

sys.path.insert(0, str(Path(__file__).resolve().parent))  # its sibling modules, as a script
from update_levers import learner, make_batch  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SIZES = {"study": ({"conv_channels": 16, "fc_sizes": (128, 64)}, 128),
         "paper": ({"conv_channels": 32, "fc_sizes": (256, 128)}, 256)}


def updates_per_second(devices: list[str], rounds: int, updates: int) -> list[dict]:
    """Median updates/s per (size, policy, device), devices timed in alternating rounds."""
    rows = []
    for size, (widths, n) in SIZES.items():
        for policy in ("baseline", "uncertainty"):
            runs = {d: learner(policy, widths, device=d) for d in devices}
            batches = {d: {k: v.to(d) for k, v in make_batch(
                runs[d].actor.obs_dim, n, torch.Generator().manual_seed(1)).items()}
                for d in devices}
            times: dict[str, list[float]] = {d: [] for d in devices}
            g = torch.Generator().manual_seed(2)
            for d in devices:  # warm-up: kernels, allocator
                for _ in range(3):
                    runs[d].update(batches[d], g)
            for _ in range(rounds):
                for d in devices:
                    sync(d)
                    t = time.perf_counter()
                    for _ in range(updates):
                        runs[d].update(batches[d], g)
                    sync(d)
                    times[d].append(updates / (time.perf_counter() - t))
            for d in devices:
                rows.append({"size": size, "policy": policy, "batch": n, "device": d,
                             "updates_per_s": statistics.median(times[d])})
    return rows


def sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def cli(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-m", "trainers.cli", *args], cwd=ROOT, env=env,
                          check=True, capture_output=True, text=True)


def training(device: str, minutes: float, repeats: int, batch: int, out: Path) -> dict:
    """The quick preset trained for ``minutes`` on ``device``, then evaluated there."""
    start = time.perf_counter()
    cli("train", "--policy", "baseline", "--preset", "quick", "--device", device,
        "--max-minutes", str(minutes), "--out", str(out / "train"), "--no-progress")
    wall = time.perf_counter() - start
    (run,) = sorted((out / "train").glob("baseline-*"))
    with open(run / "metrics.csv", newline="") as f:
        last = list(csv.DictReader(f))[-1]
    cli("evaluate", "--policy", str(run / "policy.pt"), "--scenario", "sensor_malfunction",
        "--n-robots", "20", "--repeats", str(repeats), "--batch", str(batch), "--device", device,
        "--torch-threads", "1", "--no-progress", "--no-save-poses", "--out", str(out / "eval"))
    summary = json.loads((out / "eval" / "summary.json").read_text())
    return {"device": device, "minutes": minutes, "wall_s": wall,
            "episodes": int(last["episode"]) + 1, "updates": int(last["updates"]),
            "updates_per_s": float(last["updates_per_s"]),
            "success": summary["rates"]["success"]["rate"],
            "robot_episodes": summary["robot_episodes"]}


def markdown(machine: str, rows: list[dict], train: dict) -> str:
    lines = [f"{machine}", "", "| networks, batch | policy | device | updates / s |",
             "|---|---|---|---|"]
    lines += [f"| {r['size']}, {r['batch']} | {r['policy']} | {r['device']} | "
              f"{r['updates_per_s']:.1f} |" for r in rows]
    lines += ["", f"`quick` preset on {train['device']} for {train['minutes']:g} min: "
                  f"{train['episodes']} episodes, {train['updates']} updates "
                  f"({train['updates_per_s']:.1f} / s at the end), {100 * train['success']:.1f} % "
                  f"success over {train['robot_episodes']} robot-episodes of sensor_malfunction."]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--device", default="cuda", help="the device checked (default cuda)")
    parser.add_argument("--out", type=Path, default=Path("runs/gpu_check"),
                        help="output folder (default runs/gpu_check)")
    parser.add_argument("--rounds", type=int, default=5, help="timing rounds (default 5)")
    parser.add_argument("--updates", type=int, default=20, help="updates per round (default 20)")
    parser.add_argument("--train-minutes", type=float, default=2.0,
                        help="minutes of quick-preset training (default 2)")
    parser.add_argument("--eval-repeats", type=int, default=10,
                        help="repeats of 20 robots in the evaluation (default 10)")
    parser.add_argument("--batch", type=int, default=10,
                        help="evaluation repeats in lockstep (default 10)")
    args = parser.parse_args()
    if args.device.startswith("cuda") and not torch.cuda.is_available():
        parser.error(f"--device {args.device}: torch sees no CUDA device here "
                     f"(torch {torch.__version__}); --device cpu runs the same steps")
    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    gpu = f"{torch.cuda.get_device_name(0)}, " if args.device.startswith("cuda") else ""
    machine = (f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {gpu}CPU {cpu_model()} "
               f"(one torch thread), torch {torch.__version__}")
    devices = ["cpu"] if args.device == "cpu" else ["cpu", args.device]
    rows = updates_per_second(devices, args.rounds, args.updates)
    train = training(args.device, args.train_minutes, args.eval_repeats, args.batch, args.out)
    (args.out / "gpu_check.json").write_text(json.dumps(
        {"machine": machine, "updates": rows, "training": train}, indent=1) + "\n")
    text = markdown(machine, rows, train)
    (args.out / "gpu_check.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
