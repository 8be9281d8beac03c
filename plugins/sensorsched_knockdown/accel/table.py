"""The accelerator's peak oracle: the bound of :mod:`..bound`, bit for bit, tabulated, and its closed form.

:class:`PeakTable` answers what :class:`..bound.Peaks` answers (the tests demand identical bits) with a
table of the powers instead of repeated squaring per call, and decides most comparisons with a level
from a closed form of the peak. :func:`peak_of_column` and :func:`peaks_of_columns` are the last steps of
a lookup in Python floats, for the greedy with few points (:mod:`.few`).

The matrix arithmetic here is that of :mod:`sensorsched.mobius`, written out entry by entry where the
stacked form would cost time: every product, sum and quotient is the same, in the same order (x + y and
y + x round alike), so the bits are the same.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from sensorsched import mobius

from ..gap import Gap, gap_convention

__all__ = ["PeakTable", "peak_of_column", "peaks_of_columns", "closed_form_constants"]

Column = tuple[float, float, float, float]


def _mul_rescale(x: Column, y: Column) -> Column:
    """rescale(x y) for one pair of Python-float matrices (:func:`mobius.mul`, :func:`mobius.rescale`)."""
    x0, x1, x2, x3 = x
    y0, y1, y2, y3 = y
    m0, m1, m2, m3 = x0 * y0 + x1 * y2, x0 * y1 + x1 * y3, x2 * y0 + x3 * y2, x2 * y1 + x3 * y3
    s = max(max(abs(m0), abs(m1)), max(abs(m2), abs(m3)))
    if not s > 0:
        s = 1.0
    return (m0 / s, m1 / s, m2 / s, m3 / s)


def _root(m0: float, m1: float, m2: float, m3: float) -> float:
    """:func:`mobius.fixed_point` of one Python-float matrix."""
    a = m0 - m3
    r = math.sqrt(a * a + 4.0 * m1 * m2)
    return (a + r) / (2.0 * m2) if a >= 0 else 2.0 * m1 / (r - a)


def peak_of_column(x: Column, aw: float) -> float:
    """The last steps of a :class:`PeakTable` lookup for one entry, in Python floats: G(after W) X rescaled,
    then its fixed point, for the gathered column X = U R and aw = after W (the same operations, so the
    same bits)."""
    x0, x1, x2, x3 = x
    m0 = x0 + aw * x2
    m1 = x1 + aw * x3
    s = max(max(abs(m0), abs(m1)), max(abs(x2), abs(x3)))
    if not s > 0:
        s = 1.0
    return _root(m0 / s, m1 / s, x2 / s, x3 / s)


def peaks_of_columns(cols: list[Column], aws: list[float]) -> list[float]:
    """:func:`peak_of_column` for every pair of ``cols`` and ``aws``, all aw >= 0: every entry is then
    nonnegative (the matrices have nonnegative entries), so the largest absolute entry is the largest one,
    and the loop skips the calls to abs and max (same bits)."""
    out = []
    sqrt = math.sqrt
    for (x0, x1, x2, x3), aw in zip(cols, aws, strict=True):
        m0 = x0 + aw * x2
        m1 = x1 + aw * x3
        s = m0 if m0 > m1 else m1
        t = x2 if x2 > x3 else x3
        if t > s:
            s = t
        if not s > 0:
            s = 1.0
        m0 /= s
        m1 /= s
        m2 = x2 / s
        a = m0 - x3 / s
        r = sqrt(a * a + 4.0 * m1 * m2)
        out.append((a + r) / (2.0 * m2) if a >= 0 else 2.0 * m1 / (r - a))
    return out


def closed_form_constants(sw: Any, V: Any, sqrt: Callable[[Any], Any], log1p: Callable[[Any], Any]
                          ) -> tuple[Any, Any, Any, Any]:
    """D, p+, -2 log1p(p+ / V) and the margin tol of the closed form (:class:`PeakTable`) for step growth
    ``sw`` = step W > 0 and noise ``V``: arrays with ``np.sqrt, np.log1p``, Python floats with
    ``math.sqrt, math.log1p`` (the same formula; the two log1p may differ in the last bit, which the margin
    covers)."""
    D = sqrt(sw * (sw + 4.0 * V))
    pp = 0.5 * (sw + D)
    return D, pp, -2.0 * log1p(pp / V), 1e-12 * (1.0 + 1.0 / sqrt(sw / V))


def _scale(m0: np.ndarray, m1: np.ndarray, m2: np.ndarray, m3: np.ndarray) -> np.ndarray:
    """The largest absolute entry, or 1 where all are 0 (:func:`mobius.rescale`)."""
    s = np.maximum(np.maximum(np.abs(m0), np.abs(m1)), np.maximum(np.abs(m2), np.abs(m3)))
    return np.where(s > 0, s, 1.0)


class PeakTable:
    """Worst-case peaks of a fixed set of points: the numbers of :class:`..bound.Peaks`, bit for bit, fast.

    **Table.** For dwell counts 1 <= d_i <= capacity_i the power that the bound builds by repeated
    squaring (low bits first, every product rescaled) is R(e) = rescale(R(e - 2^k) P_k) for
    2^k <= e < 2^(k+1), with P_k = A^(2^k) rescaled, A = G(step W) U; the table is filled by doubling,
    once per point and power, as far as it is asked for. A lookup is a gather and the few operations of
    G(after W) U R and the fixed point, vectorised over any batch (:meth:`__call__`).

    **Closed form.** The same peak has a closed form without powers (:meth:`closed`). A has the fixed
    points p+ = (s W + D) / 2 > 0 > p- = (s W - D) / 2, D = sqrt(s W (s W + 4 V)), and A^n multiplies
    z = (p - p+) / (p - p-) by k^n, k = (V / (p+ + V))^2. As G(after) U = G(after - step) A, the cycle
    map is p -> A^d(p) + e with e = (after - step) W >= 0, and its fixed point is lambda = p+ + x, x the
    positive root of x^2 + (D - e) x - e D / q = 0 with q = 1 - k^d = -expm1(-2 d log1p(p+ / V)):
    x = 2 C / (B + sqrt(B^2 + 4 C)) for B = D - e > 0, else (sqrt(B^2 + 4 C) - B) / 2, C = e D / q.
    Every term is free of cancellation; it is within a few ulps of the exact value. The rescaled matrix
    product is less accurate when s W / V is small (1 + s W / V loses the digits of s W / V): within
    1e-14 (1 + (s W / V)^(-1/2)) (relative) of the closed form (tests/plugins/test_knockdown_bound.py).
    ``tol`` is 100 times that bound.

    **Comparisons.** The greedy's end condition only compares peaks with a level. :meth:`clear` decides
    such comparisons from the closed form where it is more than ``tol`` away from the level: then the
    table's value lies on the same side, and so does the table's value at every (d', c') whose exact
    peak is not larger (not smaller), since the exact peak falls with d and grows with c. :meth:`below`
    gives exactly ``table(...) < level``, evaluating the table only where the closed form is not clear.

    Parameters
    ----------
    W, V : (N,)
        Process and observation noise variances of the points.
    rate : float
        Sampling rate in Hz.
    gap : str or Gap
        Gap convention (:mod:`..gap`).
    capacity : (N,) int
        Largest dwell count asked for per point (>= 1).
    """

    def __init__(self, W: np.ndarray, V: np.ndarray, rate: float, gap: str | Gap, capacity: np.ndarray) -> None:
        self.W = np.asarray(W, dtype=float)
        self.V = np.asarray(V, dtype=float)
        self.rate = float(rate)
        self.gap = gap_convention(gap)
        self.step = self.gap.step(self.rate)
        self.cap = np.asarray(capacity, dtype=np.int64)
        if np.any(self.cap < 1):
            raise ValueError("capacities must be >= 1")
        self.iv = iv = 1.0 / self.V
        sw = self.step * self.W  # A = G(step W) U = [[1 + sW/V, sW], [1/V, 1]] (mobius.then_grow of update)
        self._powers = [mobius.rescale(np.stack([1.0 + sw * iv, sw, iv, np.ones(sw.shape)]))]
        self.off = np.cumsum(self.cap) - self.cap
        self.size = int(self.cap.sum())
        self._RX: tuple[np.ndarray, np.ndarray] | None = None  # R(e) and U R(e) (:meth:`_arrays`)
        self._filled = 1  # R(e) is known for every e < _filled (and e < capacity)
        self._cap_min = int(self.cap.min())
        self._thresholds: dict[float, np.ndarray] = {}
        self._keys: dict[tuple[float, float], np.ndarray] = {}
        self._columns: dict[tuple[int, int], Column] = {}  # the scalar path's
        self._rs: dict[tuple[int, int], Column] = {}
        self._ps: dict[tuple[int, int], Column] = {}
        self._iv: list[float] = self.iv.tolist()
        self._Wl: list[float] = self.W.tolist()

    @functools.cached_property
    def _constants(self) -> tuple[np.ndarray, np.ndarray]:
        """Closed-form constants per point, rows step W (:meth:`Gap.unit`), D, p+, -2 log1p(p+ / V),
        1 - tol, 1 + tol (one gather serves a batch; a point with W = 0 gets D = 1 and -1, so that its
        peak is 0 without 0 / 0), and tol."""
        pos = self.W > 0
        with np.errstate(divide="ignore"):
            D, pp, nr2, tol = closed_form_constants(self.step * self.W, self.V, np.sqrt, np.log1p)
        tol = np.where(pos, tol, 0.0)
        cf = np.stack([self.gap.unit(self.W, self.rate), np.where(pos, D, 1.0), pp, np.where(pos, nr2, -1.0),
                       1.0 - tol, 1.0 + tol])
        return cf, tol

    @property
    def _cf(self) -> np.ndarray:
        return self._constants[0]

    @property
    def tol(self) -> np.ndarray:
        """Relative margin within which the closed form does not decide a comparison; (N,)."""
        return self._constants[1]

    @property
    def p_plus(self) -> np.ndarray:
        """Fixed point of G(step W) U: the peak under continuous sampling; (N,)."""
        return self._cf[2]

    # --- the table ------------------------------------------------------------------------------------
    def _power(self, k: int) -> np.ndarray:
        while len(self._powers) <= k:
            p = self._powers[-1]
            self._powers.append(mobius.rescale(mobius.mul(p, p)))
        return self._powers[k]

    def _arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The table, flat (index ``off[i] + e``): R(e) and X = U R(e), what the lookups gather; made on first
        use (the greedy with few points needs neither)."""
        if self._RX is None:
            R = np.empty((4, self.size))
            R[:, self.off] = np.array([1.0, 0.0, 0.0, 1.0])[:, None]
            X = np.empty((4, self.size))
            X[:, self.off] = mobius.then_update(R[:, self.off], self.iv)
            self._RX = (R, X)
        return self._RX

    @property
    def X(self) -> np.ndarray:
        """U R(e) for e below the filled part, flat like the table."""
        return self._arrays()[1]

    def _extend(self, e_max: int) -> None:
        while self._filled <= e_max:
            R, X = self._arrays()
            h = self._filled
            p = self._power(h.bit_length() - 1)
            if self._cap_min >= 2 * h:  # every point takes the whole block: (N, h) indices
                src = self.off[:, None] + np.arange(h)
                p, iv = p[:, :, None], self.iv[:, None]
            else:
                m = np.clip(self.cap - h, 0, h)
                rows = np.flatnonzero(m)
                cnt = m[rows]
                rep = np.repeat(rows, cnt)
                src = self.off[rep] + (np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt))
                p, iv = p[:, rep], self.iv[rep]
            r = mobius.rescale(mobius.mul(R[:, src], p))
            R[:, src + h] = r
            X[:, src + h] = mobius.then_update(r, iv)
            self._filled = 2 * h

    def clamp(self, dwell: np.ndarray, samples: np.ndarray) -> np.ndarray:
        """The dwell counts the bound uses with ``clamp=True`` (:meth:`Gap.clamp`)."""
        return self.gap.clamp(dwell, samples, self.rate)

    def __call__(self, dwell: np.ndarray, samples: np.ndarray | int, idx: np.ndarray | None = None, *,
                 clamp: bool = False) -> np.ndarray:
        """lambda of points ``idx`` (default all) for ``dwell`` and ``samples`` (broadcast together).

        Equal to ``peak_from_samples(W[idx], V[idx], dwell, samples, rate, gap, clamp=clamp)``.
        """
        d = np.asarray(dwell)
        c = np.asarray(samples)
        if clamp:
            d = self.clamp(d, c)
        di = d if d.dtype.kind in "iu" else np.rint(d).astype(np.int64)
        if di.size:
            lo, hi = int(di.min()), int(di.max())
            if lo < 1 or (hi > self._cap_min and (di > (self.cap if idx is None else self.cap[idx])).any()):
                raise ValueError("dwell counts must be >= 1 and within the capacities of the table")
            self._extend(hi - 1)
        off = self.off if idx is None else self.off[idx]
        W = self.W if idx is None else self.W[idx]
        x0, x1, x2, x3 = np.take(self.X, off + di - 1, axis=1)
        aw = self.gap.after(c.astype(float), d, self.rate) * W
        # G(after W) X, rescaled (mobius.then_grow, mobius.rescale), then mobius.fixed_point
        m0 = x0 + aw * x2
        m1 = x1 + aw * x3
        s = _scale(m0, m1, x2, x3)
        m0 /= s
        m1 /= s
        m2 = x2 / s
        a = m0 - x3 / s
        root = np.sqrt(a * a + 4.0 * m1 * m2)
        lam = (a + root) / (2.0 * m2)
        if (a < 0).any():  # only where after < step (not a real schedule): the other form of the root
            with np.errstate(divide="ignore", invalid="ignore"):
                lam = np.where(a >= 0, lam, 2.0 * m1 / (root - a))
        return lam

    def after_moves(self, dwell: np.ndarray, movers: np.ndarray, samples: np.ndarray) -> np.ndarray:
        """Row k: the peaks of all points for ``dwell`` with one more observation of ``movers[k]``, at
        ``samples[k]``; (len(movers), N). One lookup per distinct sample count and one per mover."""
        uniq, inv = np.unique(samples, return_inverse=True)
        rows = self(dwell[None, :], uniq[:, None])[inv]
        rows[np.arange(movers.size), movers] = self(dwell[movers] + 1, samples, movers)
        return rows

    # --- one entry at a time, in Python floats -----------------------------------------------------------
    def column(self, i: int, dwell: int) -> Column:
        """(x11, x12, x21, x22) of U R(dwell - 1) of point ``i``, what a lookup of that dwell count gathers, as
        Python floats (1 <= dwell <= capacity_i, not checked). Where the table is not filled that far, R is
        built by the table's own recursion, entry by entry, without filling it: the same bits."""
        key = (i, dwell - 1)
        col = self._columns.get(key)
        if col is None:
            r0, r1, r2, r3 = self._r(i, dwell - 1)
            iv = self._iv[i]
            col = self._columns[key] = (r0, r1, r2 + r0 * iv, r3 + r1 * iv)  # mobius.then_update
        return col

    def _r(self, i: int, e: int) -> Column:
        """R(e) of point i: rescale(R(e - 2^k) P_k), 2^k <= e < 2^(k+1), as in :meth:`_extend`."""
        key = (i, e)
        r = self._rs.get(key)
        if r is None:
            if e == 0:
                r = (1.0, 0.0, 0.0, 1.0)
            elif e < self._filled:
                r0, r1, r2, r3 = self._arrays()[0][:, int(self.off[i]) + e].tolist()
                r = (r0, r1, r2, r3)
            else:
                k = e.bit_length() - 1
                r = _mul_rescale(self._r(i, e - (1 << k)), self._p(i, k))
            self._rs[key] = r
        return r

    def _p(self, i: int, k: int) -> Column:
        """P_k = A^(2^k) of point i, rescaled, as :meth:`_power`."""
        key = (i, k)
        p = self._ps.get(key)
        if p is None:
            if k < len(self._powers):
                p0, p1, p2, p3 = self._powers[k][:, i].tolist()
                p = (p0, p1, p2, p3)
            else:
                q = self._p(i, k - 1)
                p = _mul_rescale(q, q)
            self._ps[key] = p
        return p

    def peak(self, i: int, dwell: int, samples: int) -> float:
        """``self(dwell, samples, i)`` for one point, in Python float arithmetic: the same operations in the
        same order, so the same bits, without numpy's per-call cost. ``dwell`` (not clamped) must be within
        the capacity and leave a gap that is not negative; Python ints."""
        return peak_of_column(self.column(i, dwell), self.gap.after(samples, dwell, self.rate) * self._Wl[i])

    # --- the closed form ------------------------------------------------------------------------------
    def _closed(self, d: np.ndarray, c: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Closed-form peak for (clamped) dwell d, sample count c and the gathered constants p."""
        wr, D, pp, nr2 = p[0], p[1], p[2], p[3]
        e = self.gap.excess(c, d, self.rate) * wr  # (after - step) W
        q = -np.expm1(nr2 * d)
        B = D - e
        C = e * D / q
        with np.errstate(invalid="ignore"):  # nan where e < 0 (after < step: not a real schedule)
            t = np.abs(B) + np.sqrt(B * B + 4.0 * C)
        t = t + (t == 0)
        lam = pp + np.where(B > 0, 2.0 * C / t, 0.5 * t)
        return np.where(e >= 0, lam, np.nan)

    def closed(self, dwell: np.ndarray, samples: np.ndarray | int, idx: np.ndarray | None = None, *,
               clamp: bool = False) -> np.ndarray:
        """The peak in closed form (class docstring); nan where after < step (not a real schedule)."""
        d = np.asarray(dwell)
        c = np.asarray(samples)
        if clamp:
            d = self.clamp(d, c)
        return self._closed(d, c, self._cf if idx is None else self._cf[:, idx])

    def thresholds(self, level: float) -> np.ndarray:
        """gamma_i(d), flat like the table (index ``off[i] + d - 1``): for d <= c the exact peak is below
        ``level`` exactly when c < gamma_i(d) (+inf for W_i = 0, -inf where level <= p+).

        With X = level - p+ > 0 the peak is below the level exactly when e < X (X + D) / (X + D / q(d))
        (e, D, q as in the class docstring), a bound on c (:meth:`Gap.samples_at`). A guide for searches:
        callers check what it gives with :meth:`clear`. The last few levels are cached.
        """
        if level not in self._thresholds:
            if len(self._thresholds) >= 4:
                self._thresholds.pop(next(iter(self._thresholds)))
            i = np.repeat(np.arange(self.W.size), self.cap)
            d = (np.arange(self.size) - self.off[i] + 1).astype(float)
            wr, D, pp, nr2 = self._cf[:4, i]
            q = -np.expm1(nr2 * d)
            X = level - pp
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                g = X * (X + D) / (X + D / q) / wr  # the largest excess (after - step) / step below the level
            gamma = np.where(X > 0, self.gap.samples_at(g, d, self.rate), -np.inf)
            self._thresholds[level] = np.where(self.W[i] > 0, gamma, np.inf)
        return self._thresholds[level]

    def first_below(self, idx: np.ndarray, samples: np.ndarray, level: float) -> np.ndarray:
        """Least d >= 1 with samples < gamma_i(d) for point idx (the closed-form answer to "least dwell
        below the level"); capacity_i + 1 where there is none. 1-D arrays of equal length."""
        top = int(samples.max()) if samples.size else 0
        big = next((b for (lv, b) in self._keys if lv == level and b > top + 1), None)
        if big is None:
            if len(self._keys) >= 4:
                self._keys.pop(next(iter(self._keys)))
            big = float(2 ** (top + 2).bit_length())  # above every sample count asked for
            i = np.repeat(np.arange(self.W.size), self.cap)
            self._keys[(level, big)] = i * big + np.clip(self.thresholds(level), -0.5, big - 1.0)  # sorted
        pos = self._keys[(level, big)].searchsorted(idx * big + samples, side="right")
        return pos - self.off[idx] + 1

    def clear(self, dwell: np.ndarray, samples: np.ndarray, idx: np.ndarray, level: float
              ) -> tuple[np.ndarray, np.ndarray]:
        """(below, above): where the table's peak (clamped) is certainly < ``level``, certainly >= it.

        Decided from the closed form with the margin ``tol``; see the class docstring for why the answer
        carries over to every dwell count and sample count with a smaller (larger) exact peak.
        """
        d = self.clamp(dwell, samples)
        p = self._cf[:, idx]
        lam = self._closed(d, samples, p)
        return lam < level * p[4], lam >= level * p[5]

    def below(self, dwell: np.ndarray, samples: np.ndarray, idx: np.ndarray, level: float) -> np.ndarray:
        """Exactly ``self(dwell, samples, idx, clamp=True) < level`` (1-D arrays of equal length)."""
        yes, no = self.clear(dwell, samples, idx, level)
        k = (~(yes | no)).nonzero()[0]
        if k.size:
            yes[k] = self(dwell[k], samples[k], idx[k], clamp=True) < level
        return yes
