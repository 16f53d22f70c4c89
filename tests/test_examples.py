"""Every script in ``examples/`` runs, as a user runs it (a subprocess), on a tiny budget: it
trains, evaluates in ``sensor_malfunction`` and prints the outcome rates."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TINY = {
    "sb3_supersuit.py": ["--total-timesteps", "300", "--eval-episodes", "1"],
    "cleanrl_sac.py": ["--total-steps", "60", "--learning-starts", "30", "--batch-size", "32",
                       "--hidden", "32", "--eval-episodes", "1"],
    "torchrl_ippo.py": ["--frames-per-batch", "100", "--iterations", "2", "--minibatch-size",
                        "128", "--hidden", "32", "--eval-episodes", "1"],
    "rllib_shared.py": ["--iterations", "1", "--batch-size", "60", "--minibatch-size", "30",
                        "--epochs", "1", "--hidden", "16", "--eval-episodes", "1",
                        "--num-cpus", "1"],
    "benchmarl_masac.py": ["--iterations", "1", "--frames-per-batch", "40", "--n-envs", "2",
                           "--random-frames", "20", "--optimizer-steps", "2", "--batch-size",
                           "16", "--hidden", "16", "--eval-episodes", "1"],
}
#: modules of examples/ that the scripts import (no script of their own)
MODULES = ("benchmarl_task.py",)
RLLIB_SAC = ["--algo", "sac", "--iterations", "1", "--sac-steps-per-iteration", "40",
             "--learning-starts", "20", "--sac-batch-size", "32", "--hidden", "16",
             "--eval-episodes", "1", "--num-cpus", "1"]  # rllib_shared.py's SAC path
RESULT = re.compile(r"sensor_malfunction over 20 robot-episodes: success \d+\.\d%, "
                    r"collision \d+\.\d%, stuck \d+\.\d%")


def test_every_example_has_a_smoke_test() -> None:
    assert sorted(p.name for p in EXAMPLES.glob("*.py") if p.name not in MODULES) == sorted(TINY)


MEASURED = re.compile(r"Measured \((results/[\w/.-]+\.json)\): ([\d.]+) % success in\s+"
                      r"sensor_malfunction after ([\d.]+) min")


@pytest.mark.parametrize("script", sorted(TINY))
def test_a_stated_success_is_the_committed_measurement(script: str) -> None:
    """An example states the success it reaches only as the committed run's final numbers;
    otherwise it says that they are not yet measured."""
    text = (EXAMPLES / script).read_text()
    claims = MEASURED.findall(text)
    if not claims:
        assert "not yet measured" in " ".join(text.split())
    for path, success, minutes in claims:
        run = json.loads((EXAMPLES.parent / path).read_text())
        (final,) = [s for s in run["snapshots"] if s.get("final")]
        assert (success, minutes) == (f"{100 * final['success']:.1f}", f"{final['minutes']:.0f}")


@pytest.mark.parametrize("script", sorted(TINY))
def test_example_runs_on_a_tiny_budget(script: str, tmp_path: Path) -> None:
    """... and writes its final result into ``--curve``, in the form the stated measurements
    are checked against."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
    curve = tmp_path / "curve.json"
    done = subprocess.run([sys.executable, str(EXAMPLES / script), *TINY[script],
                           "--curve", str(curve)],
                          capture_output=True, text=True, timeout=300, env=env,
                          cwd=EXAMPLES.parent)
    assert done.returncode == 0, done.stderr[-3000:]
    printed = RESULT.search(done.stdout)
    assert printed, done.stdout[-2000:]
    (final,) = [s for s in json.loads(curve.read_text())["snapshots"] if s.get("final")]
    assert f"success {100 * final['success']:.1f}%" in printed[0]


def test_rllib_sac_runs_on_a_tiny_budget() -> None:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
    done = subprocess.run([sys.executable, str(EXAMPLES / "rllib_shared.py"), *RLLIB_SAC],
                          capture_output=True, text=True, timeout=300, env=env,
                          cwd=EXAMPLES.parent)
    assert done.returncode == 0, done.stderr[-3000:]
    assert RESULT.search(done.stdout), done.stdout[-2000:]
    # 40 env steps of 10 robots: the one buffer holds more transitions than env steps
    stored = re.search(r"replay buffer (\d+) robot-transitions", done.stdout)
    assert stored and int(stored[1]) > 40, done.stdout[-2000:]


def test_the_sb3_example_repeats_a_run_with_its_seed(tmp_path: Path, monkeypatch) -> None:
    """``--seed`` seeds SB3's random first actions and the networks (SB3's own ``seed=`` cannot
    reach SuperSuit's vector env): the same seed trains the same weights, another seed not."""
    import torch
    from stable_baselines3 import SAC

    monkeypatch.syspath_prepend(str(EXAMPLES))
    import sb3_supersuit

    def weights(seed: int, name: str) -> dict:
        path = tmp_path / name
        sb3_supersuit.main(sb3_supersuit.Args(total_timesteps=300, eval_episodes=1, seed=seed,
                                              save=str(path)))
        return SAC.load(path, device="cpu").policy.state_dict()

    threads = torch.get_num_threads()  # main() sets its --torch-threads
    try:
        a, b, c = weights(0, "a.zip"), weights(0, "b.zip"), weights(1, "c.zip")
    finally:
        torch.set_num_threads(threads)
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert not all(torch.equal(a[k], c[k]) for k in a)
