"""Table and figure of results/malfunction_fill/: success / collision / stuck against the
effective FOV for each fill value, with the reference report's 0.1 m and full-FOV numbers."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).resolve().parent
REPORT = HERE.parent / "reproduce" / "results.json"
POLICIES = {"uncertainty": "uncertainty-aware (balanced)", "baseline": "baseline"}
FOVS = (180, 150, 120, 90, 60)
FILLS = ("0.1", "0.4", "1", "4")


OUTCOMES = ("success", "collision", "stuck")
MODES = ("over_confident", "balanced", "over_conservative")


def rates(summary: dict) -> dict:
    return {k: (v["rate"], *v["ci95"]) for k, v in summary["rates"].items()}


def load_table() -> dict:
    """(name, fov, fill) -> {outcome: (rate, low, high)}; name is ``baseline``, ``uncertainty``
    (balanced) or ``uncertainty-<mode>``. The 0.1 m and full-FOV cells of the first two are the
    reference report's sweep; the rest are ``evals/<name>-fov<F>-fill<X>/summary.json``."""
    sweep = json.loads(REPORT.read_text())["sweep"]
    table = {}
    for policy in POLICIES:
        for fov, r in sweep[policy].items():
            table[(policy, int(float(fov)), "0.1")] = {o: (r[o], *r["ci95"][o]) for o in OUTCOMES}
    names = list(POLICIES) + [f"uncertainty-{m}" for m in MODES if m != "balanced"]
    for name in names:
        for fov in FOVS[1:]:
            for fill in FILLS:
                if (name, fov, fill) not in table:
                    path = HERE / "evals" / f"{name}-fov{fov}-fill{fill}" / "summary.json"
                    table[(name, fov, fill)] = rates(json.loads(path.read_text()))
    for policy in POLICIES:  # full FOV: no blind beams, the same cell for every fill
        for fill in FILLS:
            table[(policy, 180, fill)] = table[(policy, 180, "0.1")]
    return table


def errorbars(ax, fovs, cells: list[tuple[float, float, float]], **kwargs) -> None:
    """Rates with their 95 % intervals against the FOV."""
    ax.errorbar(fovs, [v[0] for v in cells],
                yerr=[[v[0] - v[1] for v in cells], [v[2] - v[0] for v in cells]],
                marker="o", capsize=3, **kwargs)


def main() -> None:
    table = load_table()
    lines = ["| policy | FOV (deg) | blind beams (m) | success | collision | stuck |",
             "|---|---|---|---|---|---|"]
    for policy in POLICIES:
        for fov in FOVS:
            for fill in FILLS[:1] if fov == 180 else FILLS:
                r = table[(policy, fov, fill)]
                cells = [f"{100 * r[o][0]:.1f} % [{100 * r[o][1]:.1f}, {100 * r[o][2]:.1f}]"
                         for o in OUTCOMES]
                lines.append(f"| {POLICIES[policy]} | {fov} | {'-' if fov == 180 else fill} | "
                             + " | ".join(cells) + " |")
    (HERE / "table.md").write_text("\n".join(lines) + "\n")
    fig, axes = plt.subplots(2, 3, figsize=(11, 6), sharex=True, sharey=True,
                             layout="constrained")
    for i, policy in enumerate(POLICIES):
        for j, outcome in enumerate(OUTCOMES):
            ax = axes[i, j]
            for fill in FILLS:
                errorbars(ax, FOVS, [table[(policy, fov, fill)][outcome] for fov in FOVS],
                          label=f"blind beams {fill} m")
            ax.set_title(f"{POLICIES[policy]}: {outcome}", fontsize=9)
            ax.set_ylim(-0.03, 1.03)
            if i == 1:
                ax.set_xlabel("effective FOV (deg)")
    axes[0, 0].invert_xaxis()
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("sensor_malfunction, 20 robots x 50 repeats, 95 % Wilson intervals", fontsize=10)
    fig.savefig(HERE / "fill_sensitivity.png", dpi=110)
    print((HERE / "table.md").read_text())
    plot_modes(table)


def plot_modes(table: dict) -> None:
    """The uncertainty-aware policy's three modes against the baseline, per fill value."""
    series = [(m.replace("_", "-"), "uncertainty" if m == "balanced" else f"uncertainty-{m}")
              for m in MODES] + [("baseline", "baseline")]
    lines = ["| FOV (deg) | blind beams (m) | over-confident | balanced | over-conservative | "
             "baseline |", "|---|---|---|---|---|---|"]
    fig, axes = plt.subplots(len(FILLS), 3, figsize=(11, 10), sharex=True, sharey=True,
                             layout="constrained")
    for i, fill in enumerate(FILLS):
        for fov in FOVS[1:]:
            lines.append(f"| {fov} | {fill} | " + " | ".join(
                f"{100 * table[(name, fov, fill)]['success'][0]:.1f} / "
                f"{100 * table[(name, fov, fill)]['collision'][0]:.1f}" for _, name in series)
                + " |")
        for j, outcome in enumerate(OUTCOMES):
            ax = axes[i, j]
            for label, name in series:
                fovs = [f for f in FOVS if (name, f, fill) in table]
                errorbars(ax, fovs, [table[(name, f, fill)][outcome] for f in fovs], label=label,
                          linestyle="--" if label == "baseline" else "-")
            ax.set_title(f"blind beams {fill} m: {outcome}", fontsize=9)
            ax.set_ylim(-0.03, 1.03)
            if i == len(FILLS) - 1:
                ax.set_xlabel("effective FOV (deg)")
    axes[0, 0].invert_xaxis()
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("uncertainty-aware policy's modes vs the baseline, sensor_malfunction, "
                 "20 robots x 50 repeats, 95 % Wilson intervals", fontsize=10)
    fig.savefig(HERE / "modes.png", dpi=100)
    (HERE / "modes_table.md").write_text(
        "success / collision (%), 1,000 robot-episodes per cell\n\n" + "\n".join(lines) + "\n")
    print((HERE / "modes_table.md").read_text())


if __name__ == "__main__":
    main()
