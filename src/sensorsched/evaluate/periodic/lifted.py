"""The lifted DARE of one cycle with a full W, solved by doubling, and the covariances over the cycle.

Take the pre-update instant of the first observation of the cycle as the reference, let tau_j be the
time of observation j (point p_j) after it and T = K dt. Over one cycle the stacked observations are
y = C x_0 + v with v_j = w_{p_j}(tau_j) + n_j, w the Wiener increment, so

    Q = T W,    R_jl = min(tau_j, tau_l) W[p_j, p_l] + delta_jl V_{p_j},    S_j = tau_j W[:, p_j]

and the reference covariance X solves the filter DARE X = X + Q - (X C^T + S)(C X C^T + R)^-1 (.)^T.
With A = I - S R^-1 C, G = C^T R^-1 C and H = Q - S R^-1 S^T that is X = H + A X (I + G X)^-1 A^T,
solved by the structure-preserving doubling algorithm (SDA; quadratic convergence, a few N^3 steps,
batched over patterns). The covariance at any instant t of the cycle then follows without stepping
through the samples: with the innovations of the observations before t, g_j (the columns of
(X C^T + S) L^-T, L the Cholesky factor of C X C^T + R),

    Sigma(t) = X + t W - sum_{tau_j < t} g_j g_j^T,

and the DARE residual is T W - sum_j g_j g_j^T (checked). :func:`lifted_dare` keeps the same DARE
through ``control.dare`` as a reference. W must be well conditioned on the points with process noise
(condition number at most :data:`COND_LIMIT`, checked per block of correlated points).

A diagonal drift x_i' = a_i x_i + w_i (an element's ``a``, per second) keeps this structure: the
transition over t seconds is E(t) = diag(e^{a t}) and the noise Q(t)_il = W_il t exprel((a_i + a_l) t)
(:mod:`sensorsched.discretise`), both closed forms, one per sample for every point. The lifted system has
C_j = e^{a_p tau_j} e_p^T (p = p_j), R_jl = e^{a_p (tau_j - tau_l)} Q(tau_l)_{p_j p_l} for tau_j >= tau_l,
S_j = E(T - tau_j) Q(tau_j) e_p and the cycle's own F = E(T), Q(T), so X = F X F + Q(T) - (F X C^T + S)
(C X C^T + R)^-1 (.)^T is solved by the same doubling (with A = F - S R^-1 C). With the gains g_j, the
columns of (X C^T + E(T)^-1 S) L^-T, the covariance at any instant t of the cycle is

    Sigma(t) = E(t) (X - sum_{tau_j < t} g_j g_j^T) E(t) + Q(t),

which is the random walk's formula when a = 0 (that path is kept as it is, operation for operation).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...discretise import exprel
from ...errors import EvaluationError

__all__ = ["cycle_covariances", "lifted_dare", "solve_lifted", "COND_LIMIT"]

#: Largest condition number of W (per block of correlated points with process noise) accepted.
COND_LIMIT = 1e12
#: Largest relative residual of the DARE solution accepted.
_RESIDUAL_TOL = 1e-7
#: SDA stops when the solution changes by less than this (relative to its largest entry).
_SDA_TOL = 1e-14
_SDA_MAX_ITER = 80
#: Largest number of doubles of working arrays in one batch of the block solver.
_BATCH_DOUBLES = 4_000_000
#: Blocks of at least this many points are solved pattern after pattern from the previous solution.
_WARM_MIN = 40


_CONTROLLER: list[Any] = []  # the threadpoolctl controller, made once (finding the libraries takes ms)


@contextlib.contextmanager
def _one_blas_thread() -> Iterator[None]:
    """Run BLAS single-threaded: the matrices are small, and a multi-threaded OpenBLAS makes their
    solves many times slower (more on a busy machine). No-op without threadpoolctl."""
    if not _CONTROLLER:
        try:
            import scipy.linalg  # noqa: F401  (its BLAS is loaded before the libraries are listed)
            from threadpoolctl import ThreadpoolController
        except ImportError:  # pragma: no cover
            _CONTROLLER.append(None)
        else:
            _CONTROLLER.append(ThreadpoolController())
    if _CONTROLLER[0] is None:  # pragma: no cover
        yield
        return
    with _CONTROLLER[0].limit(limits=1, user_api="blas"):
        yield


def _sda(A: np.ndarray, G: np.ndarray, H: np.ndarray) -> np.ndarray:
    """Solve X = A^T X (I + G X)^-1 A + H for a batch (B, n, n) by structure-preserving doubling."""
    n = A.shape[-1]
    eye = np.eye(n)
    tr: Callable[[np.ndarray], np.ndarray] = lambda x: np.swapaxes(x, -1, -2)  # noqa: E731
    delta, last, converged = np.inf, np.inf, False
    for _ in range(_SDA_MAX_ITER):
        Y = np.linalg.solve(eye + G @ H, np.concatenate([A, G], axis=-1))
        Y1, Y2 = Y[..., :n], Y[..., n:]
        H_new = H + tr(A) @ (H @ Y1)
        H_new = 0.5 * (H_new + tr(H_new))
        scale = np.maximum(np.abs(H_new).max(axis=(-2, -1)), 1e-300)
        delta = float(np.max(np.abs(H_new - H).max(axis=(-2, -1)) / scale))
        H = H_new
        # quadratic convergence: the next change is about (delta / last^2) delta^2; stop when that is
        # below the tolerance (saves the last, confirming, iteration)
        if delta <= _SDA_TOL or (np.isfinite(last) and delta <= 1e-6 and delta**3 / last**2 <= 1e-2 * _SDA_TOL):
            converged = True
            break
        last = delta
        G_new = G + (A @ Y2) @ tr(A)
        G = 0.5 * (G_new + tr(G_new))
        A = A @ Y1
    if not (converged and np.all(np.isfinite(H))):
        raise EvaluationError("exact evaluator: the doubling iteration for the lifted DARE did not converge "
                              f"(last change {delta:.2e}); W may be too ill-conditioned")
    return H


@dataclass(eq=False)
class _Element:
    """One block of points under one sub-pattern: its observations and, once solved, the steady state."""

    idx: np.ndarray  # global indices of the block's points, (n,)
    k: np.ndarray  # sample of each observation, sorted, (m,)
    pt: np.ndarray  # local point index of each observation, (m,)
    bad: bool = False  # some point of the block (W_i > 0) is never observed: objectives are infinite
    X: np.ndarray | None = None  # pre-update covariance at sample k[0], (n, n)
    Gt: np.ndarray | None = None  # innovation gains, row j = g_j, (m, n)
    W: np.ndarray | None = None
    dt: float = 1.0
    K: int = 1
    a: np.ndarray | None = None  # the block's drift per point (diagonal A), (n,); None: the random walk

    def events(self) -> tuple[np.ndarray, np.ndarray]:
        """Distinct observation samples and the index of each one's first observation."""
        ke, je = np.unique(self.k, return_index=True)
        return ke, je

    def covs_at(self, ks: np.ndarray) -> np.ndarray:
        """Pre-update covariances at samples ``ks`` (any in [0, K)), (len, n, n), in the order given.

        Sigma(t) = X + t W - sum_{j: tau_j < t} g_j g_j^T, the prefix sums taken chunk by chunk with
        matrix products (never one (m, n, n) array).
        """
        assert self.X is not None and self.Gt is not None and self.W is not None
        ks = np.asarray(ks, dtype=np.int64)
        rel = np.mod(ks - self.k[0], self.K)
        j = np.searchsorted(self.k - self.k[0], rel, side="left")  # observations strictly before
        order = np.argsort(j, kind="stable")
        n = self.X.shape[0]
        out = np.empty((ks.size, n, n))
        g = self.Gt
        base = np.zeros((n, n))
        cur = 0
        for c0 in range(0, ks.size, 16):
            sel = order[c0 : c0 + 16]
            jt = j[sel]
            lo, hi = int(jt[0]), int(jt[-1])
            if lo > cur:
                base += g[cur:lo].T @ g[cur:lo]
                cur = lo
            blk = g[lo:hi]
            if blk.shape[0]:
                mask = (np.arange(hi - lo)[None, :] < (jt - lo)[:, None]).astype(float)
                part = np.swapaxes(mask[:, :, None] * blk[None], 1, 2) @ blk
            else:
                part = np.zeros((sel.size, n, n))
            if self.a is None:
                out[sel] = self.X[None] + (rel[sel] * self.dt)[:, None, None] * self.W[None] - (base[None] + part)
            else:
                t = rel[sel] * self.dt
                e = np.exp(t[:, None] * self.a[None, :])  # E(t), (len, n)
                inner = self.X[None] - (base[None] + part)
                out[sel] = e[:, :, None] * inner * e[:, None, :] + _noise(self.W, self.a, t)
        return out

    def diag_at_events(self) -> np.ndarray:
        """Pre-update variances of the block's points at its observation samples, (E, n)."""
        assert self.X is not None and self.Gt is not None and self.W is not None
        ke, je = self.events()
        c = np.concatenate([np.zeros((1, self.Gt.shape[1])), np.cumsum(self.Gt**2, axis=0)])
        t = (ke - self.k[0]) * self.dt
        if self.a is None:
            return np.diagonal(self.X)[None] + t[:, None] * np.diagonal(self.W)[None] - c[je]
        x = t[:, None] * self.a[None, :]
        w = np.diagonal(self.W)[None]
        return np.exp(2.0 * x) * (np.diagonal(self.X)[None] - c[je]) + w * t[:, None] * exprel(2.0 * x)


def _noise(W: np.ndarray, a: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Q(t) of a diagonal drift ``a`` (n,) for every time in ``t`` (len,): W_il t exprel((a_i + a_l) t),
    (len, n, n)."""
    if np.all(a == a[0]):  # one drift for all: one exprel per time
        return W[None] * (t * exprel(2.0 * a[0] * t))[:, None, None]
    s = a[:, None] + a[None, :]
    return W[None] * t[:, None, None] * exprel(s[None] * t[:, None, None])


def solve_lifted(elements: Sequence[_Element], W: np.ndarray, V: np.ndarray, K: int, dt: float,
                 each: Callable[[_Element], None] | None = None) -> None:
    """Solve the lifted DARE of every element (batched by block size); fills ``X`` and ``Gt``.

    ``W`` (N, N) and ``V`` (N,) are the problem's; each element's block is ``W[idx][:, idx]``. Blocks of
    at least ``_WARM_MIN`` points are solved one sub-pattern after the other, each from the previous
    one's covariance by plain fixed-point iteration of the lifted cycle map (neighbouring patterns differ
    by a few observations, and the iteration contracts fast); doubling is the fallback and the start.
    With ``each``, every element is handed to it as soon as it is solved and its solution is then
    released (``X`` and ``Gt`` set to None once no later element starts from it).
    """
    groups: dict[int, list[_Element]] = {}
    for e in elements:
        groups.setdefault(e.idx.size, []).append(e)
    T = K * dt

    def release(e: _Element) -> None:
        e.X = e.Gt = None

    for n, group in groups.items():
        if n >= _WARM_MIN:
            prev: _Element | None = None
            for e in group:
                X0 = None
                if prev is not None and prev.idx is e.idx:
                    X0 = prev.covs_at(np.array([e.k[0]]))
                _solve_batch([e], W, V, T, K, dt, n, e.k.size, X0)
                if each is not None:
                    each(e)
                    if prev is not None:
                        release(prev)
                prev = e
            if each is not None and prev is not None:
                release(prev)
            continue
        m_max = max(e.k.size for e in group)
        per = 10 * n * n + 4 * m_max * m_max + 8 * n * m_max
        chunk = max(1, _BATCH_DOUBLES // per)
        for c0 in range(0, len(group), chunk):
            part = group[c0 : c0 + chunk]
            _solve_batch(part, W, V, T, K, dt, n, max(e.k.size for e in part))
            if each is not None:
                for e in part:
                    each(e)
                    release(e)


def _solve_batch(els: list[_Element], W: np.ndarray, V: np.ndarray, T: float, K: int, dt: float, n: int,
                 m: int, X0: np.ndarray | None = None) -> None:
    """Solve the lifted DARE of ``els`` (blocks of ``n`` points, at most ``m`` observations, padded with
    dummy observations) at once; from ``X0`` (1, n, n) by fixed-point iteration when given, falling back
    to doubling. Fills each element's ``X``, ``Gt``, ``W``, ``dt`` and ``K``."""
    if els[0].a is not None:
        _solve_batch_drift(els, W, V, T, K, dt, n, m, X0)
        return
    B = len(els)
    Wb = np.stack([W[np.ix_(e.idx, e.idx)] for e in els])
    Vb = np.stack([V[e.idx] for e in els])
    p = np.zeros((B, m), dtype=np.int64)
    tau = np.zeros((B, m))
    valid = np.zeros((B, m), dtype=bool)
    for b, e in enumerate(els):
        p[b, : e.k.size] = e.pt
        tau[b, : e.k.size] = (e.k - e.k[0]) * dt
        valid[b, : e.k.size] = True
    tr: Callable[[np.ndarray], np.ndarray] = lambda x: np.swapaxes(x, -1, -2)  # noqa: E731
    both = valid[:, :, None] & valid[:, None, :]
    eye_m = np.eye(m, dtype=bool)
    Wp = np.take_along_axis(Wb, p[:, None, :], axis=2)  # (B, n, m): W[:, p_j]
    S = Wp * (tau * valid)[:, None, :]
    Wpp = np.take_along_axis(Wp, p[:, :, None], axis=1)  # (B, m, m): W[p_j, p_l]
    R = np.minimum(tau[:, :, None], tau[:, None, :]) * Wpp
    R = np.where(both, R, 0.0)
    R += np.where(eye_m[None], np.where(valid, np.take_along_axis(Vb, p, axis=1), 1.0)[:, :, None], 0.0)

    def gains(X: np.ndarray) -> np.ndarray:
        """Innovation gains (B, m, n) of the cycle started from X: rows of (X C^T + S) L^-T."""
        Xp = np.take_along_axis(X, p[:, None, :], axis=2)  # (B, n, m)
        Z = np.where(valid[:, None, :], Xp, 0.0) + S
        Xpp = np.take_along_axis(Xp, p[:, :, None], axis=1)
        M = np.where(both, Xpp, 0.0) + R
        M = 0.5 * (M + tr(M))
        try:
            L = np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            raise EvaluationError("exact evaluator: the lifted DARE solution gives an indefinite innovation "
                                  "covariance; W may be too ill-conditioned") from None
        if B == 1:  # one pattern (the warm-started path): a triangular solve
            from scipy.linalg import solve_triangular

            return solve_triangular(L[0], Z[0].T, lower=True, check_finite=False)[None]
        return np.linalg.solve(L, tr(Z))  # dummy rows are zero

    def grow(X: np.ndarray) -> np.ndarray:
        g = gains(X)
        Xn = X + T * Wb - tr(g) @ g
        return 0.5 * (Xn + tr(Xn))

    X = None if X0 is None else _fixed_point(np.array(X0, dtype=float), grow)
    if X is None:
        C = np.zeros((B, m, n))
        np.put_along_axis(C, p[:, :, None], valid[:, :, None].astype(float), axis=2)
        Y = np.linalg.solve(R, np.concatenate([C, tr(S)], axis=-1))
        RiC, RiSt = Y[..., :n], Y[..., n:]
        A = np.eye(n)[None] - S @ RiC
        G = tr(C) @ RiC
        G = 0.5 * (G + tr(G))
        H = T * Wb - S @ RiSt
        H = 0.5 * (H + tr(H))
        X = _sda(tr(A), G, H)
    Gt = gains(X)
    resid = T * Wb - tr(Gt) @ Gt
    scale = np.maximum(np.abs(X).max(axis=(-2, -1)), T * np.abs(Wb).max(axis=(-2, -1)))
    rel = np.abs(resid).max(axis=(-2, -1)) / np.maximum(scale, 1e-300)
    if not np.all(np.isfinite(X)) or float(rel.max()) > _RESIDUAL_TOL:
        raise EvaluationError("exact evaluator: the lifted DARE solution does not satisfy the Riccati equation "
                              f"(relative residual {float(rel.max()):.2e}); W may be too ill-conditioned")
    for b, e in enumerate(els):
        e.X = 0.5 * (X[b] + X[b].T)
        e.Gt = Gt[b, : e.k.size]
        e.W = Wb[b]
        e.dt, e.K = dt, K


def _solve_batch_drift(els: list[_Element], W: np.ndarray, V: np.ndarray, T: float, K: int, dt: float, n: int,
                       m: int, X0: np.ndarray | None = None) -> None:
    """:func:`_solve_batch` for elements with a diagonal drift (``e.a``): the lifted system of the module
    docstring, batched over the elements (dummy observations: zero rows of C, unit noise)."""
    B = len(els)
    Wb = np.stack([W[np.ix_(e.idx, e.idx)] for e in els])
    Vb = np.stack([V[e.idx] for e in els])
    ab = np.stack([np.asarray(e.a, dtype=float) for e in els])  # (B, n)
    p = np.zeros((B, m), dtype=np.int64)
    tau = np.zeros((B, m))
    valid = np.zeros((B, m), dtype=bool)
    for b, e in enumerate(els):
        p[b, : e.k.size] = e.pt
        tau[b, : e.k.size] = (e.k - e.k[0]) * dt
        valid[b, : e.k.size] = True
    tr: Callable[[np.ndarray], np.ndarray] = lambda x: np.swapaxes(x, -1, -2)  # noqa: E731
    both = valid[:, :, None] & valid[:, None, :]
    ap = np.take_along_axis(ab, p, axis=1)  # (B, m): drift of each observed point
    c = np.where(valid, np.exp(ap * tau), 0.0)  # C_j = c_j e_{p_j}^T
    # S0_j = E(tau_j)^-1 Q(tau_j) e_{p_j}, (B, n, m); S = E(T) S0
    Wp = np.take_along_axis(Wb, p[:, None, :], axis=2)  # (B, n, m): W[:, p_j]
    x = (ab[:, :, None] + ap[:, None, :]) * tau[:, None, :]
    S0 = np.where(valid[:, None, :], np.exp(-ab[:, :, None] * tau[:, None, :]) * Wp * tau[:, None, :] * exprel(x), 0.0)
    F = np.exp(ab * T)  # (B, n)
    S = F[:, :, None] * S0
    # R_jl = e^{a_{p_j} (tau_j - tau_l)} Q(tau_l)_{p_j p_l} for tau_j >= tau_l (the later observation's drift)
    Wpp = np.take_along_axis(Wp, p[:, :, None], axis=1)  # (B, m, m): W[p_j, p_l]
    lo = np.minimum(tau[:, :, None], tau[:, None, :])
    later = np.where(tau[:, :, None] >= tau[:, None, :], ap[:, :, None], ap[:, None, :])
    pair = (ap[:, :, None] + ap[:, None, :]) * lo
    R = np.exp(later * np.abs(tau[:, :, None] - tau[:, None, :])) * Wpp * lo * exprel(pair)
    R = np.where(both, R, 0.0)
    R = 0.5 * (R + tr(R))
    R += np.where(np.eye(m, dtype=bool)[None], np.where(valid, np.take_along_axis(Vb, p, axis=1), 1.0)[:, :, None], 0.0)
    QT = Wb * T * exprel((ab[:, :, None] + ab[:, None, :]) * T)

    def gains(X: np.ndarray) -> np.ndarray:
        """Gains (B, m, n): rows of (X C^T + S0) L^-T, L the Cholesky factor of C X C^T + R."""
        Xp = np.take_along_axis(X, p[:, None, :], axis=2) * c[:, None, :]  # (B, n, m): X C^T
        Z = Xp + S0
        M = np.take_along_axis(Xp, p[:, :, None], axis=1) * c[:, :, None] + R
        M = 0.5 * (M + tr(M))
        try:
            L = np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            raise EvaluationError("exact evaluator: the lifted DARE solution gives an indefinite innovation "
                                  "covariance; W may be too ill-conditioned") from None
        if B == 1:
            from scipy.linalg import solve_triangular

            return solve_triangular(L[0], Z[0].T, lower=True, check_finite=False)[None]
        return np.linalg.solve(L, tr(Z))

    def cycle(X: np.ndarray, g: np.ndarray) -> np.ndarray:
        """The covariance one cycle after X: E(T) (X - g^T g) E(T) + Q(T)."""
        Xn = F[:, :, None] * (X - tr(g) @ g) * F[:, None, :] + QT
        return 0.5 * (Xn + tr(Xn))

    X = None if X0 is None else _fixed_point(np.array(X0, dtype=float), lambda X: cycle(X, gains(X)))
    if X is None:
        C = np.zeros((B, m, n))
        np.put_along_axis(C, p[:, :, None], c[:, :, None], axis=2)
        Y = np.linalg.solve(R, np.concatenate([C, tr(S)], axis=-1))
        RiC, RiSt = Y[..., :n], Y[..., n:]
        A = F[:, :, None] * np.eye(n)[None] - S @ RiC
        G = tr(C) @ RiC
        G = 0.5 * (G + tr(G))
        H = QT - S @ RiSt
        H = 0.5 * (H + tr(H))
        X = _sda(tr(A), G, H)
    Gt = gains(X)
    resid = cycle(X, Gt) - X
    scale = np.maximum(np.abs(X).max(axis=(-2, -1)), np.abs(QT).max(axis=(-2, -1)))
    rel = np.abs(resid).max(axis=(-2, -1)) / np.maximum(scale, 1e-300)
    if not np.all(np.isfinite(X)) or float(rel.max()) > _RESIDUAL_TOL:
        raise EvaluationError("exact evaluator: the lifted DARE solution does not satisfy the Riccati equation "
                              f"(relative residual {float(rel.max()):.2e}); W may be too ill-conditioned")
    for b, e in enumerate(els):
        e.X = 0.5 * (X[b] + X[b].T)
        e.Gt = Gt[b, : e.k.size]
        e.W = Wb[b]
        e.dt, e.K = dt, K


def _check_conditioning(W: np.ndarray, blocks: list[np.ndarray]) -> None:
    """Raise EvaluationError when W on a block (global indices) has condition number above COND_LIMIT."""
    for idx in blocks:
        if idx.size < 2:
            continue
        ev = np.linalg.eigvalsh(W[np.ix_(idx, idx)])
        if ev[0] <= ev[-1] / COND_LIMIT:
            cond = np.inf if ev[0] <= 0 else ev[-1] / ev[0]
            raise EvaluationError(f"exact evaluator: W is singular or ill-conditioned (condition number "
                                  f"{cond:.3g} > {COND_LIMIT:.0e}) on the points with process noise; "
                                  "add a nugget to the process")


def lifted_dare(observed: np.ndarray, W: np.ndarray, V: np.ndarray, dt: float) -> np.ndarray:
    """Reference: the pre-update covariance at sample 0 of the periodic steady state through the lifted
    filter DARE solved by ``control.dare`` (slow; the evaluator uses :func:`solve_lifted`).

    Parameters
    ----------
    observed : (K, N) bool
        The cycle's observation pattern; every point must be observed at least once.
    W : (N, N)
        Process noise covariance per second, positive definite (checked: condition number <= COND_LIMIT).
    V : (N,)
        Observation noise variances.
    dt : float
        Sampling period, s.

    Raises
    ------
    EvaluationError
        When W is too ill-conditioned, control.dare fails, or its solution does not satisfy the equation.
    """
    import control

    K, N = observed.shape
    W = 0.5 * (W + W.T)
    _check_conditioning(W, [np.arange(N)])
    ks, pts = np.nonzero(observed)
    m = ks.size
    C = np.zeros((m, N))
    C[np.arange(m), pts] = 1.0
    Q = K * dt * W
    R = np.minimum(ks[:, None], ks[None, :]) * dt * W[np.ix_(pts, pts)] + np.diag(V[pts])
    S = (ks[None, :] * dt) * W[:, pts]
    R = 0.5 * (R + R.T)
    try:
        X, L, _ = control.dare(np.eye(N), C.T, Q, R, S)
    except Exception as e:  # control raises ControlArgument, ValueError or LinAlgError
        detail = str(e).splitlines()[0] if str(e) else "no detail"
        raise EvaluationError(f"exact evaluator: the lifted DARE has no stabilising solution "
                              f"({type(e).__name__}: {detail})") from None
    X = 0.5 * (np.asarray(X) + np.asarray(X).T)
    PC = X @ C.T + S
    resid = Q - PC @ np.linalg.solve(C @ X @ C.T + R, PC.T)
    scale = max(float(np.abs(X).max()), float(np.abs(Q).max()))
    rel = float(np.abs(resid).max()) / scale
    if not np.all(np.isfinite(X)) or rel > _RESIDUAL_TOL or np.any(np.abs(L) >= 1):
        raise EvaluationError("exact evaluator: control.dare returned a solution that does not satisfy the "
                              f"lifted Riccati equation (relative residual {rel:.2e})")
    return X


def cycle_covariances(observed: np.ndarray, W: np.ndarray, V: np.ndarray, dt: float,
                      P0: np.ndarray | None = None) -> np.ndarray:
    """Pre-update covariances over one cycle of the periodic steady state, (K, N, N), full W.

    ``observed`` is (K, N); ``W`` (N, N); ``P0`` the initial covariance, (N,) or (N, N), used only for
    points with W_i = 0 that are never observed (their variance stays at P0_ii). Returns inf entries
    when a point with W_i > 0 is never observed.
    """
    K, N = observed.shape
    W = 0.5 * (np.asarray(W, dtype=float) + np.asarray(W, dtype=float).T)
    V = np.asarray(V, dtype=float)
    noisy = np.diag(W) > 0
    seen = observed.any(axis=0)
    if np.any(noisy & ~seen):
        return np.full((K, N, N), np.inf)
    out = np.zeros((K, N, N))
    if P0 is not None:
        p0 = np.diag(P0) if np.ndim(P0) == 2 else np.asarray(P0, dtype=float)
        lost = np.flatnonzero(~noisy & ~seen)
        out[:, lost, lost] = p0[lost]
    act = np.flatnonzero(noisy)
    if act.size:
        _check_conditioning(W, [act])
        ks, pts = np.nonzero(observed[:, act])
        e = _Element(act, ks.astype(np.int64), pts.astype(np.int64))
        with _one_blas_thread():
            solve_lifted([e], W, V, K, dt)
        out[np.ix_(np.arange(K), act, act)] = e.covs_at(np.arange(K))
    return out


def _fixed_point(X: np.ndarray, step: Callable[[np.ndarray], np.ndarray]) -> np.ndarray | None:
    """Iterate the cycle map ``step`` from a nearby solution ``X`` (B, n, n) until it converges (the
    relative change below 1e-15, or below 1e-9 and shrinking geometrically so that what is left is below
    1e-16), at most 30 times; None when it does not (the caller then solves from scratch)."""
    last = np.inf
    for _ in range(30):
        Xn = step(X)
        delta = float(np.max(np.abs(Xn - X).max(axis=(-2, -1)) / np.abs(Xn).max(axis=(-2, -1))))
        X = Xn
        r = delta / last
        if delta <= 1e-15 or (delta <= 1e-9 and r < 0.5 and delta * r / (1 - r) <= 1e-16):
            return X
        last = delta
    return None
