"""The run-folder lock: one holder at a time, refused with the holder's PID, released on exit
and on process death."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from trainers.common.run_lock import LOCK_NAME, RunFolderLocked, RunLock

HOLDER = textwrap.dedent("""
    import sys
    from trainers.common.run_lock import RunLock
    lock = RunLock(sys.argv[1]).acquire()
    print("held", flush=True)
    sys.stdin.read()  # hold until killed or stdin closes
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
    with RunLock(run):  # ...but the operating system let the lock go with the process
        assert (run / LOCK_NAME).read_text().startswith(f"PID {os.getpid()} ")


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
