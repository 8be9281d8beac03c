"""The worst-case steady-state peak of each point (Lemma 3 and Eq. 17, corrected).

For a point with variance growth W_i per second, noise V_i and d_i >= 1 consecutive observations per
cycle, write u(p) = p V_i / (p + V_i) for the update and g_s(p) = p + s W_i for s seconds of growth. The
peak lambda_i, just before the first observation of a series, is the fixed point of the cycle map

    lambda = g_after( u( (g_step o u)^(d_i - 1) (lambda) ) )           (u acts first)

with step and after given by the gap convention (:mod:`.gap`); for the default ``corrected`` one,
step = 1 / rate and after = T_wc = (ceil(T rate) + 1 - d_i) / rate, T the cycle time the schedule
actually has (ceil with a 1e-9 tolerance, :func:`sensorsched.ceil_samples`).

Each map is a Mobius transformation (:mod:`sensorsched.mobius`): U = [[1, 0], [1/V, 1]] and
G(s W) = [[1, s W], [0, 1]]. The cycle matrix is

    M = G(after W) U (G(step W) U)^(d - 1),

the power taken by repeated squaring with every product rescaled (the map does not change with the
scale), so nothing overflows for d in the thousands or large W / V; lambda is its positive fixed point,
:func:`sensorsched.mobius.fixed_point`, free of cancellation as m11 - m22 >= 0 whenever after >= step
(every real schedule), and 0 when W_i = 0.

:class:`Peaks` is the greedy's peak oracle on these formulas. The accelerator's
:class:`~sensorsched_knockdown.accel.table.PeakTable` gives the same numbers, bit for bit, faster.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from sensorsched import ceil_samples, mobius
from sensorsched.discretise import exprel

from .gap import GAP_CONVENTIONS, Gap, GapConvention, gap_convention

__all__ = ["GapConvention", "GAP_CONVENTIONS", "gap_times", "cycle_matrix", "peak_from_samples",
           "worst_case_peak", "iterate_peak", "PeakOracle", "Peaks"]


def gap_times(samples: np.ndarray | int, dwell: np.ndarray, rate: float,
              gap: str | Gap = "corrected") -> tuple[np.ndarray, np.ndarray]:
    """Growth times (s) of the cycle map: between observations of a series, and after its last one.

    Parameters
    ----------
    samples : int array, any shape broadcasting with ``dwell``
        ceil(T rate), the most sampling periods between first observations of consecutive series.
    dwell : int array
        d_i >= 1, observations per series.
    rate : float
        Sampling rate in Hz.
    gap : {"corrected", "published-2019", "published-2020"} or Gap
        The gap convention (:mod:`.gap`).

    Returns
    -------
    step, after : float arrays of the broadcast shape, in s.
    """
    g = gap_convention(gap)
    c, d = np.broadcast_arrays(np.asarray(samples, dtype=float), np.asarray(dwell, dtype=float))
    return np.full(c.shape, g.step(rate)), g.after(c, d, rate)


def _power(m: np.ndarray, e: np.ndarray) -> np.ndarray:
    """m^e for whole e >= 0 (shape of the batch), by repeated squaring, low bits first, rescaled."""
    result = mobius.identity(e.shape)
    while np.any(e > 0):
        result = np.where((e & 1) == 1, mobius.rescale(mobius.mul(result, m)), result)
        e = e >> 1
        if np.any(e > 0):
            m = mobius.rescale(mobius.mul(m, m))
    return result


def _grow(m: np.ndarray, s: np.ndarray, W: np.ndarray, a: np.ndarray | None) -> np.ndarray:
    """The map m followed by s seconds of growth: p + s W for the random walk, else the affine
    e^{2 a s} p + W s exprel(2 a s) of a point with drift a (:mod:`sensorsched.discretise`)."""
    if a is None:
        return mobius.then_grow(m, s * W)
    x = 2.0 * a * s
    return mobius.then_affine(m, np.exp(x), W * s * exprel(x))


def _cycle(W: np.ndarray, V: np.ndarray, dwell: np.ndarray, step: np.ndarray, after: np.ndarray,
           a: np.ndarray | None = None) -> np.ndarray:
    """M = G(after) U (G(step) U)^(d - 1), rescaled, stacked (4,) + broadcast shape; G the growth of the
    random walk, or with a drift ``a`` (per second) the affine map of the point's own dynamics."""
    arrays = [np.asarray(x, dtype=float) for x in (W, V, dwell, step, after)]
    if a is not None:
        arrays.append(np.asarray(a, dtype=float))
    b = np.broadcast_arrays(*arrays)
    W, V, d, step, after = b[:5]
    aa = b[5] if a is not None else None
    e = np.rint(d).astype(np.int64) - 1
    if np.any(e < 0):
        raise ValueError("dwell counts must be >= 1")
    series = _power(mobius.rescale(_grow(mobius.update(V), step, W, aa)), e)  # (G(step) U)^(d-1)
    return mobius.rescale(_grow(mobius.then_update(series, 1.0 / V), after, W, aa))


def cycle_matrix(W: np.ndarray, V: np.ndarray, dwell: np.ndarray, step: np.ndarray,
                 after: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Entries (m11, m12, m21, m22) of M = G(after W) U (G(step W) U)^(d - 1), rescaled.

    W (1/s), V, dwell (>= 1), step and after (s) broadcast together; every entry has the broadcast shape.
    """
    m = _cycle(W, V, dwell, step, after)
    return (m[0], m[1], m[2], m[3])


def peak_from_samples(W: np.ndarray, V: np.ndarray, dwell: np.ndarray, samples: np.ndarray | int, rate: float,
                      gap: str | Gap = "corrected", *, clamp: bool = False,
                      drift: np.ndarray | None = None) -> np.ndarray:
    """Worst-case peak variance lambda_i given ceil(T rate) = ``samples``; broadcast over all inputs.

    Parameters
    ----------
    W : array (per second), V : array (> 0), dwell : int array (>= 1), samples : int array
        Broadcast together, e.g. shape (N,) or (K, N).
    rate : float
        Sampling rate in Hz.
    gap : str or Gap
        Gap convention (:mod:`.gap`).
    clamp : bool
        A real schedule always has d_i <= ceil(T rate). With ``clamp``, a larger d_i is replaced by the
        largest one whose gap after the series is not negative (:meth:`Gap.clamp`), i.e. lambda is
        extended by its value there, which for ``corrected`` is the peak under continuous sampling. The
        extension stays non-increasing in d_i and non-decreasing in ``samples``, which the greedy's end
        condition relies on.
    drift : array or None
        a_i, the points' own drift per second (x_i' = a_i x_i + w_i; None or 0: the random walk). The
        growth over s seconds is then p -> e^{2 a s} p + W s exprel(2 a s), still a linear-fractional
        map; longer gaps still give larger peaks (the variance stays below the stationary W / (-2 a) of a
        stable point), so the same worst case (d_i observations, then the longest gap) bounds it.

    Returns
    -------
    float array of the broadcast shape, in the state's units squared.
    """
    g = gap_convention(gap)
    if clamp:
        dwell = g.clamp(np.asarray(dwell), np.asarray(samples), rate)
    step, after = gap_times(samples, dwell, rate, g)
    if drift is not None and not np.any(drift):
        drift = None
    return mobius.fixed_point(_cycle(W, V, dwell, step, after, drift))


def worst_case_peak(W: np.ndarray, V: np.ndarray, dwell: np.ndarray, cycle_time: float | np.ndarray,
                    rate: float, gap: str | Gap = "corrected") -> np.ndarray:
    """Worst-case steady-state peak lambda_i of every point for cycle time ``cycle_time`` (s).

    Shapes broadcast: W, V (N,), dwell (N,) or (K, N), cycle_time scalar or broadcastable. Returns the
    broadcast shape. See :func:`peak_from_samples`.
    """
    return peak_from_samples(W, V, dwell, ceil_samples(cycle_time, rate), rate, gap)


def iterate_peak(W: float, V: float, dwell: int, samples: int, rate: float, gap: str | Gap = "corrected",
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


class PeakOracle(Protocol):
    """What the greedy asks of the bound: the worst-case peaks of a fixed set of N points.

    Implemented by :class:`Peaks` (the formulas above) and by the accelerator's ``PeakTable`` (the same
    numbers, bit for bit).
    """

    @property
    def gap(self) -> Gap:
        """The gap convention of the peaks."""
        ...

    def __call__(self, dwell: np.ndarray, samples: np.ndarray | int, idx: np.ndarray | None = None, *,
                 clamp: bool = False) -> np.ndarray:
        """lambda of points ``idx`` (default all) for ``dwell`` and ``samples``, broadcast together
        (with ``clamp``, extended beyond the largest real dwell count, :func:`peak_from_samples`)."""
        ...

    def after_moves(self, dwell: np.ndarray, movers: np.ndarray, samples: np.ndarray) -> np.ndarray:
        """Row k: the peaks of all points for ``dwell`` with one more observation of point
        ``movers[k]``, at ``samples[k]``; (len(movers), N)."""
        ...


@dataclass(frozen=True, eq=False)
class Peaks:
    """The peak oracle on the formulas of this module: :func:`peak_from_samples` for fixed points.

    Parameters
    ----------
    W, V : (N,)
        Process noise per second (diagonal of W) and observation noise of the points.
    rate : float
        Sampling rate in Hz.
    gap : Gap
        Gap convention.
    drift : (N,) or None
        The points' own drift per second (None: the random walk).
    """

    W: np.ndarray
    V: np.ndarray
    rate: float
    gap: Gap
    drift: np.ndarray | None = None

    def __call__(self, dwell: np.ndarray, samples: np.ndarray | int, idx: np.ndarray | None = None, *,
                 clamp: bool = False) -> np.ndarray:
        """lambda of points ``idx`` (default all) for ``dwell`` and ``samples`` (broadcast together)."""
        W, V = (self.W, self.V) if idx is None else (self.W[idx], self.V[idx])
        a = self.drift if self.drift is None or idx is None else self.drift[idx]
        return peak_from_samples(W, V, dwell, samples, self.rate, self.gap, clamp=clamp, drift=a)

    def after_moves(self, dwell: np.ndarray, movers: np.ndarray, samples: np.ndarray) -> np.ndarray:
        """Peaks after one more observation of each of ``movers`` (one row each, at ``samples``)."""
        moved = np.repeat(dwell[None, :], movers.size, axis=0)
        moved[np.arange(movers.size), movers] += 1
        return self(moved, np.asarray(samples)[:, None])
