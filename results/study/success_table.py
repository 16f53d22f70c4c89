"""Print a table of success rates (%), one column per training run's evaluation cells (a study's
``cells/<variant>-seed<s>/`` folder), one row per cell; a missing cell shows as "-".

    python results/study/success_table.py results/study/ten_seeds/cells/*
    python results/study/success_table.py \\
        "baseline-seed0, 100 ep=results/study/ten_seeds/cells/baseline-seed0" --rows full gen-crowd

A column is a folder (labelled with its name) or ``LABEL=FOLDER``. The rows (``--rows``) are
cell names (``full``, ``<malfunction>-fov<F>``, ``gen-<scene>[-<malfunction>-fov<F>]``) and
``gen-means``: the generalisation set's means over its four scenes, healthy and under each of its
malfunctions at 90 deg. By default every sweep cell of the studies here, then ``gen-means``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

SWEEP = ["full"] + [f"{m}-fov{f}" for m in ("fill0.1", "fill0.4", "fill4", "noise", "dropout",
                                            "stuck") for f in (90, 60)]
SCENES = ["pillar_room", "office", "cluttered_corridor", "crowd"]
GEN_FAULTS = (None, "fill0.4", "noise", "dropout", "stuck")


def rate(folder: Path, cell: str) -> float | None:
    path = folder / cell / "summary.json"
    if not path.is_file():
        return None
    return 100 * json.loads(path.read_text())["rates"]["success"]["rate"]


def shown(x: float | None) -> str:
    return "-" if x is None else f"{x:.1f}"


def generalisation_means(columns: list[tuple[str, Path]]) -> list[str]:
    lines = []
    for fault in GEN_FAULTS:
        name = ("generalisation, no fault" if fault is None
                else f"generalisation, {fault} at 90 deg") + " (mean of 4 scenes)"
        means = []
        for _, folder in columns:
            xs = [rate(folder, f"gen-{g}" if fault is None else f"gen-{g}-{fault}-fov90")
                  for g in SCENES]
            means.append(None if None in xs else sum(xs) / len(xs))  # type: ignore[arg-type]
        lines.append(f"| {name} | " + " | ".join(shown(m) for m in means) + " |")
    return lines


def table(columns: list[tuple[str, Path]], rows: list[str]) -> list[str]:
    lines = ["| cell | " + " | ".join(label for label, _ in columns) + " |",
             "|---|" + "---|" * len(columns)]
    for row in rows:
        if row == "gen-means":
            lines += generalisation_means(columns)
        else:
            lines.append(f"| {row} | " + " | ".join(shown(rate(f, row)) for _, f in columns)
                         + " |")
    return lines


def column(text: str) -> tuple[str, Path]:
    label, eq, folder = text.rpartition("=")
    path = Path(folder)
    if not path.is_dir():
        raise SystemExit(f"{folder!r} is not a folder (give a run's cells folder, "
                         f"e.g. results/study/ten_seeds/cells/baseline-seed0)")
    return (label if eq else path.name), path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("columns", nargs="+", help="a run's cells folder, or LABEL=FOLDER")
    parser.add_argument("--rows", nargs="+", default=[*SWEEP, "gen-means"],
                        help="cell names, or gen-means (default: the sweep, then gen-means)")
    args = parser.parse_args()
    print("\n".join(table([column(c) for c in args.columns], args.rows)))


if __name__ == "__main__":
    main()
