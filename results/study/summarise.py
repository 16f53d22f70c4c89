"""Tables of results/study/: per variant and training seed, the final sensor_malfunction
evaluation, the training budget and time, and (uncertainty-aware runs) the probe's summary;
the mean and the lowest seed per variant. Writes table.md beside this file.

    python results/study/summarise.py
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: variant folder -> what it is
VARIANTS = {
    "v2": "study preset (lr 1e-3, 1e-4 from episode 50)",
    "v1": "study preset before: constant lr 1e-3",
}


def run_row(run: Path) -> dict:
    with open(run / "metrics.csv", newline="") as f:
        last = list(csv.DictReader(f))[-1]
    s = json.loads((run / "eval_sensor_malfunction" / "summary.json").read_text())
    row = {"run": run.name, "episodes": int(last["episode"]) + 1, "updates": int(last["updates"]),
           "minutes": float(last["wall_s"]) / 60.0, "n": s["robot_episodes"],
           **{k: s["rates"][k]["rate"] for k in ("success", "collision", "stuck")},
           "ci": s["rates"]["success"]["ci95"], "speed": None, "clearance": None}
    probe = run / "probe" / "probe.json"
    if probe.is_file():
        p = json.loads(probe.read_text())["summary"]
        row["speed"], row["clearance"] = p["speed_change"], p["clearance_change"]
    return row


def pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:+.1f} %"


def table(variant: str) -> str:
    runs = sorted(p for p in (HERE / variant).iterdir()
                  if (p / "eval_sensor_malfunction" / "summary.json").is_file())
    rows = [run_row(r) for r in runs]
    out = [f"### {variant}: {VARIANTS[variant]}", "",
           "| run | episodes | updates | training (min) | success [95 % CI] | collision | stuck "
           "| probe: speed c=0->2 | probe: clearance c=0->2 |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['run']} | {r['episodes']} | {r['updates']:,} | {r['minutes']:.1f} | "
                   f"{r['success']:.1%} [{r['ci'][0]:.1%}, {r['ci'][1]:.1%}] | "
                   f"{r['collision']:.1%} | {r['stuck']:.1%} | {pct(r['speed'])} | "
                   f"{pct(r['clearance'])} |")
    kinds = sorted({r["run"].rsplit("-seed", 1)[0] for r in rows})
    out += ["", "| policy | seeds | mean success | lowest seed | longest training (min) |",
            "|---|---|---|---|---|"]
    for k in kinds:
        rs = [r for r in rows if r["run"].rsplit("-seed", 1)[0] == k]
        mean = sum(r["success"] for r in rs) / len(rs)
        out.append(f"| {k} | {len(rs)} | {mean:.1%} | {min(r['success'] for r in rs):.1%} | "
                   f"{max(r['minutes'] for r in rs):.1f} |")
    return "\n".join(out) + "\n"


def main() -> None:
    text = "\n".join(table(v) for v in VARIANTS if (HERE / v).is_dir())
    (HERE / "table.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
