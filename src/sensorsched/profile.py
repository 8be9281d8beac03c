"""Piecewise-constant inverse-speed profiles: arc length <-> time in closed form.

Segment j covers arc lengths [j L / J, (j + 1) L / J) and is flown at inverse speed alpha_j (s/m), so
the cycle time is T = (L / J) sum_j alpha_j (the paper's Eq. 9).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

__all__ = ["VelocityProfile", "ceil_samples"]

#: Relative tolerance under which T * rate counts as a whole number of sampling periods.
WHOLE_TOL = 1e-9


def ceil_samples(cycle_time: float | np.ndarray, rate: float) -> np.ndarray:
    """ceil(T * rate) with a tolerance: a product within 1e-9 (relative) of an integer is that integer."""
    x = np.asarray(cycle_time, dtype=float) * rate
    r = np.rint(x)
    close = np.abs(x - r) <= WHOLE_TOL * np.maximum(1.0, np.abs(x))
    return np.where(close, r, np.ceil(x)).astype(np.int64)


@dataclass(frozen=True, eq=False)
class VelocityProfile:
    """Inverse speed ``alpha`` (shape (J,), s/m) on J equal segments of a closed path of ``length`` m."""

    alpha: np.ndarray
    length: float
    _bounds: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        a = np.ascontiguousarray(self.alpha, dtype=float)
        a.setflags(write=False)
        object.__setattr__(self, "alpha", a)
        if a.ndim != 1 or a.size == 0 or not np.all(np.isfinite(a)) or np.any(a <= 0):
            raise ValueError("alpha must be a non-empty 1-D array of positive finite inverse speeds")
        # times at segment boundaries, shape (J + 1,): t(jL/J)
        t = np.empty(a.size + 1)
        t[0] = 0.0
        np.cumsum(a * self.segment_length, out=t[1:])
        object.__setattr__(self, "_bounds", t)

    @property
    def segments(self) -> int:
        """J, the number of segments."""
        return int(self.alpha.size)

    @property
    def segment_length(self) -> float:
        """L / J in m."""
        return float(self.length) / self.alpha.size

    @property
    def cycle_time(self) -> float:
        """T in s, the time for one lap."""
        return float(self._bounds[-1])

    @property
    def boundary_times(self) -> np.ndarray:
        """Times (s) at which the vehicle, starting at theta = 0, reaches each segment boundary; (J + 1,)."""
        return self._bounds

    @cached_property
    def speed(self) -> np.ndarray:
        """Speed per segment in m/s, shape (J,)."""
        return 1.0 / self.alpha

    def time_at(self, theta: np.ndarray | float) -> np.ndarray:
        """Time (s) to travel from theta = 0 to ``theta`` (m, taken modulo L), in [0, T)."""
        th = np.mod(np.asarray(theta, dtype=float), self.length)
        j = np.minimum((th / self.segment_length).astype(np.int64), self.segments - 1)
        return self._bounds[j] + (th - j * self.segment_length) * self.alpha[j]

    def theta_at(self, time: np.ndarray | float) -> np.ndarray:
        """Arc position (m, in [0, L)) reached ``time`` seconds after passing theta = 0."""
        t = np.mod(np.asarray(time, dtype=float), self.cycle_time)
        j = np.searchsorted(self._bounds, t, side="right") - 1
        j = np.clip(j, 0, self.segments - 1)
        th = j * self.segment_length + (t - self._bounds[j]) / self.alpha[j]
        # rounding can push a position a hair past L; fold it back into [0, L)
        return np.where(th >= self.length, th - self.length, th)

    def positions(self, theta0: np.ndarray | float, times: np.ndarray) -> np.ndarray:
        """Arc positions at ``times`` (shape (K,)) for each start ``theta0`` (shape (B,)); (B, K)."""
        start = self.time_at(np.atleast_1d(theta0))
        return self.theta_at(start[:, None] + np.asarray(times, dtype=float)[None, :])

    def time_between(self, start: float, end: float) -> float:
        """Time (s) to travel from arc ``start`` to arc ``end`` going forward (wraps past L)."""
        d = float(self.time_at(end) - self.time_at(start))
        return d + self.cycle_time if d < 0 else d
