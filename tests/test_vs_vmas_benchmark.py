"""``benchmarks/vs_vmas.py``: our side of the comparison at VMAS's density (VMAS itself is an
optional extra, ``scripts/setup.sh vmas``, not installed for the test suite)."""

from __future__ import annotations

from pathlib import Path

import pytest
from script_loading import load_script

ROOT = Path(__file__).resolve().parents[1]
vs_vmas = load_script(ROOT / "benchmarks" / "vs_vmas.py")


@pytest.mark.parametrize("n", [4, 20])
def test_our_side_places_n_robots_at_the_density_and_steps_them(n):
    # 0.25 robots per m^2: a 4 m square for 4 robots, about 8.9 m for 20
    assert vs_vmas.side_of(n) == pytest.approx((n / 0.25) ** 0.5)
    assert vs_vmas.our_rate(n, seconds=0.05) > 0
