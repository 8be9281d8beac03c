"""The full-W path: blocks of correlated points, their sub-patterns solved, objectives assembled per block.

Points whose process noises are uncorrelated (W_ij = 0 up to 2^-53 / N of sqrt(W_ii W_jj), a
perturbation of W below its rounding error) evolve independently: W splits into connected blocks, each
solved on its own sub-patterns (the observations of its points), which are far fewer and far smaller
than the global patterns. Only the undominated sub-patterns are solved, and those of every needed global
pattern when an objective needs whole patterns. An objective that is the maximum over blocks
(:mod:`.rules`) takes the worst block directly; a sum-rule objective adds the blocks' values at the
pattern's instants; any other is evaluated on the assembled covariance.

A point with W_i > 0 that a sub-pattern never observes makes its objectives infinite; the other points
of the block keep the steady state of their own (marginal) filter.

With a diagonal drift ``a`` (x_i' = a_i x_i + w_i, the Gaussian field's and Ornstein-Uhlenbeck's A) the
blocks are those of W still, each solved by the lifted DARE with the drift (:mod:`.lifted`); a point that
forgets (a_i < 0) need not be observed (it stays in its block's filter), and a block that a sub-pattern
does not observe at all sits at its stationary covariance W_il / -(a_i + a_l). Between observations
each point's variance only grows (it stays below its stationary variance), so point peaks are read at
observation instants; whole covariances only grow between observations when every point has the same
drift (then Sigma(t + s) = e^{2 a s} Sigma + (1 - e^{2 a s}) P_inf >= Sigma), otherwise an objective is
evaluated at every sample of the cycle.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...interfaces import Objective
from .dominance import _best, _Context, _undominated, _Values
from .lifted import _check_conditioning, _Element, solve_lifted
from .phases import _distinct
from .rules import _rule, _spectral

#: When the solved sub-patterns of an evaluation would hold more than this (bytes), and every objective is a
#: maximum over blocks (the spectral radius) with the worst case only asked for, each is evaluated as soon
#: as it is solved and released (:func:`_streamed`).
_HELD_BYTES = 256 * 2**20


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


def _dare_values(ctx: _Context, W: np.ndarray, objectives: Sequence[Objective], report_all: bool,
                 a: np.ndarray | None = None) -> _Values:
    """Worst values (M,), the distinct pattern attaining each, per-pattern values (Q, M) and peaks (Q, N)
    (with ``report_all``), the point peaks (N,) and the number of block steady states solved. ``a`` (N,):
    a diagonal drift per second (None: the random walk)."""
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
    stationary: list[_Element] = []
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
            forget = a is not None and bool(np.all(a[idx[np.setdiff1d(np.arange(n), present)]] < 0))
            if present.size == n or (forget and present.size):
                e = _Element(idx, k, lp, a=None if a is None else a[idx])
            elif forget:  # a block of points that forget, never observed: its stationary covariance
                assert a is not None
                e = _stationary(idx, W, a, K, ctx.dt)
            elif present.size:  # some point never observed: solve the marginal filter of the others
                remap = np.full(n, -1, dtype=np.int64)
                remap[present] = np.arange(present.size)
                e = _Element(idx[present], k, remap[lp], bad=True, a=None if a is None else a[idx[present]])
            else:
                e = None
            got[int(s)] = e
            if e is not None and e.X is None:
                elements.append(e)
            elif e is not None:
                stationary.append(e)
        elems_of.append(got)
    prune = a is None or bool(np.all(a <= 0))
    held = 8 * sum(e.idx.size * (e.idx.size + e.k.size) for e in elements)
    if not whole and not report_all and held > _HELD_BYTES:
        where = {id(e): (b, s) for b in range(len(blocks)) for s, e in elems_of[b].items() if e is not None}
        values, worst_q, point_peaks = _streamed(objectives, elements, stationary, where, sub_ids, ctx, W, K, prune)
        quiet_lost = ~ctx.noisy & ~ctx.seen.all(axis=0)
        point_peaks = np.where(ctx.noisy, point_peaks, np.where(quiet_lost, ctx.p0, 0.0))
        return values, worst_q, np.full((Q, M), -np.inf), None, point_peaks, len(elements) + len(stationary)
    solve_lifted(elements, W, ctx.V, K, ctx.dt)
    elements += stationary
    point_peaks = np.where(ctx.noisy, -np.inf, 0.0)
    for e in elements:
        point_peaks[e.idx] = np.maximum(point_peaks[e.idx], e.diag_at_events().max(axis=0))
    quiet_lost = ~ctx.noisy & ~ctx.seen.all(axis=0)
    point_peaks = np.where(ctx.noisy, point_peaks, np.where(quiet_lost, ctx.p0, 0.0))
    vals = np.full((Q, M), -np.inf)
    values, worst_q = [], []
    for j, (o, rule) in enumerate(zip(objectives, rules, strict=True)):
        if rule == "max":
            v, q = _values_max(o, blocks, sub_ids, elems_of, ctx, vals[:, j], report_all, prune)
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


def _stationary(idx: np.ndarray, W: np.ndarray, a: np.ndarray, K: int, dt: float) -> _Element:
    """A block of points with drift ``a`` (all < 0) that is never observed: its covariance is the
    stationary W_il / -(a_i + a_l) at every instant (one dummy observation time, no gains)."""
    ab = a[idx]
    Wb = W[np.ix_(idx, idx)]
    X = Wb / -(ab[:, None] + ab[None, :])
    e = _Element(idx, np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64), a=ab)
    e.X, e.Gt, e.W, e.dt, e.K = 0.5 * (X + X.T), np.zeros((0, idx.size)), Wb, dt, K
    return e


def _values_max(o: Objective, blocks: list[np.ndarray], sub_ids: list[np.ndarray],
                elems_of: list[dict[int, _Element | None]], ctx: _Context, col: np.ndarray, report_all: bool,
                prune: bool = True) -> tuple[float, int]:
    """A max-rule objective: worst over blocks and their solved sub-patterns (and noiseless points).

    Fills ``col`` (Q,) with every pattern's value when ``report_all`` (every sub-pattern is solved then).
    For the largest eigenvalue, instants are skipped that cannot beat the value that matters (the worst
    so far; that of its own pattern with ``report_all``): observations only lower the covariance, so by
    Weyl's inequality lambda(Sigma(t)) <= lambda(Sigma(t_f)) + (t - t_f) lambda(W) after an evaluated t_f
    (also with a drift that only forgets, a_i <= 0: then Sigma(t) <= Sigma(t_f) + (t - t_f) W; ``prune``
    False evaluates every instant).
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
        v = _element_value(o, e, b, ctx, lam_w, prune, -np.inf if report_all else best, spectral)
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


def _element_value(o: Objective, e: _Element | None, b: int, ctx: _Context, lam_w: dict[int, float], prune: bool,
                   floor: float, spectral: bool) -> float:
    """A max-rule objective's largest value over the cycle of one solved element of block ``b`` (inf for a
    block with a point never observed), or any value <= ``floor`` when it cannot exceed it (the top
    eigenvalue's chain); ``lam_w`` keeps lambda(W) per block."""
    if e is None or e.bad:
        return np.inf
    if not spectral:
        ks = e.events()[0] if o.monotone and ctx.between else np.arange(e.K)
        v = -np.inf
        for c0 in range(0, ks.size, 64):
            v = max(v, float(np.max(o.of_matrix(e.covs_at(ks[c0 : c0 + 64])))))
        return v
    if b not in lam_w:  # lambda(W) of the block, once per block
        assert e.W is not None
        lam_w[b] = float(np.linalg.eigvalsh(e.W)[-1])
    every = None if ctx.between else np.mod(e.k[0] + np.arange(e.K), e.K)
    return _max_eigen_chain(o, e, lam_w[b] if prune else np.inf, floor, ks=every)


def _streamed(objectives: Sequence[Objective], elements: list[_Element], stationary: list[_Element],
              where: dict[int, tuple[int, int]], sub_ids: list[np.ndarray], ctx: _Context, W: np.ndarray,
              K: int, prune: bool) -> tuple[list[float], list[int], np.ndarray]:
    """Max-rule objectives and the point peaks with every element evaluated as soon as it is solved and its
    solution then released (memory: one element at a time instead of all of them). ``where`` maps an
    element (by id) to its (block, sub-pattern)."""
    best = [-np.inf] * len(objectives)
    best_q = [0] * len(objectives)
    spectral = [o.monotone and _spectral(o) for o in objectives]
    lam_w: dict[int, float] = {}
    point_peaks = np.where(ctx.noisy, -np.inf, 0.0)

    def take(e: _Element) -> None:
        point_peaks[e.idx] = np.maximum(point_peaks[e.idx], e.diag_at_events().max(axis=0))
        b, s = where[id(e)]
        for j, o in enumerate(objectives):
            v = _element_value(o, e, b, ctx, lam_w, prune, best[j], spectral[j])
            if v > best[j]:
                best[j], best_q[j] = v, int(np.flatnonzero(sub_ids[b] == s)[0])

    solve_lifted(elements, W, ctx.V, K, ctx.dt, each=take)
    for e in stationary:
        take(e)
    for j, o in enumerate(objectives):
        if (~ctx.noisy).any():
            for q in range(len(ctx.first)):
                v = float(np.max(o.of_matrix(ctx.quiet_const(q)[:, None, None])))
                if v > best[j]:
                    best[j], best_q[j] = v, q
        for bad in np.flatnonzero(ctx.bad_q).tolist():  # a pattern that never observes a point: inf
            if best[j] < np.inf:
                best[j], best_q[j] = np.inf, int(bad)
    return best, best_q, point_peaks


def _top_eigenvalues(covs: np.ndarray) -> np.ndarray:
    """Largest eigenvalue of each symmetric matrix (LAPACK dsyevr for that eigenvalue alone)."""
    from scipy.linalg import eigh

    n = covs.shape[-1]
    if n <= 32:
        return np.linalg.eigvalsh(covs)[:, -1]
    return np.array([eigh(c, eigvals_only=True, subset_by_index=[n - 1, n - 1], driver="evr",
                         check_finite=False)[0] for c in covs])


def _max_eigen_chain(o: Objective, e: _Element, lam_w: float, floor: float, run: int = 1,
                     ks: np.ndarray | None = None) -> float:
    """Largest eigenvalue of ``e``'s covariance over its observation instants (or the samples ``ks``, in
    cyclic order from the element's first observation), or any value <= ``floor`` when it cannot exceed
    ``floor``; evaluates only instants the Weyl chain cannot rule out (none with ``lam_w`` = inf). (``o``
    is the top eigenvalue, checked by :func:`_spectral`; it is computed here for that eigenvalue alone.)

    With one drift a < 0 for every point of the block the chain is sharper: the covariance s seconds after
    an instant t_f is at most e^{2 a s} Sigma(t_f) + (1 - e^{2 a s}) P_inf (observations only lower it,
    and Q(s) = (1 - e^{2 a s}) P_inf with P_inf = W / -2a), so lambda(t) <= lambda_inf - (lambda_inf -
    lambda(t_f)) e^{2 a (t - t_f)} with lambda_inf = lambda(W) / -2a, which grows towards lambda_inf at the
    rate the field forgets instead of at lambda(W)."""
    if ks is None:
        ks = e.events()[0]
    if e.a is not None and e.idx.size <= 32:  # small blocks with a drift: every instant in one batch
        return float(_top_eigenvalues(e.covs_at(ks)).max())
    t = np.mod(ks - ks[0], e.K) * e.dt
    v = -np.inf
    i = 0
    if e.a is not None and np.isfinite(lam_w) and bool(np.all(e.a == e.a[0])) and e.a[0] < 0:
        r = -2.0 * float(e.a[0])  # the chain in logs: M = max_g log(lambda_inf - lambda_g) + r t_g
        inf = lam_w / r
        if floor >= inf:
            return floor
        log_m = -np.inf
        while i < ks.size:
            if np.isfinite(log_m) and inf - np.exp(log_m - r * t[i]) <= max(v, floor):
                i += 1
                continue
            f = _top_eigenvalues(e.covs_at(ks[i : i + run]))
            v = max(v, float(f.max()))
            with np.errstate(divide="ignore"):
                log_m = max(log_m, float(np.max(np.log(np.maximum(inf - f, 0.0)) + r * t[i : i + run])))
            i += run
        return v
    offset = np.inf  # min over evaluated instants g of lambda_g - t_g lambda_W
    while i < ks.size:
        if np.isfinite(lam_w) and t[i] * lam_w + offset <= max(v, floor):
            i += 1
            continue
        f = _top_eigenvalues(e.covs_at(ks[i : i + run]))
        v = max(v, float(f.max()))
        if np.isfinite(lam_w):
            offset = min(offset, float(np.min(f - t[i : i + run] * lam_w)))
        i += run
    return v


def _values_whole(o: Objective, rule: str, blocks: list[np.ndarray], sub_ids: list[np.ndarray],
                  elems_of: list[dict[int, _Element | None]], ctx: _Context, col: np.ndarray) -> None:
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
                # None only for a block never observed with a point that never forgets: q is bad, skipped
                assert e is not None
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
                    assert e is not None  # as above: q is not bad
                    full[np.ix_(np.arange(kk.size), e.idx, e.idx)] = e.covs_at(kk)
                if quiet.size:
                    full[:, quiet, quiet] = qc
                best = max(best, float(np.max(o.of_matrix(full))))
            col[q] = best
