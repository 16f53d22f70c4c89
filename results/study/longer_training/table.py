"""The longer-trained fault-aware actors (150 episodes) beside the same runs after 100 (the
ten-seed study's cells) and the baselines' seeds 0 and 1 after 100: success in % per cell.

    python results/study/longer_training/table.py
"""

from __future__ import annotations

import json
from pathlib import Path

HERE = Path(__file__).resolve().parent
TEN = HERE.parent / "ten_seeds" / "cells"
CELLS = ("full", "fill0.1-fov90", "fill4-fov90", "noise-fov90", "dropout-fov90", "stuck-fov90",
         "gen-pillar_room", "gen-office", "gen-cluttered_corridor", "gen-crowd")
COLUMNS = [(f"{v}-seed{s}, 100 ep", TEN / f"{v}-seed{s}") for v in ("baseline", "baseline_aug")
           for s in (0, 1)]
COLUMNS += [(f"uncertainty_fault_aug-seed{s}, {e} ep", base / f"uncertainty_fault_aug-seed{s}")
            for s in (0, 1) for e, base in ((100, TEN), (150, HERE / "cells"))]


def success(folder: Path, cell: str) -> str:
    rates = json.loads((folder / cell / "summary.json").read_text())["rates"]
    return f"{100 * rates['success']['rate']:.1f}"


def main() -> None:
    print("| cell | " + " | ".join(name for name, _ in COLUMNS) + " |")
    print("|---|" + "---|" * len(COLUMNS))
    for cell in CELLS:
        print(f"| {cell} | " + " | ".join(success(f, cell) for _, f in COLUMNS) + " |")


if __name__ == "__main__":
    main()
