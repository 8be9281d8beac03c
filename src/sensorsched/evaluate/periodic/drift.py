"""The full path with a coupled drift: the lifted periodic Riccati equation of x' = A x + w.

Over one sampling period the state moves as x_{k+1} = Phi x_k + e_k, Phi = expm(A dt), e_k ~ N(0, Q(dt))
(:mod:`sensorsched.discretise`). Lift a cycle of K samples with observations y_j = H_j x_{k_j} + n_j at
samples k_j: with eps_k = sum_{i<k} Phi^{k-1-i} e_i (the noise accumulated from the cycle's start),

    x_K = Phi^K x_0 + eps_K,      y_j = H_j Phi^{k_j} x_0 + H_j eps_{k_j} + n_j,

and Cov(eps_a, eps_b) = Phi^{a-b} Q(b dt) for a >= b. The pre-update covariance X at the cycle's first
sample solves the filter DARE of the lifted system, A_l = Phi^K, C_l = [H_j Phi^{k_j}], Q_l = Q(K dt),
R_jl = H_j Cov(eps_{k_j}, eps_{k_l}) H_l' + delta_jl V_{p_j}, S = Cov(eps_K, y) = [Phi^{K-k_j} Q(k_j dt) H_j'].
The covariances at every sample of the cycle follow by running the filter once through the cycle from X;
it returns to X (checked). A point whose own dynamics are stable need not be observed: the lifted system
stays detectable.

Cost. The transitions are computed once per cycle length K and kept with the problem (a search scores
many schedules of a few cycle lengths): Phi once (Van Loan), then Phi^k and Q(k dt) = Phi Q((k-1) dt)
Phi' + Q(dt) for k <= K, one transition per sample for every point, 2 K products of N x N matrices. Each
undominated pattern with m observations then costs the lifted matrices, gathered from those (O(m^2 N)),
and the doubling iteration (a few O(N^3 + m^3) steps), batched over the patterns; the covariances over
the cycle are one pass through the K samples with scalar (rank-one) updates, batched over the patterns
(O(K N^3)), and each objective is evaluated on all of them in one call. Every instant of the cycle is
evaluated (with a coupled drift an objective need not peak at an observation). Meant for the tens of
points of a coupled field, not for hundreds. :func:`_lifted_start` keeps the same DARE through
``control.dare`` as the reference the tests compare with.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ...discretise import step as discrete_step
from ...errors import EvaluationError
from ...interfaces import Objective
from .dominance import _best, _Context, _Values
from .lifted import _check_conditioning, _sda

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


def _transitions(A: np.ndarray, W: np.ndarray, dt: float, K: int) -> tuple[np.ndarray, np.ndarray]:
    """Phi^k and Q(k dt) for k = 0 .. K, (K + 1, N, N) each: one step by Van Loan, the rest by recursion."""
    one = discrete_step(A, W, dt)
    Phi = one.phi if one.phi.ndim == 2 else np.diag(one.phi)
    Q1 = one.q if one.q.ndim == 2 else np.diag(one.q)
    n = Phi.shape[0]
    P = np.empty((K + 1, n, n))
    Qs = np.empty((K + 1, n, n))
    P[0], Qs[0] = np.eye(n), 0.0
    for k in range(K):
        P[k + 1] = Phi @ P[k]
        q = Phi @ Qs[k] @ Phi.T + Q1
        Qs[k + 1] = 0.5 * (q + q.T)
    return P, Qs


def _lifted_batch(codes: list[np.ndarray], N: int, K: int, P: np.ndarray, Qs: np.ndarray,
                  V: np.ndarray) -> np.ndarray:
    """X (B, N, N) of every pattern (observation codes k * N + i, sorted), by doubling, batched."""
    B = len(codes)
    m = max(max(c.size for c in codes), 1)
    kk = np.zeros((B, m), dtype=np.int64)
    pp = np.zeros((B, m), dtype=np.int64)
    valid = np.zeros((B, m), dtype=bool)
    for b, c in enumerate(codes):
        kk[b, : c.size], pp[b, : c.size] = np.divmod(c, N)
        valid[b, : c.size] = True
    tr: Callable[[np.ndarray], np.ndarray] = lambda x: np.swapaxes(x, -1, -2)  # noqa: E731
    C = np.where(valid[:, :, None], P[kk, pp, :], 0.0)  # (B, m, N): rows H_j Phi^{k_j}
    hi = kk[:, :, None] >= kk[:, None, :]
    k_hi = np.where(hi, kk[:, :, None], kk[:, None, :])
    k_lo = np.where(hi, kk[:, None, :], kk[:, :, None])
    p_hi = np.where(hi, pp[:, :, None], pp[:, None, :])
    p_lo = np.where(hi, pp[:, None, :], pp[:, :, None])
    R = np.einsum("bjlr,bjlr->bjl", P[k_hi - k_lo, p_hi, :], Qs[k_lo, :, p_lo])
    both = valid[:, :, None] & valid[:, None, :]
    R = np.where(both, 0.5 * (R + tr(R)), 0.0)
    R += np.where(np.eye(m, dtype=bool)[None], np.where(valid, V[pp], 1.0)[:, :, None], 0.0)
    S = np.einsum("bjar,bjr->baj", P[K - kk], Qs[kk, :, pp])  # (B, N, m): Phi^{K - k_j} Q(k_j dt) H_j'
    S = np.where(valid[:, None, :], S, 0.0)
    Y = np.linalg.solve(R, np.concatenate([C, tr(S)], axis=-1))
    RiC, RiSt = Y[..., :N], Y[..., N:]
    A = P[K][None] - S @ RiC
    G = tr(C) @ RiC
    G = 0.5 * (G + tr(G))
    H = Qs[K][None] - S @ RiSt
    H = 0.5 * (H + tr(H))
    X = _sda(tr(A), G, H)
    X = 0.5 * (X + tr(X))
    # the filter DARE itself, checked: X = Phi^K X Phi^K' + Q_l - (Phi^K X C' + S)(C X C' + R)^-1 (.)'
    Z = P[K][None] @ X @ tr(C) + S
    M = C @ X @ tr(C) + R
    resid = P[K][None] @ X @ tr(P[K][None]) + Qs[K][None] - Z @ np.linalg.solve(M, tr(Z)) - X
    scale = np.maximum(np.abs(X).max(axis=(-2, -1)), np.abs(Qs[K]).max())
    rel = np.abs(resid).max(axis=(-2, -1)) / np.maximum(scale, 1e-300)
    if not np.all(np.isfinite(X)) or float(rel.max()) > _RESIDUAL_TOL:
        raise EvaluationError("exact evaluator: the lifted Riccati equation with the drift has no stabilising "
                              f"solution (relative residual {float(rel.max()):.2e})")
    return X


def _cycle_batch(X: np.ndarray, codes: list[np.ndarray], N: int, K: int, Phi: np.ndarray, Q: np.ndarray,
                 V: np.ndarray) -> np.ndarray:
    """Pre-update covariances at the K samples of every pattern's cycle from its X, (B, K, N, N): scalar
    updates, one observed point after another, batched over the patterns; checks the return to X."""
    B = X.shape[0]
    obs = [np.divmod(c, N) for c in codes]  # (samples, points) of each pattern, sorted by sample
    slots = np.zeros((B, K), dtype=np.int64)
    for b, (ks, _) in enumerate(obs):
        np.add.at(slots[b], ks, 1)
    depth = slots.max(axis=0)
    # per sample, one index array (B,) per slot: the point each pattern observes in that slot, -1 none
    per_k: list[list[np.ndarray]] = [[np.full(B, -1, dtype=np.int64) for _ in range(int(d))] for d in depth]
    for b, (ks, pts) in enumerate(obs):
        used = np.zeros(K, dtype=np.int64)
        for kk, ii in zip(ks.tolist(), pts.tolist(), strict=True):
            per_k[kk][used[kk]][b] = ii
            used[kk] += 1
    out = np.empty((B, K, N, N))
    Pc = X.copy()
    rows = np.arange(B)
    for k in range(K):
        out[:, k] = Pc
        for idx in per_k[k]:
            on = idx >= 0
            j = np.maximum(idx, 0)
            sv = Pc[rows, :, j]  # (B, N): P[:, i]
            denom = sv[rows, j] + V[j]
            upd = (sv[:, :, None] * sv[:, None, :]) / denom[:, None, None]
            Pc = Pc - np.where(on[:, None, None], upd, 0.0)
            Pc = 0.5 * (Pc + np.swapaxes(Pc, -1, -2))
        Pc = Phi[None] @ Pc @ Phi.T[None] + Q[None]
        Pc = 0.5 * (Pc + np.swapaxes(Pc, -1, -2))
    scale = np.maximum(np.abs(X).max(axis=(-2, -1)), 1e-300)
    resid = np.abs(Pc - X).max(axis=(-2, -1)) / scale
    if not np.all(np.isfinite(Pc)) or float(resid.max()) > _RESIDUAL_TOL:
        raise EvaluationError("exact evaluator: the periodic solution with the drift does not repeat after a "
                              f"cycle (relative residual {float(resid.max()):.2e})")
    return out


#: Largest number of doubles of the per-pattern arrays solved in one batch.
_BATCH_DOUBLES = 4_000_000


def _drift_values(ctx: _Context, W: np.ndarray, A: np.ndarray, objectives: Sequence[Objective],
                  report_all: bool, cache: Any = None) -> _Values:
    """Worst values (M,), the pattern attaining each, per-pattern values (Q, M) and peaks (Q, N), the point
    peaks (N,) and the number of patterns solved, for any W and drift ``A`` ((N,) or (N, N)).

    ``cache(key, make)`` keeps the transitions per cycle length (the problem's memo); None computes them."""
    pat = ctx.pat
    N, K = pat.N, pat.K
    Am = np.diag(A) if A.ndim == 1 else A
    W = 0.5 * (W + W.T)
    noisy = np.flatnonzero(ctx.noisy)
    if noisy.size > 1:
        _check_conditioning(W, [noisy])
    key = ("drift-transitions", K, ctx.dt)
    make: Callable[[], tuple[np.ndarray, np.ndarray]] = lambda: _transitions(Am, W, ctx.dt, K)  # noqa: E731
    P, Qs = make() if cache is None else cache(key, make)
    Phi, Q1 = P[1], Qs[1]
    Qn = len(ctx.first)
    M = len(objectives)
    vals = np.full((Qn, M), -np.inf)
    peaks_q = np.full((Qn, N), -np.inf)
    todo = [q for q in range(Qn) if (ctx.need_q[q] or report_all) and not ctx.bad_q[q]]
    m_max = max([ctx.dcodes[q].size for q in todo] + [1])
    per = 12 * N * N + 4 * m_max * m_max * (N + 2) + K * N * N
    chunk = max(1, _BATCH_DOUBLES // per)
    for c0 in range(0, len(todo), chunk):
        qs = todo[c0 : c0 + chunk]
        codes = [ctx.dcodes[q] for q in qs]
        X = _lifted_batch(codes, N, K, P, Qs, ctx.V)
        covs = _cycle_batch(X, codes, N, K, Phi, Q1, ctx.V)
        flat = covs.reshape(-1, N, N)
        for j, o in enumerate(objectives):
            vals[qs, j] = np.asarray(o.of_matrix(flat), dtype=float).reshape(len(qs), K).max(axis=1)
        peaks_q[qs] = np.diagonal(covs, axis1=-2, axis2=-1).max(axis=1)
    solved = len(todo)
    vals[ctx.bad_q] = np.inf
    values, worst_q = [], []
    for j in range(M):
        v, qq = _best(vals[:, j], ctx.need_q if not report_all else np.ones(Qn, dtype=bool))
        values.append(v)
        worst_q.append(qq)
    good = ~ctx.bad_q & (ctx.need_q | report_all)
    point_peaks = peaks_q[good].max(axis=0) if good.any() else np.full(N, np.inf)
    return values, worst_q, vals, peaks_q, point_peaks, solved
