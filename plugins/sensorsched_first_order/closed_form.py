"""Closed-form solution of the corrected first-order LP when no segment is shared by two regions.

Write tau_i = sum_j alpha_j m_ij (time in F_i) and T = s sum_j alpha_j (s = L / J). Every peak
p_i (T - tau_i) is non-decreasing in every alpha_j (its coefficient p_i (s - m_ij) is >= 0), so the only
reason to fly slower than v_max is a stability row tau_i >= kappa_i T. When every segment touches at most
one region, the program separates: for a required time-in-region t, the least time spent on the
segments of region i is h_i(t), reached by filling its segments from 1/v_max up to 1/v_min in order of
decreasing overlap (fully covered first; equal overlaps filled together, uniformly). The same order
also minimises the time spent outside F_i on those segments. The cycle time then solves

    T = T_out + sum_i h_i(max(kappa_i T, t0_i)),      t0_i = |F_i| / v_max,

whose least root T* (a convex piecewise-linear equation, solved exactly between its breakpoints) is the
least cycle time of any stable profile, and the greedy fill at T* minimises every point's peak at once:
it is the unique lexicographic optimum (min max peak, then min T) up to the distribution of time among
segments with equal overlap, which the uniform fill makes canonical. With kappa_i T <= t0_i for all i at
T = L / v_max (every region long enough for one sample at v_max) the answer is constant speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sensorsched import PlanningError

from .model import AccumulationModel

__all__ = ["separable", "RegionFill", "region_fills", "solve_closed_form"]

#: Overlaps that differ by less than this fraction of a segment count as equal (filled together).
TIE_TOL = 1e-9


def separable(model: AccumulationModel) -> bool:
    """True when no segment overlaps two regions (each column of the overlap matrix has <= 1 entry)."""
    m = model.overlaps
    J = m.shape[1]
    keep = m.data > TIE_TOL * model.seg
    counts = np.bincount(m.indices[keep], minlength=J)
    return bool(np.all(counts <= 1))


@dataclass(frozen=True, eq=False)
class RegionFill:
    """The greedy fill of one region's segments.

    ``cols`` are the region's segment indices grouped by overlap (``groups[g]`` indexes into ``cols``),
    ``overlap[g]`` the common overlap (m) of group g, ``tau_knots`` / ``time_knots`` (s) the time in the
    region and the time on its segments after filling groups 0..g-1 to 1/v_min (length G + 1).
    """

    cols: np.ndarray
    groups: list[np.ndarray]
    overlap: np.ndarray
    tau_knots: np.ndarray
    time_knots: np.ndarray


def region_fills(model: AccumulationModel) -> list[RegionFill]:
    """The greedy fill of every region (assumes :func:`separable`)."""
    t = _fill_tables(model)
    out = []
    for i, (lo, hi) in enumerate(zip(t.start[:-1], t.start[1:], strict=True)):
        groups = [np.arange(k - lo, e - lo) for k, e in t.groups[i]]
        out.append(RegionFill(t.cols[lo:hi], groups, np.array(t.overlap[i], dtype=float),
                              np.array(t.tau[i]), np.array(t.time[i])))
    return out


@dataclass(frozen=True, eq=False)
class _FillTables:
    """Every region's greedy fill in one place (what :class:`RegionFill` holds, without an object per region).

    ``cols`` holds the segments of every region in fill order, region i in ``cols[start[i]:start[i + 1]]``;
    ``groups[i]`` the (begin, end) bounds of its overlap groups in ``cols``, ``overlap[i]`` their common
    overlap (m) and ``tau[i]`` / ``time[i]`` the knots (s) of :class:`RegionFill`, as Python floats.
    """

    cols: np.ndarray
    start: list[int]
    groups: list[list[tuple[int, int]]]
    overlap: list[list[float]]
    tau: list[list[float]]
    time: list[list[float]]


def _fill_tables(model: AccumulationModel) -> _FillTables:
    """The fill of every region in one pass over the overlap matrix.

    Bit for bit what a region-by-region computation gives: one sort of all entries by (region, decreasing
    overlap, segment) orders each region as sorting it alone would, the knots are the same sequential
    sums (``np.cumsum`` adds in order), and every sum over several overlaps is numpy's own, on the same
    values in the same order.
    """
    m, s = model.overlaps, model.seg
    n_regions = m.shape[0]
    tie = TIE_TOL * s
    keep = m.data > tie
    rows = np.repeat(np.arange(n_regions), np.diff(m.indptr))[keep]
    cols, vals = m.indices[keep], m.data[keep]
    order = np.lexsort((cols, -vals, rows))  # per region: decreasing overlap, then by index
    cols, vals = cols[order], vals[order]
    start = np.searchsorted(rows, np.arange(n_regions + 1)).tolist()  # rows stay sorted (CSR order)
    v = vals.tolist()
    a_min, da = model.a_min, model.a_max - model.a_min
    groups, overlap, taus, times = [], [], [], []
    for lo, hi in zip(start[:-1], start[1:], strict=True):
        bounds: list[tuple[int, int]] = []
        ov: list[float] = []
        k = lo
        while k < hi:
            e = k + 1
            while e < hi and v[k] - v[e] <= tie:
                e += 1
            bounds.append((k, e))
            ov.append(v[k] if e == k + 1 else float(np.add.reduce(vals[k:e]) / (e - k)))  # = .mean()
            k = e
        tau0 = float(a_min * np.add.reduce(vals[lo:hi]))
        base = a_min * s * (hi - lo)
        tau, time = [tau0], [base]
        c_tau = c_time = 0.0
        for g, ((k, e), o) in enumerate(zip(bounds, ov, strict=True)):
            n = float(e - k)
            x_tau, x_time = n * o * da, n * s * da
            c_tau, c_time = (x_tau, x_time) if g == 0 else (c_tau + x_tau, c_time + x_time)
            tau.append(tau0 + c_tau)
            time.append(base + c_time)
        groups.append(bounds)
        overlap.append(ov)
        taus.append(tau)
        times.append(time)
    return _FillTables(cols, start, groups, overlap, taus, times)


def _phi(T: np.ndarray, tau: list[np.ndarray], time: list[np.ndarray], kappa: np.ndarray,
         T_out: float, extra: np.ndarray | None = None) -> np.ndarray:
    """T_out + sum_i h_i(max(kappa_i T + extra_i, t0_i)) for an array of cycle times T (inf beyond a
    capacity)."""
    total = np.full(T.shape, T_out)
    for i, (x, y, k) in enumerate(zip(tau, time, kappa, strict=True)):
        need = np.maximum(k * T, x[0]) if extra is None else np.maximum(k * T + extra[i], x[0])
        h = np.interp(need, x, y)
        total += np.where(need <= x[-1] * (1 + 1e-12), h, np.inf)
    return total


def _excess_at_constant_speed(t: _FillTables, kappa: list[float], T_out: float, Tc: float) -> float | None:
    """``_phi([Tc])[0] - Tc``, bit for bit, when every region needs no more than its time at v_max at the
    cycle time Tc (then every h_i is its first time knot: np.interp returns fp[0] at x = xp[0] when
    xp[1] > xp[0]); else None, and the general path decides."""
    total = T_out
    for tau, time, k in zip(t.tau, t.time, kappa, strict=True):
        if not (k * Tc <= tau[0] <= tau[-1] * (1 + 1e-12)) or (len(tau) > 1 and not tau[1] > tau[0]):
            return None
        total += time[0]
    return total - Tc


def solve_closed_form(model: AccumulationModel) -> np.ndarray:
    """The canonical optimal inverse speeds, shape (J,), s/m (assumes :func:`separable`).

    Raises
    ------
    PlanningError
        When no profile within the speed bounds satisfies every stability row.
    """
    m, s = model.overlaps, model.seg
    J = m.shape[1]
    t = _fill_tables(model)
    kappa = model.kappa.tolist()
    in_region = np.zeros(J, dtype=bool)
    in_region[t.cols] = True
    T_out = model.a_min * s * float(np.count_nonzero(~in_region))
    Tc = model.a_min * s * J
    b = [model.extra_of(i) for i in range(len(kappa))]  # the margin's extra time in each region (s)
    cap = min(((tau[-1] - e) / k for tau, k, e in zip(t.tau, kappa, b, strict=True) if k > 0), default=np.inf)
    if cap < Tc * (1 - 1e-12):
        ratio = [(tau[-1] - e) / k if k > 0 else np.inf for tau, k, e in zip(t.tau, kappa, b, strict=True)]
        i = int(np.argmin(ratio))
        raise PlanningError(f"first-order: point {i} cannot meet its stability row even at v_min")
    # most problems fly at v_max: then g[0] below needs no candidate list and no np.interp
    excess = _excess_at_constant_speed(t, kappa, T_out, Tc) if Tc <= cap and model.extra is None else None
    if excess is not None and excess <= 1e-12 * Tc:
        T = Tc
    else:
        tau_knots = [np.array(x) for x in t.tau]
        time_knots = [np.array(y) for y in t.time]
        knots = [(x - e) / k for x, k, e in zip(tau_knots, kappa, b, strict=True) if k > 0]
        cand = np.concatenate([[Tc], *knots, [cap] if np.isfinite(cap) else []])
        cand = np.unique(cand[(cand >= Tc) & (cand <= cap)])
        g = _phi(cand, tau_knots, time_knots, model.kappa, T_out, model.extra) - cand
        if g[0] <= 1e-12 * Tc:
            T = Tc
        else:
            below = np.flatnonzero(g <= 0)
            if below.size == 0:
                raise PlanningError("first-order: the stability rows cannot all be met within the speed bounds")
            k = int(below[0])
            t0, t1, g0, g1 = cand[k - 1], cand[k], g[k - 1], g[k]
            T = float(t0 + (t1 - t0) * g0 / (g0 - g1))
    alpha = np.full(J, model.a_min)
    da = model.a_max - model.a_min
    for tau, bounds, ov, kap, e in zip(t.tau, t.groups, t.overlap, kappa, b, strict=True):
        extra = max(kap * T + (e if kap > 0 else 0.0) - tau[0], 0.0)
        for (k, e), o in zip(bounds, ov, strict=True):
            if extra <= 0:
                break
            cols = t.cols[k:e]
            full = (e - k) * o * da
            if extra >= full:
                alpha[cols] = model.a_max
                extra -= full
            else:
                alpha[cols] = model.a_min + extra / ((e - k) * o)
                extra = 0.0
    return np.clip(alpha, model.a_min, model.a_max)
