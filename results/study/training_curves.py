"""The in-training evaluations of a study's runs, per variant: what each run's success in
``sensor_malfunction`` with no malfunction (the in-training evaluations, held-out seeds, every
10 episodes in the studies) does between the middle and the end of training, and when the
temperature turns negative (the uncertainty-aware variants' decay from alpha_h to alpha_l < 0)
and the learning rate drops.

    python results/study/training_curves.py results/study/ten_seeds results/study/broad \\
        --out results/study/training_curves

Writes ``<out>.md`` (a table per variant: success of the evaluations at episodes 39-59 and at
79-99, the change per seed) and ``<out>.png`` (every run's curve, the variant's median in bold).
Reads each run's ``eval.csv`` and ``metrics.csv``; a run without ``eval.csv`` is left out.
"""

from __future__ import annotations

import argparse
import csv
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

MIDDLE, END = (39, 49, 59), (79, 89, 99)  # the evaluations (last episode of each ten)
SECOND_HALF = 50  # training episodes from here on are the member table's
OUTCOMES = ("success", "collision", "stuck")


def rows(path: Path) -> list[dict[str, str]]:
    with path.open() as f:
        return list(csv.DictReader(f))


def first_episode(metrics: list[dict[str, str]], key: str, below: float) -> int | None:
    return next((int(r["episode"]) for r in metrics if r[key] and float(r[key]) < below), None)


def run_curve(run: Path) -> dict:
    evals, metrics = rows(run / "eval.csv"), rows(run / "metrics.csv")
    curve = {int(r["episode"]): float(r["success_rate"]) for r in evals}
    lr0 = float(metrics[0]["learning_rate"])
    members: dict[str, list[tuple[float, float, float]]] = defaultdict(list)
    for r in metrics:  # the second half's training episodes, per member of the training set
        if int(r["episode"]) >= SECOND_HALF and r.get("member"):
            members[r["member"]].append(tuple(float(r[f"{k}_rate"]) for k in OUTCOMES))
    return {"curve": curve, "alpha_negative": first_episode(metrics, "alpha", 0.0),
            "lr_drop": first_episode(metrics, "learning_rate", lr0), "members": members}


def gather(folders: list[Path]) -> dict[str, dict[int, dict]]:
    """{variant: {seed: run_curve}} over every ``<variant>-seed<k>`` folder with an eval.csv."""
    runs: dict[str, dict[int, dict]] = defaultdict(dict)
    for folder in folders:
        for run in sorted(folder.glob("*-seed*")):
            if (run / "eval.csv").is_file():
                variant, _, seed = run.name.rpartition("-seed")
                runs[variant][int(seed)] = run_curve(run)
    return dict(runs)


def alpha_negative(seeds: dict[int, dict]) -> float | None:
    """The median episode from which the variant's runs train with alpha < 0 (None: never)."""
    episodes = [r["alpha_negative"] for r in seeds.values() if r["alpha_negative"]]
    return float(np.median(episodes)) if episodes else None


def window(curve: dict[int, float], episodes: tuple[int, ...]) -> float | None:
    values = [curve[e] for e in episodes if e in curve]
    return float(np.mean(values)) if len(values) == len(episodes) else None


def table(runs: dict[str, dict[int, dict]]) -> list[str]:
    lines = ["| variant | seeds | alpha < 0 from episode (median) | learning rate drops at | "
             f"success, episodes {MIDDLE[0]}-{MIDDLE[-1]} | {END[0]}-{END[-1]} | change "
             "(mean; seeds that fall > 10 points) | per seed (middle -> end) |",
             "|---|---|---|---|---|---|---|---|"]
    for variant, seeds in runs.items():
        pairs = {s: (window(r["curve"], MIDDLE), window(r["curve"], END))
                 for s, r in seeds.items()}
        pairs = {s: p for s, p in pairs.items() if None not in p}
        if not pairs:
            continue
        mid, end = (np.array([p[i] for p in pairs.values()]) for i in (0, 1))
        negative = alpha_negative(seeds)
        alpha = "never" if negative is None else f"{int(negative)}"
        drops = sorted({r["lr_drop"] for r in seeds.values()} - {None})
        per_seed = ", ".join(f"{s}: {100 * a:.0f} -> {100 * b:.0f}"
                             for s, (a, b) in sorted(pairs.items()))
        change = round(100 * (end - mid).mean(), 1) + 0.0  # no "-0.0"
        lines.append(f"| {variant} | {len(pairs)} | {alpha} | {', '.join(map(str, drops))} | "
                     f"{100 * mid.mean():.1f} % | {100 * end.mean():.1f} % | {change:+.1f} "
                     f"points; {int((end - mid < -0.1).sum())} of {len(pairs)} | {per_seed} |")
    return lines


def member_table(runs: dict[str, dict[int, dict]]) -> list[str]:
    """Outcome rates of the training episodes from episode SECOND_HALF on (stochastic actions,
    the training set's faults and options), per member of the training set and variant."""
    members = sorted({m for seeds in runs.values() for r in seeds.values() for m in r["members"]})
    lines = [f"Training episodes from episode {SECOND_HALF} on, per member of the training set "
             "(stochastic actions; the variant's augmentation included): success / collision / "
             "stuck in %, over every run of the variant (episodes). A member's options can differ "
             "between training sets (the broad set's corridor is narrower, its random scenes have "
             "walkers).", "",
             "| variant | " + " | ".join(members) + " |",
             "|---|" + "---|" * len(members)]
    for variant, seeds in runs.items():
        cells = []
        for m in members:
            rates = np.array([x for r in seeds.values() for x in r["members"].get(m, [])])
            cells.append("-" if not len(rates) else " / ".join(
                f"{100 * v:.0f}" for v in rates.mean(0)) + f" ({len(rates)})")
        lines.append(f"| {variant} | " + " | ".join(cells) + " |")
    return lines


def plot(runs: dict[str, dict[int, dict]], path: Path) -> None:
    ncols = min(3, len(runs))
    nrows = -(-len(runs) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.4 * ncols, 2.8 * nrows), sharex=True,
                             sharey=True, squeeze=False)
    for ax in axes.flat[len(runs):]:
        ax.set_visible(False)
    for ax, (variant, seeds) in zip(axes.flat, runs.items()):
        episodes = sorted(set.intersection(*(set(r["curve"]) for r in seeds.values())))
        for r in seeds.values():
            ax.plot(sorted(r["curve"]), [r["curve"][e] for e in sorted(r["curve"])],
                    color="0.7", lw=0.8)
        ax.plot(episodes, [np.median([r["curve"][e] for r in seeds.values()])
                           for e in episodes], color="C0", lw=2.2, label="median")
        negative = alpha_negative(seeds)
        if negative is not None:
            ax.axvline(negative, color="C3", ls="--", lw=1, label="alpha < 0")
        ax.set_title(f"{variant} ({len(seeds)} seeds)", fontsize=8)
        ax.legend(fontsize=6, loc="lower right")
    for ax in axes[:, 0]:
        ax.set_ylabel("in-training success")
    for ax in axes[-1]:
        ax.set_xlabel("episode")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folders", type=Path, nargs="+", help="study folders")
    parser.add_argument("--out", type=Path, required=True, help="output stem (.md and .png)")
    ns = parser.parse_args()
    missing = [str(f) for f in ns.folders if not f.is_dir()]
    if missing:
        raise SystemExit(f"not a folder: {', '.join(missing)}")
    runs = gather(ns.folders)
    if not runs:
        raise SystemExit("no run with an eval.csv in " + ", ".join(map(str, ns.folders)))
    plot(runs, ns.out.with_suffix(".png"))
    folders = " ".join(map(str, ns.folders))
    lines = ["# In-training evaluations per variant", "",
             f"`python results/study/training_curves.py {folders} --out {ns.out}`: success in "
             "the in-training evaluations (seeded episodes of `sensor_malfunction` with no "
             "malfunction, every 10 episodes; they select `best_policy.pt`), the mean of "
             f"episodes {', '.join(map(str, MIDDLE))} against that of "
             f"{', '.join(map(str, END))}; the curves in `{ns.out.with_suffix('.png').name}`.",
             "", *table(runs), "", *member_table(runs)]
    ns.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
