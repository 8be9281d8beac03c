"""The diagonal-W path: per (pattern, point) steady states as fixed points of scalar Mobius cycles.

Diagonal W decouples the filter into scalar periodic Riccati maps, one per (pattern, point) pair. The
cycle map of a pair is the product of the determinant-one Mobius matrices U = [[1, 0], [1/V, 1]]
(update) and G = [[1, s W], [0, 1]] (growth over the s seconds to the next observation), rescaled after
each product; its positive fixed point is the pair's pre-update variance at its first observation
(:mod:`sensorsched.mobius`). The variances at every other instant follow by stepping through the
pair's observations once. The lifted DARE gives the same numbers (tested).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ... import mobius
from ...discretise import exprel, unobserved_variance
from ...interfaces import Objective
from ...kalman import update_diagonal
from .dominance import _best, _Context, _Values
from .phases import _Patterns
from .rules import _rule


def _growth(s: np.ndarray, W: np.ndarray, a: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Scale and shift of the variance over ``s`` seconds: (1, s W) for the random walk, else
    (e^{2 a s}, W s exprel(2 a s)); all arrays of one shape."""
    if a is None:
        return np.ones(np.shape(s)), s * W
    x = 2.0 * a * s
    return np.exp(x), W * s * exprel(x)


def _diagonal_pairs(pat: _Patterns, first: list[int], W: np.ndarray, V: np.ndarray,
                    dt: float, a: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per observation of every (pattern q, point i) pair: keys, samples, pre- and post-update variances.

    ``a`` (N,): the points' drift per second (None: the random walk). Returns key (q * N + i), k, pre,
    post (sorted by key then k) and the peaks (Q, N) (0 for a point never observed; see the caller).
    """
    N, K = pat.N, pat.K
    qs = np.concatenate([np.full(pat.ptr[p + 1] - pat.ptr[p], q, dtype=np.int64) for q, p in enumerate(first)]
                        + [np.zeros(0, dtype=np.int64)])
    ks = np.concatenate([pat.of(p)[0] for p in first] + [np.zeros(0, dtype=np.int64)])
    pts = np.concatenate([pat.of(p)[1] for p in first] + [np.zeros(0, dtype=np.int64)])
    key = qs * N + pts
    order = np.argsort(key * K + ks, kind="stable")  # by key, then k (0 <= k < K): np.lexsort's order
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
    if a is not None:
        scale, shift = _growth(gap * dt, W[pts], a[pts])
    iv = 1.0 / V[pts]
    # the cycle map of each pair, U at its first observation acting first, (4, pairs); each product is
    # rescaled to unit largest entry as by mobius.rescale but without its guard for an all-zero matrix,
    # which keeps an overflowed cycle (largest entry NaN) as it is instead of all NaN: NaN results
    # either way, but with the other sign bit
    m = mobius.identity((start.size,))
    for j in range(int(count.max())):
        act = np.flatnonzero(count > j)
        r = start[act] + j
        u = mobius.then_update(m[:, act], iv[r])
        x = mobius.then_grow(u, g[r]) if a is None else mobius.then_affine(u, scale[r], shift[r])
        m[:, act] = x / np.maximum(np.maximum(np.abs(x[0]), np.abs(x[1])), np.maximum(np.abs(x[2]), np.abs(x[3])))
    lam = mobius.fixed_point(m)
    wpair = W[pts[start]]
    lam = np.where(wpair == 0, 0.0, lam)
    pre = np.empty(key.size)
    post = np.empty(key.size)
    # through the cycle from the fixed point: p V / (p + V), then + s W (as scalars, not as mobius.apply,
    # whose form (p + 0) / ((1 / V) p + 1) rounds differently; kalman.update_diagonal is that formula to the
    # bit away from the float limits)
    cur = lam.copy()
    for j in range(int(count.max())):
        act = np.flatnonzero(count > j)
        r = start[act] + j
        pre[r] = cur[act]
        u = update_diagonal(cur[act], V[pts[r]], True)  # p V / (p + V), stable at the float limits
        post[r] = u
        cur[act] = u + g[r] if a is None else scale[r] * u + shift[r]
    pk = np.maximum.reduceat(pre, start)
    peaks.reshape(-1)[key[start]] = pk
    return key, ks, pre, post, peaks


def _diagonal_at(q: int, events: np.ndarray, key: np.ndarray, ks: np.ndarray, post: np.ndarray,
                 W: np.ndarray, N: int, K: int, dt: float, const: np.ndarray,
                 a: np.ndarray | None = None) -> np.ndarray:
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
    if a is None:
        val = po[jj] + elapsed * dt * W[None, :]
    else:
        scale, shift = _growth(elapsed * dt, W[None, :], a[None, :])
        val = scale * po[jj] + shift
    return np.where(has[None, :], val, out)


def _mobius_values(ctx: _Context, w: np.ndarray, objectives: Sequence[Objective],
                   a: np.ndarray | None = None) -> _Values:
    """Worst values (M,), the distinct pattern attaining each, per-pattern values (Q, M) and peaks (Q, N),
    the point peaks (N,) and the number of patterns solved, for a diagonal W with diagonal ``w`` (N,) and
    the drift ``a`` (N,) of a diagonal A (None: the random walk)."""
    pat = ctx.pat
    N, K = pat.N, pat.K
    key, ks, pre, post, peaks = _diagonal_pairs(pat, ctx.first, w, ctx.V, ctx.dt, a)
    const = np.where(ctx.noisy, np.inf, ctx.p0) if a is None else unobserved_variance(a, w, ctx.p0)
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
                var = _diagonal_at(qi, ev, key, ks, post, w, N, K, ctx.dt, const, a)
                vals[qi, j] = np.max(o.of_diagonal(var))
        vals[ctx.bad_q, j] = np.inf
        v, q = _best(vals[:, j], need)
        values.append(v)
        worst_q.append(q)
    return values, worst_q, vals, peaks, peaks.max(axis=0) if Q else np.zeros(N), Q
