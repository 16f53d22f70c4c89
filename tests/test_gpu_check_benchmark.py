"""``benchmarks/gpu_check.py``, the prepared check for a GPU machine, on the CPU on a tiny budget:
every step runs and the files it writes hold what BENCHMARKS.md takes from them (timings are
never asserted)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]


def test_the_check_runs_on_the_cpu_and_writes_its_table(tmp_path):
    subprocess.run([sys.executable, str(ROOT / "benchmarks" / "gpu_check.py"), "--device", "cpu",
                    "--train-minutes", "0.05", "--rounds", "1", "--updates", "1",
                    "--eval-repeats", "1", "--batch", "1", "--out", str(tmp_path)],
                   cwd=ROOT, check=True, capture_output=True, text=True)
    got = json.loads((tmp_path / "gpu_check.json").read_text())
    assert {(r["size"], r["policy"], r["device"]) for r in got["updates"]} == {
        (s, p, "cpu") for s in ("study", "paper") for p in ("baseline", "uncertainty")}
    assert all(r["updates_per_s"] > 0 for r in got["updates"])
    train = got["training"]
    assert train["device"] == "cpu" and train["episodes"] >= 1 and train["robot_episodes"] == 20
    assert 0.0 <= train["success"] <= 1.0
    text = (tmp_path / "gpu_check.md").read_text()
    assert "| study, 128 | baseline | cpu |" in text and "quick` preset on cpu" in text


@pytest.mark.skipif(torch.cuda.is_available(), reason="a GPU is here: --device cuda runs")
def test_cuda_without_a_gpu_is_a_clear_error(tmp_path):
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "gpu_check.py"),
                           "--out", str(tmp_path)], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 2
    assert "torch sees no CUDA device here" in done.stderr and "--device cpu" in done.stderr
