"""The full path with a drift: the lifted periodic Riccati equation of x' = A x + w, through control's DARE.

Over one sampling period the state moves as x_{k+1} = Phi x_k + e_k, Phi = expm(A dt), e_k ~ N(0, Q(dt))
(:mod:`sensorsched.discretise`). Lift a cycle of K samples with observations y_j = H_j x_{k_j} + n_j at
samples k_j: with eps_k = sum_{i<k} Phi^{k-1-i} e_i (the noise accumulated from the cycle's start),

    x_K = Phi^K x_0 + eps_K,      y_j = H_j Phi^{k_j} x_0 + H_j eps_{k_j} + n_j,

and Cov(eps_a, eps_b) = Phi^{a-b} Q(b dt) for a >= b. The pre-update covariance X at the cycle's first
sample solves the filter DARE of the lifted system, A_l = Phi^K, C_l = [H_j Phi^{k_j}], Q_l = Q(K dt),
R_jl = H_j Cov(eps_{k_j}, eps_{k_l}) H_l' + delta_jl V_{p_j}, S = Cov(eps_K, y) = [Phi^{K-k_j} Q(k_j dt) H_j'],
solved by ``control.dare``. The covariances at every sample of the cycle follow by running the filter
once through the cycle from X; it returns to X (checked). A point whose own dynamics are stable
(A_ii < 0) need not be observed: the lifted system stays detectable.

Every instant of the cycle is evaluated (with a general drift an objective need not peak at an
observation); patterns are solved one by one on the whole set of points. Meant for the tens of points of
a spatio-temporal field, not for hundreds.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...discretise import step as discrete_step
from ...errors import EvaluationError
from ...interfaces import Objective
from .dominance import _best, _Context
from .lifted import _check_conditioning

_RESIDUAL_TOL = 1e-7


def _lifted_start(obs_k: np.ndarray, obs_p: np.ndarray, K: int, Phi: np.ndarray, Qs: list[np.ndarray],
                  V: np.ndarray) -> np.ndarray:
    """X, the periodic pre-update covariance at sample 0, for observations (k_j, p_j) sorted by k."""
    import control

    n = Phi.shape[0]
    powers = [np.eye(n)]
    for _ in range(K):
        powers.append(Phi @ powers[-1])
    m = obs_k.size
    C = np.stack([powers[k][p] for k, p in zip(obs_k, obs_p, strict=True)])  # (m, n): rows H_j Phi^{k_j}
    R = np.empty((m, m))
    for j in range(m):
        for i in range(j + 1):
            a, b = obs_k[j], obs_k[i]  # a >= b
            cov = powers[a - b] @ Qs[b]  # Cov(eps_a, eps_b)
            R[j, i] = R[i, j] = cov[obs_p[j], obs_p[i]]
    R[np.diag_indices(m)] += V[obs_p]
    S = np.stack([(powers[K - k] @ Qs[k])[:, p] for k, p in zip(obs_k, obs_p, strict=True)], axis=1)  # (n, m)
    A_l, Q_l = powers[K], Qs[K]
    try:
        X, _, _ = control.dare(A_l.T, C.T, 0.5 * (Q_l + Q_l.T), 0.5 * (R + R.T), S)
    except Exception as e:  # control raises ControlArgument, ValueError or LinAlgError
        detail = str(e).splitlines()[0] if str(e) else "no detail"
        raise EvaluationError(f"exact evaluator: the lifted Riccati equation with the drift has no stabilising "
                              f"solution ({type(e).__name__}: {detail})") from None
    return 0.5 * (np.asarray(X) + np.asarray(X).T)


def _cycle(X: np.ndarray, obs_k: np.ndarray, obs_p: np.ndarray, K: int, Phi: np.ndarray, Q: np.ndarray,
           V: np.ndarray) -> np.ndarray:
    """Pre-update covariances at the K samples of the cycle from X, (K, n, n); checks the return to X."""
    n = X.shape[0]
    out = np.empty((K, n, n))
    P = X.copy()
    j = 0
    for k in range(K):
        out[k] = P
        while j < obs_k.size and obs_k[j] == k:  # scalar updates, one observed point after another
            i = obs_p[j]
            s = P[:, i].copy()
            P = P - np.outer(s, s) / (s[i] + V[i])
            P = 0.5 * (P + P.T)
            j += 1
        P = Phi @ P @ Phi.T + Q
        P = 0.5 * (P + P.T)
    scale = max(float(np.abs(X).max()), 1e-300)
    resid = float(np.abs(P - X).max()) / scale
    if not np.all(np.isfinite(P)) or resid > _RESIDUAL_TOL:
        raise EvaluationError("exact evaluator: the periodic solution with the drift does not repeat after a "
                              f"cycle (relative residual {resid:.2e})")
    return out


def _drift_values(ctx: _Context, W: np.ndarray, A: np.ndarray, objectives: Sequence[Objective],
                  report_all: bool) -> tuple:
    """Worst values (M,), the pattern attaining each, per-pattern values (Q, M) and peaks (Q, N), the point
    peaks (N,) and the number of patterns solved, for any W and drift ``A`` ((N,) or (N, N))."""
    pat = ctx.pat
    N, K = pat.N, pat.K
    Am = np.diag(A) if A.ndim == 1 else A
    W = 0.5 * (W + W.T)
    noisy = np.flatnonzero(ctx.noisy)
    if noisy.size > 1:
        _check_conditioning(W, [noisy])
    one = discrete_step(Am, W, ctx.dt)
    Phi = one.phi if one.phi.ndim == 2 else np.diag(one.phi)
    Q = one.q if one.q.ndim == 2 else np.diag(one.q)
    Qs = []  # Q(k dt), k = 0 .. K
    for k in range(K + 1):
        st = discrete_step(Am, W, k * ctx.dt)
        Qs.append(st.q if st.q.ndim == 2 else np.diag(st.q))
    Qn = len(ctx.first)
    M = len(objectives)
    vals = np.full((Qn, M), -np.inf)
    peaks_q = np.full((Qn, N), -np.inf)
    solved = 0
    for q in range(Qn):
        if not (ctx.need_q[q] or report_all) or ctx.bad_q[q]:
            continue
        c = ctx.dcodes[q]
        obs_k, obs_p = c // N, c % N
        X = _lifted_start(obs_k, obs_p, K, Phi, Qs, ctx.V)
        covs = _cycle(X, obs_k, obs_p, K, Phi, Q, ctx.V)
        solved += 1
        for j, o in enumerate(objectives):
            vals[q, j] = float(np.max(o.of_matrix(covs)))
        peaks_q[q] = np.diagonal(covs, axis1=-2, axis2=-1).max(axis=0)
    vals[ctx.bad_q] = np.inf
    values, worst_q = [], []
    for j in range(M):
        v, qq = _best(vals[:, j], ctx.need_q if not report_all else np.ones(Qn, dtype=bool))
        values.append(v)
        worst_q.append(qq)
    good = ~ctx.bad_q & (ctx.need_q | report_all)
    point_peaks = peaks_q[good].max(axis=0) if good.any() else np.full(N, np.inf)
    return values, worst_q, vals, peaks_q, point_peaks, solved
