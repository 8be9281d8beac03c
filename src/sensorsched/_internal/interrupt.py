"""SIGINT and SIGTERM as an exception, once: what lets a run stop at any moment and clean up after itself.

Standard library only, so the command line imports it at start-up.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any

__all__ = ["Interrupted", "stop_on_signals", "signal_name"]


class Interrupted(KeyboardInterrupt):
    """A run stopped by SIGINT or SIGTERM. ``signum`` is the signal, ``exit_status`` 128 + signum (130,
    143), and the message says what is stored and how to resume."""

    def __init__(self, signum: int, message: str = "") -> None:
        super().__init__(message)
        self.signum = signum
        self.message = message

    @property
    def exit_status(self) -> int:
        return 128 + self.signum

    def __str__(self) -> str:
        return self.message or f"interrupted by {signal_name(self.signum)}"


def signal_name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


@contextlib.contextmanager
def stop_on_signals() -> Iterator[None]:
    """While inside, SIGINT and SIGTERM raise :class:`Interrupted` in the main thread, once: a signal that
    comes while the first one is being handled (workers stopped, the store closed, the message printed)
    is ignored, so the cleanup itself is never interrupted. The previous handlers come back on exit.
    Outside the main thread it does nothing. Nested uses share the first signal."""
    global _DEPTH
    if threading.current_thread() is not threading.main_thread() or _DEPTH:
        yield
        return
    hit: list[int] = []

    def handler(signum: int, frame: Any) -> None:
        if hit:
            return
        hit.append(signum)
        raise Interrupted(signum)

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    _DEPTH += 1
    try:
        yield
    finally:
        _DEPTH -= 1
        for s, h in previous.items():
            signal.signal(s, h)


_DEPTH = 0
