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
    m, s = model.overlaps, model.seg
    da = model.a_max - model.a_min
    out = []
    for i in range(m.shape[0]):
        lo, hi = m.indptr[i], m.indptr[i + 1]
        cols, vals = m.indices[lo:hi], m.data[lo:hi]
        keep = vals > TIE_TOL * s
        cols, vals = cols[keep], vals[keep]
        order = np.lexsort((cols, -vals))  # decreasing overlap, then by index
        cols, vals = cols[order], vals[order]
        groups: list[np.ndarray] = []
        overlap: list[float] = []
        k = 0
        while k < vals.size:
            e = k + 1
            while e < vals.size and vals[k] - vals[e] <= TIE_TOL * s:
                e += 1
            groups.append(np.arange(k, e))
            overlap.append(float(vals[k:e].mean()))
            k = e
        ov = np.array(overlap)
        n = np.array([g.size for g in groups], dtype=float)
        tau = np.concatenate([[model.a_min * vals.sum()], model.a_min * vals.sum() + np.cumsum(n * ov * da)])
        base = model.a_min * s * cols.size
        time = np.concatenate([[base], base + np.cumsum(n * s * da)])
        out.append(RegionFill(cols, groups, ov, tau, time))
    return out


def _phi(T: np.ndarray, fills: list[RegionFill], kappa: np.ndarray, T_out: float) -> np.ndarray:
    """T_out + sum_i h_i(max(kappa_i T, t0_i)) for an array of cycle times T (inf beyond a capacity)."""
    total = np.full(T.shape, T_out)
    for f, k in zip(fills, kappa, strict=True):
        need = np.maximum(k * T, f.tau_knots[0])
        h = np.interp(need, f.tau_knots, f.time_knots)
        total += np.where(need <= f.tau_knots[-1] * (1 + 1e-12), h, np.inf)
    return total


def solve_closed_form(model: AccumulationModel) -> np.ndarray:
    """The canonical optimal inverse speeds, shape (J,), s/m (assumes :func:`separable`).

    Raises
    ------
    PlanningError
        When no profile within the speed bounds satisfies every stability row.
    """
    m, s = model.overlaps, model.seg
    J = m.shape[1]
    fills = region_fills(model)
    kappa = model.kappa
    in_region = np.zeros(J, dtype=bool)
    for f in fills:
        in_region[f.cols] = True
    T_out = model.a_min * s * float(np.count_nonzero(~in_region))
    Tc = model.a_min * s * J
    active = kappa > 0
    cap = min((f.tau_knots[-1] / k for f, k in zip(fills, kappa, strict=True) if k > 0), default=np.inf)
    if cap < Tc * (1 - 1e-12):
        ratio = [f.tau_knots[-1] / k if k > 0 else np.inf for f, k in zip(fills, kappa, strict=True)]
        i = int(np.argmin(ratio))
        raise PlanningError(f"first-order: point {i} cannot meet its stability row even at v_min")
    knots = [f.tau_knots / k for f, k, a in zip(fills, kappa, active, strict=True) if a]
    cand = np.concatenate([[Tc], *knots, [cap] if np.isfinite(cap) else []])
    cand = np.unique(cand[(cand >= Tc) & (cand <= cap)])
    g = _phi(cand, fills, kappa, T_out) - cand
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
    for f, kap in zip(fills, kappa, strict=True):
        extra = max(kap * T - f.tau_knots[0], 0.0)
        for grp, ov in zip(f.groups, f.overlap, strict=True):
            if extra <= 0:
                break
            cols = f.cols[grp]
            full = cols.size * ov * da
            if extra >= full:
                alpha[cols] = model.a_max
                extra -= full
            else:
                alpha[cols] = model.a_min + extra / (cols.size * ov)
                extra = 0.0
    return np.clip(alpha, model.a_min, model.a_max)
