"""``results/fault_detection/aggregates.py``'s robot-level aggregates of per-beam evidence,
against values worked by hand."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parents[1] / "results" / "fault_detection"))
from aggregates import aggregates, peak_memory  # noqa: E402


def test_peak_memory_keeps_the_decayed_peak() -> None:
    total = np.array([[10.0, 0.0], [0.0, 2.0], [5.0, 1.0]])
    # robot 0: 10, max(9, 0) = 9, max(8.1, 5) = 8.1; robot 1: 0, 2, max(1.8, 1) = 1.8
    np.testing.assert_allclose(peak_memory(total, 0.9), [[10, 0], [9, 2], [8.1, 1.8]])


def test_the_aggregates_of_one_robot() -> None:
    evidence = np.array([[[0.6, 0.3, 0.0]], [[0.2, 0.2, 0.9]]])  # (T=2, N=1, B=3)
    out = aggregates(evidence)
    assert out["sum"][:, 0] == pytest.approx([0.9, 1.3])
    assert out["largest e_i"][:, 0] == pytest.approx([0.6, 0.9])
    assert out["beams with e_i >= 0.5"][:, 0] == pytest.approx([1, 1])
    assert out["beams with e_i >= 0.3"][:, 0] == pytest.approx([2, 1])
    assert out["sum of e_i^2"][:, 0] == pytest.approx([0.45, 0.89])
    assert out["peak memory of the sum, lam 0.99"][:, 0] == pytest.approx([0.9, 1.3])
    assert out["exponential average of the sum, lam 0.9"][:, 0] == pytest.approx(
        [0.09, 0.9 * 0.09 + 0.13])
