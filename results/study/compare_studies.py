"""Compare one variant of a study folder with one of another (e.g. a variant trained on the paper's
set and on the broad set), group by group, with the study's own statistics: rliable's IQM with
its stratified-bootstrap interval for each, and the probability of improvement P(B > A) with its
interval (``trainers.study.compare``). The groups are the study report's: the full FOV, each
malfunction cell, the generalisation set healthy and under each of its malfunctions.

    python results/study/compare_studies.py results/study/ten_seeds:baseline \\
        results/study/broad:baseline_broad --seeds 8 9

Without ``--seeds``: every seed both sides have finished. Both folders must hold every cell of
the seeds given; the cells are those of the ten-seed study's command (``--fovs-deg 90 60``, every
malfunction, the generalisation set at 90 deg).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from trainers.study.compare import comparison, shared_seeds
from trainers.study.few_seeds import interval_text


def side(spec: str) -> tuple[Path, str]:
    folder, sep, variant = spec.rpartition(":")
    if not sep:
        raise SystemExit(f"expected FOLDER:VARIANT, got {spec!r}")
    return Path(folder), variant


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("a", help="FOLDER:VARIANT, the reference")
    parser.add_argument("b", help="FOLDER:VARIANT, compared with the reference")
    parser.add_argument("--seeds", type=int, nargs="+",
                        help="training seeds (default: every seed both sides have finished)")
    ns = parser.parse_args()
    a, b = side(ns.a), side(ns.b)
    try:
        seeds = tuple(ns.seeds) if ns.seeds else shared_seeds(a, b)
        if not seeds:
            raise ValueError("the two sides have no finished seed in common")
        rows = comparison(a, b, seeds)
    except ValueError as err:
        raise SystemExit(f"{ns.a!r} against {ns.b!r}: {err}") from None
    print(f"Seeds {', '.join(map(str, seeds))}; IQM % [95 % interval]; P(B > A) [95 % interval]\n")
    print(f"| group | A: {a[1]} ({a[0]}) | B: {b[1]} ({b[0]}) | P(B > A) |")
    print("|---|---|---|---|")
    for name, ia, ib, p in rows:
        print(f"| {name} | {interval_text(ia)} | {interval_text(ib)} | "
              f"{interval_text(p, pct=False)} |")


if __name__ == "__main__":
    main()
