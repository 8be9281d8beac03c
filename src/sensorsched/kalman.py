"""Kalman covariance steps for a Wiener process: growth between samples and the Riccati update.

Two paths: the diagonal one works on variances (shape B + (N,)) and costs O(N) a sample; the matrix one
works on covariances (shape B + (N, N)). With diagonal V, observing several points at once equals
observing them one after another, so the matrix path applies scalar updates point by point:
Sigma+ = Sigma - Sigma e_i e_i^T Sigma / (Sigma_ii + V_i), i.e. Sigma - Sigma H^T (H Sigma H^T + V)^-1 H Sigma.

Both stay finite near the float limits. The scalar update is p V / (p + V) wherever that is a normal
number, and elsewhere (p or V near 1e308, where p + V or p V overflows, or near 1e-300, where p V
underflows) the same quantity as s / (1 + s / l), s and l the smaller and larger of p and V, which
neither overflows nor underflows. The matrix update multiplies by the gain first, k = Sigma e_i / (Sigma_ii
+ V_i), then subtracts k (Sigma e_i)^T, when the largest entry of Sigma e_i or V_i lies outside [1e-150, 1e150]
(where Sigma e_i e_i^T Sigma would overflow or underflow). Away from the extremes both are the usual
formulas to the bit.
"""

from __future__ import annotations

import numpy as np

#: below it a product of two variances may underflow (the smallest normal float)
_TINY = np.finfo(float).tiny
#: entries of Sigma e_i outside [_LOW, _HIGH] take the gain-first matrix update
_LOW, _HIGH = 1e-150, 1e150

__all__ = ["update_diagonal", "update_diagonal_quiet", "update_matrix", "riccati_update"]


def update_diagonal(var: np.ndarray, V: np.ndarray, observed: np.ndarray | bool) -> np.ndarray:
    """Variances after observing the points flagged in ``observed``: p V / (p + V) there, p elsewhere.

    ``var``, ``V`` and ``observed`` broadcast to a common shape B + (N,). Returns a new array.
    """
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        return update_diagonal_quiet(var, V, observed)


def update_diagonal_quiet(var: np.ndarray, V: np.ndarray, observed: np.ndarray | bool) -> np.ndarray:
    """:func:`update_diagonal` for a caller that holds ``np.errstate(over, under, invalid="ignore")``
    around many steps (a simulation loop): entering it once per sample costs more than the update."""
    post = np.asarray(var * V / (var + V))
    # min and max are NaN when any entry is: one test for non-finite and subnormal entries
    if not (post.min(initial=np.inf) >= _TINY and post.max(initial=0.0) < np.inf):
        post = _stable(np.asarray(var, dtype=float), np.asarray(V, dtype=float), post)
    return np.where(observed, post, var)


def _stable(var: np.ndarray, V: np.ndarray, post: np.ndarray) -> np.ndarray:
    """p V / (p + V) as s / (1 + s / l) where the direct form overflowed, underflowed or gave NaN; an
    infinite p gives V (and an infinite V gives p), p = V = 0 gives 0."""
    s, big = np.minimum(var, V), np.maximum(var, V)
    ratio = np.divide(s, big, out=np.zeros(np.broadcast(s, big).shape), where=big > 0)
    alt = np.where(big == np.inf, np.where(s == np.inf, np.inf, s), s / (1.0 + ratio))
    need = ~np.isfinite(post) | ((post < _TINY) & (var > 0) & (V > 0))
    return np.where(need & ~np.isnan(var) & ~np.isnan(V), alt, post)


def update_matrix(cov: np.ndarray, V: np.ndarray, observed: np.ndarray) -> np.ndarray:
    """Covariances (B, N, N) after observing the points flagged in ``observed`` (B, N); V is (B, N).

    Updates in place and returns ``cov``. Symmetrises the result.
    """
    points = np.flatnonzero(observed.any(axis=0))
    for i in points:
        rows = np.flatnonzero(observed[:, i])
        s = cov[rows, :, i]  # (b, N) = Sigma e_i
        gain = 1.0 / (s[:, i] + V[rows, i])
        v = V[rows, i]
        top = np.abs(s).max(initial=0.0)
        if (top > _HIGH or 0 < top < _LOW) or not (_LOW <= v.min(initial=1.0) and v.max(initial=1.0) <= _HIGH):
            with np.errstate(over="ignore", under="ignore"):
                # the gain first: k = Sigma e_i / (Sigma_ii + V_i) never overflows where the result does not
                big = np.maximum(s[:, i], v)
                k = (s / big[:, None]) / ((s[:, i] + v) / big)[:, None]
                cov[rows] -= k[:, :, None] * s[:, None, :]
                keep = s * (v / big / ((s[:, i] + v) / big))[:, None]
                cov[rows, i, :] = keep
                cov[rows, :, i] = keep
            continue
        cov[rows] -= (s[:, :, None] * s[:, None, :]) * gain[:, None, None]
        # row and column i in the cancellation-free form Sigma_ij V_i / (Sigma_ii + V_i)
        keep = s * (V[rows, i] * gain)[:, None]
        cov[rows, i, :] = keep
        cov[rows, :, i] = keep
    if points.size:
        cov += np.swapaxes(cov, -1, -2)
        cov *= 0.5
    return cov


def riccati_update(cov: np.ndarray, H: np.ndarray, V: np.ndarray) -> np.ndarray:
    """Textbook update Sigma - Sigma H^T (H Sigma H^T + V)^-1 H Sigma for one covariance (N, N).

    ``H`` is (m, N), ``V`` the (m, m) noise covariance of the m observations.
    """
    if H.shape[0] == 0:
        return cov.copy()
    S = H @ cov @ H.T + V
    K = np.linalg.solve(S, H @ cov).T
    out = cov - K @ H @ cov
    return 0.5 * (out + out.T)
