"""``results/study/compare_studies.py`` on the committed studies: a variant against itself gives
equal IQMs and P(B > A) = 0.5 in every group; a bad spec names the valid variants."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).parents[1]
SCRIPT = ROOT / "results/study/compare_studies.py"


def compare(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *argv], cwd=ROOT, capture_output=True,
                          text=True, env={"PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"})


def test_a_variant_against_itself() -> None:
    out = compare("results/study/ten_seeds:baseline", "results/study/ten_seeds:baseline",
                  "--seeds", "8", "9")
    assert out.returncode == 0, out.stderr
    rows = [line.split(" | ") for line in out.stdout.splitlines() if line.startswith("| ")][1:]
    assert len(rows) == 18  # full FOV, 12 malfunction cells, 5 generalisation groups
    for name, a, b, p in rows:
        assert a == b, name
        assert p.startswith("0.50 ["), (name, p)


def test_broad_against_the_paper_set_reads_both_folders() -> None:
    out = compare("results/study/ten_seeds:uncertainty_fault_aug",
                  "results/study/broad:uncertainty_fault_aug_broad", "--seeds", "8", "9")
    assert out.returncode == 0, out.stderr
    full = next(line for line in out.stdout.splitlines() if line.startswith("| full FOV"))
    # IQM of two seeds' single cell is their mean: 61.0 / 85.5 % and 66.8 / 70.0 %
    assert full.startswith("| full FOV | 73.2 [") and "| 68.4 [" in full


def test_a_bad_spec_names_the_variants() -> None:
    out = compare("results/study/ten_seeds:basline", "results/study/broad:baseline_broad",
                  "--seeds", "8")
    assert out.returncode != 0 and "'results/study/ten_seeds:basline'" in out.stderr
    assert "baseline_broad" in out.stderr


def test_without_seeds_it_takes_the_seeds_both_sides_finished() -> None:
    from trainers.study.compare import finished_seeds, shared_seeds

    ten = (ROOT / "results/study/ten_seeds", "baseline")
    broad = (ROOT / "results/study/broad", "baseline_broad")
    assert finished_seeds(*ten) == tuple(range(10))
    seeds = shared_seeds(ten, broad)
    assert {8, 9} <= set(seeds) and set(seeds) == set(finished_seeds(*broad))
    out = compare("results/study/ten_seeds:baseline", "results/study/broad:baseline_broad")
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith(f"Seeds {', '.join(map(str, seeds))};")


def test_seed_means_are_the_cells_means() -> None:
    import csv

    import pytest

    from trainers.study.compare import seed_means

    side = (ROOT / "results/study/ten_seeds", "baseline")
    with open(side[0] / "cells.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["variant"] == "baseline"]
    full = {int(r["seed"]): float(r["success"]) for r in rows if r["cell"] == "full"}
    gen = [[float(r["success"]) for r in rows if int(r["seed"]) == s
            and r["cell"].startswith("gen-") and "-fov" not in r["cell"]] for s in (3, 7)]
    assert seed_means(side, (3, 7), "full FOV") == pytest.approx([full[3], full[7]])
    assert len(gen[0]) == 4
    assert seed_means(side, (3, 7), "generalisation, no fault") == pytest.approx(
        [sum(g) / len(g) for g in gen])
    with pytest.raises(ValueError, match="unknown group 'full'; groups: \\['full FOV'"):
        seed_means(side, (3,), "full")
