"""``benchmarks/env_step.py``: the fixed-work mode that whole-process timings of two versions
run (``--fixed-steps``), and the scene it shares with ``benchmarks/vs_vmas.py``."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from script_loading import load_script

ROOT = Path(__file__).resolve().parents[1]
env_step = load_script(ROOT / "benchmarks" / "env_step.py")


def test_the_density_scene_holds_the_robots_at_the_crowd_density():
    env = env_step.density_env(9)
    env.reset(seed=0)
    xmin, ymin, xmax, ymax = env.unwrapped.layout.bounds
    assert len(env.agents) == 9
    assert (xmax - xmin) * (ymax - ymin) == pytest.approx(9 / env_step.CROWD_DENSITY)


def test_fixed_steps_counts_steps_not_seconds():
    class Counting:
        """A stand-in env whose robots never end: counts the steps it is given."""
        agents = ["a", "b"]
        steps = 0

        def reset(self, seed=None):
            pass

        def step(self, actions):
            assert set(actions) == {"a", "b"}
            self.steps += 1

    env = Counting()
    env_step.random_steps(env, 2, seconds=1e9, warmup=3, max_steps=17)
    assert env.steps == 3 + 17


def test_the_fixed_steps_command_prints_a_rate_per_n():
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "env_step.py"),
                          "--fixed-steps", "30", "--n", "3", "5"], cwd=ROOT, capture_output=True,
                         text=True, env={"OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)})
    assert out.returncode == 0, out.stderr
    rates = re.findall(r"^N = (\d+): ([\d,]+) agent-steps/s", out.stdout, re.M)
    assert [n for n, _ in rates] == ["3", "5"] and all(float(r.replace(",", "")) > 0
                                                       for _, r in rates)
