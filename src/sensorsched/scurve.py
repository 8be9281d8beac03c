"""S-curves: flown trajectories within a jerk limit, as knots with constant jerk between them.

Law. An :class:`SCurve` over one cycle is a list of knots (t_k, theta_k, v_k, a_k, j_k): time (s), arc
length (m), speed (m/s), acceleration along the path (m/s^2) and the jerk (m/s^3) held until the next
knot. On [t_k, t_{k+1}), with tau = t - t_k,

    theta(t) = theta_k + v_k tau + a_k tau^2 / 2 + j_k tau^3 / 6,
    v(t) = v_k + a_k tau + j_k tau^2 / 2,        a(t) = a_k + j_k tau,

and the next knot continues the same motion (theta, v and a continuous; a realised run under speed
faults may jump in v and a, as two knots at one instant). The knots run from (0, 0, v_0, a_0) to
(T, L, v_0, a_0). This is the form trials.jsonl keeps (``scurve.knots``); any implementation re-flies it
exactly from these numbers.

The limiter (:func:`jerk_limit`). Below a piecewise-constant speed cap (a plan, v_max, the turn caps)
and within ``a_max``, the fastest motion is the envelope of :func:`~sensorsched.trajectory.limit_caps`:
plateaus where a cap binds (a valley at a corner is a plateau of length 0) joined by ramps at +-a_max.
A jerk limit j_max keeps every plateau speed and replaces every transfer between consecutive plateaus by
its S-curve: up from the slower plateau's speed to a peak w, a cruise at w, down to the next plateau's
speed, each speed change with the acceleration trapezoidal (jerk +-j_max, then a_max, then -+j_max) or
triangular when the change dv is below a_max^2 / j_max. A change from v_1 to v_2 takes

    D(v_1, v_2) = (v_1 + v_2) / 2 (dv / a_max + a_max / j_max)   or   (v_1 + v_2) sqrt(dv / j_max)

metres, more than the a_max ramp's (v_2^2 - v_1^2) / (2 a_max). A transfer that does not fit between its
plateaus shortens the faster one; a plateau that is used up is removed when both its neighbours are
slower (their transfer merges into one whose peak stays below the removed plateau's speed), and is
lowered to the speed that just fits, kept as a point at its far end, when one neighbour is faster (a
step of a staircase); the pass repeats until every transfer fits. The slowest plateau never changes.

Why it is feasible. Every S-curve piece keeps |a| <= a_max and |jerk| <= j_max. A transfer that leaves
the point (e, u) with a = 0 stays below sqrt(u^2 + 2 a_max (theta - e)), one that arrives at (s, u')
below sqrt(u'^2 + 2 a_max (s - theta)), and its peak is capped by the speed of every original plateau it
passes over; between consecutive original plateaus the envelope is the smaller of their two ramps, so
the S-curve stays at or below the a_max envelope everywhere: it never exceeds a cap, and no stretch (no
sensing region) is crossed faster than by the a_max trajectory, whose own crossing is never faster than
the plan. The tests check all of this on random caps.

How near time-optimal. Not exactly: every transfer starts and ends at zero acceleration on its plateaus
(bang-bang jerk in between), where the time-optimal motion leaves a slower cap already accelerating (it
dips just below the cap before the cap ends, to have its acceleration built up there) and passes a
used-up staircase step without levelling off. ``benchmarks/scurve_optimum.py`` measures the gap against a
fine numerical optimum of the discretised problem (sequential LP on a 0.5 m grid) and the a_max lap (a
lower bound): 1.25 % on one speed change, 0.76 % between two corners, 1.6 % to 4.8 % on random plans of 40
segments (measured when it was added; the benchmark's docstring has the table).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .trajectory import KNOT_TOL, Trajectory, caps_arrays, limit_caps, min_caps

__all__ = ["SCurve", "jerk_limit", "transfer_distance", "warp_scurve", "as_scurve", "SCURVE_TOL"]

#: Relative tolerance within which consecutive knots must continue one another's motion (theta, v, a).
SCURVE_TOL = 1e-9


def transfer_distance(v1: np.ndarray | float, v2: np.ndarray | float, a_max: float, j_max: float) -> np.ndarray:
    """Metres an S-curve needs to change speed from ``v1`` to ``v2`` (m/s, broadcast), starting and ending
    at zero acceleration (module docstring); 0 when they are equal."""
    p, q = np.asarray(v1, dtype=float), np.asarray(v2, dtype=float)
    dv = np.abs(q - p)
    trap = dv >= a_max * a_max / j_max
    with np.errstate(invalid="ignore"):
        return np.where(trap, 0.5 * (p + q) * (dv / a_max + a_max / j_max), (p + q) * np.sqrt(dv / j_max))


def _change(dv: float, a_max: float, j_max: float) -> list[tuple[float, float]]:
    """(duration s, jerk sign) of the phases of a speed change of ``dv`` > 0 (an increase)."""
    if dv <= 0:
        return []
    if dv >= a_max * a_max / j_max:
        ramp = a_max / j_max
        hold = dv / a_max - ramp
        return [(ramp, 1.0), (hold, 0.0), (ramp, -1.0)] if hold > 0 else [(ramp, 1.0), (ramp, -1.0)]
    ramp = float(np.sqrt(dv / j_max))
    return [(ramp, 1.0), (ramp, -1.0)]


def _bisect(f: Any, lo: np.ndarray, hi: np.ndarray, target: np.ndarray) -> np.ndarray:
    """x in [lo, hi] with f(x) = target for f increasing (vectorised bisection to the last bit); lo where
    f(lo) >= target, hi where f(hi) <= target."""
    lo, hi = np.array(lo, dtype=float), np.array(hi, dtype=float)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        done = (mid == lo) | (mid == hi)
        if np.all(done):
            break
        below = f(mid) <= target
        lo = np.where(below & ~done, mid, lo)
        hi = np.where(~below & ~done, mid, hi)
    return np.where(f(hi) <= target, hi, lo)


# --- the motion -----------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SCurve(Trajectory):
    """Knots (t, theta, v, a, jerk) over one cycle of a closed path of ``length`` m (module docstring).

    A :class:`~sensorsched.trajectory.Trajectory` whose knots (``theta``, ``v``, ``knot_times``) follow the
    S-curve law instead of v^2 linear in theta: every kinematic method is its own. ``acc`` (K,) m/s^2 and
    ``jerk`` (K,) m/s^3 (the jerk after each knot; the last 0) complete the knots. ``source`` keeps the
    limiter's inputs (breaks, caps, a_max, j_max) of an S-curve made by :func:`jerk_limit`, so that it can
    be slowed by a further cap (padding) through the same limiter; None for a realised run.
    """

    times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    acc: np.ndarray = field(default_factory=lambda: np.zeros(0))
    jerk: np.ndarray = field(default_factory=lambda: np.zeros(0))
    source: tuple[np.ndarray, np.ndarray, float, float] | None = None

    law = "jerk"

    def __post_init__(self) -> None:
        arrays = [np.ascontiguousarray(x, dtype=float) for x in (self.times, self.theta, self.v, self.acc, self.jerk)]
        t, th, v, a, j = arrays
        L = float(self.length)
        if t.ndim != 1 or t.size < 2 or any(x.shape != t.shape for x in arrays):
            raise ValueError("an S-curve needs at least two knots of (t, theta, v, a, jerk)")
        if not all(np.all(np.isfinite(x)) for x in arrays) or np.any(v <= 0):
            raise ValueError("S-curve knots must be finite with positive speeds")
        if t[0] != 0 or np.any(np.diff(t) < 0):
            raise ValueError("S-curve knot times must rise from 0")
        if abs(th[0]) > KNOT_TOL * L or abs(th[-1] - L) > KNOT_TOL * L or np.any(np.diff(th) < 0):
            raise ValueError(f"S-curve knot positions must rise from 0 to the path length {L} m")
        dur = np.diff(t)
        live = np.flatnonzero(dur > 0)
        if not live.size:
            raise ValueError("an S-curve must take some time")
        # each knot continues the motion of the one before (a jump of v and a only at one instant)
        tau = dur[live]
        k = live
        th1 = th[k] + tau * (v[k] + tau * (0.5 * a[k] + tau * j[k] / 6.0))
        v1 = v[k] + tau * (a[k] + 0.5 * tau * j[k])
        a1 = a[k] + tau * j[k]
        scale_v = max(float(np.max(v)), 1e-300)
        scale_a = max(float(np.max(np.abs(a))), float(np.max(np.abs(j))) * float(np.max(tau)), 1e-300)
        bad = ((np.abs(th1 - th[k + 1]) > SCURVE_TOL * L) | (np.abs(v1 - v[k + 1]) > SCURVE_TOL * scale_v)
               | (np.abs(a1 - a[k + 1]) > SCURVE_TOL * scale_a))
        if bad.any():
            i = int(k[np.argmax(bad)])
            b = int(np.argmax(bad))
            raise ValueError(f"S-curve knot {i + 1} does not continue the motion of knot {i} (by the law: theta "
                             f"{float(th1[b])!r} m, v {float(v1[b])!r} m/s, a {float(a1[b])!r} m/s^2)")
        th = th.copy()
        th[0], th[-1] = 0.0, L
        for x in (t, th, v, a, j):
            x.setflags(write=False)
        for name, x in (("times", t), ("theta", th), ("v", v), ("acc", a), ("jerk", j), ("_t", t), ("_live", live)):
            object.__setattr__(self, name, x)
        object.__setattr__(self, "length", L)

    # --- construction -------------------------------------------------------------------------------
    @classmethod
    def from_knots(cls, knots: Sequence[Sequence[float]], length: float,  # type: ignore[override]
                   source: tuple[np.ndarray, np.ndarray, float, float] | None = None) -> SCurve:
        """From ``[[t, theta, v, a, jerk], ...]`` (the record's form)."""
        k = np.asarray(knots, dtype=float).reshape(-1, 5)
        return cls(k[:, 1], k[:, 2], length, times=k[:, 0], acc=k[:, 3], jerk=k[:, 4], source=source)

    def knots(self) -> list[list[float]]:
        """``[[t, theta, v, a, jerk], ...]``, the record's form."""
        return np.column_stack([self.times, self.theta, self.v, self.acc, self.jerk]).tolist()

    def describe(self) -> dict[str, Any]:
        """The record's ``scurve``: ``knots`` and, for the limiter's own output, the ``caps`` it was made below
        ([[start, end, cap], ...], the finite ones) with its ``a_max`` and ``j_max``."""
        out: dict[str, Any] = {"knots": self.knots()}
        if self.source is not None:
            b, c, a_max, j_max = self.source
            fin = np.isfinite(c)
            out["caps"] = np.column_stack([b[:-1][fin], b[1:][fin], c[fin]]).tolist()
            out["a_max"], out["j_max"] = a_max, j_max
        return out

    @classmethod
    def from_record(cls, data: Any, length: float) -> SCurve:
        """From the record's ``scurve`` (:meth:`describe`'s form; a plain list of knots too)."""
        if isinstance(data, dict):
            source = None
            if data.get("caps") is not None and data.get("a_max") is not None and data.get("j_max") is not None:
                b, c = caps_arrays(data["caps"], length)
                source = (np.array(b), np.array(c), float(data["a_max"]), float(data["j_max"]))
            return cls.from_knots(data["knots"], length, source=source)
        return cls.from_knots(data, length)

    # --- kinematics -----------------------------------------------------------------------------------
    def _piece_of_time(self, t: np.ndarray) -> np.ndarray:
        starts = self._t[self._live]
        return self._live[np.clip(np.searchsorted(starts, t, side="right") - 1, 0, self._live.size - 1)]

    def _piece_of_theta(self, theta: np.ndarray) -> np.ndarray:
        starts = self.theta[self._live]
        return self._live[np.clip(np.searchsorted(starts, theta, side="right") - 1, 0, self._live.size - 1)]

    def _tau_of(self, k: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """The time into piece ``k`` at which it reaches ``theta``: the root of the cubic in [0, duration]
        (increasing, since v > 0), by Newton's method safeguarded by bisection."""
        th0, v0, a0, j0 = self.theta[k], self.v[k], self.acc[k], self.jerk[k]
        dur = self._t[k + 1] - self._t[k]
        s = theta - th0
        lo, hi = np.zeros(s.shape), dur.copy()
        tau = np.clip(s / v0, 0.0, dur)
        for _ in range(100):
            f = tau * (v0 + tau * (0.5 * a0 + tau * j0 / 6.0)) - s
            lo = np.where(f <= 0, tau, lo)
            hi = np.where(f > 0, tau, hi)
            d = v0 + tau * (a0 + 0.5 * tau * j0)
            step = tau - f / np.where(d > 0, d, 1.0)
            bad = ~((step >= lo) & (step <= hi)) | (d <= 0)
            new = np.where(f == 0, tau, np.where(bad, 0.5 * (lo + hi), step))
            if np.all(np.abs(new - tau) <= 4e-16 * np.maximum(dur, 1e-300)):
                tau = new
                break
            tau = new
        return np.clip(tau, 0.0, dur)

    def speed_at(self, theta: np.ndarray | float) -> np.ndarray:
        th = np.mod(np.asarray(theta, dtype=float), self.length)
        k = self._piece_of_theta(th)
        tau = self._tau_of(k, th)
        return self.v[k] + tau * (self.acc[k] + 0.5 * tau * self.jerk[k])

    def acceleration_at(self, theta: np.ndarray | float) -> np.ndarray:
        """Acceleration along the path (m/s^2) at arc positions ``theta`` (taken modulo L)."""
        th = np.mod(np.asarray(theta, dtype=float), self.length)
        k = self._piece_of_theta(th)
        return self.acc[k] + self.jerk[k] * self._tau_of(k, th)

    def time_at(self, theta: np.ndarray | float) -> np.ndarray:
        th = np.mod(np.asarray(theta, dtype=float), self.length)
        k = self._piece_of_theta(th)
        return self._t[k] + self._tau_of(k, th)

    def theta_at(self, time: np.ndarray | float) -> np.ndarray:
        shape = np.shape(time)
        t = np.mod(np.atleast_1d(np.asarray(time, dtype=float)), self.cycle_time)
        k = self._piece_of_time(t)
        tau = np.minimum(t - self._t[k], self._t[k + 1] - self._t[k])
        th = self.theta[k] + tau * (self.v[k] + tau * (0.5 * self.acc[k] + tau * self.jerk[k] / 6.0))
        th = np.clip(th, self.theta[k], self.theta[k + 1])
        th[th >= self.length] -= self.length
        return th.reshape(shape)

    def accelerations(self) -> np.ndarray:
        """The mean acceleration (m/s^2) over each knot interval, (K - 1,): the change of speed over its
        duration (0 where it takes no time). The acceleration itself is ``acc`` at the knots, linear in
        time between them."""
        dur = np.diff(self._t)
        out = np.zeros(dur.size)
        k = self._live
        out[k] = (self.v[k + 1] - self.v[k]) / dur[k]
        return out

    def speeds_between(self, k: np.ndarray, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
        """The largest speed of piece ``k`` over [t0, t1] (times into the piece): at the ends, or at the
        turning point tau = -a / j where the acceleration passes zero inside."""
        v0, a0, j0 = self.v[k], self.acc[k], self.jerk[k]

        def at(tau: np.ndarray) -> np.ndarray:
            return v0 + tau * (a0 + 0.5 * tau * j0)

        top = np.maximum(at(t0), at(t1))
        with np.errstate(divide="ignore", invalid="ignore"):
            turn = np.where(j0 != 0, -a0 / j0, -1.0)
        inside = (turn > t0) & (turn < t1)
        return np.where(inside, np.maximum(top, at(np.where(inside, turn, 0.0))), top)

    def peak_speeds(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        a = np.asarray(starts, dtype=float).reshape(-1)
        b = np.asarray(ends, dtype=float).reshape(-1)
        # each stretch cut at the knots inside it; on each cut the largest speed of its piece
        cut_a = np.concatenate([a, self.theta[self._live]])
        cut_b = np.concatenate([b, self.theta[self._live + 1]])
        out = np.zeros(a.size)
        starts_live = self.theta[self._live]
        ka = np.clip(np.searchsorted(starts_live, a, side="right") - 1, 0, self._live.size - 1)
        kb = np.clip(np.searchsorted(starts_live, b, side="left") - 1, 0, self._live.size - 1)
        n = kb - ka + 1
        m_of = np.repeat(np.arange(a.size), n)
        j = np.repeat(ka, n) + (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n))
        k = self._live[j]
        lo = np.maximum(self.theta[k], a[m_of])
        hi = np.minimum(self.theta[k + 1], b[m_of])
        t0 = self._tau_of(k, lo)
        t1 = self._tau_of(k, np.maximum(hi, lo))
        v = self.speeds_between(k, t0, t1)
        np.maximum.at(out, m_of, v)
        del cut_a, cut_b
        return out

    def within(self, v_min: float, v_max: float, a_max: float | None, *, rtol: float = 1e-9,
               caps: tuple[np.ndarray, np.ndarray] | None = None, j_max: float | None = None) -> str | None:
        """Why the S-curve breaks the limits (speed outside [v_min, v_max] anywhere, |a| above ``a_max``, a
        jerk above ``j_max``, a jump of speed or acceleration, a speed above ``caps``), or None."""
        k = self._live
        dur = self._t[k + 1] - self._t[k]
        top = self.speeds_between(k, np.zeros(k.size), dur)
        v0, a0, j0 = self.v[k], self.acc[k], self.jerk[k]
        with np.errstate(divide="ignore", invalid="ignore"):
            turn = np.where(j0 != 0, -a0 / j0, -1.0)
        inside = (turn > 0) & (turn < dur)
        low = np.minimum(v0, v0 + dur * (a0 + 0.5 * dur * j0))
        low = np.where(inside, np.minimum(low, v0 + turn * (a0 + 0.5 * turn * j0)), low)
        if np.any(low < v_min * (1 - rtol)) or np.any(top > v_max * (1 + rtol)):
            i = int(np.argmax((low < v_min * (1 - rtol)) | (top > v_max * (1 + rtol))))
            return (f"the piece after knot {int(k[i])} flies between {low[i]!r} and {top[i]!r} m/s, outside "
                    f"[{v_min}, {v_max}]")
        dead = np.flatnonzero(np.diff(self._t) == 0)
        jump = dead[(self.v[dead + 1] != self.v[dead]) | (self.acc[dead + 1] != self.acc[dead])]
        if jump.size:
            return f"knots {int(jump[0])} and {int(jump[0]) + 1} jump in speed or acceleration at one instant"
        if a_max is not None and np.max(np.abs(self.acc)) > a_max * (1 + rtol):
            i = int(np.argmax(np.abs(self.acc)))
            return f"knot {i} has the acceleration {self.acc[i]:.9g} m/s^2, above a_max = {a_max} m/s^2"
        if j_max is not None and np.max(np.abs(self.jerk[k])) > j_max * (1 + rtol):
            i = int(k[np.argmax(np.abs(self.jerk[k]))])
            return f"the piece after knot {i} has the jerk {self.jerk[i]:.9g} m/s^3, above j_max = {j_max} m/s^3"
        if caps is not None:
            from .trajectory import caps_broken

            return caps_broken(self, caps[0], caps[1], rtol=rtol)
        return None

    # --- slowing by a further cap: the same limiter on the caps that made it and the new one ----------
    def capped(self, free: Sequence[tuple[float, float]], cap: float) -> SCurve:
        """The S-curve of :func:`jerk_limit` below its own caps and ``cap`` m/s on the stretches ``free``."""
        if self.source is None:
            raise ValueError("a realised S-curve run cannot be capped: it keeps no caps")
        breaks, caps, a_max, j_max = self.source
        f = np.asarray(free, dtype=float).reshape(-1, 2)
        f = f[f[:, 1] > f[:, 0]]
        if not f.size:
            return self
        f = f[np.argsort(f[:, 0])]
        b = np.unique(np.concatenate([[0.0, self.length], f.ravel()]))
        mid = 0.5 * (b[:-1] + b[1:])
        j = np.searchsorted(f[:, 0], mid, side="right") - 1
        on = (j >= 0) & (mid < f[np.maximum(j, 0), 1])
        extra = (b, np.where(on, float(cap), np.inf))
        nb, nc = min_caps((breaks, caps), extra)
        return jerk_limit(nb, nc, a_max, j_max, self.length)

    def scaled(self, k: float) -> SCurve:
        """The same path flown ``k`` >= 1 times slower: times times k, speeds / k, accelerations / k^2, jerks
        / k^3 (every limit kept; the source caps dropped: it is no longer the limiter's output)."""
        return SCurve(self.theta, self.v / k, self.length, times=self.times * k, acc=self.acc / (k * k),
                      jerk=self.jerk / (k * k * k))

    def slow_cap(self, target: float, free: Sequence[tuple[float, float]], v_min: float) -> float:
        """The cap c (m/s) on the stretches ``free`` with T(c) = ``target`` s for :meth:`capped` (the limiter
        re-run below its caps and c), by a bracketing root search on [v_min, max v]."""
        from scipy.optimize import brentq

        T = self.cycle_time
        slowest = self.capped(free, v_min).cycle_time
        if slowest < target * (1 - 1e-12):
            raise ValueError(f"cannot pad the cycle of {T:.9g} s to {target:.9g} s: the stretches outside every "
                             "region at v_min do not hold the extra time")
        hi = float(np.max(self.v))
        if slowest <= target or hi <= v_min:
            return v_min
        return float(brentq(lambda x: self.capped(free, x).cycle_time - target, v_min, hi, xtol=1e-15 * hi,
                            rtol=1e-15, maxiter=200))

    def _cruises(self, free: Sequence[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The stretches [p, q] (m) where the S-curve cruises (no acceleration, no jerk) inside a stretch of
        ``free``, with the piece k and the speed u of each: (p, q, k, u)."""
        f = np.asarray(free, dtype=float).reshape(-1, 2)
        f = f[f[:, 1] > f[:, 0]]
        k = self._live[(self.acc[self._live] == 0) & (self.jerk[self._live] == 0)]
        P, Q, K = [], [], []
        for a, b in f:
            lo, hi = np.maximum(self.theta[k], a), np.minimum(self.theta[k + 1], b)
            on = hi > lo
            P.append(lo[on])
            Q.append(hi[on])
            K.append(k[on])
        p, q, kk = (np.concatenate(z) if z else np.zeros(0) for z in (P, Q, K))
        kk = kk.astype(np.int64)
        order = np.argsort(p, kind="stable")
        return p[order], q[order], kk[order], self.v[kk[order]]

    def _dip_to(self, need: float, free: Sequence[tuple[float, float]], v_min: float) -> SCurve | None:
        """``need`` more seconds by dipping the cruises on ``free`` (see :meth:`slowed_to`); None when they
        cannot hold it."""
        a_s = float(np.max(np.abs(self.acc)))
        j_s = float(np.max(np.abs(self.jerk)))
        p, q, k, u = self._cruises(free)
        if a_s == 0 or j_s == 0 or not u.size:
            return None
        D = q - p

        def change_time(dv: np.ndarray) -> np.ndarray:
            return np.where(dv >= a_s * a_s / j_s, dv / a_s + a_s / j_s, 2.0 * np.sqrt(dv / j_s))

        def extra(w: np.ndarray) -> np.ndarray:  # extra time of each cruise dipping to w (<= u)
            cruise = D - 2.0 * transfer_distance(w, u, a_s, j_s)
            return 2.0 * change_time(u - w) + cruise / w - D / u

        floor = _bisect(lambda w: -2.0 * transfer_distance(w, u, a_s, j_s), np.full(u.shape, float(v_min)),
                        u.copy(), -D)  # the deepest dip each cruise holds (its length = the two transfers)
        floor = np.minimum(np.maximum(floor, v_min), u)

        def total(w: float) -> float:
            return float(np.sum(extra(np.minimum(np.maximum(w, floor), u))))

        if total(float(np.min(floor))) < need * (1 - 1e-12):
            return None
        lo, hi = float(np.min(floor)), float(np.max(u))
        for _ in range(200):  # total falls as w rises
            mid = 0.5 * (lo + hi)
            if mid in (lo, hi):
                break
            lo, hi = (mid, hi) if total(mid) >= need else (lo, mid)
        return self._dipped(p, q, k, u, np.minimum(np.maximum(lo, floor), u), a_s, j_s)

    def _capped_to(self, target: float, free: Sequence[tuple[float, float]], v_min: float,
                   hi: float) -> tuple[SCurve | None, SCurve | None]:
        """Bisection on a cap c in [v_min, hi] on ``free`` for T(c) = ``target``: (an S-curve within 1e-12 of
        the target or None, the fastest candidate found below the target or None)."""
        lo = v_min
        if self.capped(free, lo).cycle_time < target * (1 - 1e-12):
            return None, None
        below = None
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            if mid in (lo, hi) or hi - lo <= 1e-13 * hi:
                break
            cand = self.capped(free, mid)
            if abs(cand.cycle_time - target) <= 1e-12 * target:
                return cand, cand
            if cand.cycle_time > target:
                lo = mid
            else:
                hi, below = mid, cand
        return None, below

    def _relimited_to(self, target: float, free: Sequence[tuple[float, float]], v_min: float) -> SCurve | None:
        """The limiter re-run below the S-curve's caps and a cap c on ``free`` with T(c) = ``target``
        (:meth:`slowed_to`); where T(c) jumps over the target (the limiter's choices change at some c), the
        fastest S-curve below it is slowed further on one free stretch at a time by a cap of its own, and
        else its cruises dipped."""
        top = float(np.max(self.v))
        found, below = self._capped_to(target, free, v_min, top)
        if found is not None or below is None:
            return found
        stretches = sorted((tuple(f) for f in np.asarray(free, dtype=float).reshape(-1, 2) if f[1] > f[0]),
                           key=lambda f: f[0] - f[1])  # the longest first
        for f in stretches:
            found, _ = below._capped_to(target, [f], v_min, float(np.max(below.v)))
            if found is not None:
                return found
        return below._dip_to(target - below.cycle_time, free, v_min)

    def slowed_to(self, target: float, free: Sequence[tuple[float, float]], v_min: float,
                  rate: float | None = None) -> SCurve:
        """Slowed to the cycle time ``target`` (s) on the stretches ``free`` only (outside every region).

        First by dips: each cruise there (no acceleration, no jerk) dips to a speed w, an S-curve down, a
        cruise at w and an S-curve back up within the S-curve's own largest |a| and |jerk|; one w for all,
        each cruise's own floor kept (v_min, or the deepest dip its length holds), solved by bisection on the
        total extra time, which falls continuously as w rises. Nothing else changes, so no stretch is crossed
        faster than before, and it depends on the knots alone. When the cruises cannot hold the time (or there
        are none), the limiter is re-run below the S-curve's own caps and a cap c on ``free``
        (:meth:`capped`), c found by bisection (and where T(c) jumps over the target, the fastest S-curve
        below it capped on one free stretch at a time, then dipped: :meth:`_relimited_to`); a re-run is below
        the a_max trajectory of caps at or below the old ones, so it is never faster than the plan. With
        ``rate``, T rate is whole to :func:`sensorsched.ceil_samples`' tolerance (checked).

        Raises
        ------
        ValueError
            When the stretches outside every region cannot absorb the extra time.
        """
        from .profile import is_whole

        T = self.cycle_time
        if target <= T:
            return self
        out = self._dip_to(target - T, free, v_min)
        if out is None and self.source is not None:
            out = self._relimited_to(target, free, v_min)
        if out is None:
            raise ValueError(f"cannot pad the cycle of {T:.9g} s to {target:.9g} s: the stretches outside every "
                             "region do not hold the extra time within the S-curve's limits")
        got = out.cycle_time
        done = is_whole(got, rate) if rate is not None else abs(got - target) <= 1e-12 * target
        if not done:
            raise ValueError(f"cannot pad the cycle of {T:.9g} s to {target:.9g} s: the S-curve found takes "
                             f"{got:.12g} s")
        return out

    def _dipped(self, p: np.ndarray, q: np.ndarray, k: np.ndarray, u: np.ndarray, w: np.ndarray, a_s: float,
                j_s: float) -> SCurve:
        """The S-curve with the cruise of piece k_i over [p_i, q_i] (at u_i) dipped to w_i."""
        dips: dict[int, list[tuple[float, float, float, float]]] = {}
        for pi, qi, ki, ui, wi in zip(p.tolist(), q.tolist(), k.tolist(), u.tolist(), w.tolist(), strict=True):
            if wi < ui:
                dips.setdefault(ki, []).append((pi, qi, ui, wi))
        t, th, v, a, jk = [0.0], [0.0], [float(self.v[0])], [float(self.acc[0])], []

        def piece(dur: float, jerk: float) -> None:
            if dur <= 0:
                return
            x, vv, aa = th[-1], v[-1], a[-1]
            jk.append(jerk)
            t.append(t[-1] + dur)
            th.append(x + dur * (vv + dur * (0.5 * aa + dur * jerk / 6.0)))
            v.append(vv + dur * (aa + 0.5 * dur * jerk))
            a.append(aa + dur * jerk if jerk != 0 else aa)

        for m in range(self.theta.size - 1):
            dur = float(self._t[m + 1] - self._t[m])
            if dur == 0:  # a jump at one instant (a run's): keep it
                jk.append(float(self.jerk[m]))
                t.append(t[-1])
                th.append(th[-1])
                v.append(float(self.v[m + 1]))
                a.append(float(self.acc[m + 1]))
                continue
            if m not in dips:
                piece(dur, float(self.jerk[m]))
                th[-1], v[-1], a[-1] = float(self.theta[m + 1]), float(self.v[m + 1]), float(self.acc[m + 1])
                continue
            um = float(self.v[m])
            for pi, qi, ui, wi in dips[m]:
                piece((pi - th[-1]) / um, 0.0)
                for d, sg in _change(ui - wi, a_s, j_s):
                    piece(d, -sg * j_s)
                a[-1] = 0.0
                cruise = (qi - pi - 2.0 * float(transfer_distance(wi, ui, a_s, j_s))) / wi
                piece(cruise, 0.0)
                for d, sg in _change(ui - wi, a_s, j_s):
                    piece(d, sg * j_s)
                a[-1], v[-1] = 0.0, ui
            piece((float(self.theta[m + 1]) - th[-1]) / um, 0.0)
            th[-1], v[-1], a[-1] = float(self.theta[m + 1]), float(self.v[m + 1]), float(self.acc[m + 1])
        jk.append(0.0)
        arrays = _drop_instants(*(np.array(z, dtype=float) for z in (t, th, v, a, jk)))
        return SCurve(arrays[1], arrays[2], self.length, times=arrays[0], acc=arrays[3], jerk=arrays[4])


# --- the limiter -----------------------------------------------------------------------------------------
def _plateaus(env: Trajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plateaus of an a_max envelope (where it holds a cap: constant speed over positive length, or a
    valley of length 0), in order: starts, ends (m; a plateau over theta = 0 starts below 0) and speeds."""
    th, v = env.theta, env.v
    L = env.length
    flat = np.abs(np.diff(v)) <= 1e-12 * np.maximum(v[1:], v[:-1])
    sgn = np.where(flat, 0, np.sign(v[1:] - v[:-1]))
    s, e, u = [], [], []
    k, n = 0, flat.size
    while k < n:
        if flat[k]:
            m = k
            while m + 1 < n and flat[m + 1]:
                m += 1
            s.append(th[k])
            e.append(th[m + 1])
            u.append(v[k])
            k = m + 1
        else:
            k += 1
    # valleys of length 0: braking in, accelerating out (a corner); knot 0 is knot K-1
    before = np.concatenate([[sgn[-1]], sgn[:-1]])
    valley = np.flatnonzero((before < 0) & (sgn > 0))
    for i in valley:
        s.append(th[i])
        e.append(th[i])
        u.append(v[i])
    S, E, U = np.array(s, dtype=float), np.array(e, dtype=float), np.array(u, dtype=float)
    order = np.argsort(S, kind="stable")
    S, E, U = S[order], E[order], U[order]
    if S.size > 1 and S[0] == 0.0 and E[-1] == L and flat[0] and flat[-1] and abs(U[0] - U[-1]) <= 1e-12 * U[0]:
        S = np.concatenate([[S[-1] - L], S[1:-1]])  # one plateau over theta = 0
        E = np.concatenate([[E[0]], E[1:-1]])
        U = U[:-1]
    return S, E, U


@dataclass
class _Plan:
    """The plateaus as the fitting passes change them: the originals (S, E, U) in order from the slowest
    (positions from its start), which are kept (``kept``, indices in order), their speeds now (``u``) and,
    for a lowered one, the point it is kept at (``at``, NaN otherwise)."""

    S: np.ndarray
    E: np.ndarray
    U: np.ndarray
    L: float
    a: float
    j: float
    kept: list[int]
    u: np.ndarray
    at: np.ndarray
    pinned: set[int] = field(default_factory=set)  # steps a merged transfer overshot: lowered, never removed
    steps: set[int] = field(default_factory=set)  # plateaus removed: checked once the passes settle

    def ends(self, i: int) -> tuple[float, float]:
        return (self.at[i], self.at[i]) if np.isfinite(self.at[i]) else (self.S[i], self.E[i])

    def over(self, i: int, k: int, lo: float, hi: float) -> float:
        """The least original speed of the plateaus that the transfer from kept ``i`` to kept ``k`` passes
        over (strictly between its ends ``lo`` and ``hi``): the removed ones between and any part of the
        two beyond their ends now."""
        P = self.S.size
        cap = np.inf
        m = (i + 1) % P
        while m != k:
            if m not in self.steps:  # (every removed plateau is checked instead: _fit)
                cap = min(cap, self.U[m])
            m = (m + 1) % P
        shift = self.L if k <= i else 0.0
        if self.E[i] > lo + 1e-12 * self.L:
            cap = min(cap, self.U[i])
        if self.S[k] + shift < hi - 1e-12 * self.L:
            cap = min(cap, self.U[k])
        return cap


def _phases(u0: float, w: float, u1: float, span: float, a: float, j: float) -> list[tuple[float, float]]:
    """(duration s, jerk m/s^3) of a transfer over ``span`` m: up from ``u0`` to ``w``, cruise at ``w``, down
    to ``u1``."""
    up = [(d, sg * j) for d, sg in _change(w - u0, a, j)]
    down = [(d, -sg * j) for d, sg in _change(w - u1, a, j)]
    cruise = (span - float(transfer_distance(u0, w, a, j)) - float(transfer_distance(w, u1, a, j))) / w
    return up + ([(cruise, 0.0)] if cruise > 0 else []) + down


def _integrate(phases: list[tuple[float, float]], x0: float, v0: float) -> tuple[np.ndarray, ...]:
    """Knots (t, theta, v, a, jerk) of the phases from (0, x0, v0, a = 0)."""
    t, th, v, acc, jk = [0.0], [x0], [v0], [0.0], []
    for dur, jj in phases:
        if dur <= 0:
            continue
        x, vv, aa = th[-1], v[-1], acc[-1]
        jk.append(jj)
        t.append(t[-1] + dur)
        th.append(x + dur * (vv + dur * (0.5 * aa + dur * jj / 6.0)))
        v.append(vv + dur * (aa + 0.5 * dur * jj))
        acc.append(aa + dur * jj if jj != 0 else aa)
    jk.append(0.0)
    return tuple(np.array(z, dtype=float) for z in (t, th, v, acc, jk))


def _overshoots(plan: _Plan, left: int, right: int, f: int, e: float, s: float, u0: float, w: float,
                u1: float) -> bool:
    """Whether the transfer from kept ``left`` (end ``e``) to kept ``right`` (start ``s``) flies faster than
    the removed step ``f`` (its speed U over its original extent) somewhere over it."""
    span = s - e
    phases = _phases(u0, w, u1, span, plan.a, plan.j)
    if span <= 0 or not phases:
        return False
    t, th, v, acc, jk = _integrate(phases, 0.0, u0)
    one = SCurve(th, v, float(th[-1]), times=t, acc=acc, jerk=jk)
    lo, hi = plan.S[f], plan.E[f]
    shift = plan.L if lo < e - 1e-12 * plan.L else 0.0  # the step lies past theta = L of this lap
    lo, hi = lo + shift - e, hi + shift - e
    lo, hi = min(max(lo, 0.0), one.length), min(max(hi, 0.0), one.length)
    top = float(one.peak_speeds(np.array([lo]), np.array([hi]))[0]) if hi > lo else float(
        one.point_speeds(np.array([min(lo, one.length * (1 - 1e-15))]))[0])
    return top > plan.U[f] * (1 + 1e-12)


def _fit(plan: _Plan) -> tuple[list[int], np.ndarray, np.ndarray, np.ndarray]:
    """The passes of the module docstring: (kept plateaus, their starts, their ends, each transfer's peak).
    A used-up step of a staircase is first removed (the transfer over it merged); when the merged transfer
    then flies faster than the step over it, the step is restored, pinned, and lowered instead."""
    while True:
        kept, start, end, w = _passes(plan)
        n = len(kept)
        restore = []
        for t in range(n):
            left, right = kept[t], kept[(t + 1) % n]
            m = (left + 1) % plan.S.size
            s_right = start[(t + 1) % n] + (plan.L if t == n - 1 else 0.0)
            while m != right:
                if m in plan.steps and _overshoots(plan, left, right, m, end[t], s_right, plan.u[left], w[t],
                                                   plan.u[right]):
                    restore.append(m)
                m = (m + 1) % plan.S.size
        if not restore:
            return kept, start, end, w
        plan.pinned.update(restore)
        plan.steps.difference_update(restore)
        plan.kept = sorted(set(plan.kept) | set(restore))
        for m in restore:
            plan.u[m], plan.at[m] = plan.U[m], np.nan


def _place_peak(plan: _Plan, i: int, ul: float, ur: float, e_left: float,
                s_right: float) -> tuple[float, float] | None:
    """A pinned peak plateau ``i`` used up: (speed, point) of the fastest point p of its original extent
    that the transfers from its neighbours (ending at ``e_left``, starting at ``s_right``) both reach with
    zero acceleration, the point as early as possible; None when not even max(ul, ur) is reachable there."""
    a, j = plan.a, plan.j
    lo_p, hi_p = plan.S[i], plan.E[i]

    def fits(u: np.ndarray) -> np.ndarray:
        first = np.maximum(e_left + transfer_distance(ul, u, a, j), lo_p)
        last = np.minimum(s_right - transfer_distance(u, ur, a, j), hi_p)
        return first <= last

    base = max(ul, ur)
    if not bool(fits(np.array(base))):
        return None
    lo, hi = base, float(plan.U[i])
    if bool(fits(np.array(hi))):
        u = hi
    else:
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if mid in (lo, hi):
                break
            lo, hi = (mid, hi) if bool(fits(np.array(mid))) else (lo, mid)
        u = lo
    p = float(max(e_left + float(transfer_distance(ul, u, a, j)), lo_p))
    return u, p


def _passes(plan: _Plan) -> tuple[list[int], np.ndarray, np.ndarray, np.ndarray]:
    tol = 1e-12 * plan.L
    a, j = plan.a, plan.j
    for _ in range(8 * plan.S.size + 50):
        kept = plan.kept
        n = len(kept)
        lo = np.array([plan.ends(i)[0] for i in kept])
        hi = np.array([plan.ends(i)[1] for i in kept])
        u = plan.u[kept]
        nxt = np.roll(np.arange(n), -1)
        room = lo[nxt] + np.where(nxt == 0, plan.L, 0.0) - hi  # each transfer's gap now
        need = transfer_distance(u, u[nxt], a, j)
        deficit = np.maximum(need - room, 0.0)
        push_end = np.where(u > u[nxt], deficit, 0.0)
        push_start = np.roll(np.where(u[nxt] > u, deficit, 0.0), 1)
        start, end = lo + push_start, hi - push_end
        used = np.flatnonzero(start > end + tol)
        if not used.size:
            break
        remove = []
        for t in used.tolist():
            i = kept[t]
            left, right = kept[(t - 1) % n], kept[(t + 1) % n]
            ul, ur = plan.u[left], plan.u[right]
            e_left = plan.ends(left)[1] - (plan.L if t == 0 else 0.0)
            s_right = plan.ends(right)[0] + (plan.L if t == n - 1 else 0.0)
            if i not in plan.pinned:  # removed, and checked once the passes settle (_fit)
                remove.append(i)
                plan.steps.add(i)
            elif ul < plan.u[i] and ur < plan.u[i]:  # a peak: the fastest point of its extent both reach
                placed = _place_peak(plan, i, ul, ur, e_left, s_right)
                if placed is None:  # not even the faster neighbour's speed fits: the merged transfer stays below
                    remove.append(i)
                else:
                    plan.u[i], plan.at[i] = placed
            elif ul < plan.u[i]:  # a step up a staircase: lowered to what the transfer in reaches at its end
                p = plan.ends(i)[1]
                top = min(plan.u[i], plan.over(left, i, e_left, p))
                plan.u[i] = float(_bisect(lambda w, ul=ul: transfer_distance(ul, w, a, j), np.array(ul),
                                          np.array(top), np.array(p - e_left)))
                plan.at[i] = p
            else:  # a step down: lowered to what reaches the next plateau from its start
                p = plan.ends(i)[0]
                top = min(plan.u[i], plan.over(i, right, p, s_right))
                plan.u[i] = float(_bisect(lambda w, ur=ur: transfer_distance(w, ur, a, j), np.array(ur),
                                          np.array(top), np.array(s_right - p)))
                plan.at[i] = p
        plan.kept = [i for i in kept if i not in set(remove)]
    else:  # pragma: no cover - every pass removes or lowers a plateau
        raise RuntimeError("jerk_limit: the fitting passes did not settle")
    # the peaks: the fastest w with D(u, w) + D(w, u') within the gap, below what the transfer passes over
    n = len(plan.kept)
    gap = np.maximum(room, need)
    caps = np.array([plan.over(plan.kept[t], plan.kept[(t + 1) % n], end[t],
                               start[(t + 1) % n] + (plan.L if t == n - 1 else 0.0)) for t in range(n)])
    base = np.maximum(u, u[nxt])
    ceiling = np.sqrt(0.5 * (u * u + u[nxt] ** 2) + a * gap)  # the a_max peak: no S-curve gets higher
    top = np.maximum(np.minimum(caps, ceiling), base)
    w = _bisect(lambda x: transfer_distance(u, x, a, j) + transfer_distance(x, u[nxt], a, j), base, top, gap)
    return plan.kept, start, end, w


def _assemble(plan: _Plan, kept: list[int], start: np.ndarray, end: np.ndarray, w: np.ndarray,
              origin: float) -> tuple[np.ndarray, ...]:
    """The knots (t, theta, v, a, jerk) of plateaus and transfers from theta = ``origin``, one lap."""
    a, j, L = plan.a, plan.j, plan.L
    t_k, th_k, v_k, a_k, j_k = [0.0], [0.0], [float(plan.u[kept[0]])], [0.0], []
    n = len(kept)
    for t in range(n):
        u0, u1 = float(plan.u[kept[t]]), float(plan.u[kept[(t + 1) % n]])
        s_next = float(start[(t + 1) % n]) + (L if t == n - 1 else 0.0)
        phases: list[tuple[float, float]] = []
        hold = (float(end[t]) - th_k[-1]) / u0  # the plateau, from where the transfer before it ended
        if hold * u0 > 1e-12 * L:  # (a rounding's worth of plateau is none)
            phases.append((hold, 0.0))
        phases += [(d, jj) for d, jj in _phases(u0, float(w[t]), u1, s_next - float(end[t]), a, j)
                   if jj != 0 or d * float(w[t]) > 1e-15 * L]
        for dur, jj in phases:
            if dur <= 0:
                continue
            tau, x, v, acc = dur, th_k[-1], v_k[-1], a_k[-1]
            j_k.append(jj)
            t_k.append(t_k[-1] + tau)
            th_k.append(x + tau * (v + tau * (0.5 * acc + tau * jj / 6.0)))
            v_k.append(v + tau * (acc + 0.5 * tau * jj))
            a_k.append(acc + tau * jj if jj != 0 else acc)
        a_k[-1] = 0.0  # every transfer ends at zero acceleration (exactly, not to rounding)
    # the last plateau's end is the first plateau's start + L
    hold = (L - th_k[-1]) / float(plan.u[kept[0]])
    if hold * float(plan.u[kept[0]]) > 1e-12 * L:
        j_k.append(0.0)
        t_k.append(t_k[-1] + hold)
        th_k.append(L)
        v_k.append(float(plan.u[kept[0]]))
        a_k.append(0.0)
    j_k.append(0.0)
    return _drop_instants(*(np.array(x, dtype=float) for x in (t_k, th_k, v_k, a_k, j_k)))


def _rotate(t: np.ndarray, th: np.ndarray, v: np.ndarray, a: np.ndarray, jk: np.ndarray, origin: float,
            L: float) -> tuple[np.ndarray, ...]:
    """The lap of knots that starts at theta = ``origin`` re-started at theta = 0, which is its arc
    ``L - origin``; the piece there is split in two (the same polynomial either side)."""
    cut = L - origin
    if origin <= 0 or cut >= L:
        return t, th, v, a, jk
    K = t.size
    k = int(np.clip(np.searchsorted(th, cut, side="right") - 1, 0, K - 2))
    one = SCurve(th, v, L, times=t, acc=a, jerk=jk)
    tau = float(one._tau_of(np.array([k]), np.array([cut]))[0])
    pt = t[k] + tau
    pv = v[k] + tau * (a[k] + 0.5 * tau * jk[k])
    pa = a[k] + tau * jk[k]
    T = t[-1]
    # the cut, old knots k+1 .. K-1 (K-1, at L, is old knot 0), old knots 1 .. k, the cut again
    nt = np.concatenate([[0.0], t[k + 1:] - pt, T - pt + t[1:k + 1], [T]])
    nth = np.concatenate([[0.0], th[k + 1:] - cut, L - cut + th[1:k + 1], [L]])
    nv = np.concatenate([[pv], v[k + 1:], v[1:k + 1], [pv]])
    na = np.concatenate([[pa], a[k + 1:], a[1:k + 1], [pa]])
    nj = np.concatenate([[jk[k]], jk[k + 1:K - 1], [jk[0]], jk[1:k + 1], [0.0]])
    return _drop_instants(nt, nth, nv, na, nj)


def _drop_instants(t: np.ndarray, th: np.ndarray, v: np.ndarray, a: np.ndarray,
                   jk: np.ndarray) -> tuple[np.ndarray, ...]:
    """Knots without pieces of no duration: of two knots at one instant (the same state to rounding) the later
    is kept (its jerk is the one that follows), the first knot's time and place kept at 0."""
    keep = np.ones(t.size, dtype=bool)
    keep[:-1] = np.diff(t) > 0  # (a planned S-curve has no jumps: two knots at one instant differ by rounding)
    keep[-1] = True
    first = int(np.argmax(keep))
    out = [x[keep].copy() for x in (t, th, v, a, jk)]
    if first > 0:  # the knot at t = 0 was dropped for a later one at the same instant
        out[0][0], out[1][0] = 0.0, 0.0
    return tuple(out)


def jerk_limit(breaks: np.ndarray | Sequence[float], caps: np.ndarray | Sequence[float], a_max: float,
               j_max: float, length: float) -> SCurve:
    """A fast trajectory below a piecewise-constant speed cap within ``a_max`` and ``j_max`` around the loop:
    the a_max envelope (:func:`~sensorsched.trajectory.limit_caps`) with every transfer between its plateaus
    an S-curve (module docstring); never faster than that envelope anywhere.

    Parameters
    ----------
    breaks, caps : array_like
        As :func:`~sensorsched.trajectory.limit_caps`: (M + 1,) m and (M,) m/s (inf for none).
    a_max : float
        Largest acceleration along the path, m/s^2, > 0.
    j_max : float
        Largest change of acceleration per second, m/s^3, > 0.
    length : float
        L, m.
    """
    if not (np.isfinite(j_max) and j_max > 0):
        raise ValueError(f"j_max must be a positive finite jerk in m/s^3, got {j_max}")
    b, c = np.array(breaks, dtype=float), np.array(caps, dtype=float)
    L = float(length)
    env = limit_caps(b, c, a_max, L)
    S, E, U = _plateaus(env)
    m = int(np.argmin(U))
    origin = float(S[m])
    P = S.size
    order = [(m + k) % P for k in range(P)]
    S, E, U = S[order] - origin, E[order] - origin, U[order]
    S, E = np.where(S < 0, S + L, S), np.where(E < 0, E + L, E)
    E = np.where(E < S, E + L, E)
    plan = _Plan(S, E, U, L, float(a_max), float(j_max), list(range(P)), U.copy(), np.full(P, np.nan))
    kept, start, end, w = _fit(plan)
    t0, th0, v0, a0, jk0 = _assemble(plan, kept, start, end, w, origin)
    t, th, v, a, jk = _rotate(t0, th0, v0, a0, jk0, float(np.mod(origin, L)), L)
    return SCurve(th, v, L, times=t, acc=a, jerk=jk, source=(b, c, float(a_max), float(j_max)))


def as_scurve(traj: Trajectory) -> SCurve:
    """``traj`` in the S-curve law: itself, or knots with constant acceleration as pieces of zero jerk (a
    change of acceleration, and a jump of speed, as two knots at one instant)."""
    if isinstance(traj, SCurve):
        return traj
    th, v, t = traj.theta, traj.v, traj.knot_times
    acc = traj.accelerations()  # per knot interval (0 at a jump)
    K = th.size
    # every knot twice: the state arriving (the interval before) and leaving (the interval after)
    a_in = np.concatenate([[acc[-1] if acc.size else 0.0], acc])
    a_out = np.concatenate([acc, [acc[0] if acc.size else 0.0]])
    tt, xx, vv, aa = (np.repeat(z, 2) for z in (t, th, v, np.zeros(K)))
    aa[0::2], aa[1::2] = a_in, a_out
    jj = np.zeros(2 * K)
    keep = np.ones(2 * K, dtype=bool)
    keep[1:] = (np.diff(tt) > 0) | (np.diff(vv) != 0) | (np.diff(aa) != 0)  # drop repeats of one state
    keep[0] = True
    out = [z[keep] for z in (tt, xx, vv, aa, jj)]
    return SCurve(out[1], out[2], traj.length, times=out[0], acc=out[3], jerk=out[4])


# --- a realised run -------------------------------------------------------------------------------------
def warp_scurve(cmd: SCurve, start: float, factor: np.ndarray, rate: float) -> SCurve:
    """The realised run of a vehicle that flies the S-curve ``cmd`` (one cycle) from arc ``start`` at
    ``factor`` (K,) times the commanded speed over each sampling period (as
    :func:`sensorsched.faults.warp`): the commanded clock runs at the factor, so on each piece the motion is
    the commanded polynomial with time scaled, v by f, a by f^2, the jerk by f^3; speed and acceleration
    jump where the factor changes. Knots in unwrapped distance from the start, over K sampling periods."""
    f = np.asarray(factor, dtype=float)
    if f.ndim != 1 or not f.size or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ValueError("speed factors must be positive and finite")
    dt = 1.0 / rate
    tau = np.concatenate([[0.0], np.cumsum(f * dt)])  # commanded time at each factor change
    T, L = cmd.cycle_time, cmd.length
    t_start = float(cmd.time_at(start))
    cycles = int(np.floor((t_start + tau[-1]) / T)) + 1
    # events: where a commanded piece starts (its index known) and where the factor changes
    live = cmd._live
    kt = np.concatenate([cmd.times[live] + c * T for c in range(cycles + 1)]) - t_start
    kk = np.tile(live, cycles + 1)
    lk = np.repeat(np.arange(cycles + 1), live.size)
    inside = (kt > 0) & (kt < tau[-1])
    kt, kk, lk = kt[inside], kk[inside], lk[inside]
    ct = t_start + tau
    lap_f = np.floor(ct / T)
    kf = cmd._piece_of_time(ct - lap_f * T)
    events = np.concatenate([tau, kt])
    piece = np.concatenate([kf, kk])
    lap = np.concatenate([lap_f, lk.astype(float)])
    order = np.argsort(events, kind="stable")
    events, piece, lap = events[order], piece[order], lap[order]
    keep = np.ones(events.size, dtype=bool)
    keep[:-1] = np.diff(events) > 0  # of two events at one instant keep the later (a commanded knot's)
    events, piece, lap = events[keep], piece[keep], lap[keep]
    per = np.clip(np.searchsorted(tau, events, side="right") - 1, 0, f.size - 1)  # the factor after each
    k = piece
    s = np.clip(t_start + events - lap * T - cmd._t[k], 0.0, cmd._t[k + 1] - cmd._t[k])
    x = cmd.theta[k] + s * (cmd.v[k] + s * (0.5 * cmd.acc[k] + s * cmd.jerk[k] / 6.0)) + lap * L
    v = cmd.v[k] + s * (cmd.acc[k] + 0.5 * s * cmd.jerk[k])
    acc = cmd.acc[k] + s * cmd.jerk[k]
    jj = cmd.jerk[k]
    fe = f[per]
    real = np.concatenate([[0.0], np.cumsum(np.diff(events) / fe[:-1])])  # real time at each event
    x0 = x[0]
    # knots: at each event the state after it; at a factor change also the state before it (the previous factor)
    change = np.isin(events, tau[1:-1])
    t_out, x_out, v_out, a_out, j_out = [], [], [], [], []
    for i in range(events.size):
        if change[i]:
            fb = f[per[i] - 1]
            t_out.append(real[i])
            x_out.append(x[i] - x0)
            v_out.append(v[i] * fb)
            a_out.append(acc[i] * fb * fb)
            j_out.append(0.0)
        fi = fe[i]
        t_out.append(real[i])
        x_out.append(x[i] - x0)
        v_out.append(v[i] * fi)
        a_out.append(acc[i] * fi * fi)
        j_out.append(jj[i] * fi ** 3)
    j_out[-1] = 0.0
    tt, xx = np.array(t_out), np.array(x_out)
    xx = np.maximum.accumulate(xx)
    return SCurve(xx, np.array(v_out), float(xx[-1]), times=tt, acc=np.array(a_out), jerk=np.array(j_out))
