"""Benchmark: success against wall-clock time of training, for our two SAC policies (the `study`
preset) and for Stable-Baselines3 SAC on the same env, several training seeds each; one figure.

Sources (the run folders are read, never changed):

- ours: ``<study>/<policy>-seed<S>/`` of ``uncertain-crowd train --preset study`` (``eval.csv``:
  the held-out evaluations during training, in ``sensor_malfunction`` for that preset, with the
  run's wall-clock time; ``eval_sensor_malfunction/summary.json``: the final evaluation, if
  made);
- SB3: ``<sb3>/sb3-seed<S>/`` of ``benchmarks/sb3_sac.py`` evaluated with
  ``--evaluate-snapshots`` (``train.json``: the snapshots' times;
  ``eval_<scenario>_snapshot_<M>min/`` and ``eval_<scenario>/summary.json``: their evaluations);
- the SB3 example: ``--sb3-curves``, the files of ``examples/sb3_supersuit.py --curve`` (its
  snapshots' and final evaluation's success against minutes of training).

``--run`` first trains (and evaluates) whatever of that is missing, one job at a time, with the
commands it prints; then the figure ``time_to_policy.png``, ``table.md`` and ``curves.json`` go to
``--out``. Each curve starts at (0 min, 0 %). The time of a training run includes its in-training
evaluations; SB3's is the time of ``model.learn``.

    python benchmarks/time_to_policy.py --study runs/study --sb3 runs/ttp \
        --out results/time_to_policy
    python benchmarks/time_to_policy.py --run --seeds 0 1 2 --sb3-minutes 20 ...
    python benchmarks/time_to_policy.py --study results/study/v2 --sb3 None \
        --sb3-curves results/sb3_example/seed0.json results/sb3_example/seed1.json ...
"""

from __future__ import annotations

import csv
import json
import shlex
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

POLICIES = ("baseline", "uncertainty")
LABELS = {"baseline": "ours: SAC baseline (3 scans)",
          "uncertainty": "ours: uncertainty-aware SAC",
          "sb3": "SB3 SAC (MlpPolicy) via SuperSuit",
          "sb3_example": "SB3 SAC, examples/sb3_supersuit.py"}
COLORS = {"baseline": "tab:blue", "uncertainty": "tab:orange", "sb3": "tab:gray",
          "sb3_example": "tab:green"}


@dataclass
class Args:
    """Success in sensor_malfunction against minutes of training: our two policies (study preset)
    and SB3 SAC, one curve per training seed; figure, table and JSON in --out."""

    study: Path = Path("runs/study")
    """Folder of our run folders <policy>-seed<S> (`uncertain-crowd train --preset study`)."""
    sb3: Path | None = Path("runs/time_to_policy_sb3")
    """Folder of SB3 run folders sb3-seed<S> (`benchmarks/sb3_sac.py`, made by --run); None: no
    SB3 curves."""
    sb3_runs: list[Path] = field(default_factory=list)
    """Further SB3 run folders of `benchmarks/sb3_sac.py` with evaluated snapshots (e.g.
    results/sb3_sac), by the seed in their train.json."""
    sb3_curves: list[Path] = field(default_factory=list)
    """Curve files of `examples/sb3_supersuit.py --curve` (e.g. results/sb3_example/seed0.json),
    by the seed in their args."""
    out: Path = Path("results/time_to_policy")
    """Where time_to_policy.png, table.md and curves.json go."""
    seeds: tuple[int, ...] = (0, 1, 2)
    """Training seeds."""
    target: float = 0.95
    """Success rate whose first crossing the table reports (time to policy)."""
    run: bool = False
    """Train and evaluate the missing runs first (one at a time), printing each command."""
    predictor: Path = Path("results/predictor/predictor.pt")
    """Predictor of the uncertainty-aware policy (with --run)."""
    torch_threads: int = 1
    """torch threads of each training run (with --run)."""
    final_repeats: int = 50
    """Repeats of the final sensor_malfunction evaluation of our runs (with --run)."""
    sb3_minutes: float = 20.0
    """Wall-clock budget of each SB3 run (with --run)."""
    sb3_snapshot_minutes: float = 5.0
    """Minutes between SB3 snapshots, each evaluated (with --run)."""
    sb3_repeats: int = 3
    """Evaluation repeats of each SB3 snapshot, on the seeds our runs evaluate on during training
    (the study preset's eval_seed 1000000 and eval_episodes 3)."""
    max_minutes: float | None = 25.0
    """Right end of the figure's time axis (None: the longest run); the table has every run."""
    train_options: list[str] = field(default_factory=list)
    """Extra options for `uncertain-crowd train` (with --run)."""


# --------------------------------------------------------------------------------- curves
def ours_curve(run: Path) -> dict:
    """Minutes and success rates of the in-training evaluations of one of our run folders, and
    its final evaluation (None when not made)."""
    with open(run / "eval.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{run}/eval.csv holds no evaluation yet")
    minutes = [0.0] + [float(r["wall_s"]) / 60.0 for r in rows]
    success = [0.0] + [float(r["success_rate"]) for r in rows]
    final = None
    summary = run / "eval_sensor_malfunction" / "summary.json"
    if summary.is_file():
        s = json.loads(summary.read_text())
        final = {"success": s["rates"]["success"]["rate"], "ci95": s["rates"]["success"]["ci95"],
                 "collision": s["rates"]["collision"]["rate"],
                 "robot_episodes": s["robot_episodes"]}
    with open(run / "metrics.csv", newline="") as f:
        last = list(csv.DictReader(f))[-1]
    return {"minutes": minutes, "success": success, "final": final,
            "episodes": int(last["episode"]) + 1, "updates": int(last["updates"]),
            "training_minutes": float(last["wall_s"]) / 60.0}


def sb3_curve(run: Path, scenario: str = "sensor_malfunction") -> dict:
    """Minutes and success rates of an SB3 run's evaluated snapshots and its final model."""
    train = json.loads((run / "train.json").read_text())
    minutes, success = [0.0], [0.0]
    for snap in train["snapshots"]:
        summary = run / f"eval_{scenario}_{Path(snap['file']).stem}" / "summary.json"
        if summary.is_file():
            minutes.append(float(snap["wall_s"]) / 60.0)
            success.append(json.loads(summary.read_text())["rates"]["success"]["rate"])
    final = None
    summary = run / f"eval_{scenario}" / "summary.json"
    if summary.is_file():
        s = json.loads(summary.read_text())
        minutes.append(float(train["wall_s"]) / 60.0)
        success.append(s["rates"]["success"]["rate"])
        final = {"success": s["rates"]["success"]["rate"], "ci95": s["rates"]["success"]["ci95"],
                 "collision": s["rates"]["collision"]["rate"],
                 "robot_episodes": s["robot_episodes"]}
    if len(minutes) == 1:
        raise ValueError(f"{run}: no evaluated snapshot or final model (run benchmarks/sb3_sac.py "
                         f"--mode evaluate --evaluate-snapshots --out {run})")
    return {"minutes": minutes, "success": success, "final": final,
            "episodes": int(train["episodes"]), "updates": int(train["updates"]),
            "training_minutes": float(train["wall_s"]) / 60.0}


def example_curve(run: dict, path: Path) -> dict:
    """Minutes and success rates of the SB3 example's snapshots and final evaluation (``run``:
    its ``--curve`` file ``path``, read); its minutes are training only (the clock stops during
    snapshots)."""
    from trainers.common.stats import wilson_interval

    snaps = [s for s in run["snapshots"] if not s.get("final")]
    finals = [s for s in run["snapshots"] if s.get("final")]
    if len(finals) != 1:
        raise ValueError(f"{path}: expected one final evaluation in 'snapshots', "
                         f"found {len(finals)}")
    (f,) = finals
    n = 20 * int(run["args"]["eval_episodes"])  # sensor_malfunction has 20 robots
    return {"minutes": [0.0] + [s["minutes"] for s in snaps] + [f["minutes"]],
            "success": [0.0] + [s["success"] for s in snaps] + [f["success"]],
            "final": {"success": f["success"], "collision": f["collision"], "robot_episodes": n,
                      "ci95": list(wilson_interval(round(f["success"] * n), n))},
            "episodes": None, "updates": None, "training_minutes": f["minutes"]}


def first_crossing(curve: dict, target: float) -> float | None:
    """Minutes of the first evaluation with success >= target (None: never)."""
    for m, s in zip(curve["minutes"], curve["success"]):
        if s >= target:
            return m
    return None


def mean_curve(curves: list[dict], grid: np.ndarray) -> np.ndarray:
    """The seeds' mean success on ``grid``: each curve a step function held at its latest
    evaluation, also after its run has ended (what that seed has at that time)."""
    values = []
    for c in curves:
        m, s = np.asarray(c["minutes"]), np.asarray(c["success"])
        values.append(s[np.clip(np.searchsorted(m, grid, side="right") - 1, 0, None)])
    return np.mean(values, axis=0)


def collect(args: Args) -> dict[str, dict[int, dict]]:
    """Every curve that the folders hold, by method and seed."""
    curves: dict[str, dict[int, dict]] = {}
    for policy in POLICIES:
        for seed in args.seeds:
            run = Path(args.study) / f"{policy}-seed{seed}"
            if (run / "eval.csv").is_file():
                curves.setdefault(policy, {})[seed] = ours_curve(run)
    sb3 = [Path(args.sb3) / f"sb3-seed{seed}" for seed in args.seeds] if args.sb3 else []
    for run in sb3 + [Path(p) for p in args.sb3_runs]:
        if (run / "train.json").is_file():
            seed = int(json.loads((run / "train.json").read_text())["config"]["seed"])
            if seed in args.seeds:
                curves.setdefault("sb3", {})[seed] = sb3_curve(run)
    for path in args.sb3_curves:
        run = json.loads(Path(path).read_text())
        seed = int(run["args"]["seed"])
        if seed in args.seeds:
            curves.setdefault("sb3_example", {})[seed] = example_curve(run, path)
    if not curves:
        raise ValueError(f"no run folder found: expected {args.study}/<policy>-seed<S>/eval.csv "
                         f"or {args.sb3}/sb3-seed<S>/train.json for seeds {list(args.seeds)}")
    return curves


# ----------------------------------------------------------------------------- outputs
def plot(curves: dict[str, dict[int, dict]], target: float, path: Path,
         max_minutes: float | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.5), constrained_layout=True)
    for method, runs in curves.items():
        color = COLORS[method]
        for _, c in sorted(runs.items()):
            ax.step(c["minutes"], 100 * np.asarray(c["success"]), where="post", color=color,
                    alpha=0.35, lw=1)
            if c["final"] is not None:  # the final evaluation, at the end of training
                ax.plot(c["training_minutes"], 100 * c["final"]["success"], "D", color=color,
                        ms=5, mec="k", mew=0.5)
        end = max(c["minutes"][-1] for c in runs.values())
        grid = np.linspace(0.0, end, 400)
        ax.plot(grid, 100 * mean_curve(list(runs.values()), grid), color=color, lw=2.2,
                label=f"{LABELS[method]} (mean of {len(runs)} seeds)")
    ax.axhline(100 * target, color="k", ls=":", lw=1)
    if max_minutes is not None:
        ax.set_xlim(0, max_minutes)
    ax.set_xlabel("training time (min, wall clock)")
    ax.set_ylabel("success in sensor_malfunction (%)")
    ax.set_ylim(-2, 102)
    ax.set_title("Time to policy (thin: in-training evaluations of one seed; diamond: its final "
                 "evaluation)", fontsize=9)
    ax.legend(loc="lower right", fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def table(curves: dict[str, dict[int, dict]], target: float) -> str:
    lines = [f"| method | seed | episodes | updates | training (min) | first eval >= "
             f"{target:.0%} (min) | last in-training eval | final evaluation (success, 95 % CI) |",
             "|---|---|---|---|---|---|---|---|"]
    for method, runs in curves.items():
        for seed, c in sorted(runs.items()):
            hit = first_crossing(c, target)
            f = c["final"]
            final = (f"{f['success']:.1%} [{f['ci95'][0]:.1%}, {f['ci95'][1]:.1%}] "
                     f"({f['robot_episodes']} robot-episodes)") if f else "-"
            budget = "- | -" if c["updates"] is None else f"{c['episodes']} | {c['updates']:,}"
            lines.append(f"| {LABELS[method]} | {seed} | {budget} | "
                         f"{c['training_minutes']:.1f} | "
                         f"{'never' if hit is None else f'{hit:.1f}'} | "
                         f"{c['success'][-1]:.1%} | {final} |")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------- runs
def _run(cmd: list[str]) -> None:
    print("+ " + " ".join(shlex.quote(c) for c in cmd), flush=True)
    subprocess.run(cmd, check=True)


def run_missing(args: Args) -> None:
    """Train and evaluate the runs that the folders do not hold yet, one at a time."""
    cli = [sys.executable, "-m", "trainers.cli"]
    for seed in args.seeds:
        for policy in POLICIES:
            run = Path(args.study) / f"{policy}-seed{seed}"
            if not (run / "checkpoint.pt").exists():
                extra = ["--predictor", str(args.predictor)] if policy == "uncertainty" else []
                _run(cli + ["train", "--policy", policy, "--preset", "study", "--seed", str(seed),
                            "--torch-threads", str(args.torch_threads), "--out", str(args.study),
                            "--run-name", run.name, "--no-progress", *extra,
                            *args.train_options])
            if not (run / "eval_sensor_malfunction" / "summary.json").exists():
                _run(cli + ["evaluate", "--policy", str(run), "--scenario", "sensor_malfunction",
                            "--repeats", str(args.final_repeats), "--no-save-poses",
                            "--out", str(run / "eval_sensor_malfunction"), "--no-progress"])
        if args.sb3 is not None and not (Path(args.sb3) / f"sb3-seed{seed}" /
                                         "train.json").exists():
            _run([sys.executable, str(Path(__file__).with_name("sb3_sac.py")), "--mode", "both",
                  "--out", str(Path(args.sb3) / f"sb3-seed{seed}"), "--seed", str(seed),
                  "--minutes", str(args.sb3_minutes),
                  "--snapshot-minutes", str(args.sb3_snapshot_minutes),
                  "--torch-threads", str(args.torch_threads), "--repeats", str(args.sb3_repeats),
                  "--eval-seed", "1000000", "--evaluate-snapshots", "--no-save-poses",
                  "--no-progress"])


def main(args: Args) -> None:
    if not 0.0 < args.target <= 1.0:
        raise ValueError(f"--target must be in (0, 1], got {args.target!r}")
    if not args.seeds:
        raise ValueError("--seeds needs at least one seed")
    if args.run:
        run_missing(args)
    curves = collect(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plot(curves, args.target, out / "time_to_policy.png", args.max_minutes)
    (out / "table.md").write_text(table(curves, args.target))
    (out / "curves.json").write_text(json.dumps(
        {m: {str(s): c for s, c in runs.items()} for m, runs in curves.items()}, indent=1) + "\n")
    print(table(curves, args.target))
    print(f"Figure: {(out / 'time_to_policy.png').resolve()}")


if __name__ == "__main__":
    import tyro

    main(tyro.cli(Args))
