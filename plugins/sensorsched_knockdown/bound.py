"""The worst-case steady-state peak of each point (Lemma 3 and Eq. 17, corrected), in closed form.

For a point with variance growth W_i per second, noise V_i and d_i >= 1 consecutive observations per
cycle, write u(p) = p V_i / (p + V_i) for the update and g_s(p) = p + s W_i for s seconds of growth. The
peak lambda_i, just before the first observation of a series, is the fixed point of the cycle map

    lambda = g_after( u( (g_step o u)^(d_i - 1) (lambda) ) )           (u acts first)

with, for the default ``corrected`` gap convention, step = 1 / rate and after = T_wc =
(ceil(T rate) + 1 - d_i) / rate, T the cycle time the schedule actually has (ceil with a 1e-9 tolerance,
:func:`sensorsched.ceil_samples`).

Each map is a Mobius transformation, a 2x2 matrix up to scale: u = [[1, 0], [1/V, 1]] and
g_s = [[1, s W], [0, 1]] (both of determinant one). The cycle matrix is M = G(after) U (G(step) U)^(d-1);
the power is taken by repeated squaring and every product is rescaled to unit largest entry (a Mobius
map does not change when its matrix is scaled), so nothing overflows for d in the hundreds or large
W / V. The fixed point is the positive root of m21 x^2 + (m22 - m11) x - m12 = 0,

    lambda = ((m11 - m22) + sqrt((m11 - m22)^2 + 4 m12 m21)) / (2 m21),

free of cancellation because m11 - m22 >= 0; it is 0 when W_i = 0.

:class:`PeakTable` gives the same numbers, bit for bit, for a fixed set of points at a fraction of the
cost (the powers tabulated once), and decides most comparisons with a level from a closed form of the
peak without powers; the greedy (:mod:`.greedy`) uses it. :meth:`PeakTable.peak` gives one entry in Python
floats, again the same bits, for the greedy's path with few points.

Gap conventions (``gap``), for reproducing the published figures:

``corrected`` (default)
    step = 1 / rate, after = (ceil(T rate) + 1 - d) / rate. Tight and valid.
``published-2019``
    The authors' oldest code: step = 1 s (growth W_i, not W_i / rate, between observations of a series)
    and after = ceil(T rate) / rate whatever d is. Valid but loose for d >= 2 (and identical in step to
    ``corrected`` at 1 Hz).
``published-2020``
    Later commits, literally: step = 1 s and after = ceil(T rate) / rate - d (seconds minus a count);
    at 1 Hz that is (ceil(T rate) - d) / rate, one sampling period short, so simulated peaks can exceed
    it. Only for the investigation of the published figures; not a bound.
"""

from __future__ import annotations

import functools
import math
from typing import Literal

import numpy as np

from sensorsched import ceil_samples

__all__ = ["GapConvention", "GAP_CONVENTIONS", "gap_times", "peak_from_samples", "worst_case_peak",
           "iterate_peak", "cycle_matrix", "PeakTable"]

GapConvention = Literal["corrected", "published-2019", "published-2020"]
GAP_CONVENTIONS: tuple[str, ...] = ("corrected", "published-2019", "published-2020")

_Mat = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def gap_times(samples: np.ndarray, dwell: np.ndarray, rate: float,
              gap: str = "corrected") -> tuple[np.ndarray, np.ndarray]:
    """Growth times (s) of the cycle map: between observations of a series, and after its last one.

    Parameters
    ----------
    samples : int array, any shape broadcasting with ``dwell``
        ceil(T rate), the most sampling periods between first observations of consecutive series.
    dwell : int array
        d_i >= 1, observations per series.
    rate : float
        Sampling rate in Hz.
    gap : {"corrected", "published-2019", "published-2020"}
        See the module docstring.

    Returns
    -------
    step, after : float arrays of the broadcast shape, in s.
    """
    c = np.asarray(samples, dtype=float)
    d = np.asarray(dwell, dtype=float)
    c, d = np.broadcast_arrays(c, d)
    if gap == "corrected":
        return np.full(c.shape, 1.0 / rate), (c + 1.0 - d) / rate
    if gap == "published-2019":
        return np.ones(c.shape), c / rate
    if gap == "published-2020":
        return np.ones(c.shape), c / rate - d
    raise ValueError(f"unknown gap convention {gap!r}; choose one of {', '.join(GAP_CONVENTIONS)}")


# A 2x2 matrix is stacked as (m11, m12, m21, m22) on axis 0 (shape (4, ...)). The elementwise operations
# below are exactly those of the scalar formulas (x_11 y_11 + x_12 y_21, ...; rescale by the largest
# absolute entry), so the stacked and the scalar arithmetic give the same bits.
_L1, _R1, _L2, _R2 = [0, 0, 2, 2], [0, 1, 0, 1], [1, 1, 3, 3], [2, 3, 2, 3]


def _mul(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Stacked 2x2 product x y: (x11 y11 + x12 y21, x11 y12 + x12 y22, x21 y11 + x22 y21, x21 y12 + x22 y22)."""
    return x[_L1] * y[_R1] + x[_L2] * y[_R2]


def _scale(m0, m1, m2, m3):
    """The largest absolute entry, or 1 where all are 0."""
    s = np.maximum(np.maximum(np.abs(m0), np.abs(m1)), np.maximum(np.abs(m2), np.abs(m3)))
    return np.where(s > 0, s, 1.0)


def _rescale(x: np.ndarray) -> np.ndarray:
    return x / _scale(x[0], x[1], x[2], x[3])


def _mul_rescale(x: tuple[float, float, float, float], y: tuple[float, float, float, float]
                 ) -> tuple[float, float, float, float]:
    """rescale(x y) for one pair of Python-float matrices: the operations of :func:`_mul` and :func:`_rescale`."""
    x0, x1, x2, x3 = x
    y0, y1, y2, y3 = y
    m0, m1, m2, m3 = x0 * y0 + x1 * y2, x0 * y1 + x1 * y3, x2 * y0 + x3 * y2, x2 * y1 + x3 * y3
    s = max(max(abs(m0), abs(m1)), max(abs(m2), abs(m3)))
    if not s > 0:
        s = 1.0
    return (m0 / s, m1 / s, m2 / s, m3 / s)


def peak_of_column(x: tuple[float, float, float, float], aw: float) -> float:
    """The last steps of a :class:`PeakTable` lookup for one entry, in Python floats: G(after) X rescaled,
    then its fixed point, for the gathered column X = U R and aw = after * W (the same operations, so the
    same bits)."""
    x0, x1, x2, x3 = x
    m0 = x0 + aw * x2
    m1 = x1 + aw * x3
    s = max(max(abs(m0), abs(m1)), max(abs(x2), abs(x3)))
    if not s > 0:
        s = 1.0
    m0 /= s
    m1 /= s
    m2 = x2 / s
    m3 = x3 / s
    diff = m0 - m3
    if not diff > 0.0:  # np.maximum(diff, 0.0)
        diff = 0.0
    return (diff + math.sqrt(diff * diff + 4.0 * m1 * m2)) / (2.0 * m2)


def peaks_of_columns(cols: list[tuple[float, float, float, float]], aws: list[float]) -> list[float]:
    """:func:`peak_of_column` for every pair of ``cols`` and ``aws``, all aw >= 0: every entry is then
    nonnegative (the matrices have nonnegative entries), so the largest absolute entry is the largest one,
    and the loop skips the calls to abs and max (same bits)."""
    out = []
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
        m3 = x3 / s
        diff = m0 - m3
        if not diff > 0.0:
            diff = 0.0
        out.append((diff + math.sqrt(diff * diff + 4.0 * m1 * m2)) / (2.0 * m2))
    return out


def _finish(r: np.ndarray, iv: np.ndarray, after: np.ndarray, W: np.ndarray) -> np.ndarray:
    """G(after) U R for a stacked R (U R is :func:`_apply_update`), rescaled."""
    return _apply_growth(_apply_update(r, iv), after * W)


def _apply_update(r: np.ndarray, iv: np.ndarray) -> np.ndarray:
    """U R = [[r11, r12], [r11 / V + r21, r12 / V + r22]] (iv = 1 / V)."""
    x = r.copy()
    x[2:4] = r[0:2] * iv + r[2:4]
    return x


def _apply_growth(x: np.ndarray, aw: np.ndarray) -> np.ndarray:
    """G(after) X = [[x11 + aW x21, x12 + aW x22], [x21, x22]] (aw = after W), rescaled."""
    shape = np.broadcast_shapes(x.shape[1:], np.shape(aw))
    m = np.empty((4,) + shape)
    m[...] = x
    m[0:2] += aw * x[2:4]
    return _rescale(m)


def _fixed_point(m: np.ndarray) -> np.ndarray:
    """Positive root of m21 x^2 + (m22 - m11) x - m12 = 0, without cancellation."""
    diff = np.maximum(m[0] - m[3], 0.0)
    return (diff + np.sqrt(diff * diff + 4.0 * m[1] * m[2])) / (2.0 * m[2])


def _step_matrix(W: np.ndarray, V: np.ndarray, step: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """A = G(step) U = [[1 + sW/V, sW], [1/V, 1]], rescaled, and 1 / V."""
    iv = 1.0 / V
    sw = step * W
    return _rescale(np.stack([1.0 + sw * iv, sw, iv, np.ones(np.shape(sw))])), iv


def cycle_matrix(W: np.ndarray, V: np.ndarray, dwell: np.ndarray, step: np.ndarray,
                 after: np.ndarray) -> _Mat:
    """Entries (m11, m12, m21, m22) of M = G(after) U (G(step) U)^(d - 1), rescaled; broadcast shape."""
    arrays = (np.asarray(a, dtype=float) for a in (W, V, dwell, step, after))
    W, V, d, step, after = np.broadcast_arrays(*arrays)
    power, iv = _step_matrix(W, V, step)
    result = np.stack([np.ones(W.shape), np.zeros(W.shape), np.zeros(W.shape), np.ones(W.shape)])
    e = np.rint(d).astype(np.int64) - 1
    if np.any(e < 0):
        raise ValueError("dwell counts must be >= 1")
    while np.any(e > 0):
        odd = (e & 1).astype(bool)
        if odd.any():
            result = np.where(odd, _rescale(_mul(result, power)), result)
        e = e >> 1
        if np.any(e > 0):
            power = _rescale(_mul(power, power))
    m = _finish(result, iv, after, W)
    return (m[0], m[1], m[2], m[3])


class PeakTable:
    """Worst-case peaks of a fixed set of points: the numbers of :func:`peak_from_samples`, bit for bit, fast.

    **Table.** For dwell counts 1 <= d_i <= capacity_i the power that :func:`cycle_matrix` builds by
    repeated squaring (low bits first, every product rescaled) is R(e) = rescale(R(e - 2^k) P_k) for
    2^k <= e < 2^(k+1), with P_k = A^(2^k) rescaled; the table is filled by doubling, once per point and
    power, as far as it is asked for. A lookup is a gather and the few operations of G(after) U R and the
    fixed point, vectorised over any batch (:meth:`__call__`).

    **Closed form.** The same peak has a closed form without powers (:meth:`closed`). A = G(step) U has
    the fixed points p+ = (s W + D) / 2 > 0 > p- = (s W - D) / 2, D = sqrt(s W (s W + 4 V)), and A^n
    multiplies z = (p - p+) / (p - p-) by k^n, k = (V / (p+ + V))^2. As G(after) U = G(after - step) A,
    the cycle map is p -> A^d(p) + e with e = (after - step) W >= 0, and its fixed point is
    lambda = p+ + x, x the positive root of x^2 + (D - e) x - e D / q = 0 with
    q = 1 - k^d = -expm1(-2 d log1p(p+ / V)): x = 2 C / (B + sqrt(B^2 + 4 C)) for B = D - e > 0, else
    (sqrt(B^2 + 4 C) - B) / 2, C = e D / q. Every term is free of cancellation; it is within a few ulps
    of the exact value. The rescaled matrix product is less accurate when s W / V is small (1 + s W / V
    loses the digits of s W / V): within 1e-14 (1 + (s W / V)^(-1/2)) (relative) of the closed form
    (tests/plugins/test_knockdown_bound.py). ``tol`` is 100 times that bound.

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
    gap : str
        Gap convention (module docstring).
    capacity : (N,) int
        Largest dwell count asked for per point (>= 1).
    """

    def __init__(self, W: np.ndarray, V: np.ndarray, rate: float, gap: str, capacity: np.ndarray) -> None:
        self.W = np.asarray(W, dtype=float)
        self.V = np.asarray(V, dtype=float)
        self.rate = float(rate)
        self.gap = gap
        if gap not in GAP_CONVENTIONS:
            raise ValueError(f"unknown gap convention {gap!r}; choose one of {', '.join(GAP_CONVENTIONS)}")
        self.step = 1.0 / self.rate if gap == "corrected" else 1.0  # as gap_times
        self.cap = np.asarray(capacity, dtype=np.int64)
        if np.any(self.cap < 1):
            raise ValueError("capacities must be >= 1")
        power, self.iv = _step_matrix(self.W, self.V, self.step)
        self._powers = [power]
        self.off = np.cumsum(self.cap) - self.cap
        self.size = int(self.cap.sum())
        self._RX: tuple[np.ndarray, np.ndarray] | None = None  # R(e) and U R(e) (:meth:`_arrays`)
        self._filled = 1  # R(e) is known for every e < _filled (and e < capacity)
        self._cap_min = int(self.cap.min())
        self._thresholds: dict[float, np.ndarray] = {}
        self._keys: dict[tuple[float, float], np.ndarray] = {}
        self._columns: dict[tuple[int, int], tuple[float, float, float, float]] = {}  # the scalar path's
        self._rs: dict[tuple[int, int], tuple[float, float, float, float]] = {}
        self._ps: dict[tuple[int, int], tuple[float, float, float, float]] = {}
        self._iv: list[float] = self.iv.tolist()
        self._Wl: list[float] = self.W.tolist()

    @functools.cached_property
    def _constants(self) -> tuple[np.ndarray, np.ndarray]:
        """Closed-form constants per point, rows W (/ rate for ``corrected``), D, p+, -2 log1p(p+ / V),
        1 - tol, 1 + tol (one gather serves a batch; a point with W = 0 gets D = 1 and -1, so that its
        peak is 0 without 0 / 0), and tol."""
        sw = self.step * self.W
        pos = self.W > 0
        D = np.sqrt(sw * (sw + 4.0 * self.V))
        pp = 0.5 * (sw + D)
        with np.errstate(divide="ignore"):
            tol = np.where(pos, 1e-12 * (1.0 + 1.0 / np.sqrt(sw / self.V)), 0.0)
        cf = np.stack([self.W / self.rate if self.gap == "corrected" else self.W, np.where(pos, D, 1.0), pp,
                       np.where(pos, -2.0 * np.log1p(pp / self.V), -1.0), 1.0 - tol, 1.0 + tol])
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
        """Fixed point of G(step) U: the peak under continuous sampling; (N,)."""
        return self._cf[2]

    # --- the table ------------------------------------------------------------------------------------
    def _power(self, k: int) -> np.ndarray:
        while len(self._powers) <= k:
            p = self._powers[-1]
            self._powers.append(_rescale(_mul(p, p)))
        return self._powers[k]

    def _arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The table, flat (index ``off[i] + e``): R(e) and X = U R(e), what the lookups gather; made on first
        use (the greedy with few points needs neither)."""
        if self._RX is None:
            R = np.empty((4, self.size))
            R[:, self.off] = np.array([1.0, 0.0, 0.0, 1.0])[:, None]
            X = np.empty((4, self.size))
            X[:, self.off] = _apply_update(R[:, self.off], self.iv)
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
            r = _rescale(_mul(R[:, src], p))
            R[:, src + h] = r
            X[:, src + h] = _apply_update(r, iv)
            self._filled = 2 * h

    def clamp(self, dwell: np.ndarray, samples: np.ndarray) -> np.ndarray:
        """The dwell counts :func:`peak_from_samples` uses with ``clamp=True``."""
        if self.gap == "corrected":
            return np.minimum(dwell, samples)
        if self.gap == "published-2020":
            return np.minimum(dwell, np.floor(np.asarray(samples) / self.rate))
        return dwell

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
        cf = c.astype(float)
        if self.gap == "corrected":  # the arithmetic of gap_times
            after = (cf + 1.0 - d) / self.rate
        elif self.gap == "published-2019":
            after = cf / self.rate
        else:
            after = cf / self.rate - d
        aw = after * W
        # G(after) X (as _apply_growth), rescaled, then the fixed point (as _fixed_point)
        m0 = x0 + aw * x2
        m1 = x1 + aw * x3
        s = _scale(m0, m1, x2, x3)
        m0 /= s
        m1 /= s
        m2 = x2 / s
        m3 = x3 / s
        diff = np.maximum(m0 - m3, 0.0)
        return (diff + np.sqrt(diff * diff + 4.0 * m1 * m2)) / (2.0 * m2)

    # --- one entry at a time, in Python floats -----------------------------------------------------------
    def column(self, i: int, dwell: int) -> tuple[float, float, float, float]:
        """(x11, x12, x21, x22) of U R(dwell - 1) of point ``i``, what a lookup of that dwell count gathers, as
        Python floats (1 <= dwell <= capacity_i, not checked). Where the table is not filled that far, R is
        built by the table's own recursion, entry by entry, without filling it: the same bits."""
        key = (i, dwell - 1)
        col = self._columns.get(key)
        if col is None:
            r0, r1, r2, r3 = self._r(i, dwell - 1)
            iv = self._iv[i]
            col = self._columns[key] = (r0, r1, r0 * iv + r2, r1 * iv + r3)  # _apply_update
        return col

    def _r(self, i: int, e: int) -> tuple[float, float, float, float]:
        """R(e) of point i: rescale(R(e - 2^k) P_k), 2^k <= e < 2^(k+1), as in :meth:`_extend`."""
        key = (i, e)
        r = self._rs.get(key)
        if r is None:
            if e == 0:
                r = (1.0, 0.0, 0.0, 1.0)
            elif e < self._filled:
                r = tuple(self._arrays()[0][:, int(self.off[i]) + e].tolist())
            else:
                k = e.bit_length() - 1
                r = _mul_rescale(self._r(i, e - (1 << k)), self._p(i, k))
            self._rs[key] = r
        return r

    def _p(self, i: int, k: int) -> tuple[float, float, float, float]:
        """P_k = A^(2^k) of point i, rescaled, as :meth:`_power`."""
        key = (i, k)
        p = self._ps.get(key)
        if p is None:
            if k < len(self._powers):
                p = tuple(self._powers[k][:, i].tolist())
            else:
                q = self._p(i, k - 1)
                p = _mul_rescale(q, q)
            self._ps[key] = p
        return p

    def peak(self, i: int, dwell: int, samples: int) -> float:
        """``self(dwell, samples, i)`` for one point, in Python float arithmetic: the same operations in the
        same order, so the same bits, without numpy's per-call cost. ``dwell`` (not clamped) must be within
        the capacity and leave a gap that is not negative; Python ints."""
        if self.gap == "corrected":  # the arithmetic of __call__
            after = (samples + 1.0 - dwell) / self.rate
        elif self.gap == "published-2019":
            after = samples / self.rate
        else:
            after = samples / self.rate - dwell
        return peak_of_column(self.column(i, dwell), after * self._Wl[i])

    # --- the closed form ------------------------------------------------------------------------------
    def _closed(self, d, c, p):
        """Closed-form peak for (clamped) dwell d, sample count c and the gathered constants p."""
        wr, D, pp, nr2 = p[0], p[1], p[2], p[3]
        if self.gap == "corrected":
            e = (c - d) * wr  # (after - step) W
        elif self.gap == "published-2019":
            e = (c / self.rate - 1.0) * wr
        else:
            e = (c / self.rate - d - 1.0) * wr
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
        (e, D, q as in the class docstring), a bound on c. A guide for searches: callers check what it
        gives with :meth:`clear`. The last few levels are cached.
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
                g = X * (X + D) / (X + D / q) / wr  # the largest (after - step) below the level, s
            if self.gap == "corrected":
                gamma = d + g * self.rate
            elif self.gap == "published-2019":
                gamma = self.rate * (g + 1.0)
            else:
                gamma = self.rate * (g + d + 1.0)
            gamma = np.where(X > 0, gamma, -np.inf)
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


def peak_from_samples(W: np.ndarray, V: np.ndarray, dwell: np.ndarray, samples: np.ndarray, rate: float,
                      gap: str = "corrected", *, clamp: bool = False) -> np.ndarray:
    """Worst-case peak variance lambda_i given ceil(T rate) = ``samples``; broadcast over all inputs.

    Parameters
    ----------
    W : array (per second), V : array (> 0), dwell : int array (>= 1), samples : int array
        Broadcast together, e.g. shape (N,) or (K, N).
    rate : float
        Sampling rate in Hz.
    gap : str
        Gap convention, see the module docstring.
    clamp : bool
        A real schedule always has d_i <= ceil(T rate). With ``clamp``, a larger d_i is replaced by the
        largest one whose gap after the series is not negative (``samples`` for ``corrected``; the
        2019 gap does not depend on d_i), i.e. lambda is extended by its value there, which for
        ``corrected`` is the peak under continuous sampling. The extension stays non-increasing in d_i
        and non-decreasing in ``samples``,
        which the greedy's end condition relies on.

    Returns
    -------
    float array of the broadcast shape, in the state's units squared.
    """
    if clamp and gap == "corrected":
        dwell = np.minimum(np.asarray(dwell), np.asarray(samples))
    elif clamp and gap == "published-2020":
        dwell = np.minimum(np.asarray(dwell), np.floor(np.asarray(samples) / rate))
    step, after = gap_times(samples, dwell, rate, gap)
    return _fixed_point(np.stack(cycle_matrix(W, V, dwell, step, after)))


def worst_case_peak(W: np.ndarray, V: np.ndarray, dwell: np.ndarray, cycle_time: float | np.ndarray,
                    rate: float, gap: str = "corrected") -> np.ndarray:
    """Worst-case steady-state peak lambda_i of every point for cycle time ``cycle_time`` (s).

    Shapes broadcast: W, V (N,), dwell (N,) or (K, N), cycle_time scalar or broadcastable. Returns the
    broadcast shape. See :func:`peak_from_samples`.
    """
    return peak_from_samples(W, V, dwell, ceil_samples(cycle_time, rate), rate, gap)


def iterate_peak(W: float, V: float, dwell: int, samples: int, rate: float, gap: str = "corrected",
                 *, start: float = 0.0, cycles: int = 100_000, rtol: float = 1e-15) -> float:
    """The same peak by plain iteration of the scalar recursion (a reference for tests; slow).

    Starts from ``start`` just before the first observation of a series and applies the cycle map until
    the value changes by less than ``rtol`` (relative) or ``cycles`` cycles have run.
    """
    step, after = (float(x) for x in gap_times(np.array(samples), np.array(dwell), rate, gap))
    p = float(start)
    for _ in range(cycles):
        q = p
        for k in range(int(dwell)):
            q = q * V / (q + V)
            q += (step if k < dwell - 1 else after) * W
        if abs(q - p) <= rtol * max(abs(q), 1e-300):
            return q
        p = q
    return p
