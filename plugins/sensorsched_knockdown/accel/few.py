"""Greedy Knockdown for few points, in Python floats: the same path as :func:`..greedy.knockdown`, faster.

Up to :data:`SCALAR_POINTS` points (the paper's N <= 8) with the ``max`` rule, numpy's cost per call
dominates arrays this small, so the path runs on Python floats: every peak is the table's
(:meth:`.table.PeakTable.peak`, the same bits), every sample count that of
:func:`..cycle.samples_per_cycle` on the Eq. 18 cycle time, and the end test gives the answer of
:func:`..end.cannot_beat_max` by another route (:meth:`FewPoints.cannot_beat`): a relaxation
(lambda_i >= p+_i + (c - d_i) W_i / rate) first confines a witness to an interval of sample counts, on
which the fixed-point iteration then decides exactly; n_i(c) comes from the closed form, with the table
consulted only at near ties.
"""

from __future__ import annotations

import math

import numpy as np

from sensorsched.profile import WHOLE_TOL

from ..cycle import CycleModel, samples_per_cycle
from ..end import EndCondition, end_condition
from ..gap import Gap
from ..greedy import GreedyResult
from .end import cannot_beat_max
from .table import PeakTable, closed_form_constants, peaks_of_columns

__all__ = ["SCALAR_POINTS", "FewPoints", "greedy_few"]

SCALAR_POINTS = 16  # up to this many points the max rule runs in Python floats


class FewPoints:
    """Eq. 18, the closed form of the peaks and the ``max`` rule's end test for few points, in Python floats.

    Every sample count is that of :func:`..cycle.samples_per_cycle` on :class:`CycleModel`'s cycle time,
    and :meth:`cannot_beat` answers what :func:`.end.cannot_beat_max` answers (corrected gap). The
    closed-form constants are the table's (:func:`.table.closed_form_constants`), in Python floats.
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
        # the table's closed-form constants (PeakTable._constants), active points only, in Python floats
        self.wr, self.D, self.pp, self.nr2, self.tol = {}, {}, {}, {}, {}
        gap, step = table.gap, table.step
        for i in self.act:
            w, v = float(W[i]), float(V[i])
            self.wr[i] = gap.unit(w, rate)
            self.D[i], self.pp[i], self.nr2[i], self.tol[i] = closed_form_constants(step * w, v, math.sqrt,
                                                                                   math.log1p)
        self._cf = {i: (self.wr[i], self.D[i], self.pp[i], self.nr2[i]) for i in self.act}

    def term(self, j: int, dwell: int) -> float:
        """Point j's term of Eq. 18, max(|F_j| / v_max, d_j / rate) (s)."""
        t = dwell / self.rate
        return self.cross[j] if self.cross[j] > t else t

    def samples(self, d: list[int]) -> int:
        """``samples_per_cycle(float(cycle(d)), rate)``."""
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
            return samples_per_cycle(float(self.cycle(np.asarray(d))), rate)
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
        """:func:`.end.least_dwell` for one point (lo <= c): what the bisection returns, -1 where the peak at hi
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
        """What :func:`.end.cannot_beat_max` answers (corrected gap): no d' >= d within the capacities has every
        lambda_i(d'_i, c(d')) < best.

        A relaxation first rules out all sample counts but an interval. A table value below ``best`` means
        an exact peak below lev_i = best (1 + tol_i) (1 + 1e-12), and the exact peak is at least p+_i + e,
        e = (c - d_i) W_i / rate (:func:`.end.hopeless`). So a witness d' with sample count c has, for every
        active i, d'_i > c - G_i with G_i = (lev_i - p+_i) rate / W_i (rounded up), hence
        c < capacity_i + G_i; and c >= rate T(d') - tau (ceil_samples' tolerance and rounding), where
        rate T(d') >= S(c) = rate free / v_max + sum_j max(rate |F_j| / v_max, y_j, c - G_j) (the last term
        for active j only) for any lower bound y <= d'. S(c) - c is convex and piecewise linear with slopes
        -1, 0, 1, 2, ... at the sorted b_j = max(rate |F_j| / v_max, y_j) + G_j, so S(c) - c <= tau holds
        on one interval of c (:meth:`_window`).

        On it, the fixed-point iteration of :func:`.end.cannot_beat_max` decides exactly: c -> c(max(d, n(c)))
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
            return cannot_beat_max(self.table, np.array(d, dtype=np.int64), self.cap_array, self.act_array,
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


def greedy_few(table: PeakTable, cycle: CycleModel, cap: np.ndarray, act: np.ndarray, gap: Gap, end: str,
               max_depth: int | None, max_steps: int) -> GreedyResult:
    """:func:`..greedy.knockdown` with the ``max`` rule (objective max) on ``table``'s points, in Python floats.

    The same steps as the readable loop: Eq. 18 from its terms, the peaks entry by entry, the first
    largest peak, the end condition (:mod:`..end`) with :meth:`FewPoints.cannot_beat` as the safe test
    where the gap fills the cycle (else :func:`.end.cannot_beat_max` on the table).
    """
    few = FewPoints(table.W, table.V, cycle, cap, act, table)
    n, caps, acts, rate = few.n, few.cap, few.act, few.rate
    if gap.fills_cycle:
        stop: EndCondition = end_condition(end, max_depth, few.cannot_beat)
    else:
        stop = end_condition(end, max_depth, lambda d, best: cannot_beat_max(
            table, np.array(d, dtype=np.int64), cap, act, cycle, best))
    after = gap.after
    Wl = table.W.tolist()
    d = [1] * n
    cols = [table.column(i, 1) for i in range(n)]  # U R(d_i - 1): what the lookups gather
    terms = [few.term(j, 1) for j in range(n)]
    values: list[float] = []
    best_val, best = math.inf, None
    stopped = "max-steps"
    for step in range(max_steps):
        c = few.samples_of(terms, d)
        lam = peaks_of_columns(cols, [after(c, k, rate) * w for k, w in zip(d, Wl, strict=True)])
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
        reason = stop(step, d, a, improved, best_val)
        if reason is not None:
            stopped = reason
            break
        d[a] += 1
        cols[a] = table.column(a, d[a])
        terms[a] = few.term(a, d[a])
    assert best is not None
    dw, lam, step = best
    dwell = np.array(dw, dtype=np.int64)
    return GreedyResult(dwell, np.array(lam), best_val, float(cycle(dwell)), step, np.asarray(values), stopped,
                        table)
