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


def rates(summary: dict) -> dict:
    return {k: (v["rate"], *v["ci95"]) for k, v in summary["rates"].items()}


def reference() -> dict:
    """(policy, fov) -> rates at 0.1 m (and full FOV) from the reference report's sweep."""
    sweep = json.loads(REPORT.read_text())["sweep"]
    return {(policy, int(float(fov))): {o: (r[o], *r["ci95"][o])
                                        for o in ("success", "collision", "stuck")}
            for policy in POLICIES for fov, r in sweep[policy].items()}


def main() -> None:
    ref = reference()
    table = {}
    for policy in POLICIES:
        for fov in FOVS:
            for fill in FILLS:
                if fov == 180 or fill == "0.1":
                    table[(policy, fov, fill)] = ref[(policy, fov)]
                else:
                    path = HERE / "evals" / f"{policy}-fov{fov}-fill{fill}" / "summary.json"
                    table[(policy, fov, fill)] = rates(json.loads(path.read_text()))
    lines = ["| policy | FOV (deg) | blind beams (m) | success | collision | stuck |",
             "|---|---|---|---|---|---|"]
    for (policy, fov, fill), r in table.items():
        if fov == 180 and fill != "0.1":
            continue
        cells = [f"{100 * r[o][0]:.1f} % [{100 * r[o][1]:.1f}, {100 * r[o][2]:.1f}]"
                 for o in ("success", "collision", "stuck")]
        lines.append(f"| {POLICIES[policy]} | {fov} | {'-' if fov == 180 else fill} | "
                     + " | ".join(cells) + " |")
    (HERE / "table.md").write_text("\n".join(lines) + "\n")
    fig, axes = plt.subplots(2, 3, figsize=(11, 6), sharex=True, sharey=True,
                             layout="constrained")
    for i, policy in enumerate(POLICIES):
        for j, outcome in enumerate(("success", "collision", "stuck")):
            ax = axes[i, j]
            for fill in FILLS:
                y = [table[(policy, fov, fill)][outcome] for fov in FOVS]
                ax.errorbar(FOVS, [v[0] for v in y],
                            yerr=[[v[0] - v[1] for v in y], [v[2] - v[0] for v in y]],
                            marker="o", capsize=3, label=f"blind beams {fill} m")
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


MODES = ("over_confident", "balanced", "over_conservative")


def plot_modes(table: dict) -> None:
    """The uncertainty-aware policy's three modes against the baseline, per fill value."""
    def cell(mode: str, fov: int, fill: str) -> dict:
        if mode == "balanced":
            return table[("uncertainty", fov, fill)]
        if fov == 180:
            return None
        path = HERE / "evals" / f"uncertainty-{mode}-fov{fov}-fill{fill}" / "summary.json"
        return rates(json.loads(path.read_text()))

    lines = ["| FOV (deg) | blind beams (m) | over-confident | balanced | over-conservative | "
             "baseline |", "|---|---|---|---|---|---|"]
    fig, axes = plt.subplots(len(FILLS), 3, figsize=(11, 10), sharex=True, sharey=True,
                             layout="constrained")
    for i, fill in enumerate(FILLS):
        for fov in FOVS[1:]:
            cells = [cell(m, fov, fill) for m in MODES] + [table[("baseline", fov, fill)]]
            lines.append(f"| {fov} | {fill} | " + " | ".join(
                f"{100 * c['success'][0]:.1f} / {100 * c['collision'][0]:.1f}" for c in cells)
                + " |")
        for j, outcome in enumerate(("success", "collision", "stuck")):
            ax = axes[i, j]
            series = [(m.replace("_", "-"), lambda fov, m=m: cell(m, fov, fill)) for m in MODES]
            series.append(("baseline", lambda fov: table[("baseline", fov, fill)]))
            for label, get in series:
                fovs = [f for f in FOVS if f != 180 or label in ("balanced", "baseline")]
                y = [get(f)[outcome] for f in fovs]
                ax.errorbar(fovs, [v[0] for v in y],
                            yerr=[[v[0] - v[1] for v in y], [v[2] - v[0] for v in y]],
                            marker="o", capsize=3, label=label,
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
