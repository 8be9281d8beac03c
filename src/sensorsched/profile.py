"""Piecewise-constant inverse-speed profiles: arc length <-> time in closed form.

Segment j covers arc lengths [j L / J, (j + 1) L / J) and is flown at inverse speed alpha_j (s/m), so
the cycle time is T = (L / J) sum_j alpha_j (the paper's Eq. 9).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

__all__ = ["VelocityProfile", "ceil_samples", "is_whole", "pad_to_whole", "pad_to"]

#: Relative tolerance under which T * rate counts as a whole number of sampling periods.
WHOLE_TOL = 1e-9


def ceil_samples(cycle_time: float | np.ndarray, rate: float) -> np.ndarray:
    """ceil(T * rate) with a tolerance: a product within 1e-9 (relative) of an integer is that integer."""
    x = np.asarray(cycle_time, dtype=float) * rate
    r = np.rint(x)
    close = np.abs(x - r) <= WHOLE_TOL * np.maximum(1.0, np.abs(x))
    return np.where(close, r, np.ceil(x)).astype(np.int64)


def is_whole(cycle_time: float, rate: float) -> bool:
    """Whether T * rate is a whole number of sampling periods (to the tolerance of :func:`ceil_samples`)."""
    x = float(cycle_time) * rate
    return abs(x - round(x)) <= WHOLE_TOL * max(1.0, abs(x))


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
        shape = np.shape(time)
        t = np.atleast_1d(np.asarray(time, dtype=float))
        # fmod equals mod, bit for bit, on non-negative times (the usual case) and is twice as fast
        t = np.fmod(t, self.cycle_time) if t.size and t.min() >= 0 else np.mod(t, self.cycle_time)
        j = np.searchsorted(self._bounds, t, side="right")
        j -= 1
        np.clip(j, 0, self.segments - 1, out=j)
        th = t - self._bounds.take(j)
        th /= self.alpha.take(j)
        th += j * self.segment_length
        # rounding can push a position a hair past L; fold it back into [0, L)
        th[th >= self.length] -= self.length
        return th.reshape(shape)

    def positions(self, theta0: np.ndarray | float, times: np.ndarray) -> np.ndarray:
        """Arc positions at ``times`` (shape (K,)) for each start ``theta0`` (shape (B,)); (B, K)."""
        start = self.time_at(np.atleast_1d(theta0))
        return self.theta_at(start[:, None] + np.asarray(times, dtype=float)[None, :])

    def time_between(self, start: float, end: float) -> float:
        """Time (s) to travel from arc ``start`` to arc ``end`` going forward (wraps past L)."""
        d = float(self.time_at(end) - self.time_at(start))
        return d + self.cycle_time if d < 0 else d


def pad_to_whole(profile: VelocityProfile, rate: float, free: np.ndarray,
                 alpha_max: float) -> tuple[VelocityProfile, bool]:
    """Slow ``profile`` down to the next whole number of sampling periods per cycle.

    The extra time ceil(T rate) / rate - T goes to the segments flagged in ``free`` (typically those
    outside every sensing region, so no region's dwell changes): each gets the same increase of inverse
    speed, those reaching ``alpha_max`` (1 / v_min) are capped and the rest share the remainder.

    Parameters
    ----------
    profile : VelocityProfile
        The schedule to pad.
    rate : float
        Sampling rate in Hz.
    free : bool array, shape (J,)
        Segments that may absorb the extra time.
    alpha_max : float
        Largest allowed inverse speed, s/m.

    Returns
    -------
    (profile, padded)
        The padded profile (the input itself when T * rate is already whole) and whether it was padded.

    Raises
    ------
    ValueError
        When the free segments cannot absorb the extra time within ``alpha_max``.
    """
    T = profile.cycle_time
    if is_whole(T, rate):
        return profile, False
    return pad_to(profile, float(ceil_samples(T, rate)) / rate, free, alpha_max, rate), True


def pad_to(profile: VelocityProfile, target: float, free: np.ndarray, alpha_max: float,
           rate: float | None = None) -> VelocityProfile:
    """``profile`` slowed to the cycle time ``target`` (s, at least its own) on the segments flagged
    ``free``: each gets the same increase of inverse speed, those reaching ``alpha_max`` (s/m) are capped
    and the rest share the remainder. With ``rate``, rounding is finished so that T rate is whole (the
    last few ulps on the largest free segment).

    Raises
    ------
    ValueError
        When the free segments cannot absorb the extra time within ``alpha_max``.
    """
    T = profile.cycle_time
    free = np.asarray(free, dtype=bool)
    alpha = np.array(profile.alpha, dtype=float)
    seg = profile.segment_length
    extra = (target - T) / seg  # inverse-speed units summed over segments
    if extra <= 0:
        return profile
    room = np.where(free, np.maximum(alpha_max - alpha, 0.0), 0.0)
    if room.sum() < extra * (1 - 1e-12):
        raise ValueError(f"cannot pad the cycle of {T:.9g} s to {target:.9g} s: the {int(free.sum())} "
                         "segments outside every region are already at v_min")
    order = np.argsort(room[free])
    idx = np.flatnonzero(free)[order]
    left = extra
    for k, j in enumerate(idx):
        share = left / (idx.size - k)
        add = min(share, room[j])
        alpha[j] += add
        left -= add
    out = VelocityProfile(alpha, profile.length)
    if rate is not None and not is_whole(out.cycle_time, rate):  # rounding: the last ulps on one segment
        j = idx[-1]
        alpha[j] += (target - out.cycle_time) / seg
        out = VelocityProfile(alpha, profile.length)
    return out
