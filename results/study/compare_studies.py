"""Compare one variant of a study folder with one of another (e.g. a variant trained on the paper's
set and on the broad set), group by group, with the study's own statistics: rliable's IQM with
its stratified-bootstrap interval for each, and the probability of improvement P(B > A) with its
interval (``trainers.study.few_seeds``). The groups are the study report's: the full FOV, each
malfunction cell, the generalisation set healthy and under each of its malfunctions.

    python results/study/compare_studies.py results/study/ten_seeds:baseline \\
        results/study/broad:baseline_broad --seeds 8 9

Both folders must hold every cell of the seeds given; the cells are those of the ten-seed study's
command (``--fovs-deg 90 60``, every malfunction, the generalisation set at 90 deg).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from trainers.study.config import VARIANTS, StudyArgs
from trainers.study.data import gather
from trainers.study.few_seeds import groups, improvement, interval_text, iqm, scores


def side(spec: str, seeds: tuple[int, ...]) -> tuple[str, dict, StudyArgs]:
    folder, sep, variant = spec.rpartition(":")
    if not sep or variant not in VARIANTS:
        raise SystemExit(f"expected FOLDER:VARIANT with a study variant, got {spec!r}; "
                         f"variants: {sorted(VARIANTS)}")
    if not Path(folder).is_dir():
        raise SystemExit(f"no study folder {folder!r}")
    args = StudyArgs(out=Path(folder), variants=(variant,), seeds=seeds, fovs_deg=(90.0, 60.0),
                     behaviours=())
    return variant, gather(args), args


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("a", help="FOLDER:VARIANT, the reference")
    parser.add_argument("b", help="FOLDER:VARIANT, compared with the reference")
    parser.add_argument("--seeds", type=int, nargs="+", required=True, help="training seeds")
    ns = parser.parse_args()
    seeds = tuple(ns.seeds)
    (va, da, args), (vb, db, _) = side(ns.a, seeds), side(ns.b, seeds)
    print(f"Seeds {', '.join(map(str, seeds))}; IQM % [95 % interval]; P(B > A) [95 % interval]\n")
    print(f"| group | A: {va} ({ns.a.rpartition(':')[0]}) | B: {vb} ({ns.b.rpartition(':')[0]}) "
          "| P(B > A) |")
    print("|---|---|---|---|")
    for name, cells in groups(args).items():
        ma, mb = scores(da, va, seeds, cells), scores(db, vb, seeds, cells)
        if ma is None or mb is None:
            raise SystemExit(f"{name}: a cell is missing for seeds {seeds} "
                             f"({'A' if ma is None else 'B'})")
        print(f"| {name} | {interval_text(iqm(ma))} | {interval_text(iqm(mb))} | "
              f"{interval_text(improvement(mb, ma), pct=False)} |")


if __name__ == "__main__":
    main()
