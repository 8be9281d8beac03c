"""Linear process dynamics x' = A x + w, w white with intensity W, over a step of tau seconds.

The state after tau seconds is x(t + tau) = Phi x(t) + e with Phi = expm(A tau) and e ~ N(0, Q),

    Q = integral_0^tau e^{A s} W e^{A' s} ds,

computed by Van Loan's method: the block matrix [[-A, W], [0, A']] tau has the exponential
[[., Phi^-1 Q], [0, Phi']], so Q = Phi (Phi^-1 Q) (scipy.linalg.expm). Fast paths:

- the random walk (A = 0): Phi = I, Q = tau W, exactly;
- diagonal A = diag(a): Phi = diag(e^{a_i tau}) and Q_ij = W_ij tau exprel((a_i + a_j) tau), with
  exprel(x) = (e^x - 1) / x (1 at x = 0), evaluated with expm1 so that nothing cancels for a small
  (a_i + a_j) tau; for a diagonal W only Q_ii = W_i tau exprel(2 a_i tau).

A stable point (a_i < 0) forgets: with no observation its variance tends to the stationary
W_i / (-2 a_i). ``A`` is given as N numbers (diagonal) or an N x N matrix, per second; None or all zeros
is the random walk.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def expm(a: np.ndarray) -> np.ndarray:
    """scipy.linalg.expm, imported on first use (loading the plugins needs no scipy)."""
    from scipy.linalg import expm as _expm

    return np.asarray(_expm(a))

__all__ = ["exprel", "Step", "step", "is_random_walk", "stationary_variance", "unobserved_variance"]


def exprel(x: np.ndarray | float) -> np.ndarray:
    """(e^x - 1) / x, 1 at x = 0, without cancellation for small |x|."""
    x = np.asarray(x, dtype=float)
    small = np.abs(x) < 1e-8
    safe = np.where(small, 1.0, x)
    return np.where(small, 1.0 + 0.5 * x, np.expm1(safe) / safe)


def is_random_walk(A: np.ndarray | None) -> bool:
    """Whether the drift ``A`` (None, (N,) or (N, N)) is the random walk's, A = 0."""
    return A is None or not np.any(np.asarray(A))


@dataclass(frozen=True, eq=False)
class Step:
    """Phi and Q of one step: ``phi`` (N,) and ``q`` (N,) when A and W are diagonal, else (N, N) each."""

    phi: np.ndarray
    q: np.ndarray

    @property
    def diagonal(self) -> bool:
        return self.phi.ndim == 1


def step(A: np.ndarray | None, W: np.ndarray, tau: float) -> Step:
    """Phi = expm(A tau) and Q = integral_0^tau e^{A s} W e^{A' s} ds for ``tau`` seconds.

    Parameters
    ----------
    A : None, (N,) or (N, N)
        Drift per second (None or zeros: the random walk).
    W : (N,) or (N, N)
        Process noise intensity per second (variances of a diagonal W, or the matrix).
    tau : float
        Step in s, >= 0.

    Returns
    -------
    Step
        Diagonal (``phi`` and ``q`` of shape (N,)) when A and W are both diagonal, else (N, N) matrices.
    """
    W = np.asarray(W, dtype=float)
    n = W.shape[0]
    if A is None:
        A = np.zeros(n)
    A = np.asarray(A, dtype=float)
    a_diag = A.ndim == 1 or not np.any(A - np.diag(np.diag(A)))
    w_diag = W.ndim == 1
    if a_diag:
        a = A if A.ndim == 1 else np.diag(A).copy()
        phi = np.exp(a * tau)
        if w_diag:
            return Step(phi, W * tau * exprel(2.0 * a * tau))
        Q = W * tau * exprel((a[:, None] + a[None, :]) * tau)
        return Step(np.diag(phi), 0.5 * (Q + Q.T))
    Am = A
    Wm = np.diag(W) if w_diag else W
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n] = -Am
    big[:n, n:] = Wm
    big[n:, n:] = Am.T
    E = expm(big * tau)
    Phi = E[n:, n:].T
    Q = Phi @ E[:n, n:]
    return Step(Phi, 0.5 * (Q + Q.T))


def stationary_variance(a: np.ndarray, W: np.ndarray) -> np.ndarray:
    """The variance a point with no observation tends to: W_i / (-2 a_i) where a_i < 0, inf otherwise
    (a_i >= 0 with W_i > 0), 0 where W_i = 0. ``a`` and ``W`` are (N,)."""
    a = np.asarray(a, dtype=float)
    W = np.asarray(W, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(a < 0, W / (-2.0 * a), np.inf)
    return np.where(W > 0, out, 0.0)


def unobserved_variance(a: np.ndarray, W: np.ndarray, p0: np.ndarray) -> np.ndarray:
    """The steady-state variance of points that are never observed, from initial variances ``p0``:
    W_i / (-2 a_i) for a stable point (a_i < 0), inf for a point with noise that never forgets
    (W_i > 0, a_i >= 0); without noise 0 when a_i < 0, p0_i when a_i = 0, inf when a_i > 0 and p0_i > 0.
    All (N,)."""
    a, W, p0 = (np.asarray(x, dtype=float) for x in (a, W, p0))
    quiet = np.where(a < 0, 0.0, np.where(a == 0, p0, np.where(p0 > 0, np.inf, 0.0)))
    return np.where(W > 0, stationary_variance(a, W), quiet)
