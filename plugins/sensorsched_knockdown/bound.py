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

from typing import Literal

import numpy as np

from sensorsched import ceil_samples

__all__ = ["GapConvention", "GAP_CONVENTIONS", "gap_times", "peak_from_samples", "worst_case_peak",
           "iterate_peak", "cycle_matrix"]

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


def _mul(x: _Mat, y: _Mat) -> _Mat:
    a1, b1, c1, d1 = x
    a2, b2, c2, d2 = y
    return (a1 * a2 + b1 * c2, a1 * b2 + b1 * d2, c1 * a2 + d1 * c2, c1 * b2 + d1 * d2)


def _rescale(x: _Mat) -> _Mat:
    s = np.maximum(np.maximum(np.abs(x[0]), np.abs(x[1])), np.maximum(np.abs(x[2]), np.abs(x[3])))
    s = np.where(s > 0, s, 1.0)
    return (x[0] / s, x[1] / s, x[2] / s, x[3] / s)


def cycle_matrix(W: np.ndarray, V: np.ndarray, dwell: np.ndarray, step: np.ndarray,
                 after: np.ndarray) -> _Mat:
    """Entries (m11, m12, m21, m22) of M = G(after) U (G(step) U)^(d - 1), rescaled; broadcast shape."""
    arrays = (np.asarray(a, dtype=float) for a in (W, V, dwell, step, after))
    W, V, d, step, after = np.broadcast_arrays(*arrays)
    iv = 1.0 / V
    sw = step * W
    one, zero = np.ones(W.shape), np.zeros(W.shape)
    # A = G(step) U = [[1 + sW/V, sW], [1/V, 1]]
    power: _Mat = _rescale((1.0 + sw * iv, sw, iv, one))
    result: _Mat = (one, zero, zero, one)
    e = np.rint(d).astype(np.int64) - 1
    if np.any(e < 0):
        raise ValueError("dwell counts must be >= 1")
    while np.any(e > 0):
        odd = (e & 1).astype(bool)
        if odd.any():
            prod = _rescale(_mul(result, power))
            result = tuple(np.where(odd, p, r) for p, r in zip(prod, result, strict=True))  # type: ignore[assignment]
        e = e >> 1
        if np.any(e > 0):
            power = _rescale(_mul(power, power))
    # U R, then G(after) (U R)
    r11, r12, r21, r22 = result
    x = (r11, r12, r11 * iv + r21, r12 * iv + r22)
    aw = after * W
    m = (x[0] + aw * x[2], x[1] + aw * x[3], x[2], x[3])
    return _rescale(m)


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
    m11, m12, m21, m22 = cycle_matrix(W, V, dwell, step, after)
    diff = np.maximum(m11 - m22, 0.0)
    return (diff + np.sqrt(diff * diff + 4.0 * m12 * m21)) / (2.0 * m21)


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
