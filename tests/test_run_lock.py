"""The run-folder lock: one holder at a time, refused with the holder's PID, released on exit
and on process death; a lock left by a process that died is taken over with one line saying
so."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from trainers.common.run_lock import LOCK_NAME, RunFolderLocked, RunLock, stale_lock_note

HOLDER = textwrap.dedent("""
    import sys
    from trainers.common.run_lock import RunLock
    lock = RunLock(sys.argv[1]).acquire()
    print("held", flush=True)
    sys.stdin.read()  # hold until killed or stdin closes
""")
# takes the lock and ends at once without releasing it (os._exit: no clean-up, no __del__)
DIES_HOLDING = textwrap.dedent("""
    import os, sys
    from trainers.common.run_lock import RunLock
    lock = RunLock(sys.argv[1]).acquire()  # kept: an unbound one is released at once
    os._exit(0)
""")


def test_a_second_lock_on_the_folder_is_refused_naming_folder_and_pid(tmp_path: Path) -> None:
    run = tmp_path / "run"
    with RunLock(run) as first:
        assert first.held
        with pytest.raises(RunFolderLocked) as caught:
            RunLock(run).acquire()
    message = str(caught.value)
    assert str(run) in message and f"PID {os.getpid()} " in message
    assert caught.value.run_dir == run and caught.value.holder.startswith(f"PID {os.getpid()} ")
    assert isinstance(caught.value, RuntimeError)


def test_the_lock_is_released_on_exit_and_on_an_exception(tmp_path: Path) -> None:
    with RunLock(tmp_path):
        assert (tmp_path / LOCK_NAME).read_text().startswith(f"PID {os.getpid()} ")
    assert (tmp_path / LOCK_NAME).read_text() == ""  # kept, emptied
    with pytest.raises(KeyError), RunLock(tmp_path):
        raise KeyError("boom")
    with RunLock(tmp_path) as again:  # free again
        assert again.held
    assert not again.held


def test_other_folders_are_independent(tmp_path: Path) -> None:
    with RunLock(tmp_path / "a"), RunLock(tmp_path / "b") as b:
        assert b.held


def test_a_missing_folder_is_created_or_an_error(tmp_path: Path) -> None:
    with RunLock(tmp_path / "x" / "y"):
        assert (tmp_path / "x" / "y" / LOCK_NAME).is_file()
    with pytest.raises(FileNotFoundError, match="run folder .*missing does not exist"):
        RunLock(tmp_path / "missing", create=False).acquire()
    assert not (tmp_path / "missing").exists()


def test_another_process_holds_it_until_it_is_killed(tmp_path: Path) -> None:
    run = tmp_path / "run"
    child = subprocess.Popen([sys.executable, "-c", HOLDER, str(run)], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "held"
        with pytest.raises(RunFolderLocked, match=f"PID {child.pid} "):
            RunLock(run).acquire()
    finally:
        child.kill()  # SIGKILL: no clean-up runs in the holder
        child.wait(timeout=30)
        child.stdin.close()
        child.stdout.close()
    assert (run / LOCK_NAME).read_text().startswith(f"PID {child.pid} ")  # stale text...
    with RunLock(run) as lock:  # ...but the operating system let the lock go with the process
        assert (run / LOCK_NAME).read_text().startswith(f"PID {os.getpid()} ")
    assert lock.taken_over is not None and lock.taken_over.startswith(f"PID {child.pid} ")


def test_a_lock_left_by_a_dead_process_is_taken_over_with_one_line(tmp_path, capsys) -> None:
    run = tmp_path / "run"
    dead = subprocess.Popen([sys.executable, "-c", DIES_HOLDING, str(run)])
    assert dead.wait(timeout=60) == 0  # exited, and reaped
    with pytest.raises(ProcessLookupError):
        os.kill(dead.pid, 0)  # the PID is a real one, and its process is gone
    left = (run / LOCK_NAME).read_text().strip()
    assert left.startswith(f"PID {dead.pid} on {socket.gethostname()} since ")
    with RunLock(run) as lock:
        assert lock.taken_over == left
        assert (run / LOCK_NAME).read_text().startswith(f"PID {os.getpid()} ")
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.endswith("\n")  # one line
    assert err.startswith(f"run folder {run}: taking over the lock left by PID {dead.pid} on "
                          f"{socket.gethostname()} (holder since ")
    assert "ended without releasing it" in err
    # released cleanly, the file is empty: the next holder takes it over silently
    with RunLock(run) as again:
        assert again.taken_over is None
    assert capsys.readouterr().err == ""


def test_a_lock_file_of_unknown_text_is_quoted_when_taken_over(tmp_path, capsys) -> None:
    (tmp_path / LOCK_NAME).write_text("something else\n")
    with RunLock(tmp_path) as lock:
        assert lock.taken_over == "something else"
    err = capsys.readouterr().err
    assert err == stale_lock_note(tmp_path, "something else") + "\n"
    assert "left by a holder whose lock file reads 'something else'" in err


def test_a_live_holder_stays_an_error_naming_its_pid_and_what_to_do(tmp_path, capsys) -> None:
    run = tmp_path / "run"
    child = subprocess.Popen([sys.executable, "-c", HOLDER, str(run)], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "held"
        with pytest.raises(RunFolderLocked) as caught:
            RunLock(run).acquire()
    finally:
        child.stdin.close()  # the holder reads EOF and exits
        child.wait(timeout=30)
        child.stdout.close()
    message = str(caught.value)
    assert f"wait for PID {child.pid} (on {socket.gethostname()}) to end or stop it" in message
    assert "or use another run folder" in message and "removing the lock file" in message
    assert "taking over" not in capsys.readouterr().err  # refused: nothing taken over


def test_acquiring_twice_with_one_object_is_an_error(tmp_path: Path) -> None:
    lock = RunLock(tmp_path).acquire()
    try:
        with pytest.raises(RuntimeError, match="already holds"):
            lock.acquire()
    finally:
        lock.release()
    lock.release()  # releasing what is not held does nothing


def test_the_error_survives_pickling_as_a_process_pool_sends_it(tmp_path):
    # a study task that meets a locked run raises this in a worker; the pool pickles it back
    import pickle

    from trainers.common.run_lock import RunFolderLocked

    err = RunFolderLocked(tmp_path / "run", "PID 1 on host since then")
    back = pickle.loads(pickle.dumps(err))
    assert isinstance(back, RunFolderLocked) and str(back) == str(err)
    assert back.run_dir == err.run_dir and back.holder == err.holder
