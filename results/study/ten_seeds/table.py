"""Print this folder's table of success rates (%), one column per finished training run:
every sweep cell and the generalisation set's means over its four scenes.

    python results/study/ten_seeds/table.py
"""

from __future__ import annotations

import json
from pathlib import Path

CELLS = Path(__file__).resolve().parent / "cells"
SWEEP = ["full"] + [f"{m}-fov{f}" for m in ("fill0.1", "fill0.4", "fill4", "noise", "dropout",
                                            "stuck") for f in (90, 60)]
SCENES = ["pillar_room", "office", "cluttered_corridor", "crowd"]


def rate(run: str, cell: str) -> float | None:
    path = CELLS / run / cell / "summary.json"
    if not path.is_file():
        return None
    return 100 * json.loads(path.read_text())["rates"]["success"]["rate"]


def main() -> None:
    runs = sorted(p.name for p in CELLS.iterdir() if p.is_dir())
    shown = lambda x: "-" if x is None else f"{x:.1f}"  # noqa: E731
    print("| cell | " + " | ".join(runs) + " |")
    print("|---|" + "---|" * len(runs))
    for cell in SWEEP:
        print(f"| {cell} | " + " | ".join(shown(rate(r, cell)) for r in runs) + " |")
    for fault in (None, "fill0.4", "noise", "dropout", "stuck"):
        name = ("generalisation, no fault" if fault is None
                else f"generalisation, {fault} at 90 deg") + " (mean of 4 scenes)"
        means = []
        for r in runs:
            xs = [rate(r, f"gen-{g}" if fault is None else f"gen-{g}-{fault}-fov90")
                  for g in SCENES]
            means.append(None if None in xs else sum(xs) / len(xs))  # type: ignore[arg-type]
        print(f"| {name} | " + " | ".join(shown(m) for m in means) + " |")


if __name__ == "__main__":
    main()
