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

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ...errors import EvaluationError
from ...interfaces import Objective
from ...problem import Problem
from ...profile import VelocityProfile
from .dominance import _best, _Context, _undominated
from .lifted import (
    COND_LIMIT,
    _check_conditioning,
    _Element,
    _one_blas_thread,
    cycle_covariances,
    lifted_dare,
    solve_lifted,
)
from .phases import _distinct, _pattern_set, _Patterns, pad_profile, phase_patterns
from .rules import _rule, _spectral

__all__ = ["PeriodicResult", "phase_patterns", "pad_profile", "steady_state", "cycle_covariances",
           "lifted_dare", "solve_lifted", "COND_LIMIT"]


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


def _mobius_values(ctx: _Context, w: np.ndarray, objectives: Sequence[Objective]) -> tuple:
    """Worst values (M,), the distinct pattern attaining each, per-pattern values (Q, M) and peaks (Q, N),
    the point peaks (N,) and the number of patterns solved, for a diagonal W with diagonal ``w`` (N,)."""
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
    from ...trial import register_evaluator

    register_evaluator("exact", _exact_eval)


_register()
