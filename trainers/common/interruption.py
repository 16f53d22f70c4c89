"""Stopping a command cleanly: SIGTERM (what a scheduler or ``kill`` sends) is turned into the
KeyboardInterrupt that Ctrl-C raises, so both end a command the same way (``uncertain-crowd``
prints one line and exits with status 130)."""

from __future__ import annotations

import signal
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


__all__ = ["terminate_as_interrupt"]
