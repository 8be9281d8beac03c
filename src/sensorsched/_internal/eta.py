"""One line that says how long a long command has left, when that is a minute or more."""

from __future__ import annotations

import logging
import time

log = logging.getLogger("sensorsched")


def duration(seconds: float) -> str:
    """``seconds`` as minutes below an hour, else hours: '5 min', '1.2 h'."""
    if seconds < 3600:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


class LoopEstimate:
    """Says once how long the rest of a loop over ``total`` items of ``what`` will take, from the time per
    item so far, once ``after`` seconds have passed; nothing when the rest is under a minute."""

    def __init__(self, total: int, what: str, *, after: float = 5.0) -> None:
        self.total, self.what, self.after = total, what, after
        self.start, self.said = time.monotonic(), False

    def step(self, done: int) -> None:
        """``done`` of the ``total`` items are finished."""
        if self.said or done <= 0:
            return
        elapsed = time.monotonic() - self.start
        if elapsed < self.after:
            return
        self.said = True
        left = (self.total - done) * elapsed / done
        if left >= 60.0:
            log.warning("estimate: about %s more for the %d %s left (%.3g s each so far)", duration(left),
                        self.total - done, self.what, elapsed / done)
