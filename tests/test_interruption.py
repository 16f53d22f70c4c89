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


def _sigint_as_in_a_terminal() -> None:
    """A command started from a terminal gets Ctrl-C; one started in the background of a script
    (``cmd &``, ``nohup``) inherits SIGINT ignored, and Python then keeps ignoring it. The suite
    may run that way: the commands under test get SIGINT as a terminal gives it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_a_stopped_run_says_what_it_keeps_and_resumes_from_there(tmp_path, sig):
    base = [sys.executable, "-m", "trainers.cli", "train"]
    run = tmp_path / "runs" / "r"
    proc = subprocess.Popen(base + TINY + ["--episodes", "100000", "--out",
                                           str(tmp_path / "runs"), "--run-name", "r"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_sigint_as_in_a_terminal)
    try:
        deadline = time.monotonic() + 150
        while not (run / "checkpoint.pt").is_file() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert (run / "checkpoint.pt").is_file(), "no checkpoint within 150 s"
        time.sleep(1.0)  # a few more episodes
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:  # a failed check must not leave a training of 100,000 episodes running
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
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


STUDY = ["study", "--variants", "baseline", "--seeds", "0", "1", "--preset", "quick",
         "--episodes", "4", "--extra-train", "max_cycles", "40", "learning_starts", "50",
         "random_transitions", "50", "checkpoint_every", "1", "eval_episodes", "0",
         "--malfunctions", "stuck", "--fovs-deg", "90", "--repeats", "1", "--sweep-repeats", "1",
         "--n-robots", "3", "--behaviours", "--no-probe", "--generalisation", "--workers", "2"]


# Box2D's SWIG wrappers print this from a destructor at a worker's exit when the interrupt lands
# while it builds a world; nothing of ours raised it
SWIG_EXIT_NOISE = re.compile(
    r"Exception ignored in: <function b2\w+\.__del__.*?TypeError: [^\n]*\n", re.S)


@pytest.mark.parametrize("group", [True, False], ids=["ctrl-c-to-the-group", "sigterm"])
def test_a_stopped_study_stops_its_workers_says_what_it_keeps_and_continues(tmp_path, group):
    import os

    cmd = STUDY + ["--out", str(tmp_path / "s")]
    # Ctrl-C in a terminal reaches the whole process group (the workers too); SIGTERM the parent
    proc = subprocess.Popen([sys.executable, "-m", "trainers.cli", *cmd], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=_sigint_as_in_a_terminal)
    try:
        deadline = time.monotonic() + 150
        while not list(tmp_path.glob("s/*/checkpoint.pt")) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert list(tmp_path.glob("s/*/checkpoint.pt")), "no checkpoint within 150 s"
        if group:
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:  # a failed check must not leave the study and its workers running
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 130, err[-2000:]
    assert "Traceback" not in SWIG_EXIT_NOISE.sub("", err), err[-2000:]
    line = err.strip().splitlines()[-1]
    assert line.startswith("interrupted: the study folder keeps every finished training"), line
    assert line.endswith("continue with: uncertain-crowd " + " ".join(cmd)), line
    # no worker outlives it (multiprocessing's resource tracker ends a moment after)
    for _ in range(50):
        left = subprocess.run(["pgrep", "-a", "-s", str(proc.pid)], capture_output=True,
                              text=True).stdout.strip()
        if not left:
            break
        time.sleep(0.2)
    assert left == "", left
    again = subprocess.run([sys.executable, "-m", "trainers.cli", *cmd], capture_output=True,
                           text=True, timeout=300)
    assert again.returncode == 0, again.stderr[-2000:]
    for seed in (0, 1):
        assert (tmp_path / "s" / "cells" / f"baseline-seed{seed}" / "stuck-fov90"
                / "summary.json").is_file()


def test_a_signal_during_the_checkpoint_writes_waits_until_they_are_done():
    import os

    from trainers.common.interruption import signals_deferred, terminate_as_interrupt

    done = []
    with pytest.raises(KeyboardInterrupt), terminate_as_interrupt():
        with signals_deferred():
            os.kill(os.getpid(), signal.SIGTERM)   # arrives while the files are written
            time.sleep(0.05)
            done.append("buffer")
            os.kill(os.getpid(), signal.SIGINT)
            done.append("checkpoint")
        done.append("after")                       # not reached: it raises on leaving the block
    assert done == ["buffer", "checkpoint"]


def test_a_signal_while_a_training_logs_an_episode_stops_it_after_the_logs(tmp_path,
                                                                            monkeypatch):
    """Ctrl-C inside the episode's logging (TensorBoard's event queue, the CSV files) waits for
    them: the interrupted run's metrics row is whole, and the run stops right after."""
    import csv
    import os

    from trainers.sac.config import resolve_config
    from trainers.sac.trainer import Trainer

    cfg = resolve_config("quick", policy="baseline", scenario="circle", n_robots=2, max_cycles=10,
                         episodes=50, env_options={"n_beams": 24, "radius": 1.0},
                         batch_size=8, learning_starts=10, random_transitions=10,
                         conv_channels=4, fc_sizes=(8, 8), eval_every=50, eval_episodes=0,
                         checkpoint_every=50, torch_threads=1)
    trainer = Trainer(cfg, tmp_path / "run")
    log_episode = Trainer._log_episode

    def interrupted(self, row):
        if row["episode"] == 2:
            os.kill(os.getpid(), signal.SIGINT)  # in the middle of the logs
        log_episode(self, row)

    monkeypatch.setattr(Trainer, "_log_episode", interrupted)
    # Ctrl-C's handler, also when the suite runs with SIGINT ignored (see above)
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            trainer.run(progress=False)
    finally:
        trainer.close()
        signal.signal(signal.SIGINT, before)
    with open(tmp_path / "run" / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["episode"]) for r in rows] == [0, 1, 2] and rows[-1]["success_rate"] != ""
    assert trainer.episode == 3
