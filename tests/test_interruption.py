"""Stopping `uncertain-crowd train` with Ctrl-C (SIGINT) or SIGTERM, as a real subprocess: one
line naming what the run keeps and the exact command that continues it, exit status 130, no
traceback; the resume says from which episode it continues."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time

import pytest

TINY = ["--policy", "baseline", "--preset", "quick", "--scenario", "circle", "--n-robots", "2",
        "--max-cycles", "15", "--env-options", "n_beams", "24", "radius", "1.0",
        "--batch-size", "8", "--learning-starts", "10", "--random-transitions", "10",
        "--conv-channels", "4", "--fc-sizes", "8", "8", "--eval-every", "5",
        "--eval-episodes", "0", "--checkpoint-every", "1", "--torch-threads", "1",
        "--no-progress"]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_a_stopped_run_says_what_it_keeps_and_resumes_from_there(tmp_path, sig):
    base = [sys.executable, "-m", "trainers.cli", "train"]
    run = tmp_path / "runs" / "r"
    proc = subprocess.Popen(base + TINY + ["--episodes", "100000", "--out",
                                           str(tmp_path / "runs"), "--run-name", "r"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 150
    while not (run / "checkpoint.pt").is_file() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert (run / "checkpoint.pt").is_file(), "no checkpoint within 150 s"
    time.sleep(1.0)  # a few more episodes
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err[-2000:]
    assert "Traceback" not in err, err[-2000:]
    line = err.strip().splitlines()[-1]
    assert line.endswith(f"continue with: uncertain-crowd train --resume {run}"), line
    kept = int(re.search(r"keeps (\d+) episode", line).group(1))
    assert kept >= 1
    again = subprocess.run(base + ["--resume", str(run), "--episodes", str(kept + 1),
                                   "--no-progress"], capture_output=True, text=True,
                           timeout=150)
    assert again.returncode == 0, again.stderr[-2000:]
    assert f"Resuming {run} from episode {kept} (its last checkpoint)" in again.stdout
    assert f"{kept + 1} episodes, finished." in again.stdout
