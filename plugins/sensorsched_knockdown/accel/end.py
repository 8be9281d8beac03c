"""The accelerator's end test for the ``max`` rule: :func:`..end.cannot_beat_max`, the same answers, faster.

The answer is that of the readable test (three fixed-point steps, then a scan over the sample count c
in blocks, with n_i(c) found by bisection on the bound), which the tests compare against, ties
included; only the work differs. Before searching, two proofs that only ever confirm "cannot beat" are
tried: :func:`hopeless` (some point's floor p+_i + rest_i W_i, the peak with infinitely many
observations and a gap of the rest of the cycle, is already at or above the best) and
:func:`no_witness` (lower bounds on n_i(c) from closed-form thresholds already rule out every row).
Otherwise each n_i(c) is guessed from the closed form (:meth:`PeakTable.first_below`) and accepted when
the bound is clearly below the level at the guess and clearly above it one observation less (then
every probe of the bisection falls on the side of the guess); the remaining entries are bisected on the
table (:func:`least_dwell`).
"""

from __future__ import annotations

import math

import numpy as np

from sensorsched import ceil_samples

from ..cycle import CycleModel, samples_per_cycle
from .table import PeakTable

__all__ = ["least_dwell", "hopeless", "no_witness", "cannot_beat_max"]

_WITNESS_ENTRIES = 1 << 16  # rows x points the quick proof of the end test looks at


def least_dwell(table: PeakTable, idx: np.ndarray, lo: np.ndarray, hi: np.ndarray, c: np.ndarray,
                level: float, none: np.ndarray | bool | None = None) -> np.ndarray:
    """n: what the bisection ``while lo < hi: mid = (lo + hi) // 2; lo, hi = (lo, mid) if lambda(mid, c) < level
    else (mid + 1, hi)`` returns for points ``idx`` (lambda falls with d, so this is the least d in [lo, hi]
    with lambda(d, c) < level); -1 where lambda(hi, c) is not below the level. All arguments broadcast;
    lambda is the table's (clamped), so the answer is that of :func:`..end.least_dwell`.

    The answer is guessed in closed form (:meth:`PeakTable.first_below`) and taken when the peak is
    clearly below the level there and clearly not just below it (:meth:`PeakTable.clear`): every probe of
    the bisection then falls on the side of the guess, and the bisection would end there. The other
    entries are bisected. ``none``: the -1 entries, when already known.
    """
    shape = np.broadcast_shapes(np.shape(idx), np.shape(lo), np.shape(hi), np.shape(c))
    if len(shape) != 1 or np.ndim(idx) != 1 or np.ndim(lo) != 1 or np.ndim(hi) != 1 or np.ndim(c) != 1:
        idx, lo, hi, c = (np.broadcast_to(a, shape).ravel() for a in (idx, lo, hi, c))
    m = idx.size
    g = np.maximum(table.first_below(idx, c, level), lo)
    ok = g <= table.clamp(hi, c)  # a clamped dwell count counts as the clamp
    g = np.where(ok, g, lo)
    gm = np.maximum(g - 1, lo)
    if none is None:
        yes, no = table.clear(np.stack([g, gm, hi]), c[None, :], idx[None, :], level)
        nil = no[2]
        k = (~(yes[2] | nil)).nonzero()[0]
        if k.size:
            nil[k] = ~(table(hi[k], c[k], idx[k], clamp=True) < level)
    else:
        yes, no = table.clear(np.stack([g, gm]), c[None, :], idx[None, :], level)
        nil = np.broadcast_to(none, (m,))
    sure = ok & yes[0] & ((g == lo) | no[1])
    n = np.where(nil, -1, np.where(lo < hi, g, lo))
    rest = (~nil & ~sure & (lo < hi)).nonzero()[0]
    if rest.size:
        n[rest] = _bisect(table, idx[rest], lo[rest], hi[rest], c[rest], level)
    return n if len(shape) == 1 else n.reshape(shape)


def _bisect(table: PeakTable, idx: np.ndarray, lo: np.ndarray, hi: np.ndarray, c: np.ndarray,
            level: float) -> np.ndarray:
    """The bisection itself, entry by entry (1-D arrays)."""
    lo, hi = lo.copy(), hi.copy()
    a = np.arange(lo.size)
    while a.size:
        mid = (lo[a] + hi[a]) // 2
        ok = table.below(mid, c[a], idx[a], level)
        hi[a] = np.where(ok, mid, hi[a])
        lo[a] = np.where(ok, lo[a], mid + 1)
        a = a[lo[a] < hi[a]]
    return lo


def _finite_rows(table: PeakTable, act: np.ndarray, capa: np.ndarray, cs: np.ndarray, level: float) -> np.ndarray:
    """finite[r]: every lambda_i(capacity_i, cs[r]) < level (table values, clamped), for increasing cs.

    The exact peak grows with the sample count, so each point's rows below the level form a prefix. Its
    length is guessed from the thresholds and taken when the peak is clearly below the level on its last
    row and clearly not on the next (:meth:`PeakTable.clear`); other points are compared row by row.
    """
    R = cs.size
    b = np.searchsorted(cs, table.thresholds(level)[table.off[act] + capa - 1], side="left")
    sure = np.ones(act.size, dtype=bool)
    k = np.flatnonzero(b > 0)
    if k.size:
        sure[k] = table.clear(capa[k], cs[b[k] - 1], act[k], level)[0]
    k = np.flatnonzero(sure & (b < R))
    if k.size:
        sure[k] = table.clear(capa[k], cs[b[k]], act[k], level)[1]
    finite = np.arange(R) < (int(b[sure].min()) if sure.any() else R)
    u = np.flatnonzero(~sure)
    if u.size:
        i, cc = np.meshgrid(u, cs)
        finite &= table.below(capa[i.ravel()], cc.ravel(), act[i.ravel()], level).reshape(R, u.size).all(axis=1)
    return finite


def hopeless(table: PeakTable, d: np.ndarray, cap: np.ndarray, act: np.ndarray, cycle: CycleModel,
             best: float) -> bool:
    """A quick proof that no d' >= d has max_i lambda_i < best: some point's floor is already too high.

    With d'_i observations and the growth e = (after - step) W_i after its series, lambda_i is at least
    p+_i + e (the limit d -> infinity of the closed form: the series keeps it at the fixed point p+ of
    G(step) U, then it grows for the gap). The gap is at least the rest of the cycle, rest_i (every other
    term of the cycle model at the current dwell, :meth:`Gap.least_excess`; a term that is at least
    d_i / rate, and terms that only grow with the dwell counts, as Eq. 18 and its braking form have;
    ceil_samples' 1e-9 tolerance is allowed for), so when
    p+_i + rest_i W_i >= best (1 + tol_i) for some i, every table value the exact test would compare
    is >= best too, and it would find no witness either.
    """
    rate = cycle.rate
    own = cycle.own(d)  # Eq. 18: max(|F_i| / v_max, d_i / rate); with braking, plus the ramps
    rest = table.gap.least_excess(float(cycle(d)) - own[act], d[act], rate)  # s, at most after - step
    if rest is None:
        return False
    rest = rest - 2e-9 * (np.abs(rest) + cap[act] / rate + 1.0)
    floor = table.p_plus[act] + rest * table.W[act]
    return bool((floor >= best * (1.0 + table.tol[act]) * (1.0 + 1e-12)).any())


def no_witness(table: PeakTable, d: np.ndarray, cap: np.ndarray, act: np.ndarray, cycle: CycleModel,
               best: float) -> bool:
    """A proof, from lower bounds only, that no sample count c has a witness (table values), so that the
    exact test below would answer True. False: no proof (the exact test decides).

    For every c from c(d) up to the first c from which some point stays clearly above ``best`` even at its
    capacity, the closed-form thresholds give a dwell count below which every d is clearly above ``best``
    at c (checked with :meth:`PeakTable.clear` at the count just below; where that fails, d itself): a lower
    bound on what the bisection finds there. When even these lower bounds make c(max(d, n)) > c on every
    row, or leave some point with no dwell count at all, no row is a witness, and the exact test (its
    fixed-point steps and its scan alike) finds none either. Only for a gap that fills the cycle
    (:attr:`Gap.fills_cycle`, the corrected one: thresholds that rise by at least one sample per
    observation).
    """
    if not table.gap.fills_cycle:
        return False
    rate = cycle.rate
    da, capa = d[act], cap[act]
    c0 = samples_per_cycle(float(cycle(d)), rate)
    dcap = d.copy()
    dcap[act] = capa
    c_max = samples_per_cycle(float(cycle(dcap)), rate)
    # from c_inf on, point j is clearly above best even at its capacity (and more so at larger c)
    g_cap = table.thresholds(best)[table.off[act] + capa - 1]
    j = int(np.argmin(g_cap))
    c_inf = c_max + 1
    if np.isfinite(g_cap[j]) and g_cap[j] < c_max + 1:
        c = max(c0, math.ceil(g_cap[j]))
        if table.clear(capa[j:j + 1], np.array([c]), act[j:j + 1], best)[1][0]:
            c_inf = c
    R = c_inf - c0
    if R <= 0:
        return True
    if R * act.size > _WITNESS_ENTRIES:
        return False
    rows = np.arange(c0, c_inf)
    k = act.size
    idx, lo, cc = np.repeat(act, R), np.repeat(da, R), np.tile(rows, k)
    n = np.maximum(table.first_below(idx, cc, best), lo)
    up = (n > lo).nonzero()[0]
    if up.size:
        ok = table.clear(n[up] - 1, cc[up], idx[up], best)[1]  # clearly above just below the bound
        n[up[~ok]] = lo[up[~ok]]
    n = n.reshape(k, R)
    none = np.any(n > np.minimum(capa[:, None], rows[None, :]), axis=0)
    dk = np.broadcast_to(d, (R, d.size)).copy()
    dk[:, act] = np.minimum(n, capa[:, None]).T
    phi = ceil_samples(cycle(dk), rate)
    return not np.any(~none & (phi <= rows))


def cannot_beat_max(table: PeakTable, d: np.ndarray, cap: np.ndarray, act: np.ndarray, cycle: CycleModel,
                    best: float) -> bool:
    """What :func:`..end.cannot_beat_max` answers for the table's points (module docstring)."""
    rate = cycle.rate
    if hopeless(table, d, cap, act, cycle, best) or no_witness(table, d, cap, act, cycle, best):
        return True
    da, capa = d[act], cap[act]
    # A witness d' >= d with max_i lambda_i < best exists iff some c >= c(d) has n(c) finite and
    # Phi(c) = c(max(d, n(c))) <= c (then max(d, n(c)) is one). n(c) is finite up to c_fin.
    c = samples_per_cycle(float(cycle(d)), rate)
    for _ in range(3):  # a few fixed-point steps: every witness has c(d') >= c_k
        n = least_dwell(table, act, da, capa, np.full(act.size, c), best)
        if (n < 0).any():
            return True
        dk = d.copy()
        dk[act] = np.maximum(da, n)
        c_next = samples_per_cycle(float(cycle(dk)), rate)
        if c_next <= c:
            return False
        c = c_next
    dcap = d.copy()
    dcap[act] = capa
    c_max = samples_per_cycle(float(cycle(dcap)), rate)
    chunk = max(16, 4096 // max(act.size, 1))
    while c <= c_max:
        cs = np.arange(c, min(c + chunk, c_max + 1))
        finite = _finite_rows(table, act, capa, cs, best)
        rows = cs[finite]
        if rows.size:  # rows with some n_i(c) infinite cannot give a witness
            # entries point by point, rows increasing: sorted searches
            k = act.size
            n = least_dwell(table, np.repeat(act, rows.size), np.repeat(da, rows.size),
                             np.repeat(capa, rows.size), np.tile(rows, k), best, none=False)
            n = n.reshape(k, rows.size).T
            dk = np.broadcast_to(d, (rows.size, d.size)).copy()
            dk[:, act] = np.maximum(da[None, :], n)
            phi = ceil_samples(cycle(dk), rate)
            if np.any(phi <= rows):
                return False
        if not finite.all():  # n(c) is infinite from here on (lambda grows with c)
            return True
        c = int(cs[-1]) + 1
    return True
