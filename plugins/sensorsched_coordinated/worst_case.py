"""A team's exact steady state, worst case over the common sampling phase, from when each vehicle is in
each sensing region: the search's evaluator.

This computes what :func:`sensorsched.evaluate.steady_state` computes for a team of vehicles with a
diagonal W (and a diagonal drift, or none), from different inputs: instead of flying every vehicle's
motion at every sampling phase and testing arc positions against the regions, it takes, per vehicle,
its cycle (a whole number n_v of sampling periods), the times from its theta = 0 at which it enters and
leaves each of its sensing intervals (:class:`Passes`), and the time along its cycle at which it
starts. At phase phi vehicle v samples at t_v + phi + k dt (its start t_v), so an interval entered at
t_a and held for l seconds holds the samples k in [y, y + l / dt) (mod n_v) with y = (t_a - t_v - phi)
/ dt: ceil(y) and the count ceil(y + l / dt) - ceil(y) give them in closed form. The phase events, their
merging within 1e-9 dt, the representative phases (midpoints), the Mobius cycle of every (phase, point)
pair and the objective at the instants with an observation follow the exact evaluator step for step
(:mod:`sensorsched.evaluate.periodic`), so the numbers agree with it to rounding (tested); the search
keeps its answers and the scheduler checks its final choice with ``steady_state`` itself.

What it reuses: the :class:`Passes` of a vehicle depend only on its flown motion, which the search
keeps per dwell vector and cycle; a move that changes one vehicle's start or cycle recomputes nothing of
the others' motions.

Cost of one call, for P phases (two events per interval per vehicle: P <= 2 sum_v M_v for M_v intervals),
N points, a team period of n samples and O observations per phase (each point over its own period, the
least common multiple of the laps of the vehicles that see it): O(P O log(P O)) for the observation
lists and the Mobius cycles, plus, for an objective other than the spectral radius, O(P n N) for every
point's variance at every sample of the team period (a dense grid filled forward from each observation),
of which the instants with an observation are kept. No Python loop runs over phases, points or samples;
one runs over the most observations a (phase, point) pair has in its period.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sensorsched import Objective, Problem, mobius
from sensorsched.discretise import exprel, unobserved_variance
from sensorsched.kalman import update_diagonal

__all__ = ["Passes", "TeamValue", "team_worst_case", "EVENT_TOL"]

#: Phase events closer than this fraction of a sampling period are one event (as the exact evaluator).
EVENT_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class Passes:
    """When one vehicle, flying one lap of its motion from theta = 0, is inside each sensing interval.

    Attributes
    ----------
    samples : int
        n_v, the lap in sampling periods (the motion's cycle is exactly n_v / rate, to rounding).
    point : (M,) int
        The team's index of the point each interval belongs to.
    enter, leave : (M,) float
        Time (s, in [0, T)) at which the vehicle reaches the interval's start and its end (``leave`` <
        ``enter`` for an interval that wraps past theta = 0 in time).
    """

    samples: int
    point: np.ndarray
    enter: np.ndarray
    leave: np.ndarray

    @classmethod
    def of(cls, motion: object, starts: np.ndarray, ends: np.ndarray, point: np.ndarray, samples: int) -> Passes:
        """From a motion (anything with ``time_at``) and its intervals' arc starts and ends (m)."""
        time_at = motion.time_at  # type: ignore[attr-defined]
        enter = np.asarray(time_at(np.asarray(starts, dtype=float)), dtype=float).reshape(-1)
        leave = np.asarray(time_at(np.asarray(ends, dtype=float)), dtype=float).reshape(-1)
        return cls(int(samples), np.asarray(point, dtype=np.int64), enter, leave)


@dataclass(frozen=True, eq=False)
class TeamValue:
    """The team's worst case over phases: ``values`` (M,) per objective, ``point_peaks`` (N,) (each point's
    largest pre-update variance, worst phase), the team period ``samples`` and the number of phases."""

    values: np.ndarray
    point_peaks: np.ndarray
    samples: int
    phases: int


def _phases(events: np.ndarray, dt: float) -> np.ndarray:
    """The representative phases (s, in [0, dt)) between consecutive merged events, as the exact evaluator
    chooses them (:func:`sensorsched.evaluate.periodic.phases`)."""
    if events.size == 0:
        return np.array([0.5 * dt])
    ev = np.sort(np.mod(events, dt))
    keep = np.concatenate([[True], np.diff(ev) > EVENT_TOL * dt])
    ev = ev[keep]
    if ev.size > 1 and ev[0] + dt - ev[-1] <= EVENT_TOL * dt:
        ev = ev[:-1]
    nxt = np.concatenate([ev[1:], [ev[0] + dt]])
    return np.mod(0.5 * (ev + nxt), dt)


def _growth(s: np.ndarray, W: np.ndarray, a: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    if a is None:
        return np.ones(np.shape(s)), s * W
    x = 2.0 * a * s
    return np.exp(x), W * s * exprel(x)


def team_worst_case(problem: Problem, passes: Sequence[Passes], starts: Sequence[float],
                    objectives: Sequence[Objective], *, initial_covariance: np.ndarray | None = None) -> TeamValue:
    """The team's exact steady state, worst case over the common sampling phase, for a diagonal W and a
    diagonal (or no) drift.

    Parameters
    ----------
    problem : Problem
        The team's problem (its W, A, V and rate; intervals are taken from ``passes``).
    passes : K :class:`Passes`
        Every vehicle's lap.
    starts : K floats
        t_v, the time (s) along vehicle v's lap at which it is at t = 0 (the exact evaluator's
        ``time_at(start)``).
    objectives : monotone objectives
    initial_covariance : (N,), optional
        Variances kept by noiseless points that are never observed; default V.

    Returns
    -------
    TeamValue
    """
    if not problem.diagonal or not problem.drift_diagonal:
        raise ValueError("team_worst_case needs a diagonal W and a diagonal drift")
    if any(not o.monotone for o in objectives):
        raise ValueError("team_worst_case evaluates monotone objectives only")
    N, rate = problem.N, problem.rate
    dt = 1.0 / rate
    n = 1
    for p in passes:
        n = n * p.samples // int(np.gcd(n, p.samples))
    # every vehicle's intervals, stacked: lap n_v, start t_v, entry time and time inside
    nv = np.concatenate([np.full(p.point.size, p.samples, dtype=np.int64) for p in passes])
    tv = np.concatenate([np.full(p.point.size, float(t)) for p, t in zip(passes, starts, strict=True)])
    pt = np.concatenate([p.point for p in passes])
    enter = np.concatenate([p.enter for p in passes])
    leave = np.concatenate([p.leave for p in passes])
    # a point's own period: the least common multiple of the laps of the vehicles that see it
    period = np.ones(N, dtype=np.int64)
    for p in passes:
        seen_by = np.unique(p.point)
        period[seen_by] = np.lcm(period[seen_by], p.samples)
    T = nv * dt
    inside = np.mod(leave - enter, T)
    phases = _phases(np.concatenate([enter - tv, leave - tv]), dt)
    P = phases.size
    # per (phase, interval): first sample and how many (y = (t_a - t_v - phi) / dt)
    y = (enter[None, :] - tv[None, :] - phases[:, None]) / dt
    k0 = np.ceil(y)
    count = (np.ceil(y + inside[None, :] / dt) - k0).astype(np.int64)
    k0 = np.mod(k0.astype(np.int64), nv[None, :])
    tiles = period[pt] // nv
    total = (count * tiles[None, :]).reshape(-1)
    ent = np.repeat(np.arange(total.size), total)
    offset = np.arange(ent.size) - np.repeat(np.cumsum(total) - total, total)
    c = count.reshape(-1)[ent]
    col = ent % pt.size
    j, tile = offset % np.maximum(c, 1), offset // np.maximum(c, 1)
    ks = np.mod(k0.reshape(-1)[ent] + j, nv[col]) + tile * nv[col]
    key = (ent // pt.size) * N + pt[col]
    order = np.argsort(key * n + ks, kind="stable")  # by key, then k (0 <= k < n): np.lexsort's order
    key, ks = key[order], ks[order]
    pts = key % N
    W = problem.W_diag
    V = problem.V
    a = None if problem.random_walk else problem.A_diag
    p0 = V if initial_covariance is None else np.asarray(initial_covariance, dtype=float)
    p0 = np.diag(p0) if p0.ndim == 2 else p0
    noisy = W > 0
    lost = noisy if a is None else noisy & (a >= 0)
    const = np.where(noisy, np.inf, p0) if a is None else unobserved_variance(a, W, p0)
    flat = np.zeros(P * N, dtype=bool)
    flat[key] = True
    seen = flat.reshape(P, N)
    bad = np.any(lost[None, :] & ~seen, axis=1)
    peaks = np.broadcast_to(const, (P, N)).copy()
    post = np.empty(key.size)
    pre = np.empty(key.size)
    if key.size:
        start = np.flatnonzero(np.concatenate([[True], key[1:] != key[:-1]]))
        cnt = np.diff(np.concatenate([start, [key.size]]))
        nxt = np.concatenate([ks[1:], [0]])
        gap = np.where(np.arange(key.size) + 1 < np.repeat(start + cnt, cnt), nxt - ks, 0)
        last = start + cnt - 1
        gap[last] = period[pts[last]] - ks[last] + ks[start]
        g = gap * dt * W[pts]
        if a is not None:
            scale, shift = _growth(gap * dt, W[pts], a[pts])
        iv = 1.0 / V[pts]
        m = mobius.identity((start.size,))
        for r_ in range(int(cnt.max())):
            act = np.flatnonzero(cnt > r_)
            r = start[act] + r_
            u = mobius.then_update(m[:, act], iv[r])
            x = mobius.then_grow(u, g[r]) if a is None else mobius.then_affine(u, scale[r], shift[r])
            m[:, act] = x / np.maximum(np.maximum(np.abs(x[0]), np.abs(x[1])),
                                       np.maximum(np.abs(x[2]), np.abs(x[3])))
        lam = mobius.fixed_point(m)
        lam = np.where(W[pts[start]] == 0, 0.0, lam)
        cur = lam.copy()
        for r_ in range(int(cnt.max())):
            act = np.flatnonzero(cnt > r_)
            r = start[act] + r_
            pre[r] = cur[act]
            u_ = update_diagonal(cur[act], V[pts[r]], True)
            post[r] = u_
            cur[act] = u_ + g[r] if a is None else scale[r] * u_ + shift[r]
        peaks.reshape(-1)[key[start]] = np.maximum.reduceat(pre, start)
    values = np.empty(len(objectives))
    for o_, obj in enumerate(objectives):
        if obj.name == "spectral-radius":
            vals = np.max(peaks, axis=1) if N else np.zeros(P)
        else:
            vals = _at_instants(obj, key, ks, post, P, N, n, period, dt, W, a, const)
        vals = np.where(bad, np.inf, vals)
        values[o_] = float(np.max(vals))
    point_peaks = np.where(np.any(lost[None, :] & ~seen, axis=0), np.inf, peaks.max(axis=0) if P else 0.0)
    return TeamValue(values, point_peaks, n, P)


def _at_instants(obj: Objective, key: np.ndarray, ks: np.ndarray, post: np.ndarray, P: int, N: int, n: int,
                 period: np.ndarray, dt: float, W: np.ndarray, a: np.ndarray | None, const: np.ndarray) -> np.ndarray:
    """The objective's maximum over the instants with an observation in the team period of n samples, per
    phase (P,): every point's pre-update variance there, from its last observation before (the exact
    evaluator's rule), on a dense (phase, sample, point) grid filled forward from each observation."""
    # every observation tiled over the team period (a point's own period divides it)
    per = period[key % N]
    reps = n // per
    if np.all(reps == 1):
        rep, kt, qt = np.arange(key.size), ks, key
    else:
        rep = np.repeat(np.arange(key.size), reps)
        kt = ks[rep] + (np.arange(rep.size) - np.repeat(np.cumsum(reps) - reps, reps)) * per[rep]
        qt = key[rep]
        order = np.argsort(qt * n + kt, kind="stable")  # by pair, then sample (0 <= kt < n)
        rep, kt, qt = rep[order], kt[order], qt[order]
    # last[q, k]: the latest observation of pair q strictly before sample k (-1: none yet this period);
    # of several at one sample the last one (after every update there)
    code = qt * (n + 1) + kt
    final = np.flatnonzero(np.concatenate([code[1:] != code[:-1], [True]])) if code.size else code
    last = np.full((P * N, n), -1, dtype=np.int64)
    nxt = kt[final] + 1
    inside = nxt < n
    last[qt[final][inside], nxt[inside]] = final[inside]
    np.maximum.accumulate(last, axis=1, out=last)
    # before a pair's first observation of the period: its last one, a period earlier
    has = np.zeros(P * N, dtype=bool)
    has[qt] = True
    tail = np.full(P * N, -1, dtype=np.int64)
    ends = np.flatnonzero(np.concatenate([qt[1:] != qt[:-1], [True]])) if qt.size else qt
    tail[qt[ends]] = ends
    wrap = last < 0
    j = np.where(wrap, tail[:, None], last)
    jj = np.maximum(j, 0)
    k_of = kt[jj] if kt.size else np.zeros_like(jj)
    kk = np.arange(n)[None, :]
    elapsed = np.where(wrap, kk - k_of + n, kk - k_of)  # 1 .. n samples
    pts = np.arange(P * N) % N
    e = np.arange(n + 1)
    if a is None:
        shift = e[None, :] * dt * W[:, None]
        val = post[rep[jj]] + shift[pts[:, None], elapsed] if kt.size else shift[pts[:, None], elapsed]
    else:
        scale, shift = _growth(e[None, :] * dt, W[:, None], a[:, None])
        flat = pts[:, None] * (n + 1) + elapsed
        base = post[rep[jj]] if kt.size else np.zeros(jj.shape)
        val = scale.reshape(-1)[flat] * base + shift.reshape(-1)[flat]
    var = np.where(has[:, None], val, const[pts][:, None])  # (P N, n)
    var = var.reshape(P, N, n).transpose(0, 2, 1)  # (P, n, N)
    instant = np.zeros((P, n), dtype=bool)
    instant[qt // N, kt] = True
    instant[:, 0] |= ~instant.any(axis=1)  # a phase without observations: its instant 0
    out = np.asarray(obj.of_diagonal(var), dtype=float)  # (P, n)
    return np.max(np.where(instant, out, -np.inf), axis=1)
