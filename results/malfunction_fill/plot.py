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
            ax.invert_xaxis()
            ax.set_ylim(-0.03, 1.03)
            if i == 1:
                ax.set_xlabel("effective FOV (deg)")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("sensor_malfunction, 20 robots x 50 repeats, 95 % Wilson intervals", fontsize=10)
    fig.savefig(HERE / "fill_sensitivity.png", dpi=110)
    print((HERE / "table.md").read_text())


if __name__ == "__main__":
    main()
