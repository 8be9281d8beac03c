"""Flown trajectories: speed along the path as knots with constant acceleration between them.

A trajectory over one cycle is a list of knots (theta_k, v_k), k = 0 .. K-1: arc length theta (m) going
from 0 to L, never decreasing, and speed v (m/s, > 0). Between two knots v^2 is linear in theta, i.e.
the acceleration along the path is constant there, (v_b^2 - v_a^2) / (2 (theta_b - theta_a)); two knots at
the same theta are a jump of speed (allowed only for a vehicle without an acceleration limit). A
piecewise-constant inverse-speed profile is the special case with a jump at every segment boundary
(:meth:`Trajectory.from_profile`).

Kinematics in closed form, free of cancellation: a stretch of length D flown from v_a to v_b takes
2 D / (v_a + v_b) s; a distance s into it is reached after 2 s / (v_a + v(s)) s with
v(s) = sqrt(v_a^2 + (v_b^2 - v_a^2) s / D); tau seconds into it the vehicle has covered
tau (v_a + v(tau)) / 2 with v(tau) = v_a + a tau.

:func:`limit` is the core step that turns any piecewise-constant plan into the fastest trajectory that
never exceeds the planned speed anywhere and changes speed by at most ``a_max`` m/s^2 around the closed
loop. It only ever slows the vehicle, so no stretch of the path (no sensing region) is crossed faster
than planned. It is :func:`limit_caps` on the plan's segments: one time-optimal limiter below any
piecewise-constant speed cap (a plan, a speed limit, a turn limit sqrt(a_lat / kappa) per stretch of
the path's curvature, merged by :func:`min_caps`). :func:`cap_speed` caps a trajectory on some stretches,
and :func:`slow_to` / :func:`pad_trajectory` find the cap that gives a cycle time. Everything works on
arrays of knots and stretches, without a Python loop over either: the limiter is two running minima
(O(M) for M stretches), a cap is a sort of the cut points, and the cap for a cycle time is solved on the
one smooth piece of T(c) that brackets it.

A jerk limit (the design; not implemented). The limiter is v(theta) = min_m K(C_m, dist(theta, m)),
K(C, d) the largest speed from which cap C can still be reached over the distance d. At ``a_max``
K^2 = C^2 + 2 a_max d is linear in d, which makes the minimum two running minima of one number per
stretch, and the knots plateaus at caps joined by ramps at +-a_max (at most three knots per stretch). A
jerk limit j_max does not fit the min-plus form itself: the minimum of two jerk-limited laws has a
corner in the acceleration where they cross. It sits in the same limiter as a second pass over the same
arrays: the a_max envelope splits into plateaus (where a cap binds; the valleys are among them) and the
transfers between consecutive plateaus (a ramp up, a ramp down, or both meeting at a peak). With j_max
each transfer is recomputed in closed form as the S-curve transfer between its two plateau speeds
(acceleration trapezoidal, or triangular when the speed change is below a_max^2 / j_max; the distance
it needs is (v_1 + v_2) / 2 (dv / a_max + a_max / j_max), or (v_1 + v_2) sqrt(dv / j_max)), one row
per transfer, all rows at once. A transfer that no longer fits between its plateaus shortens the faster
plateau; where a plateau is used up, its two transfers merge into one with a lower peak (closed form in
the triangular case, else a safeguarded Newton per row, as :func:`slow_to` does), and the pass repeats
until no plateau is used up (each repetition removes at least one plateau; every slower plateau keeps
its speed, so no stretch is flown faster than at a_max alone). The knots then need a third law between
them (cubic in time), which :class:`Trajectory` and the record would carry.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

import numpy as np

from .profile import VelocityProfile, ceil_samples, is_whole

__all__ = ["Motion", "Trajectory", "limit", "limit_caps", "hold_caps", "caps_broken", "min_caps", "plan_caps",
           "caps_arrays", "cap_speed", "capped_cycle_time", "capped_times", "free_stretches", "pad_trajectory",
           "pad_cap", "slow_to", "KNOT_TOL"]

#: Relative tolerance (of L, or of v^2) within which knots are checked: theta ends at L, v^2 linear.
KNOT_TOL = 1e-9


class Motion(Protocol):
    """What evaluators need of a schedule's motion along the path: a planned profile or a trajectory."""

    @property
    def length(self) -> float: ...

    @property
    def cycle_time(self) -> float: ...

    def time_at(self, theta: np.ndarray | float) -> np.ndarray: ...

    def theta_at(self, time: np.ndarray | float) -> np.ndarray: ...

    def positions(self, theta0: np.ndarray | float, times: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Knots ``theta`` (K,) in m and ``v`` (K,) in m/s over one cycle of a closed path of ``length`` m.

    ``theta[0]`` is 0 and ``theta[-1]`` is L; ``v[-1]`` must equal ``v[0]`` unless the last knot is a jump
    back (the cycle closes: the speed at L is the speed at 0).
    """

    theta: np.ndarray
    v: np.ndarray
    length: float
    _t: np.ndarray = field(init=False, repr=False)  # time at every knot, (K,)
    #: the law between knots: "v2" (v^2 linear in theta); an S-curve (:class:`sensorsched.scurve.SCurve`)
    #: has "jerk" (constant jerk in time), and the caps, pads and slow-downs below re-limit it instead
    law: ClassVar[str] = "v2"
    _live: np.ndarray = field(init=False, repr=False)  # knot intervals of positive length, indices k (k, k+1)

    def __post_init__(self) -> None:
        th = np.ascontiguousarray(self.theta, dtype=float)
        v = np.ascontiguousarray(self.v, dtype=float)
        L = float(self.length)
        if th.ndim != 1 or th.shape != v.shape or th.size < 2:
            raise ValueError("a trajectory needs at least two knots, theta and v of the same length")
        if not (np.all(np.isfinite(th)) and np.all(np.isfinite(v)) and np.all(v > 0)):
            raise ValueError("knots must be finite with positive speeds")
        if abs(th[0]) > KNOT_TOL * L or abs(th[-1] - L) > KNOT_TOL * L or np.any(np.diff(th) < 0):
            raise ValueError(f"knot positions must rise from 0 to the path length {L} m")
        th = th.copy()
        th[0], th[-1] = 0.0, L
        for a in (th, v):
            a.setflags(write=False)
        object.__setattr__(self, "theta", th)
        object.__setattr__(self, "v", v)
        object.__setattr__(self, "length", L)
        d = np.diff(th)
        live = np.flatnonzero(d > 0)
        dt = np.zeros(d.size)
        dt[live] = 2.0 * d[live] / (v[live] + v[live + 1])
        t = np.zeros(th.size)
        np.cumsum(dt, out=t[1:])
        object.__setattr__(self, "_t", t)
        object.__setattr__(self, "_live", live)

    # --- construction -------------------------------------------------------------------------------
    @classmethod
    def from_knots(cls, knots: Sequence[Sequence[float]], length: float) -> Trajectory:
        """From ``[[theta, v], ...]`` (the record's form)."""
        k = np.asarray(knots, dtype=float).reshape(-1, 2)
        return cls(k[:, 0], k[:, 1], length)

    @classmethod
    def from_profile(cls, profile: VelocityProfile) -> Trajectory:
        """The piecewise-constant profile as knots: constant speed over each segment, a jump at each boundary."""
        J, seg = profile.segments, profile.segment_length
        b = np.arange(J + 1) * seg
        b[-1] = profile.length
        theta = np.repeat(b, 2)[1:-1]
        v = np.repeat(1.0 / profile.alpha, 2)
        return cls(theta, v, profile.length)

    def scaled(self, k: float) -> Trajectory:
        """The same path flown ``k`` >= 1 times slower: every time times k, every speed / k (accelerations
        / k^2: every limit kept)."""
        return Trajectory(self.theta, self.v / k, self.length)

    def knots(self) -> list[list[float]]:
        """``[[theta, v], ...]``, the record's form."""
        return np.column_stack([self.theta, self.v]).tolist()

    # --- kinematics -----------------------------------------------------------------------------------
    @property
    def cycle_time(self) -> float:
        """T in s, the time for one lap."""
        return float(self._t[-1])

    @property
    def knot_times(self) -> np.ndarray:
        """Time (s) at every knot, from theta = 0; (K,)."""
        return self._t

    def accelerations(self) -> np.ndarray:
        """Acceleration along the path on each knot interval of positive length, m/s^2; (K - 1,), 0 at jumps."""
        d = np.diff(self.theta)
        out = np.zeros(d.size)
        k = self._live
        out[k] = (self.v[k + 1] ** 2 - self.v[k] ** 2) / (2.0 * d[k])
        return out

    def jumps(self, rtol: float = 1e-12) -> np.ndarray:
        """Indices k of knot pairs (k, k+1) at the same theta with speeds more than ``rtol`` (relative)
        apart: speed jumps."""
        d = np.diff(self.theta)
        dv = np.abs(self.v[1:] - self.v[:-1])
        return np.flatnonzero((d == 0) & (dv > rtol * np.maximum(self.v[1:], self.v[:-1])))

    def _interval(self, theta: np.ndarray) -> np.ndarray:
        """The live knot interval holding each theta (in [0, L))."""
        starts = self.theta[self._live]
        j = np.searchsorted(starts, theta, side="right") - 1
        return self._live[np.clip(j, 0, self._live.size - 1)]

    def speed_at(self, theta: np.ndarray | float) -> np.ndarray:
        """Speed (m/s) at arc positions ``theta`` (taken modulo L)."""
        th = np.mod(np.asarray(theta, dtype=float), self.length)
        k = self._interval(th)
        d = self.theta[k + 1] - self.theta[k]
        s = th - self.theta[k]
        va, vb = self.v[k], self.v[k + 1]
        return np.sqrt(np.maximum(va * va + (vb * vb - va * va) * (s / d), 0.0))

    def time_at(self, theta: np.ndarray | float) -> np.ndarray:
        """Time (s) to travel from theta = 0 to ``theta`` (m, taken modulo L), in [0, T)."""
        th = np.mod(np.asarray(theta, dtype=float), self.length)
        k = self._interval(th)
        s = th - self.theta[k]
        return self._t[k] + 2.0 * s / (self.v[k] + self.speed_at(th))

    def theta_at(self, time: np.ndarray | float) -> np.ndarray:
        """Arc position (m, in [0, L)) reached ``time`` seconds after passing theta = 0."""
        shape = np.shape(time)
        t = np.mod(np.atleast_1d(np.asarray(time, dtype=float)), self.cycle_time)
        starts = self._t[self._live]
        j = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, self._live.size - 1)
        k = self._live[j]
        tau = t - self._t[k]
        va, vb = self.v[k], self.v[k + 1]
        dur = self._t[k + 1] - self._t[k]
        v_tau = va + (vb - va) * np.minimum(tau / dur, 1.0)  # speed is linear in time at constant acceleration
        th = self.theta[k] + 0.5 * tau * (va + v_tau)
        th = np.minimum(th, self.theta[k + 1])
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

    def _v2_in(self, k: np.ndarray, x: np.ndarray) -> np.ndarray:
        """v^2 at ``x`` by the law of live knot interval ``k`` (x within it)."""
        d = self.theta[k + 1] - self.theta[k]
        va2, vb2 = self.v[k] ** 2, self.v[k + 1] ** 2
        return np.maximum(va2 + (vb2 - va2) * ((x - self.theta[k]) / d), 0.0)

    def peak_speeds(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """The largest speed (m/s) flown over each stretch [start, end] of positive length (m, in [0, L],
        shapes (M,)): at its ends (just inside) and at every knot between; (M,)."""
        a, b = np.asarray(starts, dtype=float).reshape(-1), np.asarray(ends, dtype=float).reshape(-1)
        live_start = self.theta[self._live]
        ka = self._live[np.clip(np.searchsorted(live_start, a, side="right") - 1, 0, self._live.size - 1)]
        kb = self._live[np.clip(np.searchsorted(live_start, b, side="left") - 1, 0, self._live.size - 1)]
        top = np.sqrt(np.maximum(self._v2_in(ka, a), self._v2_in(kb, b)))
        i0 = np.searchsorted(self.theta, a, side="right")
        i1 = np.searchsorted(self.theta, b, side="left")
        inner = i1 > i0
        if inner.any():
            top[inner] = np.maximum(top[inner], _range_max(self.v, i0[inner], i1[inner]))
        return top

    def point_speeds(self, theta: np.ndarray) -> np.ndarray:
        """The least speed (m/s) flown at each arc position ``theta`` (m, in [0, L], shape (M,)): the least of
        the knots there (a jump passes through every speed between), else the speed there; (M,)."""
        x = np.asarray(theta, dtype=float).reshape(-1)
        out = np.asarray(self.speed_at(np.minimum(x, self.length * (1 - 1e-16))), dtype=float)
        i0 = np.searchsorted(self.theta, x, side="left")
        i1 = np.searchsorted(self.theta, x, side="right")
        at = i1 > i0
        if at.any():
            out[at] = -_range_max(-self.v, i0[at], i1[at])
        return out

    def within(self, v_min: float, v_max: float, a_max: float | None, *, rtol: float = 1e-9,
               caps: tuple[np.ndarray, np.ndarray] | None = None, j_max: float | None = None) -> str | None:
        """Why the knots break the limits (speed outside [v_min, v_max], acceleration above ``a_max``, a
        speed jump under an acceleration limit, a speed above ``caps`` (breaks, caps as :func:`limit_caps`:
        the turn caps), a change of acceleration under ``j_max``), or None when they keep them (to ``rtol``
        relative)."""
        if np.any(self.v < v_min * (1 - rtol)) or np.any(self.v > v_max * (1 + rtol)):
            k = int(np.argmax((self.v < v_min * (1 - rtol)) | (self.v > v_max * (1 + rtol))))
            return f"knot {k} has speed {self.v[k]!r} m/s outside [{v_min}, {v_max}]"
        if a_max is not None or j_max is not None:
            j = self.jumps(rtol)
            if j.size:
                return f"knots {j[0]} and {j[0] + 1} jump from {self.v[j[0]]!r} to {self.v[j[0] + 1]!r} m/s"
        if a_max is not None:
            acc = np.abs(self.accelerations())
            # a change of v^2 within rtol of the speeds is no change (knots a rounding apart, e.g. at a pad's end)
            dv2 = np.abs(np.diff(self.v ** 2))
            top2 = np.maximum(self.v[1:], self.v[:-1]) ** 2
            allowed = 2.0 * a_max * np.diff(self.theta) * (1 + rtol) + 2.0 * rtol * top2
            over = (acc > a_max * (1 + rtol)) & (dv2 > allowed)
            if over.any():
                k = int(np.argmax(np.where(over, acc, -1.0)))
                return f"knots {k} and {k + 1} need {acc[k]:.9g} m/s^2, above a_max = {a_max} m/s^2"
        if j_max is not None:
            acc = self.accelerations()[self._live]
            tol = rtol * max(float(np.max(np.abs(acc), initial=0.0)), 1e-300)
            turn = np.flatnonzero(np.abs(np.diff(np.append(acc, acc[:1]))) > tol)
            if turn.size:
                k = int(self._live[(turn[0] + 1) % self._live.size])
                return (f"the acceleration jumps at knot {k} (theta = {self.theta[k]:.9g} m): knots with constant "
                        f"acceleration between them cannot keep j_max = {j_max} m/s^3")
        if caps is not None:
            return caps_broken(self, caps[0], caps[1], rtol=rtol)
        return None


def _range_max(v: np.ndarray, i0: np.ndarray, i1: np.ndarray) -> np.ndarray:
    """max(v[i0_m:i1_m]) for each non-empty range (i0 < i1), vectorised; (M,)."""
    n = i1 - i0
    idx = np.repeat(i0, n) + (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n))
    return np.maximum.reduceat(v[idx], np.cumsum(n) - n)


def caps_broken(traj: Trajectory, breaks: np.ndarray, caps: np.ndarray, *, rtol: float = 1e-9) -> str | None:
    """Where ``traj`` flies faster than a piecewise-constant speed cap (``breaks`` (M + 1,) m, ``caps`` (M,)
    m/s, inf for none; a stretch of length 0 caps the speed at one position), or None when it keeps it to
    ``rtol`` (relative)."""
    x = np.asarray(breaks, dtype=float)
    c = np.asarray(caps, dtype=float)
    lo, hi = x[:-1], x[1:]
    run = np.isfinite(c) & (hi > lo)
    if run.any():
        top = traj.peak_speeds(lo[run], hi[run])
        bad = np.flatnonzero(top > c[run] * (1 + rtol))
        if bad.size:
            m = int(np.flatnonzero(run)[bad[0]])
            return (f"speed {float(top[bad[0]]):.9g} m/s on [{lo[m]:.9g}, {hi[m]:.9g}] m, above its turn cap "
                    f"{c[m]:.9g} m/s")
    point = np.isfinite(c) & (hi == lo)
    if point.any():
        at = traj.point_speeds(lo[point])
        bad = np.flatnonzero(at > c[point] * (1 + rtol))
        if bad.size:
            m = int(np.flatnonzero(point)[bad[0]])
            return f"speed {float(at[bad[0]]):.9g} m/s at the corner {lo[m]:.9g} m, above its cap {c[m]:.9g} m/s"
    return None


@functools.lru_cache(maxsize=256)
def _caps(stretches: tuple[tuple[float, float, float], ...], length: float) -> tuple[np.ndarray, np.ndarray]:
    b, c = [0.0], []
    for start, end, cap in stretches:
        if not (b[-1] <= start <= end <= length) or not cap > 0:
            raise ValueError(f"speed caps must be sorted stretches [start, end] within [0, {length}] m with caps > 0, "
                             f"got ({start}, {end}, {cap}) after {b[-1]} m")
        if start > b[-1]:
            b.append(start)
            c.append(np.inf)
        b.append(end)
        c.append(cap)
    if b[-1] < length:
        b.append(length)
        c.append(np.inf)
    breaks, caps = np.array(b, dtype=float), np.array(c, dtype=float)
    breaks[-1] = length
    for a in (breaks, caps):
        a.setflags(write=False)
    return breaks, caps


def caps_arrays(stretches: Sequence[Sequence[float]], length: float) -> tuple[np.ndarray, np.ndarray]:
    """Speed caps ``((start, end, cap), ...)`` (m, m, m/s; sorted, disjoint but for shared ends; the form of
    :attr:`~sensorsched.problem.Vehicle.speed_caps`) as breakpoints (M + 1,) from 0 to ``length`` and caps
    (M,) with ``inf`` where there is none, the form of :func:`~sensorsched.trajectory.limit_caps`."""
    key = tuple((float(a), float(b), float(c)) for a, b, c in stretches)
    return _caps(key, float(length))



# --- the limiter ------------------------------------------------------------------------------------------
def _check_a_max(a_max: float) -> None:
    if not (np.isfinite(a_max) and a_max > 0):
        raise ValueError(f"a_max must be a positive finite acceleration in m/s^2, got {a_max}")


def _running_argmin(key: np.ndarray) -> np.ndarray:
    """The index of the running minimum of ``key`` at every position (the last index that attains it)."""
    run = np.minimum.accumulate(key)
    return np.maximum.accumulate(np.where(key == run, np.arange(key.size), 0))


def _boundary_v2(x: np.ndarray, c2: np.ndarray, two_a: float, L: float, seg: float | None) -> np.ndarray:
    """v^2 at every stretch start x_k, the min over stretches m of c2_m + 2 a dist(x_k, stretch m); (M,).

    The distance either way round the loop is the smaller of the two one-way distances, so the minimum
    is that of two one-way passes. Going forward, boundary k sees stretch m at x_k - x_{m+1} (mod L):
    c2_m - 2 a x_{m+1} + 2 a x_k, a running minimum of c2_m - 2 a x_{m+1} over the stretches tiled over
    two laps (a stretch seen from more than a lap away is also seen from less, and that is smaller).
    Backward likewise with a running minimum from the right. Only the winner comes from the running
    minimum (computed in extended precision: c2 - 2 a x cancels); its value is then recomputed from its
    distance, so that v^2 keeps its relative precision where it is small. With ``seg`` (equal segments)
    the distance is a whole number of segments times ``seg``, as the J x J minimum gave it.
    """
    M = c2.size
    k = np.arange(M)
    xl = x.astype(np.longdouble)
    c2t = np.concatenate([c2, c2]).astype(np.longdouble)
    ta = np.longdouble(two_a)
    with np.errstate(invalid="ignore"):
        ends = np.concatenate([xl[1:], xl[1:] + L])
        behind = _running_argmin(c2t - ta * ends)[M - 1 + k] % M  # stretch m ending at or before x_k
        starts = np.concatenate([xl[:-1], xl[:-1] + L])
        rev = _running_argmin((c2t + ta * starts)[::-1])
        ahead = (2 * M - 1 - rev[2 * M - 1 - k]) % M  # stretch m starting at or after x_k
    if seg is not None:
        d_behind = np.mod(k - behind - 1, M) * seg
        d_ahead = np.mod(ahead - k, M) * seg
    else:
        d_behind = x[k] - x[behind + 1]
        d_behind = np.where(d_behind < 0, d_behind + L, d_behind)
        d_ahead = x[ahead] - x[k]
        d_ahead = np.where(d_ahead < 0, d_ahead + L, d_ahead)
    return np.minimum(c2[behind] + two_a * d_behind, c2[ahead] + two_a * d_ahead)


def _limit(x0: np.ndarray, D: np.ndarray, c2: np.ndarray, b2: np.ndarray, two_a: float, L: float,
           tol: np.ndarray) -> Trajectory:
    """The knots of the envelope from the stretch starts ``x0``, lengths ``D``, caps ``c2`` (v^2) and the
    boundary values ``b2`` (v^2 at each start; the cycle closes): inside stretch m, v^2 is
    min(c2_m, b2_m + 2 a s, b2_{m+1} + 2 a (D_m - s)), at most a ramp up, a hold and a ramp down (or two
    ramps that meet below the cap), so three knots per stretch and the closing knot at L."""
    s2, e2 = b2, np.roll(b2, -1)
    with np.errstate(invalid="ignore"):
        x_m = 0.5 * (D + (e2 - s2) / two_a)  # where the ramps from the two ends meet
        peak = s2 + two_a * x_m
        capped = peak > c2  # the cap is reached: ramp up to it, hold, ramp down
        x1 = (c2 - s2) / two_a
        x2 = D - (c2 - e2) / two_a
        first = np.where(capped, x1 > tol, (tol < x_m) & (x_m < D - tol))
        second = capped & (x2 < D - tol) & (x2 > x1 + tol)
        th = np.stack([x0, x0 + np.where(capped, x1, x_m), x0 + x2], axis=1)
    v2 = np.stack([s2, np.where(capped, c2, peak), c2], axis=1)
    live = np.stack([np.ones(x0.size, dtype=bool), first, second], axis=1)
    theta = np.append(th[live], L)
    v = np.sqrt(np.append(v2[live], s2[0]))
    tol_k = np.broadcast_to(tol[:, None], live.shape)[live]
    keep = np.ones(theta.size, dtype=bool)
    keep[1:-1] = np.diff(theta)[:-1] > tol_k[1:]  # drop knots a rounding apart
    return Trajectory(theta[keep], v[keep], L)


def limit(profile: VelocityProfile, a_max: float) -> Trajectory:
    """The fastest trajectory that never exceeds ``profile``'s speed and accelerates or brakes at most
    ``a_max`` m/s^2 around the closed loop.

    :func:`limit_caps` with the plan's J segments as the stretches and their planned speeds as the
    caps: v(theta) = min_j sqrt(c_j^2 + 2 a_max dist(theta, segment j)). The result never falls below
    the slowest planned speed.

    Parameters
    ----------
    profile : VelocityProfile
        The plan: J inverse speeds (s/m).
    a_max : float
        Largest change of speed per second along the path (m/s^2), > 0.
    """
    _check_a_max(a_max)
    c2 = (1.0 / profile.alpha) ** 2  # planned speed squared per segment
    J, seg, L = profile.segments, profile.segment_length, profile.length
    x0 = np.arange(J) * seg
    two_a = 2.0 * a_max
    b2 = _boundary_v2(np.append(x0, L), c2, two_a, L, seg)
    return _limit(x0, np.full(J, seg), c2, b2, two_a, L, np.full(J, KNOT_TOL * seg))


def plan_caps(profile: VelocityProfile) -> tuple[np.ndarray, np.ndarray]:
    """A plan as a piecewise-constant speed cap: breakpoints (J + 1,) in m and caps (J,) in m/s."""
    b = np.arange(profile.segments + 1) * profile.segment_length
    b[-1] = profile.length
    return b, 1.0 / profile.alpha


def min_caps(*caps: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The pointwise minimum of piecewise-constant speed caps over the same [0, L]: each a pair
    (breakpoints (M_i + 1,) in m from 0 to L, caps (M_i,) in m/s; ``inf`` for no cap), the result on the
    union of the breakpoints. E.g. a plan (:func:`plan_caps`) and a turn limit sqrt(a_lat / kappa) per
    stretch of the path's curvature. A stretch of length 0 (two equal breakpoints, e.g. a corner of
    :func:`sensorsched.geometry.speed_caps`) caps the speed at that one position; it is kept, as a
    stretch of length 0 of the result, with the least of the point caps given there."""
    if not caps:
        raise ValueError("min_caps needs at least one cap")
    b = np.unique(np.concatenate([np.asarray(bk, dtype=float) for bk, _ in caps]))
    mid = 0.5 * (b[:-1] + b[1:])
    out = np.full(mid.size, np.inf)
    points, point_caps = [], []
    for bk, ck in caps:  # one pass per kind of cap, each vectorised over its stretches
        bk, ck = np.asarray(bk, dtype=float), np.asarray(ck, dtype=float)
        j = np.clip(np.searchsorted(bk, mid, side="right") - 1, 0, ck.size - 1)
        out = np.minimum(out, ck[j])
        zero = (np.diff(bk) == 0) & np.isfinite(ck)
        points.append(bk[:-1][zero])
        point_caps.append(ck[zero])
    at = np.concatenate(points)
    if not at.size:
        return b, out
    pc = np.concatenate(point_caps)
    order = np.lexsort((pc, at))
    at, pc = at[order], pc[order]
    first = np.concatenate([[True], at[1:] != at[:-1]])  # the least cap at each position
    at, pc = at[first], pc[first]
    where = np.searchsorted(b, at)  # each position is a breakpoint: a stretch of length 0 starts there
    return np.insert(b, where, at), np.insert(out, where, pc)


def limit_caps(breaks: np.ndarray | Sequence[float], caps: np.ndarray | Sequence[float], a_max: float,
               length: float) -> Trajectory:
    """The time-optimal trajectory below a piecewise-constant speed cap within ``a_max`` around the loop.

    With stretches m = [x_m, x_{m+1}) and caps C_m, the fastest speed that stays below every cap and
    changes by at most ``a_max`` m/s^2 is v^2(theta) = min_m (C_m^2 + 2 a_max dist(theta, stretch m)),
    dist the distance along the closed loop either way: the largest speed from which the vehicle can
    brake into (or accelerate out of) every slower stretch in time (a speed above it would break a cap
    or the limit; every speed at or below it is reachable, so no trajectory within both is faster at any
    point, and none takes less time over any stretch). This is a min-plus convolution of the caps with
    a linear kernel; on a loop it is two running minima over the stretches tiled over two laps, O(M).
    Caps combine by their pointwise minimum (:func:`min_caps`): a plan, a speed limit, a turn limit.

    Parameters
    ----------
    breaks : array_like, shape (M + 1,)
        Stretch boundaries in m, from 0 to ``length``, non-decreasing. A stretch of length 0 caps the speed
        at that one position (a corner: the vehicle brakes into it and accelerates out of it).
    caps : array_like, shape (M,)
        Largest speed on each stretch, m/s, > 0; ``inf`` for no cap (at least one cap finite).
    a_max : float
        Largest change of speed per second along the path (m/s^2), > 0.
    length : float
        L, the path length in m.
    """
    _check_a_max(a_max)
    x = np.asarray(breaks, dtype=float)
    c = np.asarray(caps, dtype=float)
    L = float(length)
    if x.ndim != 1 or c.shape != (x.size - 1,) or c.size == 0:
        raise ValueError("limit_caps needs M + 1 breakpoints and M caps")
    if abs(x[0]) > KNOT_TOL * L or abs(x[-1] - L) > KNOT_TOL * L or np.any(np.diff(x) < 0):
        raise ValueError(f"breakpoints must rise from 0 to the path length {L} m")
    if np.any(np.isnan(c)) or np.any(c <= 0) or not np.any(np.isfinite(c)):
        raise ValueError("caps must be positive speeds in m/s (inf for none), at least one finite")
    x = x.copy()
    x[0], x[-1] = 0.0, L
    live = (np.diff(x) > 0) | np.isfinite(c)  # a stretch of length 0 without a cap caps nothing
    x = np.append(x[:-1][live], L)
    c2 = c[live] ** 2
    D = np.diff(x)
    two_a = 2.0 * a_max
    b2 = _boundary_v2(x, c2, two_a, L, None)
    return _limit(x[:-1], D, c2, b2, two_a, L, KNOT_TOL * D)


def hold_caps(breaks: np.ndarray | Sequence[float], caps: np.ndarray | Sequence[float],
              length: float) -> Trajectory:
    """The fastest motion below a piecewise-constant speed cap without an acceleration limit: the cap
    itself, as knots with a speed jump at every change (a stretch of length 0 is a jump down to its cap
    and back at one position, which takes no time). ``breaks`` and ``caps`` as :func:`limit_caps`; every
    cap finite on the stretches of positive length."""
    x = np.asarray(breaks, dtype=float)
    c = np.asarray(caps, dtype=float)
    L = float(length)
    if x.ndim != 1 or c.shape != (x.size - 1,) or c.size == 0:
        raise ValueError("hold_caps needs M + 1 breakpoints and M caps")
    if abs(x[0]) > KNOT_TOL * L or abs(x[-1] - L) > KNOT_TOL * L or np.any(np.diff(x) < 0):
        raise ValueError(f"breakpoints must rise from 0 to the path length {L} m")
    D = np.diff(x)
    live = np.isfinite(c) | (D > 0)
    if np.any(np.isnan(c)) or np.any(c <= 0) or not np.all(np.isfinite(c[D > 0])):
        raise ValueError("caps must be positive finite speeds in m/s on every stretch of positive length")
    x = x.copy()
    x[0], x[-1] = 0.0, L
    a, b, v = x[:-1][live], x[1:][live], c[live]
    theta = np.stack([a, b], axis=1).ravel()
    speed = np.repeat(v, 2)
    keep = np.ones(theta.size, dtype=bool)  # drop repeats of the same knot
    keep[1:] = (theta[1:] != theta[:-1]) | (speed[1:] != speed[:-1])
    theta, speed = theta[keep], speed[keep]
    keep = np.ones(theta.size, dtype=bool)  # and the knots inside a run of one speed
    keep[1:-1] = (speed[1:-1] != speed[:-2]) | (speed[1:-1] != speed[2:])
    theta, speed = theta[keep], speed[keep]
    if speed[-1] != speed[0]:  # the cycle closes with a jump back to the first speed
        theta, speed = np.append(theta, L), np.append(speed, speed[0])
    return Trajectory(theta, speed, L)


# --- speed caps on stretches ------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Pieces:
    """A trajectory cut where g = c^2 + h bends (h = 2 a_max dist to the nearest capped stretch): on each
    piece [p, q] both v^2 of the trajectory (f) and h are linear. Without an acceleration limit h is 0
    on a piece inside a capped stretch and inf elsewhere. Arrays of shape (P,), in cap_speed's order."""

    p: np.ndarray
    q: np.ndarray
    fp: np.ndarray
    fq: np.ndarray
    hp: np.ndarray
    hq: np.ndarray


def _stretch_arrays(free: Sequence[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    f = np.asarray(free, dtype=float).reshape(-1, 2)
    f = f[f[:, 1] > f[:, 0]]
    f = f[np.argsort(f[:, 0], kind="stable")]
    return f[:, 0].copy(), f[:, 1].copy()


def _dist(x: np.ndarray, starts: np.ndarray, ends: np.ndarray, L: float) -> np.ndarray:
    """Distance along the loop (either way) from x to the nearest stretch [start, end] (sorted, disjoint), m;
    the same numbers as min over stretches of mod(start - x, L) and mod(x - end, L)."""
    n = starts.size
    j = np.searchsorted(starts, x, side="right") - 1
    inside = (j >= 0) & (x <= ends[np.maximum(j, 0)])
    i = np.searchsorted(starts, x, side="left")
    ahead = np.where(i < n, starts[np.minimum(i, n - 1)] - x, np.inf)
    ahead = np.minimum(ahead, np.where(starts[0] < x, (starts[0] - x) + L, np.inf))
    e = np.searchsorted(ends, x, side="right") - 1
    behind = np.where(e >= 0, x - ends[np.maximum(e, 0)], np.inf)
    behind = np.minimum(behind, np.where(ends[-1] > x, (x - ends[-1]) + L, np.inf))
    return np.where(inside, 0.0, np.minimum(ahead, behind))


def _pieces(traj: Trajectory, starts: np.ndarray, ends: np.ndarray, a_max: float | None) -> _Pieces:
    """Every live knot interval of ``traj`` cut at the bends of g inside it (the stretch ends and, with a
    limit, the midpoints of the gaps between stretches, where the nearest stretch changes sides)."""
    L = traj.length
    bends = [starts, ends]
    if a_max is not None:
        nxt = np.roll(starts, -1) + np.where(np.arange(starts.size) == starts.size - 1, L, 0.0)
        bends.append(np.mod(0.5 * (ends + nxt), L))
    b = np.unique(np.clip(np.concatenate(bends), 0.0, L))
    live = traj._live
    P, Q = traj.theta[live], traj.theta[live + 1]
    j = np.searchsorted(P, b, side="right") - 1
    ok = j >= 0
    ok[ok] = (b[ok] > P[j[ok]]) & (b[ok] < Q[j[ok]])
    which = np.concatenate([np.arange(P.size), j[ok]])
    left = np.concatenate([P, b[ok]])
    order = np.argsort(left, kind="stable")  # the live intervals tile [0, L] in order: by value is by interval
    which, p = which[order], left[order]
    q = np.append(p[1:], L)  # the next cut; at an interval's end that is its end knot (the same theta)
    k = live[which]
    p0, p1 = traj.theta[k], traj.theta[k + 1]
    va2, vb2 = traj.v[k] ** 2, traj.v[k + 1] ** 2
    # v^2 at the cuts, the knots' own at the knots (so that it stays continuous where it was)
    fp = np.where(p == p0, va2, va2 + (vb2 - va2) * (p - p0) / (p1 - p0))
    fq = np.where(q == p1, vb2, va2 + (vb2 - va2) * (q - p0) / (p1 - p0))
    if a_max is None:
        mid = 0.5 * (p + q)
        m = np.searchsorted(starts, mid, side="right") - 1
        in_free = (m >= 0) & (mid < ends[np.maximum(m, 0)])
        hp = hq = np.where(in_free, 0.0, np.inf)
    else:
        hp = 2.0 * a_max * _dist(p, starts, ends, L)
        hq = 2.0 * a_max * _dist(q, starts, ends, L)
    return _Pieces(p, q, fp, fq, hp, hq)


def _capped(traj: Trajectory, pc: _Pieces, c2: float) -> Trajectory:
    """The knots of min(f, c2 + h) on the pieces: each piece's ends and, where the two cross inside it,
    the crossing."""
    g0, g1 = c2 + pc.hp, c2 + pc.hq
    f0, f1 = pc.fp, pc.fq
    with np.errstate(invalid="ignore", divide="ignore"):
        cross = np.isfinite(g0) & ((f0 - g0) * (f1 - g1) < 0)
        df, dg = f1 - f0, g1 - g0
        x = (g0 - f0) / (df - dg)
        tx = pc.p + x * (pc.q - pc.p)
        vx = f0 + x * df
    th = np.stack([pc.p, tx, pc.q], axis=1)
    v2 = np.stack([np.minimum(f0, g0), vx, np.minimum(f1, g1)], axis=1)
    live = np.ones(th.shape, dtype=bool)
    live[:, 1] = cross
    th, v = th[live], np.sqrt(v2[live])
    keep = np.ones(th.size, dtype=bool)
    keep[1:] = (th[1:] != th[:-1]) | (v[1:] != v[:-1])  # drop repeats of the same knot
    return Trajectory(th[keep], v[keep], traj.length)


def cap_speed(traj: Trajectory, free: Sequence[tuple[float, float]], cap: float, a_max: float | None) -> Trajectory:
    """``traj`` no faster than ``cap`` m/s on the stretches ``free`` ([start, end) pairs in [0, L], sorted,
    disjoint), braking into and accelerating out of them at ``a_max`` (speed jumps without a limit).

    v'^2 = min(v^2, g) with g = cap^2 + 2 a_max dist(theta, free) (g = cap^2 on ``free`` and no limit
    elsewhere when ``a_max`` is None). Both are piecewise linear in theta, so the result is again a
    trajectory, exact: every knot interval of ``traj`` is cut where g bends, and where the two cross. All
    cuts at once: O((K + S) log(K + S)) for K knots and S stretches.
    """
    if traj.law != "v2":  # an S-curve: the same limiter below its own caps and this one
        return _jerk(traj).capped(free, cap)
    starts, ends = _stretch_arrays(free)
    if not starts.size:
        return traj
    return _capped(traj, _pieces(traj, starts, ends, a_max), cap * cap)


def free_stretches(intervals: Sequence[Sequence[tuple[float, float]]], L: float) -> list[tuple[float, float]]:
    """The stretches of [0, L] outside every sensing region, sorted: the complement of the union of the
    pieces ``intervals`` (per point, [start, end) pairs already split at L)."""
    ps = np.array([(a, b) for ivs in intervals for a, b in ivs], dtype=float).reshape(-1, 2)
    ps = ps[ps[:, 1] > ps[:, 0]]
    ps = ps[np.lexsort((ps[:, 1], ps[:, 0]))]
    at = np.maximum(0.0, np.maximum.accumulate(np.concatenate([[0.0], ps[:, 1]])))  # covered up to, before each
    gap = ps[:, 0] > at[:-1]
    out = list(zip(at[:-1][gap].tolist(), ps[gap, 0].tolist(), strict=True))
    if at[-1] < L:
        out.append((float(at[-1]), float(L)))
    return out


# --- padding ------------------------------------------------------------------------------------------------
def pad_trajectory(traj: Trajectory, rate: float, free: Sequence[tuple[float, float]], v_min: float,
                   a_max: float | None) -> tuple[Trajectory, bool]:
    """Slow ``traj`` to the next whole number of sampling periods per cycle on the stretches ``free``
    (outside every sensing region), within its limits: a speed cap c on those stretches
    (:func:`cap_speed`) with T(c) rate whole (:func:`slow_to`). The cycle time falls continuously as c
    rises, and no stretch is crossed faster than before. Returns the trajectory and whether it was padded.

    Raises
    ------
    ValueError
        When the free stretches at v_min cannot absorb the extra time.
    """
    T = traj.cycle_time
    if is_whole(T, rate):
        return traj, False
    return slow_to(traj, float(ceil_samples(T, rate)) / rate, free, v_min, a_max, rate), True


def _jerk(traj: Trajectory) -> Any:
    """An S-curve as itself (its slowing methods: :meth:`sensorsched.scurve.SCurve.capped`, ``slowed_to``)."""
    return traj


def _times(u: np.ndarray, pc: _Pieces, slope: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
    """Time (s) over each piece of min(f, u + h) for caps u = c^2 (broadcast against the pieces), and
    with ``slope`` its derivative in u (s / (m/s)^2).

    On a piece of length D where the two cross at the fraction x (x = 1 where they do not), with v^2 = m_p
    at p, w at the crossing and m_q at q, the time is 2 D (x / (sqrt m_p + sqrt w) + (1 - x) /
    (sqrt w + sqrt m_q)); x and w are linear in u on a piece of fixed structure."""
    gp, gq = u + pc.hp, u + pc.hq
    f0, f1 = pc.fp, pc.fq
    with np.errstate(invalid="ignore", divide="ignore"):
        cross = np.isfinite(gp) & ((f0 - gp) * (f1 - gq) < 0)
        df, den = f1 - f0, (f1 - f0) - (pc.hq - pc.hp)
        x = np.where(cross, (gp - f0) / den, 1.0)
        mp, mq = np.minimum(f0, gp), np.minimum(f1, gq)
        w = np.where(cross, f0 + x * df, mq)
        A, B, C = np.sqrt(mp), np.sqrt(w), np.sqrt(mq)
        D2 = 2.0 * (pc.q - pc.p)
        tau = D2 * (x / (A + B) + np.where(cross, (1.0 - x) / (B + C), 0.0))
        if not slope:
            return tau, None
        dp, dq = (gp < f0).astype(float), (gq < f1).astype(float)
        dx = np.where(cross, 1.0 / den, 0.0)
        dw = np.where(cross, df * dx, dq)
        dA, dB, dC = dp / (2.0 * A), dw / (2.0 * B), dq / (2.0 * C)
        dtau = D2 * (dx / (A + B) - x * (dA + dB) / (A + B) ** 2
                     - np.where(cross, dx / (B + C) + (1.0 - x) * (dB + dC) / (B + C) ** 2, 0.0))
    return tau, dtau


def _subset(pc: _Pieces, m: np.ndarray) -> _Pieces:
    return _Pieces(pc.p[m], pc.q[m], pc.fp[m], pc.fq[m], pc.hp[m], pc.hq[m])


def _cap_for(pc: _Pieces, target: float, lo: float, hi: float, t0: float, t1: float) -> float:
    """The cap u = c^2 in [lo, hi] with T(u) = target, T decreasing, T(lo) = t0 >= target > T(hi) = t1.

    T(u) is smooth between the caps where a piece's structure changes (u + h = f at one of its ends:
    u = f_p - h_p or f_q - h_q). A k-ary search over those breakpoints (T at 16 of them at once)
    finds the one piece that brackets the target; on it T is a sum of terms 2 D / (sqrt(a u + b) +
    sqrt(c u + d)). Where no piece crosses and every capped piece is flat (T = A + S / sqrt(u), e.g.
    a profile's knots without a limit) u = (S / (target - A))^2 in closed form; otherwise a safeguarded
    Newton iteration on that piece (the analytic derivative, a bisection step whenever Newton would leave
    the bracket), to a few ulp of the target."""
    # pieces that the cap reaches at some u in (lo, hi]; the others keep their time
    reach = np.maximum(pc.fp - pc.hp, pc.fq - pc.hq) > lo
    own = 2.0 * (pc.q - pc.p) / (np.sqrt(pc.fp) + np.sqrt(pc.fq))  # each piece's time at its own speed
    fixed = float(np.sum(own[~reach]))
    pc, own = _subset(pc, reach), own[reach]
    bp = np.concatenate([pc.fp - pc.hp, pc.fq - pc.hq])
    bp = np.unique(bp[(bp > lo) & (bp < hi)])
    grid = np.concatenate([[lo], bp, [hi]])
    i0, i1 = 0, grid.size - 1
    width = 16  # a few rounds of a few evaluations: the numpy calls' overhead and the work balance here
    while i1 - i0 > 1:  # T(grid[i0]) >= target > T(grid[i1])
        idx = np.unique(np.linspace(i0, i1, min(width, i1 - i0 + 1)).round().astype(np.int64))[1:-1]
        tv = fixed + np.sum(_times(grid[idx][:, None], pc)[0], axis=1)
        above = np.flatnonzero(tv >= target)
        j = int(above[-1]) if above.size else -1
        if j >= 0:
            i0, t0 = int(idx[j]), float(tv[j])
        if j + 1 < idx.size:
            i1, t1 = int(idx[j + 1]), float(tv[j + 1])
    ulo, uhi = float(grid[i0]), float(grid[i1])
    if t0 == target:
        return ulo
    # the structure on the piece, from its middle
    um = 0.5 * (ulo + uhi)
    gp, gq = um + pc.hp, um + pc.hq
    cross = np.isfinite(gp) & ((pc.fp - gp) * (pc.fq - gq) < 0)
    capped = (gp < pc.fp) & (gq < pc.fq)
    uncapped = ~cross & ~capped
    A = fixed + float(np.sum(own[uncapped]))
    if not cross.any() and np.all(pc.hp[capped] == 0) and np.all(pc.hq[capped] == 0):
        S = float(np.sum(pc.q[capped] - pc.p[capped]))
        if S > 0 and target > A:
            u = (S / (target - A)) ** 2
            if ulo <= u <= uhi:
                return u
    pa = _subset(pc, ~uncapped)
    u = ulo + (uhi - ulo) * (t0 - target) / (t0 - t1)  # a secant step to start
    for _ in range(100):
        tau, dtau = _times(np.asarray(u), pa, slope=True)
        r = A + float(np.sum(tau)) - target
        if r > 0:
            ulo = u
        else:
            uhi = u
        if abs(r) <= 4e-16 * target or uhi - ulo <= 4e-16 * uhi:
            break
        assert dtau is not None
        d = float(np.sum(dtau))
        step = u - r / d if d < 0 else 0.5 * (ulo + uhi)
        u = step if ulo < step < uhi else 0.5 * (ulo + uhi)
    return u


def capped_times(traj: Trajectory, starts: np.ndarray, ends: np.ndarray, caps: np.ndarray) -> np.ndarray:
    """Time (s) over each stretch [start_m, end_m] (m, within [0, L], shapes (M,), any order, may overlap)
    flown at min(``traj``, cap_m): the trajectory with its speed cut to cap_m on that stretch alone (no
    braking into it), for caps (m/s, inf for none) of shape B + (M,); returns B + (M,). In closed form on
    the trajectory's pieces inside each stretch."""
    a = np.asarray(starts, dtype=float).reshape(-1)
    b = np.asarray(ends, dtype=float).reshape(-1)
    c = np.asarray(caps, dtype=float)
    M = a.size
    # the cut points of each stretch: its ends and the knots strictly inside it, stretch by stretch
    i0 = np.searchsorted(traj.theta, a, side="right")
    i1 = np.maximum(np.searchsorted(traj.theta, b, side="left"), i0)
    n = i1 - i0
    m_of = np.repeat(np.arange(M), n)
    inner = traj.theta[np.repeat(i0, n) + (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n))]
    cut = np.concatenate([a, inner, b])
    who = np.concatenate([np.arange(M), m_of, np.arange(M)])
    end = np.concatenate([np.zeros(M), np.ones(m_of.size), np.full(M, 2.0)])
    order = np.lexsort((end, cut, who))  # by stretch, then position
    cut, who = cut[order], who[order]
    p, q, owner = cut[:-1], cut[1:], who[:-1]
    keep = (who[1:] == who[:-1]) & (q > p)
    p, q, owner = p[keep], q[keep], owner[keep]
    live_start = traj.theta[traj._live]
    k = traj._live[np.clip(np.searchsorted(live_start, 0.5 * (p + q), side="right") - 1, 0, traj._live.size - 1)]
    pc = _Pieces(p, q, traj._v2_in(k, p), traj._v2_in(k, q), np.zeros(p.size), np.zeros(p.size))
    tau = _times(c[..., owner] ** 2, pc)[0]
    out = np.zeros(c.shape[:-1] + (M,))
    first = np.searchsorted(owner, np.arange(M), side="left")
    some = np.bincount(owner, minlength=M) > 0
    if some.any():
        out[..., some] = np.add.reduceat(tau, first[some], axis=-1)
    return out


def capped_cycle_time(traj: Trajectory, free: Sequence[tuple[float, float]], cap: np.ndarray | float,
                      a_max: float | None) -> np.ndarray:
    """T(c): the cycle time (s) of ``cap_speed(traj, free, c, a_max)`` for each cap c (m/s, any shape),
    in closed form on the pieces of ``traj`` without building the knots; the shape of ``cap``."""
    c = np.asarray(cap, dtype=float)
    if traj.law != "v2":
        flat = [_jerk(traj).capped(free, float(x)).cycle_time for x in c.reshape(-1)]
        return np.asarray(flat, dtype=float).reshape(c.shape)
    starts, ends = _stretch_arrays(free)
    if not starts.size:
        return np.full(c.shape, traj.cycle_time)
    pc = _pieces(traj, starts, ends, a_max)
    u = (c * c).reshape(-1, 1)
    return np.sum(_times(u, pc)[0], axis=1).reshape(c.shape)


def _pad(traj: Trajectory, target: float, free: Sequence[tuple[float, float]], v_min: float,
         a_max: float | None) -> tuple[float, _Pieces]:
    """The cap u = c^2 with T = ``target`` (> T now) and the pieces it applies to."""
    T = traj.cycle_time
    starts, ends = _stretch_arrays(free)
    lo, hi = v_min * v_min, float(np.max(traj.v)) ** 2
    pc = _pieces(traj, starts, ends, a_max) if starts.size else None
    slowest = float(np.sum(_times(np.asarray(lo), pc)[0])) if pc is not None else T
    if slowest < target * (1 - 1e-12):
        raise ValueError(f"cannot pad the cycle of {T:.9g} s to {target:.9g} s: the stretches outside every "
                         "region at v_min do not hold the extra time")
    assert pc is not None
    return (lo if slowest <= target or hi <= lo else _cap_for(pc, target, lo, hi, slowest, T)), pc


def pad_cap(traj: Trajectory, target: float, free: Sequence[tuple[float, float]], v_min: float,
            a_max: float | None) -> float:
    """The speed cap c (m/s, in [v_min, max v]) on the stretches ``free`` with T(c) = ``target`` s
    (:func:`capped_cycle_time`), solved as :func:`slow_to` does; ``target`` above the cycle time.

    Raises
    ------
    ValueError
        When the free stretches at v_min cannot absorb the extra time.
    """
    if target <= traj.cycle_time:
        raise ValueError(f"the target {target:.9g} s is not above the cycle time {traj.cycle_time:.9g} s")
    if traj.law != "v2":
        return float(_jerk(traj).slow_cap(target, free, v_min))
    return float(np.sqrt(_pad(traj, target, free, v_min, a_max)[0]))


def slow_to(traj: Trajectory, target: float, free: Sequence[tuple[float, float]], v_min: float,
            a_max: float | None, rate: float | None = None) -> Trajectory:
    """``traj`` slowed to the cycle time ``target`` (s) by a speed cap c on the stretches ``free``
    (:func:`cap_speed`): the c in [v_min, max v] that solves T(c) = target, found on the piece of T that
    brackets it (closed form where T = A + S / c there, else a safeguarded Newton iteration on that
    smooth piece: see ``_cap_for``), so T equals the target to a few ulp; with ``rate``, T rate is
    whole to the tolerance of :func:`sensorsched.ceil_samples` (checked), else T is within 1e-12
    (relative) of the target. No stretch is crossed faster than before.

    Raises
    ------
    ValueError
        When the free stretches at v_min cannot absorb the extra time.
    """
    if traj.law != "v2":  # an S-curve: the cap found by a root search on the same limiter
        return _jerk(traj).slowed_to(target, free, v_min, rate)  # type: ignore[no-any-return]
    T = traj.cycle_time
    if target <= T:
        return traj
    u, pc = _pad(traj, target, free, v_min, a_max)
    out = _capped(traj, pc, u)
    got = out.cycle_time
    done = is_whole(got, rate) if rate is not None else abs(got - target) <= 1e-12 * target
    if not done:  # (T(c) = target to a few ulp: never seen; the check keeps the contract)
        raise ValueError(f"cannot pad the cycle of {T:.9g} s to {target:.9g} s: the cap found gives {got:.12g} s")
    return out
