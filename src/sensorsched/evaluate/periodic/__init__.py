"""Exact periodic steady state of the Kalman filter for a schedule with a whole number of samples a cycle.

When the cycle time T is K sampling periods (K = T * rate whole), the sample positions repeat every
cycle: for a sampling phase phi (the time of the first sample after the vehicle passes theta = 0, in
[0, 1 / rate)) the observation pattern O_0, ..., O_{K-1} is the same in every cycle and the filter's
covariance converges to a K-periodic sequence. This module computes that sequence exactly, and its
worst case over every sampling phase.

Patterns. A sample at time t observes point i iff t lies in [t(start), t(end)) of one of its intervals,
so the pattern changes only when phi crosses one of the phase events t(boundary) mod dt. Between
consecutive events it is constant, so the midpoints between consecutive (merged) events represent every
pattern. Events closer than 1e-9 dt are merged: patterns that exist only on narrower phase sets are
artefacts of rounding (for example a dwell of d / rate minus a few ulps). Patterns are kept sparse, as
the list of (sample, point) observations, never as a (P, K, N) array.

Dominance. Removing observations never lowers a covariance (the Riccati map is monotone in the
Loewner order), so a pattern that holds every observation of another one (up to a cyclic shift of the
samples, which only relabels the cycle) is never worse on a monotone objective or on a point's peak.
Crossing one phase event adds or removes a single observation, so along the cyclic sequence of phases
about half of the patterns are dominated by a neighbour; by default (``patterns="worst"``) only the
others are solved. ``patterns="all"`` solves every distinct pattern and reports each one's values.

Lifting (full W). Take the pre-update instant of the first observation of the cycle as the reference,
let tau_j be the time of observation j (point p_j) after it and T = K dt. Over one cycle the stacked
observations are y = C x_0 + v with v_j = w_{p_j}(tau_j) + n_j, w the Wiener increment, so

    Q = T W,    R_jl = min(tau_j, tau_l) W[p_j, p_l] + delta_jl V_{p_j},    S_j = tau_j W[:, p_j]

and the reference covariance X solves the filter DARE X = X + Q - (X C^T + S)(C X C^T + R)^-1 (.)^T.
With A = I - S R^-1 C, G = C^T R^-1 C and H = Q - S R^-1 S^T that is X = H + A X (I + G X)^-1 A^T,
solved by the structure-preserving doubling algorithm (SDA; quadratic convergence, a few N^3 steps,
batched over patterns). The covariance at any instant t of the cycle then follows without stepping
through the samples: with the innovations of the observations before t, g_j (the columns of
(X C^T + S) L^-T, L the Cholesky factor of C X C^T + R),

    Sigma(t) = X + t W - sum_{tau_j < t} g_j g_j^T,

and the DARE residual is T W - sum_j g_j g_j^T (checked). For a monotone objective (and for every
point's variance) the maximum over the cycle's pre-update instants is attained at an instant that has
an observation, because the covariance only grows between them; only those instants are evaluated.
:func:`lifted_dare` keeps the same DARE through ``control.dare`` as a reference.

Blocks. Points whose process noises are uncorrelated (W_ij = 0 up to 2^-53 / N of sqrt(W_ii W_jj),
a perturbation of W below its rounding error) evolve independently: W splits into connected blocks,
each solved on its own sub-patterns, which are far fewer and far smaller. An objective that acts on a
block-diagonal covariance as the maximum over blocks (spectral radius) or the sum over blocks (trace,
log-det) is evaluated block by block (checked once per objective on random block-diagonal matrices);
any other objective is evaluated on the assembled covariance.

Diagonal W decouples into scalar periodic Riccati maps; their fixed points are computed in closed form
from the product of the determinant-one Mobius matrices U = [[1, 0], [1/V, 1]] (update) and
G = [[1, dt W], [0, 1]] (growth), rescaled after each product. The two paths agree (tested).

A point with W_i > 0 that a pattern never observes makes that pattern's objectives infinite (its
variance grows without bound); the other points keep their finite steady state (the marginal filter
of the observed points). A point with W_i = 0 is 0 in the steady state once observed, else keeps its
initial variance.

Padding. A schedule whose T * rate is not whole is first padded to ceil(T * rate) / rate on segments
outside every region (``pad_profile``); that leaves every dwell unchanged and, since Lemma 3's bound
depends on T only through ceil(T * rate), also the knockdown bound. The result says so
(``padded``, ``cycle_time``).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..errors import EvaluationError
from ..interfaces import Objective
from ..intervals import observation_mask, pieces
from ..problem import Problem
from ..profile import VelocityProfile, ceil_samples, is_whole, pad_to_whole

__all__ = ["PeriodicResult", "phase_patterns", "pad_profile", "steady_state", "cycle_covariances",
           "lifted_dare", "solve_lifted", "COND_LIMIT"]

#: Largest condition number of W (per block of correlated points with process noise) accepted.
COND_LIMIT = 1e12
#: Events closer than this fraction of a sampling period are merged.
_EVENT_TOL = 1e-9
#: Largest relative residual of the DARE solution accepted.
_RESIDUAL_TOL = 1e-7
#: SDA stops when the solution changes by less than this (relative to its largest entry).
_SDA_TOL = 1e-14
_SDA_MAX_ITER = 80
#: Largest number of doubles of working arrays in one batch of the block solver.
_BATCH_DOUBLES = 4_000_000
#: Blocks of at least this many points are solved pattern after pattern from the previous solution.
_WARM_MIN = 40


@dataclass(frozen=True, eq=False)
class PeriodicResult:
    """The exact periodic steady state of one schedule, worst case over all sampling phases.

    Attributes
    ----------
    values : (M,)
        Worst case over phases of the maximum over the cycle's pre-update instants, per objective.
    point_peaks : (N,)
        Worst case over phases of each point's largest pre-update variance over the cycle (inf for a
        point with W_i > 0 that some phase never observes).
    unobserved : (N,) bool
        Points with W_i > 0 that some phase never observes.
    samples : int
        K, sampling periods per cycle.
    cycle_time : float
        T in s (the padded one when ``padded``).
    padded : bool
        Whether the schedule was padded to a whole number of sampling periods.
    method : str
        ``"mobius"`` (diagonal W) or ``"dare"`` (lifted DARE, solved by doubling).
    worst_phases : (M,)
        A sampling phase (s, in [0, 1 / rate)) that attains each objective's worst case.
    patterns : int
        Number of distinct observation patterns over the phases.
    solved : int
        Number of (block, pattern) steady states computed (fewer than patterns x blocks thanks to
        dominance and blocks).
    phases, phase_values, phase_peaks : (P,), (P, M), (P, N) or None
        With ``patterns="all"``: a representative phase of each distinct pattern, its values and its
        points' peaks. None otherwise.
    """

    values: np.ndarray
    point_peaks: np.ndarray
    unobserved: np.ndarray
    samples: int
    cycle_time: float
    padded: bool
    method: str
    worst_phases: np.ndarray
    patterns: int
    solved: int
    phases: np.ndarray | None = None
    phase_values: np.ndarray | None = None
    phase_peaks: np.ndarray | None = None


@contextlib.contextmanager
def _one_blas_thread() -> Iterator[None]:
    """Run BLAS single-threaded: the matrices are small, and a multi-threaded OpenBLAS makes their
    solves many times slower (more on a busy machine). No-op without threadpoolctl."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover
        yield
        return
    with threadpool_limits(limits=1, user_api="blas"):
        yield


# --- padding and phases ---------------------------------------------------------------------------
def pad_profile(problem: Problem, profile: VelocityProfile) -> tuple[VelocityProfile, bool]:
    """``profile`` padded to a whole number of sampling periods, on segments outside every region.

    When those segments cannot absorb the extra time within v_min (or there are none: every segment
    touches a region), they are slowed to v_min and the rest is spread uniformly over the other
    segments. That lengthens some dwells, so every dwell time the schedule guarantees still holds.

    Raises
    ------
    EvaluationError
        When the whole path at v_min cannot absorb the extra time.
    """
    if is_whole(profile.cycle_time, problem.rate):
        return profile, False
    ov = problem.segment_overlaps(profile.segments)
    free = np.bincount(ov.indices[ov.data > 0], minlength=profile.segments) == 0
    a_max = 1.0 / problem.v_min
    target = float(ceil_samples(profile.cycle_time, problem.rate)) / problem.rate
    room = float(np.sum(np.maximum(a_max - profile.alpha[free], 0.0))) * profile.segment_length
    try:
        if room >= (target - profile.cycle_time) * (1 + 1e-9):
            return pad_to_whole(profile, problem.rate, free, a_max)
        alpha = np.array(profile.alpha)
        alpha[free] = np.maximum(alpha[free], a_max)
        slowed = VelocityProfile(alpha, profile.length)
        if is_whole(slowed.cycle_time, problem.rate):
            return slowed, True
        out, _ = pad_to_whole(slowed, problem.rate, ~free, a_max)
        return out, True
    except ValueError as e:
        raise EvaluationError(f"exact evaluator: {e}") from None


def _samples(problem: Problem, profile: VelocityProfile) -> int:
    if not is_whole(profile.cycle_time, problem.rate):
        raise EvaluationError(f"exact evaluator: a cycle of {profile.cycle_time:.12g} s is not a whole "
                              f"number of sampling periods at {problem.rate:g} Hz (pad it first)")
    return int(ceil_samples(profile.cycle_time, problem.rate))


def _phase_points(problem: Problem, profile: VelocityProfile) -> np.ndarray:
    """One phase (s, in [0, dt)) in every gap between consecutive merged phase events, in cyclic order."""
    dt = 1.0 / problem.rate
    bounds = [b for ivs in problem.intervals for iv in ivs for b in (iv.start, iv.end)]
    if not bounds:
        return np.array([0.5 * dt])
    ev = np.sort(np.mod(profile.time_at(np.array(bounds, dtype=float)), dt))
    keep = np.concatenate([[True], np.diff(ev) > _EVENT_TOL * dt])
    ev = ev[keep]
    if ev.size > 1 and ev[0] + dt - ev[-1] <= _EVENT_TOL * dt:
        ev = ev[:-1]
    nxt = np.concatenate([ev[1:], [ev[0] + dt]])
    return np.mod(0.5 * (ev + nxt), dt)


@dataclass(frozen=True, eq=False)
class _Patterns:
    """Observations of every phase, sparse: phase p observes point ``pt[j]`` at sample ``k[j]`` for
    j in ptr[p]:ptr[p+1], sorted by (sample, point)."""

    phases: np.ndarray
    ptr: np.ndarray
    k: np.ndarray
    pt: np.ndarray
    K: int
    N: int

    def of(self, p: int) -> tuple[np.ndarray, np.ndarray]:
        a, b = self.ptr[p], self.ptr[p + 1]
        return self.k[a:b], self.pt[a:b]

    def codes(self, p: int) -> np.ndarray:
        k, pt = self.of(p)
        return k.astype(np.int64) * self.N + pt


def _pattern_set(problem: Problem, profile: VelocityProfile) -> _Patterns:
    """The observations at every representative phase (same membership test as ``observation_mask``)."""
    K = _samples(problem, profile)
    N = problem.N
    dt = 1.0 / problem.rate
    phases = _phase_points(problem, profile)
    a_s, b_s, w_s = pieces(problem.intervals, problem.length, sort=True)
    disjoint = a_s.size == 0 or bool(np.all(a_s[1:] >= b_s[:-1]))
    ks, pts, counts = [], [], np.zeros(phases.size, dtype=np.int64)
    chunk = max(1, int(2_000_000 // max(K * (1 if disjoint else N), 1)))
    steps = np.arange(K) * dt
    for c0 in range(0, phases.size, chunk):
        ph = phases[c0 : c0 + chunk]
        theta = profile.theta_at(ph[:, None] + steps[None, :])
        if a_s.size == 0:
            continue
        if disjoint:
            j = np.searchsorted(a_s, theta, side="right") - 1
            jj = np.maximum(j, 0)
            hit = (j >= 0) & (theta < b_s[jj])
            r, k = np.nonzero(hit)
            pt = w_s[jj[r, k]]
        else:
            mask = observation_mask(problem.intervals, problem.length, theta)
            r, k, pt = np.nonzero(mask)
        ks.append(k)
        pts.append(pt)
        counts[c0 : c0 + ph.size] = np.bincount(r, minlength=ph.size)
    ptr = np.concatenate([[0], np.cumsum(counts)])
    k_all = np.concatenate(ks).astype(np.int64) if ks else np.zeros(0, dtype=np.int64)
    pt_all = np.concatenate(pts).astype(np.int64) if pts else np.zeros(0, dtype=np.int64)
    return _Patterns(phases, ptr, k_all, pt_all, K, N)


def phase_patterns(problem: Problem, profile: VelocityProfile) -> tuple[np.ndarray, np.ndarray]:
    """Every distinct observation pattern of a cycle, with a representative phase (dense; small cases).

    ``profile.cycle_time * rate`` must be whole (K samples a cycle).

    Returns
    -------
    phases : (P,) s, in [0, 1 / rate)
    observed : (P, K, N) bool, point i observed at sample k = 0 .. K-1 (at time phase + k / rate)
    """
    pat = _pattern_set(problem, profile)
    ids, first = _distinct([pat.codes(p) for p in range(pat.phases.size)])
    out = np.zeros((len(first), pat.K, pat.N), dtype=bool)
    for q, p in enumerate(first):
        k, pt = pat.of(p)
        out[q, k, pt] = True
    return pat.phases[first], out


# --- distinct patterns and dominance --------------------------------------------------------------
def _distinct(codes: list[np.ndarray]) -> tuple[np.ndarray, list[int]]:
    """Id of each entry's distinct value (in order of first occurrence) and the first occurrences."""
    seen: dict[bytes, int] = {}
    ids = np.empty(len(codes), dtype=np.int64)
    first: list[int] = []
    for p, c in enumerate(codes):
        key = c.tobytes()
        q = seen.get(key)
        if q is None:
            q = seen[key] = len(first)
            first.append(p)
        ids[p] = q
    return ids, first


def _covers(u: np.ndarray, v: np.ndarray, K: int, N: int) -> bool:
    """Whether every observation of ``u`` (codes k * N + i) is one of ``v``'s, up to a shift of -1, 0, 1."""
    if u.size > v.size:
        return False
    if u.size == 0:
        return True
    k, i = np.divmod(u, N)
    for s in (0, 1, -1):
        c = np.sort(((k + s) % K) * N + i) if s else u
        pos = np.searchsorted(v, c)
        if np.all(pos < v.size) and np.array_equal(v[np.minimum(pos, v.size - 1)], c):
            return True
    return False


def _undominated(ids: np.ndarray, codes: list[np.ndarray], K: int, N: int) -> np.ndarray:
    """Which distinct patterns (``codes[q]``, sorted) no cyclic neighbour in the phase sequence ``ids``
    dominates (a neighbour with a subset of the observations; equal ones: the first is kept)."""
    keep = np.ones(len(codes), dtype=bool)
    seq = [int(q) for q in ids]
    seq = [q for t, q in enumerate(seq) if q != seq[t - 1]] if len(set(seq)) > 1 else seq[:1]
    n = len(seq)
    if n <= 1:
        return keep
    for t, v in enumerate(seq):
        if not keep[v]:
            continue
        for u in (seq[t - 1], seq[(t + 1) % n]):
            if u == v:
                continue
            cu, cv = codes[u], codes[v]
            if (cu.size < cv.size or (cu.size == cv.size and u < v)) and _covers(cu, cv, K, N):
                keep[v] = False
                break
    return keep


# --- how objectives act on blocks ----------------------------------------------------------------
_RULES: dict[tuple[type, str, bool | str], str] = {}  # (objective class, repr, diagonal or test)


def _rule(obj: Objective, diagonal: bool) -> str:
    """``"max"`` or ``"sum"`` when ``obj`` of a block-diagonal covariance is the max or the sum of its
    values on the blocks (checked on random matrices), else ``"other"``."""
    key = (type(obj), repr(obj), diagonal)
    if key in _RULES:
        return _RULES[key]
    rng = np.random.default_rng(12345)
    rule = None
    try:
        for sizes in ((2, 3), (1, 2, 1), (3, 1)):
            blocks = []
            for n in sizes:
                a = rng.standard_normal((n, n + 2))
                blocks.append(a @ a.T / (n + 2) + 0.1 * np.eye(n))
            N = sum(sizes)
            full = np.zeros((N, N))
            o = 0
            for b in blocks:
                full[o : o + b.shape[0], o : o + b.shape[0]] = b
                o += b.shape[0]
            if diagonal:
                parts = [float(obj.of_diagonal(np.diag(b))) for b in blocks]
                whole = float(obj.of_diagonal(np.diag(full)))
            else:
                parts = [float(obj.of_matrix(b)) for b in blocks]
                whole = float(obj.of_matrix(full))
            tol = 1e-10 * max(1.0, abs(whole))
            here = "max" if abs(whole - max(parts)) <= tol else ("sum" if abs(whole - sum(parts)) <= tol else "other")
            if rule is None:
                rule = here
            elif rule != here:
                rule = "other"
    except Exception:  # an objective that cannot take these matrices is evaluated as a whole
        rule = "other"
    _RULES[key] = rule or "other"
    return _RULES[key]


# --- the lifted DARE, solved by doubling, batched ---------------------------------------------------
def _sda(A: np.ndarray, G: np.ndarray, H: np.ndarray) -> np.ndarray:
    """Solve X = A^T X (I + G X)^-1 A + H for a batch (B, n, n) by structure-preserving doubling."""
    n = A.shape[-1]
    eye = np.eye(n)
    tr = lambda x: np.swapaxes(x, -1, -2)  # noqa: E731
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
            out[sel] = self.X[None] + (rel[sel] * self.dt)[:, None, None] * self.W[None] - (base[None] + part)
        return out

    def diag_at_events(self) -> np.ndarray:
        """Pre-update variances of the block's points at its observation samples, (E, n)."""
        assert self.X is not None and self.Gt is not None and self.W is not None
        ke, je = self.events()
        c = np.concatenate([np.zeros((1, self.Gt.shape[1])), np.cumsum(self.Gt**2, axis=0)])
        t = (ke - self.k[0]) * self.dt
        return np.diagonal(self.X)[None] + t[:, None] * np.diagonal(self.W)[None] - c[je]


def solve_lifted(elements: Sequence[_Element], W: np.ndarray, V: np.ndarray, K: int, dt: float) -> None:
    """Solve the lifted DARE of every element (batched by block size); fills ``X`` and ``Gt``.

    ``W`` (N, N) and ``V`` (N,) are the problem's; each element's block is ``W[idx][:, idx]``. Blocks of
    at least ``_WARM_MIN`` points are solved one sub-pattern after the other, each from the previous
    one's covariance by plain fixed-point iteration of the lifted cycle map (neighbouring patterns differ
    by a few observations, and the iteration contracts fast); doubling is the fallback and the start.
    """
    groups: dict[int, list[_Element]] = {}
    for e in elements:
        groups.setdefault(e.idx.size, []).append(e)
    T = K * dt
    for n, group in groups.items():
        if n >= _WARM_MIN:
            prev: _Element | None = None
            for e in group:
                X0 = None
                if prev is not None and prev.idx is e.idx:
                    X0 = prev.covs_at(np.array([e.k[0]]))
                _solve_batch([e], W, V, T, K, dt, n, e.k.size, X0)
                prev = e
            continue
        m_max = max(e.k.size for e in group)
        per = 10 * n * n + 4 * m_max * m_max + 8 * n * m_max
        chunk = max(1, _BATCH_DOUBLES // per)
        for c0 in range(0, len(group), chunk):
            _solve_batch(group[c0 : c0 + chunk], W, V, T, K, dt, n, max(e.k.size for e in group[c0 : c0 + chunk]))


def _solve_batch(els: list[_Element], W: np.ndarray, V: np.ndarray, T: float, K: int, dt: float, n: int,
                 m: int, X0: np.ndarray | None = None) -> None:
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
    tr = lambda x: np.swapaxes(x, -1, -2)  # noqa: E731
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

    X = None
    if X0 is not None:  # fixed-point iteration of the cycle map from a nearby solution
        X, last = np.array(X0, dtype=float), np.inf
        for _ in range(30):
            g = gains(X)
            Xn = X + T * Wb - tr(g) @ g
            Xn = 0.5 * (Xn + tr(Xn))
            delta = float(np.max(np.abs(Xn - X).max(axis=(-2, -1)) / np.abs(Xn).max(axis=(-2, -1))))
            X = Xn
            r = delta / last
            if delta <= 1e-15 or (delta <= 1e-9 and r < 0.5 and delta * r / (1 - r) <= 1e-16):
                break
            last = delta
        else:
            X = None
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


def _blocks(W: np.ndarray, noisy: np.ndarray) -> list[np.ndarray]:
    """Connected blocks of the points with process noise, coupled where |W_ij| > 2^-53 / N sqrt(W_ii W_jj)."""
    from scipy.sparse.csgraph import connected_components

    act = np.flatnonzero(noisy)
    if act.size == 0:
        return []
    Wa = W[np.ix_(act, act)]
    d = np.sqrt(np.diag(Wa))
    link = np.abs(Wa) > (2.0**-53 / act.size) * d[:, None] * d[None, :]
    ncomp, lab = connected_components(link, directed=False)
    order = np.argsort(lab, kind="stable")
    cuts = np.flatnonzero(np.diff(lab[order])) + 1
    return [act[g] for g in np.split(order, cuts)]


def _check_conditioning(W: np.ndarray, blocks: list[np.ndarray]) -> None:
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


# --- the diagonal path: Mobius fixed points, per (pattern, point) ---------------------------------------
def _diagonal_pairs(pat: _Patterns, first: list[int], W: np.ndarray, V: np.ndarray,
                    dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per observation of every (pattern q, point i) pair: keys, samples, pre- and post-update variances.

    Returns key (q * N + i), k, pre, post (sorted by key then k) and the peaks (Q, N) (0 for a point
    never observed; see the caller).
    """
    N, K = pat.N, pat.K
    qs = np.concatenate([np.full(pat.ptr[p + 1] - pat.ptr[p], q, dtype=np.int64) for q, p in enumerate(first)]
                        + [np.zeros(0, dtype=np.int64)])
    ks = np.concatenate([pat.of(p)[0] for p in first] + [np.zeros(0, dtype=np.int64)])
    pts = np.concatenate([pat.of(p)[1] for p in first] + [np.zeros(0, dtype=np.int64)])
    key = qs * N + pts
    order = np.lexsort((ks, key))
    key, ks, pts = key[order], ks[order], pts[order]
    peaks = np.zeros((len(first), N))
    if key.size == 0:
        return key, ks, np.zeros(0), np.zeros(0), peaks
    start = np.flatnonzero(np.concatenate([[True], key[1:] != key[:-1]]))
    count = np.diff(np.concatenate([start, [key.size]]))
    nxt = np.concatenate([ks[1:], [0]])
    gap = np.where(np.arange(key.size) + 1 < np.repeat(start + count, count), nxt - ks, 0)
    last = start + count - 1
    gap[last] = K - ks[last] + ks[start]
    g = gap * dt * W[pts]
    iv = 1.0 / V[pts]
    # the cycle map of each pair, U at its first observation acting first; rescaled products
    P = start.size
    m11, m12, m21, m22 = np.ones(P), np.zeros(P), np.zeros(P), np.ones(P)
    for j in range(int(count.max())):
        act = np.flatnonzero(count > j)
        r = start[act] + j
        a21 = m21[act] + m11[act] * iv[r]
        a22 = m22[act] + m12[act] * iv[r]
        a11 = m11[act] + g[r] * a21
        a12 = m12[act] + g[r] * a22
        s = np.maximum(np.maximum(np.abs(a11), np.abs(a12)), np.maximum(np.abs(a21), np.abs(a22)))
        m11[act], m12[act], m21[act], m22[act] = a11 / s, a12 / s, a21 / s, a22 / s
    a = m11 - m22
    root = np.sqrt(a * a + 4.0 * m12 * m21)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.where(a >= 0, (a + root) / (2.0 * m21), 2.0 * m12 / (root - a))
    wpair = W[pts[start]]
    lam = np.where(wpair == 0, 0.0, lam)
    pre = np.empty(key.size)
    post = np.empty(key.size)
    cur = lam.copy()
    for j in range(int(count.max())):
        act = np.flatnonzero(count > j)
        r = start[act] + j
        pre[r] = cur[act]
        u = cur[act] * V[pts[r]] / (cur[act] + V[pts[r]])
        post[r] = u
        cur[act] = u + g[r]
    pk = np.maximum.reduceat(pre, start)
    peaks.reshape(-1)[key[start]] = pk
    return key, ks, pre, post, peaks


def _diagonal_at(q: int, events: np.ndarray, key: np.ndarray, ks: np.ndarray, post: np.ndarray,
                 W: np.ndarray, N: int, K: int, dt: float, const: np.ndarray) -> np.ndarray:
    """Pre-update variances of every point of pattern q at samples ``events``, (E, N).

    Points never observed in q get ``const`` (inf for W_i > 0, their initial variance otherwise).
    """
    lo, hi = np.searchsorted(key, [q * N, (q + 1) * N])
    kk, pp, po = ks[lo:hi], key[lo:hi] - q * N, post[lo:hi]
    out = np.broadcast_to(const, (events.size, N)).copy()
    if kk.size == 0:
        return out
    stride = K + 1
    ref = pp * stride + kk  # sorted (by point, then sample)
    query = np.arange(N)[None, :] * stride + events[:, None]
    j = np.searchsorted(ref, query, side="left") - 1  # last observation before the event, same point?
    first = np.searchsorted(ref, np.arange(N) * stride)
    lastp = np.searchsorted(ref, np.arange(N) * stride + stride) - 1
    has = lastp >= first
    same = (j >= 0) & (j >= first[None, :])
    j = np.where(same, j, lastp[None, :])  # wrap: the last observation of the previous cycle
    jj = np.clip(j, 0, kk.size - 1)
    elapsed = np.mod(events[:, None] - kk[jj] - 1, K) + 1
    val = po[jj] + elapsed * dt * W[None, :]
    return np.where(has[None, :], val, out)


# --- the evaluator ------------------------------------------------------------------------------------
def steady_state(
    problem: Problem,
    profile: VelocityProfile,
    objectives: Sequence[Objective],
    *,
    initial_covariance: np.ndarray | None = None,
    method: Literal["auto", "mobius", "dare"] = "auto",
    patterns: Literal["worst", "all"] = "worst",
) -> PeriodicResult:
    """Exact periodic steady state of ``profile`` on ``problem``, worst case over every sampling phase.

    Parameters
    ----------
    problem : Problem
    profile : VelocityProfile
        Padded to a whole number of sampling periods first when needed.
    objectives : M objectives
        Each is evaluated at the cycle's pre-update instants (those with an observation, for a monotone
        objective); the figure is the maximum.
    initial_covariance : (N,) or (N, N), optional
        Only used for points with W_i = 0 that are never observed; default diag(V).
    method : {"auto", "mobius", "dare"}
        ``auto``: closed-form Mobius fixed points for diagonal W, the lifted DARE otherwise. ``dare``
        forces the DARE (also for diagonal W); ``mobius`` needs diagonal W.
    patterns : {"worst", "all"}
        ``worst`` (default) solves only the patterns no neighbouring pattern dominates (all of them for a
        non-monotone objective), which gives the same worst case and point peaks; ``all`` solves every
        distinct pattern and reports each one (``phases``, ``phase_values``, ``phase_peaks``).
    """
    if patterns not in ("worst", "all"):
        raise ValueError(f"patterns must be 'worst' or 'all', got {patterns!r}")
    prof, padded = pad_profile(problem, profile)
    pat = _pattern_set(problem, prof)
    K, N = pat.K, pat.N
    dt = 1.0 / problem.rate
    V = problem.V
    P0 = problem.V if initial_covariance is None else np.asarray(initial_covariance, dtype=float)
    p0 = np.diag(P0) if P0.ndim == 2 else P0
    if method == "auto":
        method = "mobius" if problem.diagonal else "dare"
    if method == "mobius" and not problem.diagonal:
        raise EvaluationError("exact evaluator: the Mobius path needs a diagonal W")
    if method not in ("mobius", "dare"):
        raise ValueError(f"unknown method {method!r}")
    w = problem.W_diag
    noisy = w > 0
    codes = [pat.codes(p) for p in range(pat.phases.size)]
    ids, first = _distinct(codes)
    dcodes = [codes[p] for p in first]
    Q = len(first)
    seen = np.zeros((Q, N), dtype=bool)
    for q, c in enumerate(dcodes):
        seen[q, c % N] = True
    unobserved_q = noisy[None, :] & ~seen
    bad_q = np.asarray(unobserved_q.any(axis=1), dtype=bool)
    everything = patterns == "all" or any(not o.monotone for o in objectives)
    need_q = np.ones(Q, dtype=bool) if everything else _undominated(ids, dcodes, K, N)
    ctx = _Context(pat, ids, first, dcodes, need_q, seen, bad_q, noisy, p0, V, dt, everything)
    if method == "mobius":
        values, worst_q, vals_q, peaks_q, point_peaks, solved = _mobius_values(ctx, w, objectives)
    else:
        with _one_blas_thread():
            values, worst_q, vals_q, peaks_q, point_peaks, solved = _dare_values(ctx, problem.W_matrix, objectives,
                                                                                 patterns == "all")
    unobserved = np.asarray(unobserved_q.any(axis=0), dtype=bool)
    point_peaks = np.where(unobserved, np.inf, point_peaks)
    extra: dict[str, Any] = {}
    if patterns == "all":
        extra = {"phases": pat.phases[first], "phase_values": vals_q,
                 "phase_peaks": np.where(unobserved_q, np.inf, peaks_q)}
    worst = np.array([pat.phases[first[int(q)]] for q in worst_q])
    return PeriodicResult(np.asarray(values, dtype=float), point_peaks, unobserved, K, prof.cycle_time, padded,
                          method, worst, Q, solved, **extra)


@dataclass(frozen=True, eq=False)
class _Context:
    pat: _Patterns
    ids: np.ndarray  # distinct pattern of every phase
    first: list[int]  # first phase of every distinct pattern
    dcodes: list[np.ndarray]  # observations of every distinct pattern
    need_q: np.ndarray  # distinct patterns to evaluate
    seen: np.ndarray  # (Q, N)
    bad_q: np.ndarray  # (Q,)
    noisy: np.ndarray  # (N,)
    p0: np.ndarray
    V: np.ndarray
    dt: float
    everything: bool  # every pattern is needed (patterns="all" or a non-monotone objective)

    def instants(self, q: int, monotone: bool) -> np.ndarray:
        if not monotone:
            return np.arange(self.pat.K)
        ks = np.unique(self.dcodes[q] // self.pat.N)
        return ks if ks.size else np.zeros(1, dtype=np.int64)

    def quiet_const(self, q: int) -> np.ndarray:
        """Steady variances of the noiseless points in pattern q: 0 once observed, else p0."""
        quiet = ~self.noisy
        return np.where(self.seen[q, quiet], 0.0, self.p0[quiet])


def _best(vals: np.ndarray, need: np.ndarray) -> tuple[float, int]:
    v = np.where(need, vals, -np.inf)
    q = int(np.argmax(v))
    return float(v[q]), q


def _mobius_values(ctx: _Context, w: np.ndarray, objectives: Sequence[Objective]) -> tuple:
    pat = ctx.pat
    N, K = pat.N, pat.K
    key, ks, pre, post, peaks = _diagonal_pairs(pat, ctx.first, w, ctx.V, ctx.dt)
    const = np.where(ctx.noisy, np.inf, ctx.p0)
    peaks = np.where(ctx.seen, peaks, const[None, :])
    Q = len(ctx.first)
    vals = np.full((Q, len(objectives)), -np.inf)
    values, worst_q = [], []
    for j, o in enumerate(objectives):
        if o.monotone and _rule(o, diagonal=True) == "max":
            vals[:, j] = o.of_diagonal(peaks)
            need = np.ones(Q, dtype=bool)
        else:
            need = ctx.need_q
            for qi in np.flatnonzero(need & ~ctx.bad_q).tolist():
                ev = ctx.instants(qi, o.monotone)
                var = _diagonal_at(qi, ev, key, ks, post, w, N, K, ctx.dt, const)
                vals[qi, j] = np.max(o.of_diagonal(var))
        vals[ctx.bad_q, j] = np.inf
        v, q = _best(vals[:, j], need)
        values.append(v)
        worst_q.append(q)
    return values, worst_q, vals, peaks, peaks.max(axis=0) if Q else np.zeros(N), Q


def _dare_values(ctx: _Context, W: np.ndarray, objectives: Sequence[Objective], report_all: bool) -> tuple:
    """Worst values (M,), the distinct pattern attaining each, per-pattern values (Q, M) and peaks (Q, N)
    (with ``report_all``), the point peaks (N,) and the number of block steady states solved."""
    pat = ctx.pat
    N, K = pat.N, pat.K
    W = 0.5 * (W + W.T)
    blocks = _blocks(W, ctx.noisy)
    _check_conditioning(W, blocks)
    Q, M = len(ctx.first), len(objectives)
    rules = [_rule(o, diagonal=False) for o in objectives]
    whole = ctx.everything or any(r != "max" for r in rules)
    # sub-patterns of every block, per distinct global pattern
    sub_ids: list[np.ndarray] = []
    sub_codes: list[list[np.ndarray]] = []
    for idx in blocks:
        local = np.full(N, -1, dtype=np.int64)
        local[idx] = np.arange(idx.size)
        cs = []
        for c in ctx.dcodes:
            lc = local[c % N]
            keep = lc >= 0
            cs.append((c[keep] // N) * idx.size + lc[keep])
        sid_q, sfirst = _distinct(cs)
        sub_ids.append(sid_q)
        sub_codes.append([cs[q] for q in sfirst])
    # the sub-patterns to solve: the undominated ones (enough for max-rule objectives and the peaks) and
    # those of every needed global pattern when an objective needs whole patterns
    elems_of: list[dict[int, _Element | None]] = []
    elements: list[_Element] = []
    for b, idx in enumerate(blocks):
        n = idx.size
        nb = _undominated(sub_ids[b][ctx.ids], sub_codes[b], K, n)
        if whole:
            nb[np.unique(sub_ids[b][ctx.need_q])] = True
        got: dict[int, _Element | None] = {}
        for s in np.flatnonzero(nb):
            k, lp = np.divmod(sub_codes[b][s], n)
            present = np.unique(lp)
            e: _Element | None
            if present.size == n:
                e = _Element(idx, k, lp)
            elif present.size:  # some point never observed: solve the marginal filter of the others
                remap = np.full(n, -1, dtype=np.int64)
                remap[present] = np.arange(present.size)
                e = _Element(idx[present], k, remap[lp], bad=True)
            else:
                e = None
            got[int(s)] = e
            if e is not None:
                elements.append(e)
        elems_of.append(got)
    solve_lifted(elements, W, ctx.V, K, ctx.dt)
    point_peaks = np.where(ctx.noisy, -np.inf, 0.0)
    for e in elements:
        point_peaks[e.idx] = np.maximum(point_peaks[e.idx], e.diag_at_events().max(axis=0))
    quiet_lost = ~ctx.noisy & ~ctx.seen.all(axis=0)
    point_peaks = np.where(ctx.noisy, point_peaks, np.where(quiet_lost, ctx.p0, 0.0))
    vals = np.full((Q, M), -np.inf)
    values, worst_q = [], []
    for j, (o, rule) in enumerate(zip(objectives, rules, strict=True)):
        if rule == "max":
            v, q = _values_max(o, blocks, sub_ids, elems_of, ctx, vals[:, j], report_all)
        else:
            _values_whole(o, rule, blocks, sub_ids, elems_of, ctx, vals[:, j])
            vals[ctx.bad_q, j] = np.inf
            v, q = _best(vals[:, j], ctx.need_q)
        values.append(v)
        worst_q.append(q)
    if report_all:
        vals[ctx.bad_q] = np.inf
    peaks_q = None
    if report_all:
        peaks_q = np.zeros((Q, N))
        for q in range(Q):
            row = np.where(ctx.noisy, -np.inf, 0.0)
            row[~ctx.noisy] = ctx.quiet_const(q)
            for b in range(len(blocks)):
                e = elems_of[b].get(int(sub_ids[b][q]))
                if e is not None:
                    row[e.idx] = e.diag_at_events().max(axis=0)
            peaks_q[q] = row
    return values, worst_q, vals, peaks_q, point_peaks, len(elements)


def _spectral(o: Objective) -> bool:
    """Whether ``o`` of a symmetric matrix is its largest eigenvalue (checked on random matrices)."""
    key = (type(o), repr(o), "spectral")
    if key not in _RULES:
        rng = np.random.default_rng(54321)
        ok = True
        try:
            for n in (1, 2, 4):
                a = rng.standard_normal((3, n, n + 1))
                m = a @ np.swapaxes(a, 1, 2) + 0.05 * np.eye(n)
                ok &= bool(np.allclose(o.of_matrix(m), np.linalg.eigvalsh(m)[:, -1], rtol=1e-12, atol=0))
        except Exception:
            ok = False
        _RULES[key] = "yes" if ok else "no"
    return _RULES[key] == "yes"


def _values_max(o: Objective, blocks: list[np.ndarray], sub_ids: list[np.ndarray], elems_of: list[dict],
                ctx: _Context, col: np.ndarray, report_all: bool) -> tuple[float, int]:
    """A max-rule objective: worst over blocks and their solved sub-patterns (and noiseless points).

    Fills ``col`` (Q,) with every pattern's value when ``report_all`` (every sub-pattern is solved then).
    For the largest eigenvalue, instants are skipped that cannot beat the value that matters (the worst
    so far; that of its own pattern with ``report_all``): observations only lower the covariance, so by
    Weyl's inequality lambda(Sigma(t)) <= lambda(Sigma(t_f)) + (t - t_f) lambda(W) after an evaluated t_f.
    """
    Q = len(ctx.first)
    spectral = o.monotone and _spectral(o)
    order = []
    for b in range(len(blocks)):
        for s, e in elems_of[b].items():
            lead = np.inf if (e is None or e.bad) else float(e.diag_at_events().max())
            order.append((lead, b, s, e))
    order.sort(key=lambda t: -t[0])
    best, best_q = -np.inf, 0
    lam_w: dict[int, float] = {}
    val_s: list[dict[int, float]] = [{} for _ in blocks]
    for _, b, s, e in order:
        if e is None or e.bad:
            v = np.inf
        elif not spectral:
            ks = e.events()[0] if o.monotone else np.arange(e.K)
            v = -np.inf
            for c0 in range(0, ks.size, 64):
                v = max(v, float(np.max(o.of_matrix(e.covs_at(ks[c0 : c0 + 64])))))
        else:
            if e.idx.size not in lam_w:
                lam_w.clear()
            lw = lam_w.setdefault(e.idx.size, float(np.linalg.eigvalsh(e.W)[-1]))
            v = _max_eigen_chain(o, e, lw, -np.inf if report_all else best)
        val_s[b][s] = v
        if v > best:
            best, best_q = v, int(np.flatnonzero(sub_ids[b] == s)[0])
    if report_all:
        for b in range(len(blocks)):
            for q in range(Q):
                col[q] = max(col[q], val_s[b][int(sub_ids[b][q])])
    if (~ctx.noisy).any():
        for q in range(Q):
            v = float(np.max(o.of_matrix(ctx.quiet_const(q)[:, None, None])))
            if v > best:
                best, best_q = v, q
            if report_all:
                col[q] = max(col[q], v)
    return best, best_q


def _top_eigenvalues(covs: np.ndarray) -> np.ndarray:
    """Largest eigenvalue of each symmetric matrix (LAPACK dsyevr for that eigenvalue alone)."""
    from scipy.linalg import eigh

    n = covs.shape[-1]
    if n <= 32:
        return np.linalg.eigvalsh(covs)[:, -1]
    return np.array([eigh(c, eigvals_only=True, subset_by_index=[n - 1, n - 1], driver="evr",
                         check_finite=False)[0] for c in covs])


def _max_eigen_chain(o: Objective, e: _Element, lam_w: float, floor: float, run: int = 1) -> float:
    """Largest eigenvalue of ``e``'s covariance over its observation instants, or any value <= ``floor``
    when it cannot exceed ``floor``; evaluates only instants the Weyl chain cannot rule out. (``o`` is
    the top eigenvalue, checked by :func:`_spectral`; it is computed here for that eigenvalue alone.)"""
    ks = e.events()[0]
    t = (ks - ks[0]) * e.dt
    v = -np.inf
    offset = np.inf  # min over evaluated instants g of lambda_g - t_g lambda_W
    i = 0
    while i < ks.size:
        if t[i] * lam_w + offset <= max(v, floor):
            i += 1
            continue
        f = _top_eigenvalues(e.covs_at(ks[i : i + run]))
        v = max(v, float(f.max()))
        offset = min(offset, float(np.min(f - t[i : i + run] * lam_w)))
        i += run
    return v


def _values_whole(o: Objective, rule: str, blocks: list[np.ndarray], sub_ids: list[np.ndarray],
                  elems_of: list[dict], ctx: _Context, col: np.ndarray) -> None:
    """A sum-rule or other objective of every needed pattern at the pattern's instants; fills ``col``."""
    pat = ctx.pat
    N, K = pat.N, pat.K
    quiet = np.flatnonzero(~ctx.noisy)
    memo: dict[tuple[int, int], np.ndarray] = {}
    for q in np.flatnonzero(ctx.need_q & ~ctx.bad_q):
        ks = ctx.instants(int(q), o.monotone)
        qc = ctx.quiet_const(int(q))
        if rule == "sum":
            total = np.zeros(ks.size)
            for b in range(len(blocks)):
                s = int(sub_ids[b][q])
                e = elems_of[b][s]
                arr = memo.get((b, s))
                if arr is None:
                    arr = memo[(b, s)] = np.full(K, np.nan)
                miss = ks[np.isnan(arr[ks])]
                for c0 in range(0, miss.size, 256):
                    kk = miss[c0 : c0 + 256]
                    arr[kk] = o.of_matrix(e.covs_at(kk))
                total += arr[ks]
            for c in qc:
                total += float(o.of_matrix(np.array([[c]])))
            col[q] = float(np.max(total))
        else:
            best = -np.inf
            for c0 in range(0, ks.size, 64):
                kk = ks[c0 : c0 + 64]
                full = np.zeros((kk.size, N, N))
                for b in range(len(blocks)):
                    e = elems_of[b][int(sub_ids[b][q])]
                    full[np.ix_(np.arange(kk.size), e.idx, e.idx)] = e.covs_at(kk)
                if quiet.size:
                    full[:, quiet, quiet] = qc
                best = max(best, float(np.max(o.of_matrix(full))))
            col[q] = best


def _exact_eval(problem: Problem, schedule: Any, spec: Any, objectives: list[Objective],
                P0: np.ndarray) -> list[tuple[Any, int, float, dict]]:
    """The ``exact`` evaluator of trial.py: one row per objective, no initial position."""
    res = steady_state(problem, schedule.profile, objectives, initial_covariance=P0)
    return [(None, m, float(res.values[m]), {"cycle_time": res.cycle_time, "padded": bool(res.padded)})
            for m in range(len(objectives))]


def _register() -> None:
    from ..trial import register_evaluator

    register_evaluator("exact", _exact_eval)


_register()
