"""Greedy Knockdown (Algorithm 1) with a provably safe end condition.

Start with one observation per point; at every step compute the Eq. 18 cycle time and every point's
worst-case peak lambda_i (:mod:`.bound`), record the objective of the peaks, then add one observation:

``max`` rule (spectral radius, the paper's)
    to the point with the largest peak (lowest index on ties);
``decrease`` rule (trace, log-det, any other monotone objective of the peaks)
    to the point whose extra observation gives the smallest objective of the peaks (sum for trace, sum
    of logs for log-det): the largest decrease, or the smallest increase when none decreases.

A point never gets more observations than its v_min capacity (the most d with d / rate within the time
its region can take at v_min). The result is the dwell vector of the best step on the path (the first
one on ties), kept together with the peaks computed from it.

Only points with W_i > 0 enter the objective and the choice: a point with W_i = 0 has a zero peak
whatever it is given, keeps one observation, and would only make log-det -inf for every step.

End condition (``end="safe"``): stop only when no dwell vector d' >= d (componentwise, within the
capacities) can beat the best value so far; every later state of the path is such a d', so stopping
never loses the best value on the path. Both tests use that lambda_i grows with ceil(T rate) and falls
with d_i, and that T (Eq. 18) grows with every d_i.

* ``max`` rule: beating B needs lambda_i(d'_i, c) < B for all i, with c = ceil(T(d') rate). Let n_i(c)
  be the least such d_i (infinite when even the capacity does not reach below B). From c_0 = c(d),
  iterate d^k = max(d, n(c_k)), c_{k+1} = c(d^k): c_k is a lower bound on c(d') of every witness d', so
  an infinite n_i proves that none exists, and a fixed point c_{k+1} = c_k yields a witness. The test is
  exact: it stops as soon as the path cannot improve.
* ``decrease`` rule: a state with c(d') = c' leaves point i at most u_i(c') = floor(c' - rate * rest_i)
  observations (rest_i: the cycle time of the other points at their current dwell and the free path),
  so objective(lambda(u(c'), c')) bounds it from below; over a block [a, b] of c' the bound
  objective(lambda(u(b), a)) holds for all of them. Blocks are split (branch and bound) until every
  block is ruled out (stop) or a single c' remains whose bound is below the best (go on).

``max_depth`` reproduces the authors' code instead: stop as soon as the next move would bring some d_i
to the depth (6 in their code), whatever the values. As there, that state is not evaluated, so every
evaluated state has d_i <= max_depth - 1; the best step up to there is returned.

Few points (``SCALAR_POINTS``, the paper's N <= 8) with the ``max`` rule take the same path in Python floats
(:class:`_Few`): numpy's cost per call dominates arrays that small. Its peaks are the table's bits
(:meth:`PeakTable.peak`), and its end test gives the same answer as the array one: a relaxation
(lambda_i >= p+_i + (c - d_i) W_i / rate) first confines a witness to an interval of sample counts, on
which the fixed-point iteration above then decides exactly.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from sensorsched import ceil_samples
from sensorsched.profile import WHOLE_TOL

from .bound import PeakTable, peak_from_samples, peaks_of_columns
from .cycle import CycleModel

__all__ = ["GreedyResult", "greedy_knockdown", "dwell_values", "v_min_capacity"]

Rule = Literal["max", "decrease"]
Reduce = Callable[[np.ndarray], np.ndarray]

_SLACK = 1e-6  # extra room (in sampling periods) in the budget bound: only makes it more conservative
_MAX_BLOCKS = 1 << 14
_WITNESS_ENTRIES = 1 << 16  # rows x points the quick proof of the end test looks at
SCALAR_POINTS = 16  # up to this many points the max rule runs in Python floats (:class:`_Few`)


@dataclass(frozen=True, eq=False)
class GreedyResult:
    """Outcome of the greedy.

    Attributes
    ----------
    dwell : (N,) int
        d_i of the best step.
    peaks : (N,) float
        lambda_i of that step (Eq. 18 cycle time).
    value : float
        Objective of the peaks of the points with W_i > 0 at that step.
    cycle_time : float
        Eq. 18 cycle time (s) of that step.
    best_step : int
        Index of the best step (0: one observation each).
    values : (steps,) float
        Objective at every evaluated step.
    stopped : str
        ``proved`` (safe end condition), ``path-end`` (the rule has no admissible move),
        ``max-depth``, ``max-steps`` or ``trivial`` (no point has W_i > 0).
    table : PeakTable or None
        The peaks of these points for dwell counts up to their capacities (None when trivial): the same
        numbers as :func:`peak_from_samples`, faster.
    """

    dwell: np.ndarray
    peaks: np.ndarray
    value: float
    cycle_time: float
    best_step: int
    values: np.ndarray
    stopped: str
    table: PeakTable | None = field(default=None, repr=False)

    @property
    def steps(self) -> int:
        return int(self.values.size)


def _samples(T: float, rate: float) -> int:
    """``int(ceil_samples(T, rate))`` for one cycle time, in the same arithmetic."""
    x = T * rate
    r = round(x)
    return r if abs(x - r) <= WHOLE_TOL * max(1.0, abs(x)) else math.ceil(x)


def v_min_capacity(region_time: np.ndarray, rate: float) -> np.ndarray:
    """Largest d with d / rate <= ``region_time`` (s, per point) in floating point; int (N,)."""
    t = np.asarray(region_time, dtype=float)
    d = np.floor(t * rate).astype(np.int64)
    d = np.where(d / rate > t, d - 1, d)
    d = np.where((d + 1) / rate <= t, d + 1, d)
    return np.maximum(d, 0)


def dwell_values(W: np.ndarray, V: np.ndarray, cycle: CycleModel, dwell: np.ndarray, reduce: Reduce,
                 gap: str = "corrected", active: np.ndarray | None = None) -> np.ndarray:
    """Objective of the worst-case peaks for a batch of dwell vectors (B, N) (Eq. 18 cycle times); (B,)."""
    d = np.atleast_2d(np.asarray(dwell))
    c = ceil_samples(cycle(d), cycle.rate)
    lam = peak_from_samples(W[None, :], V[None, :], d, c[:, None], cycle.rate, gap)
    act = np.flatnonzero(W > 0) if active is None else active
    return reduce(lam[:, act])


def _least_dwell(table: PeakTable, idx, lo, hi, c, level, none=None):
    """n: what the bisection ``while lo < hi: mid = (lo + hi) // 2; lo, hi = (lo, mid) if lambda(mid, c) < level
    else (mid + 1, hi)`` returns for points ``idx`` (lambda falls with d, so this is the least d in [lo, hi]
    with lambda(d, c) < level); -1 where lambda(hi, c) is not below the level. All arguments broadcast;
    lambda is the table's (clamped), so the answer is that of :func:`peak_from_samples`.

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
    ok = g <= (np.minimum(hi, c) if table.gap == "corrected" else hi)  # clamped: d > c counts as c
    g = np.where(ok, g, lo)
    gm = np.maximum(g - 1, lo)
    if none is None:
        yes, no = table.clear(np.stack([g, gm, hi]), c[None, :], idx[None, :], level)
        none = no[2]
        k = (~(yes[2] | none)).nonzero()[0]
        if k.size:
            none[k] = ~(table(hi[k], c[k], idx[k], clamp=True) < level)
    else:
        yes, no = table.clear(np.stack([g, gm]), c[None, :], idx[None, :], level)
        none = np.broadcast_to(none, (m,))
    sure = ok & yes[0] & ((g == lo) | no[1])
    n = np.where(none, -1, np.where(lo < hi, g, lo))
    rest = (~none & ~sure & (lo < hi)).nonzero()[0]
    if rest.size:
        n[rest] = _bisect(table, idx[rest], lo[rest], hi[rest], c[rest], level)
    return n if len(shape) == 1 else n.reshape(shape)


def _bisect(table: PeakTable, idx, lo, hi, c, level):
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


def _finite_rows(table: PeakTable, act, capa, cs, level) -> np.ndarray:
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


def _hopeless(table: PeakTable, d, cap, act, cycle: CycleModel, best: float) -> bool:
    """A quick proof that no d' >= d has max_i lambda_i < best: some point's floor is already too high.

    With d'_i observations and the growth e = (after - step) W_i after its series, lambda_i is at least
    p+_i + e (the limit d -> infinity of the closed form: the series keeps it at the fixed point p+ of
    G(step) U, then it grows for the gap). The gap is at least the rest of the cycle, rest_i (every other
    term of Eq. 18 at the current dwell; ceil_samples' 1e-9 tolerance is allowed for), so when
    p+_i + rest_i W_i >= best (1 + tol_i) for some i, every table value the exact test would compare
    is >= best too, and it would find no witness either.
    """
    rate = cycle.rate
    own = np.maximum(cycle.crossing, d / rate)
    rest = float(cycle(d)) - own[act]
    if table.gap == "published-2019":
        rest = rest + d[act] / rate - 1.0
    elif table.gap != "corrected":
        return False
    rest = rest - 2e-9 * (np.abs(rest) + cap[act] / rate + 1.0)
    floor = table.p_plus[act] + rest * table.W[act]
    return bool((floor >= best * (1.0 + table.tol[act]) * (1.0 + 1e-12)).any())


def _no_witness(table: PeakTable, d, cap, act, cycle: CycleModel, best: float) -> bool:
    """A proof, from lower bounds only, that no sample count c has a witness (table values), so that the
    exact test below would answer True. False: no proof (the exact test decides).

    For every c from c(d) up to the first c from which some point stays clearly above ``best`` even at its
    capacity, the closed-form thresholds give a dwell count below which every d is clearly above ``best``
    at c (checked with :meth:`PeakTable.clear` at the count just below; where that fails, d itself): a lower
    bound on what the bisection finds there. When even these lower bounds make c(max(d, n)) > c on every
    row, or leave some point with no dwell count at all, no row is a witness, and the exact test (its
    fixed-point steps and its scan alike) finds none either. Only for the corrected gap (thresholds
    that rise by at least one sample per observation).
    """
    if table.gap != "corrected":
        return False
    rate = cycle.rate
    da, capa = d[act], cap[act]
    c0 = _samples(float(cycle(d)), rate)
    dcap = d.copy()
    dcap[act] = capa
    c_max = _samples(float(cycle(dcap)), rate)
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


def _cannot_beat_max(table: PeakTable, d, cap, act, cycle: CycleModel, best: float) -> bool:
    rate = cycle.rate
    if _hopeless(table, d, cap, act, cycle, best) or _no_witness(table, d, cap, act, cycle, best):
        return True
    da, capa = d[act], cap[act]
    # A witness d' >= d with max_i lambda_i < best exists iff some c >= c(d) has n(c) finite and
    # Phi(c) = c(max(d, n(c))) <= c (then max(d, n(c)) is one). n(c) is finite up to c_fin.
    c = _samples(float(cycle(d)), rate)
    for _ in range(3):  # a few fixed-point steps: every witness has c(d') >= c_k
        n = _least_dwell(table, act, da, capa, np.full(act.size, c), best)
        if (n < 0).any():
            return True
        dk = d.copy()
        dk[act] = np.maximum(da, n)
        c_next = _samples(float(cycle(dk)), rate)
        if c_next <= c:
            return False
        c = c_next
    dcap = d.copy()
    dcap[act] = capa
    c_max = _samples(float(cycle(dcap)), rate)
    chunk = max(16, 4096 // max(act.size, 1))
    while c <= c_max:
        cs = np.arange(c, min(c + chunk, c_max + 1))
        finite = _finite_rows(table, act, capa, cs, best)
        rows = cs[finite]
        if rows.size:  # rows with some n_i(c) infinite cannot give a witness
            # entries point by point, rows increasing: sorted searches
            k = act.size
            n = _least_dwell(table, np.repeat(act, rows.size), np.repeat(da, rows.size),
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


def _cannot_beat_budget(table: PeakTable, d, cap, act, cycle: CycleModel, best: float, reduce: Reduce) -> bool:
    rate = cycle.rate
    T = float(cycle(d))
    c0 = int(ceil_samples(T, rate))
    own = np.maximum(cycle.crossing, d / rate)
    rest = (T - own)[act]  # s, cycle time of everything but point i (others at their current dwell)
    da, capa = d[act], cap[act]
    c_hi = int(np.max(capa + np.ceil(rate * rest))) + 1
    if c_hi < c0:
        c_hi = c0

    def upper(cb: np.ndarray) -> np.ndarray:  # most observations point i can have when c <= cb
        u = np.floor(cb[:, None] + _SLACK + 1e-9 * np.maximum(1.0, cb[:, None]) - rate * rest[None, :])
        return np.clip(u.astype(np.int64), da[None, :], capa[None, :])

    blocks = np.array([[c0, c_hi]], dtype=np.int64)
    used = 0
    while blocks.size:
        used += blocks.shape[0]
        if used > _MAX_BLOCKS:
            return False
        a, b = blocks[:, 0], blocks[:, 1]
        lam = table(upper(b.astype(float)), a[:, None], act, clamp=True)
        alive = ~(reduce(lam) >= best)
        if np.any(alive & (a == b)):
            return False
        a, b = a[alive], b[alive]
        mid = (a + b) // 2
        blocks = np.concatenate([np.stack([a, mid], 1), np.stack([mid + 1, b], 1)])
    return True


class _Few:
    """The ``max`` rule for few points (``SCALAR_POINTS``), in Python floats: numpy's cost per call dominates
    arrays this small. Every peak is :meth:`PeakTable.peak` (the table's bits), every sample count that of
    :func:`_samples` on :class:`CycleModel`'s cycle time, and the end test (:meth:`cannot_beat`) answers
    what :func:`_cannot_beat_max` answers, by another route (its docstring).
    """

    def __init__(self, W: np.ndarray, V: np.ndarray, cycle: CycleModel, cap: np.ndarray, act: np.ndarray,
                 table: PeakTable) -> None:
        self.cycle, self.table = cycle, table
        self.rate = rate = cycle.rate
        self.n = W.size
        self.cap_array, self.act_array = cap, act
        self.cap = cap.tolist()
        self.act = act.tolist()
        self.rest = [j for j in range(self.n) if W[j] <= 0]
        self.fv = cycle.free_length / cycle.v_max
        self.cross = cycle.crossing.tolist()
        self.rfv = rate * self.fv
        self.rcross = [rate * x for x in self.cross]
        # closed-form constants (PeakTable._constants, corrected gap), active points only
        self.wr, self.D, self.pp, self.nr2, self.tol = {}, {}, {}, {}, {}
        step = 1.0 / rate
        for i in self.act:
            w, v = float(W[i]), float(V[i])
            sw = step * w
            D = math.sqrt(sw * (sw + 4.0 * v))
            pp = 0.5 * (sw + D)
            self.wr[i], self.D[i], self.pp[i] = w / rate, D, pp
            self.nr2[i] = -2.0 * math.log1p(pp / v)
            self.tol[i] = 1e-12 * (1.0 + 1.0 / math.sqrt(sw / v))
        self._cf = {i: (self.wr[i], self.D[i], self.pp[i], self.nr2[i]) for i in self.act}

    def term(self, j: int, dwell: int) -> float:
        """Point j's term of Eq. 18, max(|F_j| / v_max, d_j / rate) (s)."""
        t = dwell / self.rate
        return self.cross[j] if self.cross[j] > t else t

    def samples(self, d: list[int]) -> int:
        """``_samples(float(cycle(d)), rate)``."""
        rate = self.rate
        return self.samples_of([c if c > k / rate else k / rate for c, k in zip(self.cross, d, strict=True)], d)

    def samples_of(self, terms: list[float], d: list[int]) -> int:
        """:meth:`samples` from the terms of Eq. 18 (:meth:`term`). The sum here is sequential; where another
        order of it (numpy's) could fall on the other side of ceil_samples' tolerance, the model itself is
        asked."""
        rate = self.rate
        x = (self.fv + sum(terms)) * rate
        r = round(x)
        dist, big = abs(x - r), max(1.0, abs(x))
        if abs(dist - WHOLE_TOL * big) <= 1e-11 * big:
            return _samples(float(self.cycle(np.asarray(d))), rate)
        return r if dist <= WHOLE_TOL * big else math.ceil(x)

    def closed(self, i: int, d: int, c: int) -> float:
        """:meth:`PeakTable.closed` (corrected gap) for one point, d <= c."""
        wr, D, pp, nr2 = self._cf[i]
        e = (c - d) * wr
        q = -math.expm1(nr2 * d)
        B = D - e
        C = e * D / q
        t = abs(B) + math.sqrt(B * B + 4.0 * C)
        if t == 0:
            t = 1.0
        return pp + (2.0 * C / t if B > 0 else 0.5 * t)

    def guess(self, i: int, lo: int, c: int, level: float) -> int:
        """About the least d > lo with c < gamma_i(d) (:meth:`PeakTable.thresholds`, corrected gap): the
        iteration d <- floor(c - h(d)) + 1 of the gap h(d) = gamma_i(d) - d (increasing in d, below its
        limit rate (level - p+) / (W / rate)) from that limit; its fixed point is that d. Only a guide."""
        X = level - self.pp[i]
        wr, D, nr2, rate = self.wr[i], self.D[i], self.nr2[i], self.rate
        limit = X / wr * rate
        if not math.isfinite(limit):
            return lo + 1
        g = max(lo + 1, math.floor(c - limit) + 1)
        for _ in range(8):
            h = X * (X + D) / (X + D / -math.expm1(nr2 * g)) / wr * rate
            g_next = max(lo + 1, math.floor(c - h) + 1)
            if g_next == g:
                break
            g = g_next
        return g

    def least(self, i: int, lo: int, hi: int, c: int, level: float) -> int:
        """:func:`_least_dwell` for one point (lo <= c): what the bisection returns, -1 where the peak at hi
        (clamped) is not below the level.

        The closed form, where clear (:meth:`PeakTable.clear`), fixes the bisection's probes: clearly below
        at some d, every probe at or above d goes down; clearly not below at d, every probe at or below d
        goes up. It is asked at lo and around the guess; the bisection then runs with table values only for
        the probes between (near ties with the level: at most two), or entirely when the guess fails.
        """
        table = self.table
        top = min(hi, c)
        f, t = lo, hi + 1  # probes below f go up, probes at or above t (when <= hi) go down
        if lo < hi:
            tol = self.tol[i]
            below, above = level * (1.0 - tol), level * (1.0 + tol)
            v = self.closed(i, lo, c)
            if v < below:
                return lo
            if v >= above:
                f = lo + 1
            if level > self.pp[i]:
                g = self.guess(i, lo, c, level)
                for k in (g, g - 1, g + 1, g - 2):
                    if f <= k < t and k <= top:
                        v = self.closed(i, k, c)
                        if v < below:
                            t = k
                        elif v >= above:
                            f = k + 1
                        if f == t <= hi:
                            return t
        if f > top or (t > hi and not table.peak(i, top, c) < level):
            return -1
        while lo < hi:
            mid = (lo + hi) // 2
            if mid >= t or (mid >= f and table.peak(i, min(mid, c), c) < level):
                hi = mid
            else:
                lo = mid + 1
        return lo

    def cannot_beat(self, d: list[int], best: float) -> bool:
        """What :func:`_cannot_beat_max` answers (corrected gap): no d' >= d within the capacities has every
        lambda_i(d'_i, c(d')) < best.

        A relaxation first rules out all sample counts but an interval. A table value below ``best`` means
        an exact peak below lev_i = best (1 + tol_i) (1 + 1e-12), and the exact peak is at least p+_i + e,
        e = (c - d_i) W_i / rate (:func:`_hopeless`). So a witness d' with sample count c has, for every
        active i, d'_i > c - G_i with G_i = (lev_i - p+_i) rate / W_i (rounded up), hence
        c < capacity_i + G_i; and c >= rate T(d') - tau (ceil_samples' tolerance and rounding), where
        rate T(d') >= S(c) = rate free / v_max + sum_j max(rate |F_j| / v_max, y_j, c - G_j) (the last term
        for active j only) for any lower bound y <= d'. S(c) - c is convex and piecewise linear with slopes
        -1, 0, 1, 2, ... at the sorted b_j = max(rate |F_j| / v_max, y_j) + G_j, so S(c) - c <= tau holds
        on one interval of c (:meth:`_window`).

        On it, the fixed-point iteration of :func:`_cannot_beat_max` decides exactly: c -> c(max(d, n(c)))
        with every witness at or above the next c, a witness as soon as it does not grow, none once some
        n_i(c) is infinite (lambda grows with c) or c leaves the interval. As n(c) grows with c, n(c) is a
        lower bound y for every later row, and the interval shrinks with it after every step.
        """
        act, cap, d = self.act, self.cap, list(d)
        G = {}
        c_end = math.inf
        for i in act:
            X = best * (1.0 + self.tol[i]) * (1.0 + 1e-12) - self.pp[i] * (1.0 - 1e-14)
            if not X > 0:  # p+_i >= best: hopeless
                return True
            G[i] = X / self.wr[i] * (1.0 + 1e-9)
            c_end = min(c_end, cap[i] + G[i])
        if not all(math.isfinite(g) for g in G.values()):  # W_i / rate underflows the closed forms' scale
            return _cannot_beat_max(self.table, np.array(d, dtype=np.int64), self.cap_array, self.act_array,
                                    self.cycle, best)
        last = math.ceil(c_end) - 1
        c = self.samples(d)
        dk = list(d)
        rc = self.rcross
        base = self.rfv + sum([max(rc[j], d[j]) for j in self.rest])  # the inactive points keep their d_j
        while True:
            window = self._window(base, dk, G, c_end)
            if window is None:
                return True
            c = max(c, window[0])
            last = min(last, window[1])
            if c > last:
                return True
            for i in act:
                n = self.least(i, d[i], cap[i], c, best)
                if n < 0:
                    return True
                dk[i] = n
            c_next = self.samples(dk)
            if c_next <= c:
                return False
            c = c_next

    def _window(self, base: float, y: list[int], G: dict[int, float], c_end: float) -> tuple[int, int] | None:
        """The integer c with S(c) - c <= tau (:meth:`cannot_beat`) for the lower bound y, as (first, last);
        None where there is none. ``base``: rate free / v_max and the terms of the inactive points."""
        rc = self.rcross
        ya = [rc[i] if rc[i] > y[i] else y[i] for i in self.act]
        S0 = base + sum(ya)
        b = sorted([v + G[i] for v, i in zip(ya, self.act, strict=True)])
        tau = 1e-8 * max(1.0, c_end, S0) + 1e-6
        if S0 - b[0] > tau:  # the least value of S(c) - c, on [b_1, b_2]
            return None
        c_lo = S0 - tau  # where the slope -1 part reaches tau
        c_hi, P = c_end, b[0]
        for m in range(2, len(b) + 1):  # the slope m - 1 part: S0 - (b_1 + ... + b_m) + (m - 1) c <= tau
            P += b[m - 1]
            r = (P - S0 + tau) / (m - 1)
            if m == len(b) or r <= b[m]:
                c_hi = min(c_hi, r)
                break
        return (math.ceil(c_lo - 1e-9 * max(1.0, abs(c_lo))), math.floor(c_hi + 1e-9 * max(1.0, abs(c_hi))))


def _greedy_few(W: np.ndarray, V: np.ndarray, cycle: CycleModel, cap: np.ndarray, act: np.ndarray,
                table: PeakTable, gap: str, max_depth: int | None, end: str, max_steps: int) -> GreedyResult:
    """:func:`greedy_knockdown` with the ``max`` rule for few points: the same path, in Python floats."""
    few = _Few(W, V, cycle, cap, act, table)
    n, caps, acts, rate = few.n, few.cap, few.act, few.rate
    safe = end == "safe" and max_depth is None
    corrected = gap == "corrected"
    Wl = W.tolist()
    d = [1] * n
    cols = [table.column(i, 1) for i in range(n)]  # U R(d_i - 1): what the lookups gather
    terms = [few.term(j, 1) for j in range(n)]
    values: list[float] = []
    best_val, best = math.inf, None
    stopped = "max-steps"
    wait, next_test = 1, 0
    for step in range(max_steps):
        c = few.samples_of(terms, d)
        if corrected:  # table(d, c), entry by entry (PeakTable.peak); the gap after >= 1 / rate as d_i <= c
            cp1 = c + 1.0
            lam = peaks_of_columns(cols, [(cp1 - k) / rate * w for k, w in zip(d, Wl, strict=True)])
        else:
            after = c / rate
            lam = peaks_of_columns(cols, [after * w for w in Wl])
        a = acts[0]
        val = lam[a]
        for i in acts:
            if lam[i] > val:
                a, val = i, lam[i]
        values.append(val)
        improved = val < best_val
        if improved:
            best_val, best = val, (list(d), lam, step)
        if d[a] >= caps[a]:
            stopped = "path-end"
            break
        if improved:
            wait = 1
        elif safe and step >= next_test:
            if corrected:
                proved = few.cannot_beat(d, best_val)
            else:
                proved = _cannot_beat_max(table, np.array(d, dtype=np.int64), cap, act, cycle, best_val)
            if proved:
                stopped = "proved"
                break
            next_test, wait = step + wait, 2 * wait
        if max_depth is not None and d[a] + 1 >= max_depth:
            stopped = "max-depth"
            break
        d[a] += 1
        cols[a] = table.column(a, d[a])
        terms[a] = few.term(a, d[a])
    assert best is not None
    dw, lam, step = best
    dwell = np.array(dw, dtype=np.int64)
    return GreedyResult(dwell, np.array(lam), best_val, float(cycle(dwell)), step, np.asarray(values), stopped,
                        table)


def greedy_knockdown(
    W: np.ndarray,
    V: np.ndarray,
    cycle: CycleModel,
    capacity: np.ndarray,
    *,
    rule: Rule = "max",
    reduce: Reduce | None = None,
    gap: str = "corrected",
    max_depth: int | None = None,
    end: Literal["safe", "exhaust"] = "safe",
    max_steps: int = 1_000_000,
) -> GreedyResult:
    """Greedy Knockdown dwell counts.

    Parameters
    ----------
    W, V : (N,)
        Process variances per second (diagonal of W) and observation noise variances.
    cycle : CycleModel
        Eq. 18 for the problem (region lengths, free length, rate, v_max).
    capacity : (N,) int
        Most observations each point can get per cycle (its v_min capacity); all must be >= 1.
    rule : {"max", "decrease"}
        Which point gets the next observation (see the module docstring).
    reduce : callable (..., n) -> (...), optional
        Objective of the peaks of the points with W_i > 0 (default: max).
    gap : str
        Gap convention of the bound (:mod:`.bound`).
    max_depth : int, optional
        Stop when the next move would bring some d_i to it, without evaluating that state (the authors'
        code). Replaces the safe end condition.
    end : {"safe", "exhaust"}
        ``safe``: stop as soon as the best value provably cannot improve; ``exhaust``: follow the path
        until the rule has no admissible move (for tests).
    max_steps : int
        Hard limit on the number of steps.
    """
    W = np.asarray(W, dtype=float)
    V = np.asarray(V, dtype=float)
    cap = np.asarray(capacity, dtype=np.int64)
    if np.any(cap < 1):
        raise ValueError("every point needs a capacity of at least one observation")
    if end == "safe" and max_depth is None and gap not in ("corrected", "published-2019"):
        raise ValueError("the safe end condition is proved for the corrected and published-2019 gaps, "
                         f"not {gap!r}; "
                         "give max_depth or end='exhaust'")
    red: Reduce = reduce if reduce is not None else (lambda x: np.max(x, axis=-1))
    rate = cycle.rate
    n = W.size
    act = np.flatnonzero(W > 0)
    d = np.ones(n, dtype=np.int64)
    if act.size == 0:
        T = float(cycle(d))
        lam = peak_from_samples(W, V, d, ceil_samples(T, rate), rate, gap)
        return GreedyResult(d, lam, 0.0, T, 0, np.zeros(1), "trivial")
    table = PeakTable(W, V, rate, gap, cap)
    if (rule == "max" and reduce is None and n <= SCALAR_POINTS and gap in ("corrected", "published-2019")
            and W.min() >= 0):
        return _greedy_few(W, V, cycle, cap, act, table, gap, max_depth, end, max_steps)
    values: list[float] = []
    best_val, best = np.inf, None
    stopped = "max-steps"
    wait, next_test = 1, 0
    for step in range(max_steps):
        T = float(cycle(d))
        c = _samples(T, rate)
        lam = table(d, c)
        val = float(red(lam[act]))
        values.append(val)
        improved = val < best_val
        if improved:
            best_val, best = val, (d.copy(), lam, T, step)
        if rule == "max":
            a = int(act[np.argmax(lam[act])])
            if d[a] >= cap[a]:
                stopped = "path-end"
                break
        else:
            cand = act[d[act] < cap[act]]
            if cand.size == 0:
                stopped = "path-end"
                break
        # Test the end condition only where the path stalls, backing off exponentially after failed tests
        # (skipping a test only delays the stop; it never loses the best value).
        if improved:
            wait = 1
        elif end == "safe" and max_depth is None and step >= next_test:
            proved = (_cannot_beat_max(table, d, cap, act, cycle, best_val) if rule == "max"
                      else _cannot_beat_budget(table, d, cap, act, cycle, best_val, red))
            if proved:
                stopped = "proved"
                break
            next_test, wait = step + wait, 2 * wait
        if rule != "max":
            own = np.maximum(cycle.crossing, d / rate)
            T_new = T - own[cand] + np.maximum(cycle.crossing[cand], (d[cand] + 1) / rate)
            c_new = ceil_samples(T_new, rate)
            uniq, idx = np.unique(c_new, return_inverse=True)
            base = table(d[None, :], uniq[:, None])
            rows = base[idx]
            own_next = table(d[cand] + 1, c_new, cand)
            rows[np.arange(cand.size), cand] = own_next
            a = int(cand[np.argmin(red(rows[:, act]))])
        if max_depth is not None and d[a] + 1 >= max_depth:
            stopped = "max-depth"  # as in the authors' code, the state reaching the depth is not evaluated
            break
        d[a] += 1
    assert best is not None
    dw, lam, T, step = best
    return GreedyResult(dw, lam, best_val, T, step, np.asarray(values), stopped, table)
