"""``import uncertain_crowd`` stays light: the environment never loads torch.

Each check runs in a fresh interpreter, since this test session may already hold torch.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def run_python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, cwd=REPO)


def test_import_loads_no_torch() -> None:
    result = run_python("import sys, uncertain_crowd; assert 'torch' not in sys.modules")
    assert result.returncode == 0, result.stderr


def test_using_the_env_loads_no_torch() -> None:
    """Making, resetting, stepping and rendering an env, and the registry, load no torch."""
    code = (
        "import sys, numpy as np, pettingzoo, uncertain_crowd\n"
        "env = pettingzoo.make('parallel', uncertain_crowd.ENV_ID, scenario='random',"
        " n_robots=2, render_mode='rgb_array')\n"
        "env.reset(seed=0)\n"
        "env.step({a: np.array([0.5, 0.1], np.float32) for a in env.agents})\n"
        "assert env.render().ndim == 3\n"
        "heavy = ('torch', 'stable_baselines3')\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in heavy)\n"
        "assert not bad, bad\n"
    )
    result = run_python(code)
    assert result.returncode == 0, result.stderr


def test_the_check_can_fail() -> None:
    """The subprocess check fails when torch is in ``sys.modules`` (a stand-in, to stay fast)."""
    result = run_python("import sys, types, uncertain_crowd; "
                        "sys.modules['torch'] = types.ModuleType('torch'); "
                        "assert 'torch' not in sys.modules")
    assert result.returncode != 0 and "AssertionError" in result.stderr
