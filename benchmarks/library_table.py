"""Benchmark: how every MARL library trains on this env, in one protocol: the same wall-clock
budget, reward (the paper's: no heading shaping), evaluation and machine share for each.

Every library runs as its example in ``examples/`` does (ours: ``uncertain-crowd train``), on
``multi_scenario`` with one torch thread (``OMP_NUM_THREADS=1``), one job per core
(``--jobs``, at most the machine's cores), for ``--minutes`` of training per training seed. The
policy is evaluated after every ``--snapshot-every-min`` minutes of training (the evaluation's
time is not counted) and at the end, each time on ``--episodes`` seeded episodes of
``sensor_malfunction`` (20 robots each; scene seeds from 10,000 + the training seed, the
examples' own), deterministic actions. Each run writes ``<lib>-seed<s>.json`` (the examples'
``--curve`` format: ``{"args", "snapshots": [{"minutes", "success", "collision", "stuck", ...,
"final"?}]}``) and its log into ``--out``; a run whose file has its final snapshot is kept, so a
rerun continues the table. Then ``table.md`` (success at each snapshot, seed means and per seed;
what each curve counts of env and gradient steps) and ``curves.png`` (success against minutes).

Libraries (``--libraries``): ``ours_sac`` (``uncertain-crowd train --policy baseline --preset
study``, stopped every snapshot with ``--max-minutes`` and resumed with its replay buffer, bit
for bit), ``sb3_sac`` (examples/sb3_supersuit.py), ``cleanrl_sac`` (examples/cleanrl_sac.py),
``rllib_ppo`` and ``rllib_sac`` (examples/rllib_shared.py), ``torchrl_ippo``
(examples/torchrl_ippo.py), ``benchmarl_isac`` and ``benchmarl_masac``
(examples/benchmarl_masac.py at the CleanRL example's sample rate: a gradient step of 26
frames, 260 robot-samples, per frame collected).

    python benchmarks/library_table.py --out results/libraries/table --seeds 0 1 --minutes 30
    python benchmarks/library_table.py --out /tmp/t --libraries cleanrl_sac --minutes 0.2 \\
        --snapshot-every-min 0.1 --episodes 1          # a smoke run
"""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import tyro

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
UNBOUNDED = str(10**9)  # an iteration or step budget that the minutes always end first
#: library -> (example script, its extra arguments); every example takes the protocol's flags
EXAMPLE_RUNS: dict[str, tuple[str, list[str]]] = {
    "sb3_sac": ("sb3_supersuit.py", ["--total-timesteps", UNBOUNDED, "--torch-threads", "1"]),
    "cleanrl_sac": ("cleanrl_sac.py", ["--total-steps", UNBOUNDED, "--torch-threads", "1"]),
    "rllib_ppo": ("rllib_shared.py", ["--algo", "ppo", "--iterations", UNBOUNDED,
                                      "--num-cpus", "1"]),
    "rllib_sac": ("rllib_shared.py", ["--algo", "sac", "--iterations", UNBOUNDED,
                                      "--num-cpus", "1"]),
    "torchrl_ippo": ("torchrl_ippo.py", ["--iterations", UNBOUNDED, "--torch-threads", "1"]),
    # BenchMARL at the CleanRL example's sample rate: a gradient step per frame (one env step of
    # a 10-robot copy), 26 frames (260 robot-samples, CleanRL's 256) per step
    **{f"benchmarl_{algo}": ("benchmarl_masac.py", [
        "--algorithm", algo, "--optimizer-steps", "1000", "--batch-size", "26", "--iterations",
        UNBOUNDED, "--torch-threads", "1"]) for algo in ("isac", "masac")},
}
LIBRARIES = ("ours_sac", *EXAMPLE_RUNS)
#: what a curve's snapshot may count, and how the table names it
COUNTS = {"env_steps": "env steps", "transitions": "robot transitions stored",
          "timesteps": "agent-steps (SB3 timesteps)",
          "frames": "frames (env steps of one world copy)", "iterations": "iterations"}


@dataclass
class Args:
    """Train every library of --libraries for --minutes per seed in one protocol (module
    docstring) and write table.md and curves.png into --out."""

    out: Path = Path("results/libraries/table")
    """Folder of the runs' curves and logs, table.md and curves.png."""
    libraries: tuple[str, ...] = LIBRARIES
    """Libraries to run (see the module docstring)."""
    seeds: tuple[int, ...] = (0, 1)
    """Training seeds of every library."""
    minutes: float = 30.0
    """Training minutes per run."""
    snapshot_every_min: float = 10.0
    """Evaluate after every this many minutes of training (0: at the end only)."""
    episodes: int = 50
    """Seeded sensor_malfunction episodes per evaluation (50: 1,000 robot-episodes)."""
    jobs: int = 1
    """Runs at once (one per core at most; each gets one torch thread)."""
    report_only: bool = False
    """Only rewrite table.md and curves.png from the curves in --out."""
    python: str = sys.executable
    """The interpreter that runs the examples and ours (the project's venv)."""
    extra: dict[str, str] = field(default_factory=dict)
    """library -> extra arguments for its command, one string (e.g. benchmarl_isac
    '--n-envs 5')."""


def curve_path(args: Args, lib: str, seed: int) -> Path:
    return args.out / f"{lib}-seed{seed}.json"


def finished(path: Path) -> bool:
    if not path.is_file():
        return False
    return any(s.get("final") for s in json.loads(path.read_text()).get("snapshots", []))


def example_command(args: Args, lib: str, seed: int) -> list[str]:
    """The command line of an example's run under the protocol."""
    script, extra = EXAMPLE_RUNS[lib]
    return [args.python, str(EXAMPLES / script), *extra, "--seed", str(seed),
            "--minutes", str(args.minutes), "--snapshot-every-min", str(args.snapshot_every_min),
            "--snapshot-episodes", str(args.episodes), "--eval-episodes", str(args.episodes),
            "--curve", str(curve_path(args, lib, seed)), *args.extra.get(lib, "").split()]


def run_logged(command: list[str], log: Path) -> None:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
    with open(log, "a") as f:
        f.write("$ " + " ".join(command) + "\n")
        f.flush()
        done = subprocess.run(command, stdout=f, stderr=subprocess.STDOUT, env=env, cwd=ROOT)
    if done.returncode:
        raise RuntimeError(f"{command[1]} exited with {done.returncode}; see {log}")


def rates_of(summary: Path) -> dict[str, float]:
    rates = json.loads(summary.read_text())["rates"]
    return {k: float(rates[k]["rate"]) for k in ("success", "collision", "stuck")}


def run_ours(args: Args, seed: int, log: Path) -> None:
    """Ours: train, stop at every snapshot (``--max-minutes``), evaluate, resume (the replay
    buffer kept, so the run continues bit for bit); the curve in the examples' format."""
    run = args.out / f"ours_sac-seed{seed}"
    step = args.snapshot_every_min or args.minutes
    cli = [args.python, "-m", "trainers.cli"]
    snapshots: list[dict] = []
    trained = 0.0  # minutes, as the run counts them (it stops after the episode that passes)
    # one leg per planned snapshot: a leg that ends short of its mark (the run's clock counts
    # training, not its start-up) is made up by the next leg's budget, not by an extra leg
    for k in range(1, max(1, math.ceil(args.minutes / step - 1e-9)) + 1):
        budget = max(min(step * k, args.minutes) - trained, 1e-3)
        if (run / "checkpoint.pt").is_file():
            run_logged([*cli, "train", "--resume", str(run), "--episodes", UNBOUNDED,
                        "--max-minutes", str(budget), "--no-progress"], log)
        else:
            run_logged([*cli, "train", "--policy", "baseline", "--preset", "study", "--seed",
                        str(seed), "--episodes", UNBOUNDED, "--save-buffer", "True",
                        "--torch-threads", "1", "--out", str(args.out), "--run-name",
                        run.name, "--max-minutes", str(budget), "--no-progress",
                        *args.extra.get("ours_sac", "").split()], log)
        with open(run / "metrics.csv", newline="") as f:
            row = list(csv.DictReader(f))[-1]  # the last episode
        trained = float(row["wall_s"]) / 60
        out = run / f"eval_{len(snapshots) + 1}"
        run_logged([*cli, "evaluate", "--policy", str(run), "--scenario", "sensor_malfunction",
                    "--repeats", str(args.episodes), "--seed", str(10_000 + seed), "--out",
                    str(out), "--torch-threads", "1"], log)
        snapshots.append({"minutes": round(trained, 2), "transitions": int(row["transitions"]),
                          "gradient_steps": int(row["updates"]),
                          **rates_of(out / "summary.json")})
    snapshots[-1]["final"] = True
    curve_path(args, "ours_sac", seed).write_text(json.dumps(
        {"args": {"minutes": args.minutes, "seed": seed, "episodes": args.episodes},
         "snapshots": snapshots}, indent=1) + "\n")


def run_one(args: Args, lib: str, seed: int) -> None:
    log = args.out / f"{lib}-seed{seed}.log"
    if finished(curve_path(args, lib, seed)):
        return
    if lib == "ours_sac":
        run_ours(args, seed, log)
    else:
        run_logged(example_command(args, lib, seed), log)


def table(args: Args) -> str:
    """table.md: success at every snapshot (seed mean, per seed) and the last snapshot's counts."""
    curves = {lib: {s: json.loads(curve_path(args, lib, s).read_text())["snapshots"]
                    for s in args.seeds if finished(curve_path(args, lib, s))}
              for lib in args.libraries}
    marks = [round(args.snapshot_every_min * (k + 1), 2) for k in
             range(int(args.minutes // args.snapshot_every_min))] if args.snapshot_every_min \
        else [args.minutes]
    lines = [f"Success in `sensor_malfunction` ({args.episodes} episodes of 20 robots per "
             f"evaluation) after minutes of training on one core (a run stops at the first "
             f"episode or iteration past each mark), seed mean (per seed).", "",
             "| library | " + " | ".join(f"{m:g} min" for m in marks) + " | runs: minutes at "
             "the end | counted at the end (per minute of training) |",
             "|---|" + "---|" * (len(marks) + 2)]
    for lib, runs in curves.items():
        cells = []
        for k in range(len(marks)):
            got = [r[k]["success"] for r in runs.values() if len(r) > k]
            cells.append("-" if not got else f"{100 * sum(got) / len(got):.1f} % (" +
                         " / ".join(f"{100 * g:.1f}" for g in got) + ")")
        counted = []
        for r in runs.values():
            last = r[-1]
            counted += [f"{COUNTS[key]} {last[key] / max(last['minutes'], 1e-9):,.0f}"
                        for key in COUNTS if key in last]
            if "gradient_steps" in last:
                counted.append(f"gradient steps {last['gradient_steps'] / last['minutes']:,.0f}")
        ends = " / ".join(f"{r[-1]['minutes']:g}" for r in runs.values()) or "-"
        lines.append(f"| {lib} | " + " | ".join(cells) + f" | {len(runs)}: {ends} | "
                     + ("; ".join(counted) or "-") + " |")
    return "\n".join(lines) + "\n"


def plot(args: Args, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for i, lib in enumerate(args.libraries):
        for s in args.seeds:
            p = curve_path(args, lib, s)
            if not finished(p):
                continue
            snaps = json.loads(p.read_text())["snapshots"]
            ax.plot([0] + [x["minutes"] for x in snaps], [0] + [100 * x["success"] for x in snaps],
                    color=f"C{i}", marker="o", label=lib if s == args.seeds[0] else None)
    ax.set(xlabel="minutes of training (one core)", ylabel="success in sensor_malfunction (%)",
           ylim=(0, 100))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def check(args: Args) -> None:
    unknown = [lib for lib in args.libraries if lib not in LIBRARIES]
    if unknown:
        raise SystemExit(f"unknown libraries {unknown}; valid: {', '.join(LIBRARIES)}")
    if not args.minutes > 0 or args.snapshot_every_min < 0 or args.episodes < 1:
        raise SystemExit(f"--minutes must be > 0, --snapshot-every-min >= 0, --episodes >= 1; "
                         f"got {args.minutes}, {args.snapshot_every_min}, {args.episodes}")
    if not 1 <= args.jobs <= (os.cpu_count() or 1):
        raise SystemExit(f"--jobs must be in [1, {os.cpu_count()}] (one job per core), "
                         f"got {args.jobs}")


def main(args: Args) -> Path:
    check(args)
    args.out.mkdir(parents=True, exist_ok=True)
    if not args.report_only:
        runs = [(lib, s) for s in args.seeds for lib in args.libraries]
        with ThreadPoolExecutor(args.jobs) as pool:
            for f in [pool.submit(run_one, args, lib, s) for lib, s in runs]:
                f.result()
    (args.out / "table.md").write_text(table(args))
    plot(args, args.out / "curves.png")
    print(f"table: {args.out / 'table.md'}")
    return args.out / "table.md"


if __name__ == "__main__":
    main(tyro.cli(Args))
