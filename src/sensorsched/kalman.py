"""Kalman covariance steps for a Wiener process: growth between samples and the Riccati update.

Two paths: the diagonal one works on variances (shape B + (N,)) and costs O(N) a sample; the matrix one
works on covariances (shape B + (N, N)). With diagonal V, observing several points at once equals
observing them one after another, so the matrix path applies scalar updates point by point:
Sigma+ = Sigma - Sigma e_i e_i^T Sigma / (Sigma_ii + V_i), i.e. Sigma - Sigma H^T (H Sigma H^T + V)^-1 H Sigma.
"""

from __future__ import annotations

import numpy as np

__all__ = ["update_diagonal", "update_matrix", "riccati_update"]


def update_diagonal(var: np.ndarray, V: np.ndarray, observed: np.ndarray) -> np.ndarray:
    """Variances after observing the points flagged in ``observed``: p V / (p + V) there, p elsewhere.

    ``var``, ``V`` and ``observed`` broadcast to a common shape B + (N,). Returns a new array.
    """
    post = var * V / (var + V)
    return np.where(observed, post, var)


def update_matrix(cov: np.ndarray, V: np.ndarray, observed: np.ndarray) -> np.ndarray:
    """Covariances (B, N, N) after observing the points flagged in ``observed`` (B, N); V is (B, N).

    Updates in place and returns ``cov``. Symmetrises the result.
    """
    points = np.flatnonzero(observed.any(axis=0))
    for i in points:
        rows = np.flatnonzero(observed[:, i])
        s = cov[rows, :, i]  # (b, N) = Sigma e_i
        gain = 1.0 / (s[:, i] + V[rows, i])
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
