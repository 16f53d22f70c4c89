"""The command line's errors: one line, ``error: ...``, exit status 2, for each kind of bad input;
the traceback with UNCERTAIN_CROWD_DEBUG=1."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest


def cli(*args: str, debug: bool = False) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "UNCERTAIN_CROWD_DEBUG"}
    if debug:
        env["UNCERTAIN_CROWD_DEBUG"] = "1"
    return subprocess.run([sys.executable, "-m", "trainers.cli", *args], capture_output=True,
                          text=True, timeout=120, env=env)


def corrupt(tmp_path):
    path = tmp_path / "policy.pt"
    path.write_text("not a torch file\n")
    return str(path)


@pytest.mark.parametrize("case, args, message", [
    ("missing policy file", lambda t: ["evaluate", "--policy", str(t / "nope.pt")],
     "policy file {t}/nope.pt is not a file"),
    ("corrupt policy file", lambda t: ["evaluate", "--policy", corrupt(t)],
     "is corrupt or not a torch file"),
    ("a required option", lambda t: ["train"], "--policy is required"),
    ("a bad scenario option", lambda t: ["rollout", "--scenario", "circle", "--env-options",
                                         "radius", "-3", "--out", str(t / "r")],
     "radius"),
])
def test_a_user_error_is_one_line_with_status_2(tmp_path, case, args, message):
    done = cli(*args(tmp_path))
    assert done.returncode == 2, (case, done.stderr[-2000:])
    lines = done.stderr.strip().splitlines()
    assert "Traceback" not in done.stderr, done.stderr[-2000:]
    assert lines[-1].startswith("error: ") and message.format(t=tmp_path) in lines[-1], lines


def test_the_debug_variable_gives_the_traceback(tmp_path):
    done = cli("evaluate", "--policy", str(tmp_path / "nope.pt"), debug=True)
    assert done.returncode == 1
    assert "Traceback" in done.stderr and "ValueError: policy file" in done.stderr
