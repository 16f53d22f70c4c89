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


# the check both tests below run, and the one that shows it can fail: heavy modules loaded?
NO_HEAVY_MODULES = (
    "heavy = ('torch', 'stable_baselines3')\n"
    "bad = sorted(m for m in sys.modules if m.split('.')[0] in heavy)\n"
    "assert not bad, bad\n"
)
USE_THE_ENV = (
    "import sys, numpy as np, pettingzoo, uncertain_crowd\n"
    "env = pettingzoo.make('parallel', uncertain_crowd.ENV_ID, scenario='random',"
    " n_robots=2, render_mode='rgb_array')\n"
    "env.reset(seed=0)\n"
    "env.step({a: np.array([0.5, 0.1], np.float32) for a in env.agents})\n"
    "assert env.render().ndim == 3\n"
)


def test_import_loads_no_torch() -> None:
    result = run_python("import sys, uncertain_crowd\n" + NO_HEAVY_MODULES)
    assert result.returncode == 0, result.stderr


def test_using_the_env_loads_no_torch() -> None:
    """Making, resetting, stepping and rendering an env, and the registry, load no torch."""
    result = run_python(USE_THE_ENV + NO_HEAVY_MODULES)
    assert result.returncode == 0, result.stderr


def test_the_check_can_fail() -> None:
    """The same check fails, naming the module, when the env's use loaded a torch module (a
    stand-in put into ``sys.modules``, to stay fast)."""
    stand_in = "import types\nsys.modules['torch.nn'] = types.ModuleType('torch.nn')\n"
    result = run_python(USE_THE_ENV + stand_in + NO_HEAVY_MODULES)
    assert result.returncode != 0
    assert "AssertionError: ['torch.nn']" in result.stderr, result.stderr


def test_every_public_policy_name_is_importable_from_policies():
    import importlib

    import policies

    for name in policies.__all__:
        value = getattr(policies, name)
        module = policies._LAZY.get(name)
        if module is not None:  # the lazy names are the defining module's objects
            assert value is getattr(importlib.import_module(module), name)
    from policies import UncertaintyObservation  # noqa: F401  (the wrapper, like the others)


def test_the_installed_policies_and_trainers_are_this_projects():
    result = run_python("import policies, trainers, uncertain_crowd\n"
                        "print(policies.__file__); print(trainers.__file__)\n"
                        "assert policies.DISTRIBUTION == trainers.DISTRIBUTION == "
                        "'uncertain-crowd'\n")
    assert result.returncode == 0, result.stderr
    for line in result.stdout.split():
        assert Path(line).resolve().is_relative_to(REPO), line


def test_a_foreign_policies_package_is_named_in_a_clear_error(tmp_path):
    # another distribution's top-level `policies`, first on the path
    (tmp_path / "policies").mkdir()
    (tmp_path / "policies" / "__init__.py").write_text("def choose():\n    return 1\n")
    result = subprocess.run(
        [sys.executable, "-c", f"import sys; sys.path.insert(0, {str(tmp_path)!r}); "
         "sys.path.insert(1, '.'); import trainers.cli"],
        capture_output=True, text=True, timeout=120, cwd=REPO)
    assert result.returncode != 0
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("ImportError: the `policies` package found at")
    assert str(tmp_path) in last and "fresh virtual environment" in last
