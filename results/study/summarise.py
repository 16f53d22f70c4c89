"""Tables of results/study/: per variant and training seed, the sensor_malfunction evaluation
of each evaluated checkpoint (v1, v2: the last actor; v3: the best in-training evaluation's
actor and the last one), the training budget and time, and (uncertainty-aware runs) the probe's
summary; the mean and the lowest seed per variant and checkpoint. Writes table.md beside this
file.

    python results/study/summarise.py
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: version folder -> what it is, and where a run's full-FOV evaluation of each checkpoint is
#: (checkpoint -> a folder relative to the run's; v3 is a study folder: its cells)
VARIANTS = {
    "v3": ("study preset: v2 with heading shaping 0.5",
           {"best_policy.pt": "../cells_best/{run}/full", "policy.pt": "../cells/{run}/full"}),
    "v2": ("study preset before: lr 1e-3, 1e-4 from episode 50, no heading shaping",
           {"policy.pt": "eval_sensor_malfunction"}),
    "v1": ("study preset before that: constant lr 1e-3", {"policy.pt": "eval_sensor_malfunction"}),
}


def evaluation(run: Path, folder: str) -> Path:
    return run / folder.format(run=run.name) / "summary.json"


def run_row(run: Path, checkpoint: str, folder: str) -> dict:
    with open(run / "metrics.csv", newline="") as f:
        last = list(csv.DictReader(f))[-1]
    s = json.loads(evaluation(run, folder).read_text())
    row = {"run": run.name, "checkpoint": checkpoint, "episodes": int(last["episode"]) + 1,
           "updates": int(last["updates"]),
           "minutes": float(last["wall_s"]) / 60.0, "n": s["robot_episodes"],
           **{k: s["rates"][k]["rate"] for k in ("success", "collision", "stuck")},
           "ci": s["rates"]["success"]["ci95"], "speed": None, "clearance": None}
    probe = run / ("probe_best" if checkpoint == "best_policy.pt" else "probe") / "probe.json"
    if probe.is_file():
        p = json.loads(probe.read_text())["summary"]
        row["speed"], row["clearance"] = p["speed_change"], p["clearance_change"]
    return row


def pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:+.1f} %"


def table(variant: str) -> str:
    what, folders = VARIANTS[variant]
    rows = [run_row(r, c, f) for c, f in folders.items()
            for r in sorted((HERE / variant).iterdir())
            if (r / "metrics.csv").is_file() and evaluation(r, f).is_file()]
    out = [f"### {variant}: {what}", "",
           "| run | checkpoint | episodes | updates | training (min) | success [95 % CI] | "
           "collision | stuck | probe: speed c=0->2 | probe: clearance c=0->2 |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['run']} | {r['checkpoint']} | {r['episodes']} | {r['updates']:,} | "
                   f"{r['minutes']:.1f} | "
                   f"{r['success']:.1%} [{r['ci'][0]:.1%}, {r['ci'][1]:.1%}] | "
                   f"{r['collision']:.1%} | {r['stuck']:.1%} | {pct(r['speed'])} | "
                   f"{pct(r['clearance'])} |")
    kinds = sorted({(r["run"].rsplit("-seed", 1)[0], r["checkpoint"]) for r in rows})
    out += ["", "| policy | checkpoint | seeds | mean success | lowest seed | longest training "
            "(min) |", "|---|---|---|---|---|---|"]
    for k, c in kinds:
        rs = [r for r in rows if (r["run"].rsplit("-seed", 1)[0], r["checkpoint"]) == (k, c)]
        mean = sum(r["success"] for r in rs) / len(rs)
        out.append(f"| {k} | {c} | {len(rs)} | {mean:.1%} | "
                   f"{min(r['success'] for r in rs):.1%} | {max(r['minutes'] for r in rs):.1f} |")
    return "\n".join(out) + "\n"


def main() -> None:
    text = "\n".join(table(v) for v in VARIANTS if (HERE / v).is_dir())
    (HERE / "table.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
