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
than planned.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from .profile import VelocityProfile, ceil_samples, is_whole

__all__ = ["Motion", "Trajectory", "limit", "cap_speed", "free_stretches", "pad_trajectory", "slow_to",
           "KNOT_TOL"]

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

    def within(self, v_min: float, v_max: float, a_max: float | None, *, rtol: float = 1e-9) -> str | None:
        """Why the knots break the limits (speed outside [v_min, v_max], acceleration above ``a_max``, a
        speed jump under an acceleration limit), or None when they keep them (to ``rtol`` relative)."""
        if np.any(self.v < v_min * (1 - rtol)) or np.any(self.v > v_max * (1 + rtol)):
            k = int(np.argmax((self.v < v_min * (1 - rtol)) | (self.v > v_max * (1 + rtol))))
            return f"knot {k} has speed {self.v[k]!r} m/s outside [{v_min}, {v_max}]"
        if a_max is not None:
            j = self.jumps(rtol)
            if j.size:
                return f"knots {j[0]} and {j[0] + 1} jump from {self.v[j[0]]!r} to {self.v[j[0] + 1]!r} m/s"
            acc = np.abs(self.accelerations())
            if acc.size and acc.max() > a_max * (1 + rtol):
                k = int(np.argmax(acc))
                return f"knots {k} and {k + 1} need {acc[k]:.9g} m/s^2, above a_max = {a_max} m/s^2"
        return None


def limit(profile: VelocityProfile, a_max: float) -> Trajectory:
    """The fastest trajectory that never exceeds ``profile``'s speed and accelerates or brakes at most
    ``a_max`` m/s^2 around the closed loop.

    With c_j the planned speed of segment j and dist the distance along the loop (either way), the
    speed is v(theta) = min_j sqrt(c_j^2 + 2 a_max dist(theta, segment j)): the largest speed from which
    the vehicle can brake into (or accelerate out of) every slower segment in time. At the segment
    boundaries v^2 is the minimum over all segments (all pairs at once: J^2 numbers); inside segment j
    it is min(c_j^2, v^2(start) + 2 a s, v^2(end) + 2 a (D - s)), a cap and two ramps, so each segment
    gives at most four knots. The result never falls below the slowest planned speed.

    Parameters
    ----------
    profile : VelocityProfile
        The plan: J inverse speeds (s/m).
    a_max : float
        Largest change of speed per second along the path (m/s^2), > 0.
    """
    if not (np.isfinite(a_max) and a_max > 0):
        raise ValueError(f"a_max must be a positive finite acceleration in m/s^2, got {a_max}")
    c2 = (1.0 / profile.alpha) ** 2  # planned speed squared per segment
    J, seg, L = profile.segments, profile.segment_length, profile.length
    k = np.arange(J)
    # segments between boundary k and segment j, the shorter way round: 0 when the boundary touches j
    fwd = np.mod(k[:, None] - k[None, :] - 1, J)  # boundary k after segment j's end
    bwd = np.mod(k[None, :] - k[:, None], J)  # boundary k before segment j's start
    gap = np.minimum(fwd, bwd) * seg
    b2 = np.min(c2[None, :] + 2.0 * a_max * gap, axis=1)  # v^2 at boundary k (theta = k seg)
    start, end = b2, np.roll(b2, -1)  # v^2 at each segment's start and end
    th_list, v2_list = [], []
    for j in range(J):
        a0 = j * seg
        cap, s2, e2 = c2[j], start[j], end[j]
        # ramps: s2 + 2 a x (from the start), e2 + 2 a (seg - x) (towards the end); they meet at x_m
        x_m = 0.5 * (seg + (e2 - s2) / (2.0 * a_max))
        peak = s2 + 2.0 * a_max * x_m
        th_list.append(a0)
        v2_list.append(s2)
        tol = KNOT_TOL * seg
        if peak > cap:  # the cap is reached: ramp up to it, hold, ramp down
            x1 = (cap - s2) / (2.0 * a_max)
            x2 = seg - (cap - e2) / (2.0 * a_max)
            if x1 > tol:
                th_list.append(a0 + x1)
                v2_list.append(cap)
            if x2 < seg - tol and x2 > x1 + tol:
                th_list.append(a0 + x2)
                v2_list.append(cap)
        elif tol < x_m < seg - tol:  # the ramps meet below the cap
            th_list.append(a0 + x_m)
            v2_list.append(peak)
    th_list.append(L)
    v2_list.append(start[0])
    theta = np.array(th_list)
    v = np.sqrt(np.array(v2_list))
    keep = np.concatenate([[True], np.diff(theta) > KNOT_TOL * seg])  # drop knots a rounding apart
    keep[-1] = True
    return Trajectory(theta[keep], v[keep], L)


def cap_speed(traj: Trajectory, free: Sequence[tuple[float, float]], cap: float, a_max: float | None) -> Trajectory:
    """``traj`` no faster than ``cap`` m/s on the stretches ``free`` ([start, end) pairs in [0, L], sorted,
    disjoint), braking into and accelerating out of them at ``a_max`` (speed jumps without a limit).

    v'^2 = min(v^2, g) with g = cap^2 + 2 a_max dist(theta, free) (g = cap^2 on ``free`` and no limit
    elsewhere when ``a_max`` is None). Both are piecewise linear in theta, so the result is again a
    trajectory, exact: every knot interval of ``traj`` is cut where g bends, and where the two cross.
    """
    L = traj.length
    free = [(float(a), float(b)) for a, b in free if b > a]
    if not free:
        return traj
    starts = np.array([a for a, _ in free])
    ends = np.array([b for _, b in free])
    # where g bends: the stretch ends and, with a limit, the midpoints of the gaps between stretches
    bends = [*starts, *ends]
    if a_max is not None:
        nxt = np.roll(starts, -1) + np.where(np.arange(starts.size) == starts.size - 1, L, 0.0)
        mids = np.mod(0.5 * (ends + nxt), L)
        bends += list(mids)
    bends_arr = np.unique(np.clip(np.array(bends), 0.0, L))

    def dist(x: np.ndarray) -> np.ndarray:
        """Distance along the loop (either way) from x to the nearest free stretch, m."""
        inside = np.zeros(x.shape, dtype=bool)
        for a, b in free:
            inside |= (x >= a) & (x <= b)
        d_fwd = np.min(np.mod(starts[None, :] - x[:, None], L), axis=1)  # ahead to a stretch's start
        d_bwd = np.min(np.mod(x[:, None] - ends[None, :], L), axis=1)  # back to a stretch's end
        return np.where(inside, 0.0, np.minimum(d_fwd, d_bwd))

    def in_free(x: float) -> bool:
        return any(a <= x < b for a, b in free)

    c2 = cap * cap
    out_t: list[float] = []
    out_v2: list[float] = []
    for k in traj._live:
        p0, p1 = float(traj.theta[k]), float(traj.theta[k + 1])
        va2, vb2 = float(traj.v[k]) ** 2, float(traj.v[k + 1]) ** 2
        cuts = np.concatenate([[p0], bends_arr[(bends_arr > p0) & (bends_arr < p1)], [p1]])
        for p, q in zip(cuts[:-1], cuts[1:], strict=True):
            f = [va2 + (vb2 - va2) * (x - p0) / (p1 - p0) for x in (p, q)]
            if a_max is None:
                g = [c2, c2] if in_free(0.5 * (p + q)) else [np.inf, np.inf]
            else:
                dd = dist(np.array([p, q]))
                g = [c2 + 2.0 * a_max * dd[0], c2 + 2.0 * a_max * dd[1]]
            out_t.append(p)
            out_v2.append(min(f[0], g[0]))
            df, dg = f[1] - f[0], g[1] - g[0]
            if np.isfinite(g[0]) and (f[0] - g[0]) * (f[1] - g[1]) < 0:  # they cross inside
                x = (g[0] - f[0]) / (df - dg)
                out_t.append(p + x * (q - p))
                out_v2.append(f[0] + x * df)
            out_t.append(q)
            out_v2.append(min(f[1], g[1]))
    th = np.array(out_t)
    v = np.sqrt(np.array(out_v2))
    keep = np.ones(th.size, dtype=bool)
    keep[1:] = (th[1:] != th[:-1]) | (v[1:] != v[:-1])  # drop repeats of the same knot
    return Trajectory(th[keep], v[keep], L)


def free_stretches(intervals: Sequence[Sequence[tuple[float, float]]], L: float) -> list[tuple[float, float]]:
    """The stretches of [0, L] outside every sensing region, sorted: the complement of the union of the
    pieces ``intervals`` (per point, [start, end) pairs already split at L)."""
    ps = sorted((a, b) for ivs in intervals for a, b in ivs if b > a)
    out, at = [], 0.0
    for a, b in ps:
        if a > at:
            out.append((at, a))
        at = max(at, b)
    if at < L:
        out.append((at, L))
    return out


def pad_trajectory(traj: Trajectory, rate: float, free: Sequence[tuple[float, float]], v_min: float,
                   a_max: float | None) -> tuple[Trajectory, bool]:
    """Slow ``traj`` to the next whole number of sampling periods per cycle on the stretches ``free``
    (outside every sensing region), within its limits: a speed cap c on those stretches
    (:func:`cap_speed`), found by bisection between v_min and the fastest speed so that T rate is whole to
    the tolerance of :func:`sensorsched.ceil_samples`. The cycle time falls continuously as c rises, and
    no stretch is crossed faster than before. Returns the trajectory and whether it was padded.

    Raises
    ------
    ValueError
        When the free stretches at v_min cannot absorb the extra time.
    """
    T = traj.cycle_time
    if is_whole(T, rate):
        return traj, False
    return slow_to(traj, float(ceil_samples(T, rate)) / rate, free, v_min, a_max, rate), True


def slow_to(traj: Trajectory, target: float, free: Sequence[tuple[float, float]], v_min: float,
            a_max: float | None, rate: float | None = None) -> Trajectory:
    """``traj`` slowed to the cycle time ``target`` (s) by a speed cap on the stretches ``free``
    (:func:`cap_speed`, the cap found by bisection): to 1e-12 relative, or with ``rate`` until T rate is
    whole to the tolerance of :func:`sensorsched.ceil_samples`.

    Raises
    ------
    ValueError
        When the free stretches at v_min cannot absorb the extra time.
    """
    T = traj.cycle_time
    if target <= T:
        return traj
    slowest = cap_speed(traj, free, v_min, a_max)
    if slowest.cycle_time < target * (1 - 1e-12):
        raise ValueError(f"cannot pad the cycle of {T:.9g} s to {target:.9g} s: the stretches outside every "
                         "region at v_min do not hold the extra time")
    lo, hi = v_min, float(np.max(traj.v))
    for _ in range(200):
        c = 0.5 * (lo + hi)
        cand = cap_speed(traj, free, c, a_max)
        done = (is_whole(cand.cycle_time, rate) if rate is not None
                else abs(cand.cycle_time - target) <= 1e-12 * target)
        if done and cand.cycle_time > T:
            return cand
        if cand.cycle_time > target:
            lo = c
        else:
            hi = c
    raise ValueError(f"cannot pad the cycle of {T:.9g} s to {target:.9g} s by bisection")
