"""Which distinct patterns an evaluation solves: dominance between patterns, and the worst case over them.

Removing observations never lowers a covariance (the Riccati map is monotone in the Loewner order), so a
pattern that holds every observation of another one (up to a cyclic shift of the samples, which only
relabels the cycle) is never worse on a monotone objective or on a point's peak. Crossing one phase
event adds or removes a single observation, so along the cyclic sequence of phases about half of the
patterns are dominated by a neighbour; by default (``patterns="worst"``) only the others are solved.
``patterns="all"`` solves every distinct pattern and reports each one's values.

For the same reason the maximum of a monotone objective (and of every point's variance) over the
cycle's pre-update instants is attained at an instant that has an observation, because the covariance
only grows between them; only those instants are evaluated (:meth:`_Context.instants`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .phases import _Patterns

#: What each solver of the distinct patterns returns: the worst values (M,), the pattern attaining each,
#: the per-pattern values (Q, M) and peaks (Q, N) (None where not computed), the point peaks (N,) and the
#: number of patterns (or block steady states) solved.
_Values = tuple[list[float], list[int], np.ndarray, np.ndarray | None, np.ndarray, int]

def _covers(u: np.ndarray, v: np.ndarray, K: int, N: int) -> bool:
    """Whether every observation of ``u`` (codes k * N + i) is one of ``v``'s, up to a shift of -1, 0, 1.

    A team's pattern lists a point seen by several vehicles at one sample once per vehicle: the codes are a
    multiset, and each must appear in ``v`` at least as often as in ``u``."""
    if u.size > v.size:
        return False
    if u.size == 0:
        return True
    repeats = bool(np.any(u[1:] == u[:-1]))
    k, i = np.divmod(u, N)
    for s in (0, 1, -1):
        c = np.sort(((k + s) % K) * N + i) if s else u
        pos = np.searchsorted(v, c)
        if np.all(pos < v.size) and np.array_equal(v[np.minimum(pos, v.size - 1)], c):
            if not repeats:
                return True
            # the j-th repeat of a code must find a j-th copy in v: its rank among equal codes
            first = np.searchsorted(c, c)
            rank = np.arange(c.size) - first
            at = pos + rank
            if np.all(at < v.size) and np.array_equal(v[np.minimum(at, v.size - 1)], c):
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


@dataclass(frozen=True, eq=False)
class _Context:
    """One evaluation's distinct patterns (Q of them, over N points), those to solve, and what is known
    without solving: which points each pattern observes and the noiseless points' steady variances."""

    pat: _Patterns
    ids: np.ndarray  # distinct pattern of every phase
    first: list[int]  # first phase of every distinct pattern
    dcodes: list[np.ndarray]  # observations of every distinct pattern
    need_q: np.ndarray  # distinct patterns to evaluate
    seen: np.ndarray  # (Q, N): pattern q observes point i
    bad_q: np.ndarray  # (Q,): pattern q never observes some point with W_i > 0
    noisy: np.ndarray  # (N,): W_i > 0
    p0: np.ndarray  # (N,) initial variances (kept by noiseless points never observed)
    V: np.ndarray  # (N,) observation noise variances
    dt: float  # sampling period, s
    everything: bool  # every pattern is needed (patterns="all" or a non-monotone objective)
    between: bool = True  # covariances only grow between observations (no drift, or one drift for all)

    def instants(self, q: int, monotone: bool) -> np.ndarray:
        """Samples of pattern q at which an objective's maximum over the cycle is attained: those with an
        observation for a monotone objective (at least one) when covariances only grow between
        observations, every sample otherwise."""
        if not (monotone and self.between):
            return np.arange(self.pat.K)
        ks = np.unique(self.dcodes[q] // self.pat.N)
        return ks if ks.size else np.zeros(1, dtype=np.int64)

    def quiet_const(self, q: int) -> np.ndarray:
        """Steady variances of the noiseless points in pattern q: 0 once observed, else p0."""
        quiet = ~self.noisy
        return np.where(self.seen[q, quiet], 0.0, self.p0[quiet])


def _best(vals: np.ndarray, need: np.ndarray) -> tuple[float, int]:
    """The worst value over the needed patterns, (Q,) each, and the first pattern attaining it."""
    v = np.where(need, vals, -np.inf)
    q = int(np.argmax(v))
    return float(v[q]), q
