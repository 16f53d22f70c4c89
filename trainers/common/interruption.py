"""Stopping a command cleanly: SIGTERM (what a scheduler or ``kill`` sends) is turned into the
KeyboardInterrupt that Ctrl-C raises, so both end a command the same way (``uncertain-crowd``
prints one line and exits with status 130)."""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM stops the block as Ctrl-C does."""
    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt(signal.Signals(signum).name)

    old = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


@contextmanager
def signals_deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM until the block ends: for a group of writes that must not be cut
    between two of its files (a checkpoint and its replay buffer). A signal that comes meanwhile
    is noted and handed to the handler that was in place right after the block (Ctrl-C's
    KeyboardInterrupt, or :func:`terminate_as_interrupt`'s). Outside the main thread (where
    Python handles no signals) it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[signal.Signals] = []

    def note(signum: int, frame: object) -> None:
        caught.append(signal.Signals(signum))

    old = {s: signal.signal(s, note) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
    if caught:
        handler = old[caught[0]]
        if callable(handler):
            handler(caught[0], None)
        elif handler == signal.SIG_DFL:
            signal.raise_signal(caught[0])


__all__ = ["signals_deferred", "terminate_as_interrupt"]
