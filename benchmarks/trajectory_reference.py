"""The trajectory arithmetic as it was at commit 9e46ddd, kept unchanged as the reference for the
closed-form, vectorised implementation in ``sensorsched.trajectory`` (benchmarks ``trajectory-pad``,
and the tests in ``tests/core/test_trajectory_reference.py``).

``limit`` takes the J x J minimum over segment pairs, ``cap_speed`` loops over the knot intervals in
Python and ``slow_to`` / ``pad_trajectory`` bisect on the cap, calling ``cap_speed`` at every step, until
T rate is whole to the tolerance of :func:`sensorsched.profile.is_whole` (1e-9 relative). The
functions below are the code of 9e46ddd line for line; only the imports differ (the ``Trajectory``
class, ``KNOT_TOL`` and the profile helpers come from the package, where they have not changed).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sensorsched.profile import VelocityProfile, ceil_samples, is_whole
from sensorsched.trajectory import KNOT_TOL, Trajectory

__all__ = ["limit", "cap_speed", "free_stretches", "pad_trajectory", "slow_to"]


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
