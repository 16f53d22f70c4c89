"""``benchmarks/sac_update.py``: FLOP accounting of ours vs the CleanRL-style reference, and the
script end to end on a tiny batch (timings themselves are never asserted)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import torch
from script_loading import load_script

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "sac_update.py"
sac_update = load_script(SCRIPT)


def test_ours_does_fewer_flops_than_the_reference_and_convolutions_are_counted():
    learners, obs_dim = sac_update.make_learners("baseline", bf16=False)
    batch = sac_update.make_batch(obs_dim, 8, False, torch.Generator().manual_seed(0))
    ours = sac_update.count_flops(learners["ours"], batch, torch.Generator().manual_seed(1))
    ref = sac_update.count_flops(learners["reference"], batch, torch.Generator().manual_seed(1))
    for total, conv in (ours, ref):
        assert 0 < conv < total
    # the passes ours skips (critic backward in the actor loss, the extra actor pass for the
    # temperature) are ~23 % of the reference's FLOPs; a wasted pass added to ours breaks this
    assert 1.25 < ref[0] / ours[0] < 1.35


def test_script_prints_the_table_and_the_ceiling():
    out = subprocess.run(
        [sys.executable, str(SCRIPT), "--batch", "8", "--threads", "1", "--rounds", "1",
         "--updates", "1"], cwd=ROOT, capture_output=True, text=True, timeout=300, check=True)
    lines = out.stdout.splitlines()
    rows = [line for line in lines if line.startswith("| 8 |")]
    assert [r.split("|")[2].strip() for r in rows] == ["ours", "reference"]
    assert any(line.startswith("ceiling: matrix products run at") for line in lines)
    assert any(line.startswith("- batch 8: every FLOP of ours") and "at most" in line
               for line in lines)
