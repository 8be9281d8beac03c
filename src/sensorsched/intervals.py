"""Interval algebra on a closed path: sensing intervals, their pieces, overlaps and union, and which point
is seen at an arc position.

A sensing interval is [start, end) in m of arc length along the direction of travel, on a closed path of
length L; it wraps past L when end < start. Every other module that needs intervals (geometry, the
evaluators, the LP helpers, the schedulers) calls these functions.

The tie rule. On round-number specs samples fall exactly on region boundaries (a corner of a polygon at
a whole number of metres, reached at 30 m/s after a whole number of seconds), and floating point puts
such a sample a few 1e-11 m on either side of the boundary at random. Both evaluators therefore decide a
sample that is within :data:`TIE_TOL` sampling periods before a boundary crossing as if it were exactly
at the crossing, where [start, end) applies: at a start it is inside, at an end outside. In time this is
the membership of the position at t_k + TIE_TOL / rate (:func:`tie_shift`): every crossing within that
time after the sample counts as passed, every other one as it is. The exact evaluator's phase events use
the same tolerance (events closer than TIE_TOL sampling periods are one event, and its patterns are those
of the phases between events), so a simulated run at a phase that sits on an event has the pattern of
the phases just after it, one the exact evaluator solves. TIE_TOL is far above the rounding of the
sample positions (a few 1e-12 s over 10^3 samples) and far below any real offset of a sample from a
boundary; a position moved by less than about TIE_TOL / rate times the speed there (3e-8 m at 30 m/s and
1 Hz) decides every sample the same way.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # scipy is imported where it is used, not by `sensorsched validate`
    from scipy import sparse

__all__ = ["SensingInterval", "Intervals", "pieces", "find_overlaps", "union_length", "region_lengths",
           "segment_overlaps", "observation_mask", "single_interval_problems", "TIE_TOL", "tie_shift"]

#: The tie rule's tolerance, in sampling periods: a sample this close before a boundary crossing counts as
#: at the crossing (module docstring); the exact evaluator merges phase events this close.
TIE_TOL = 1e-9


def tie_shift(rate: float) -> float:
    """The tie rule as a time offset (s): a sample at t_k is decided by the position at t_k + TIE_TOL / rate."""
    return TIE_TOL / float(rate)


@dataclass(frozen=True)
class SensingInterval:
    """Arc-length interval [start, end) in m along the direction of travel; wraps past L when end < start."""

    start: float
    end: float

    def wraps(self) -> bool:
        return self.end < self.start

    def length(self, path_length: float) -> float:
        """Length in m."""
        d = self.end - self.start
        return d + path_length if d < 0 else d

    def pieces(self, path_length: float) -> list[tuple[float, float]]:
        """The interval as one or two non-wrapping pieces [a, b) within [0, L]."""
        if self.wraps():
            out = [(self.start, path_length)]
            if self.end > 0:
                out.append((0.0, self.end))
            return out
        return [(self.start, self.end)]

    def contains(self, theta: np.ndarray, path_length: float) -> np.ndarray:
        """Whether arc positions ``theta`` (in [0, L)) lie in [start, end)."""
        th = np.asarray(theta)
        if self.wraps():
            return (th >= self.start) | (th < self.end)
        return (th >= self.start) & (th < self.end)


#: The sensing intervals of every point: one tuple of intervals per point.
Intervals = Sequence[Sequence[SensingInterval]]


def pieces(intervals: Intervals, L: float, *, sort: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every sensing interval as non-wrapping pieces: starts (m), ends (m) and owning point, each (P,).

    In point order (and interval order within a point); with ``sort``, stably sorted by start.
    """
    a, b, who = [], [], []
    for i, ivs in enumerate(intervals):
        for iv in ivs:
            for s, e in iv.pieces(L):
                a.append(s)
                b.append(e)
                who.append(i)
    out = np.array(a, dtype=float), np.array(b, dtype=float), np.array(who, dtype=np.int64)
    if sort:
        order = np.argsort(out[0], kind="stable")
        return out[0][order], out[1][order], out[2][order]
    return out


def find_overlaps(intervals: Intervals, L: float) -> list[tuple[int, int]]:
    """Pairs (i, j), i < j, of points whose sensing regions share a stretch of positive length."""
    a, b, who = pieces(intervals, L)
    order = np.argsort(a, kind="stable")
    pairs: set[tuple[int, int]] = set()
    active: list[int] = []
    for k in order:
        active = [m for m in active if b[m] > a[k]]
        for m in active:
            if who[m] != who[k]:
                pairs.add((int(min(who[m], who[k])), int(max(who[m], who[k]))))
        active.append(int(k))
    return sorted(pairs)


def union_length(intervals: Intervals, L: float) -> float:
    """Length (m) of the union of all sensing regions along the path (overlaps counted once)."""
    ps = sorted(p for ivs in intervals for iv in ivs for p in iv.pieces(L) if p[1] > p[0])
    total, start, end = 0.0, -np.inf, -np.inf
    for a, b in ps:
        if a > end:
            if end > start:
                total += end - start
            start, end = a, b
        else:
            end = max(end, b)
    if end > start:
        total += end - start
    return float(min(total, L))


def region_lengths(intervals: Intervals, L: float) -> np.ndarray:
    """|F_i|: total arc length (m) from which each point is sensed, (N,)."""
    return np.array([sum(iv.length(L) for iv in ivs) for ivs in intervals])


def segment_overlaps(intervals: Intervals, L: float, J: int) -> sparse.csr_array:
    """|segment_j ∩ F_i| in m for J equal segments; a sparse (N, J) matrix, exact up to rounding."""
    from scipy import sparse

    n = len(intervals)
    a, b, who = pieces(intervals, L)
    seg = L / J
    pos = b > a
    a, b, who = a[pos], b[pos], who[pos]
    if not a.size:
        return sparse.csr_array((n, J))
    # the segments j0 .. j1 - 1 each piece touches, all pieces at once (piece by piece, j increasing)
    j0 = np.minimum(np.floor(a / seg).astype(np.int64), J - 1)
    j1 = np.maximum(np.minimum(np.ceil(b / seg).astype(np.int64), J), j0 + 1)
    count = j1 - j0
    piece = np.repeat(np.arange(a.size), count)
    j = j0[piece] + (np.arange(piece.size) - np.repeat(np.cumsum(count) - count, count))
    ov = np.minimum(b[piece], (j + 1) * seg) - np.maximum(a[piece], j * seg)
    keep = ov > 0
    rows, cols, vals = who[piece[keep]], j[keep], ov[keep]
    # CSR by hand (scipy's COO conversion costs more than the rest): entries by row then column, the
    # entries of one point in one segment (several of its pieces there) summed
    order = np.lexsort((cols, rows))
    rows, cols, vals = rows[order], cols[order], vals[order]
    first = np.ones(rows.size, dtype=bool)
    first[1:] = (rows[1:] != rows[:-1]) | (cols[1:] != cols[:-1])
    if not first.all():
        start = np.flatnonzero(first)
        vals = np.add.reduceat(vals, start)
        rows, cols = rows[start], cols[start]
    indptr = np.zeros(n + 1, dtype=np.int32)
    np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
    return sparse.csr_array((vals, cols.astype(np.int32), indptr), shape=(n, J))


def observation_mask(intervals: Intervals, length: float, theta: np.ndarray) -> np.ndarray:
    """Which point is seen at which arc position: theta (shape S, in [0, L)) -> bool S + (N,).

    Point i is seen at theta when theta lies in one of its intervals [start, end). The evaluators pass the
    positions of their samples under the tie rule (the module docstring: each at t_k + :func:`tie_shift`).
    """
    a, b, who = pieces(intervals, length)
    out = np.zeros(theta.shape + (len(intervals),), dtype=bool)
    if not a.size:
        return out
    order = np.argsort(a)
    a_s, b_s, w_s = a[order], b[order], who[order]
    if np.all(a_s[1:] >= b_s[:-1]):  # disjoint pieces: one binary search per sample
        k = np.searchsorted(a_s, theta, side="right") - 1
        kk = np.maximum(k, 0)
        hit = (k >= 0) & (theta < b_s[kk])
        idx = np.nonzero(hit)
        out[idx + (w_s[kk[idx]],)] = True
    else:  # overlapping regions: a point may share a sample with others
        for s, e, i in zip(a_s, b_s, w_s, strict=True):
            out[..., i] |= (theta >= s) & (theta < e)
    return out


def single_interval_problems(intervals: Intervals, L: float) -> tuple[str, tuple[int, ...]] | None:
    """The first departure from the paper's geometry (one sensing interval per point, none overlapping).

    Returns None when there is none, else ``("count", (i, n))`` for point i with n != 1 intervals, or
    ``("overlap", (i, j, pairs))`` for the first pair of overlapping regions and the number of such pairs.
    """
    for i, ivs in enumerate(intervals):
        if len(ivs) != 1:
            return "count", (i, len(ivs))
    clash = find_overlaps(intervals, L)
    if clash:
        return "overlap", (clash[0][0], clash[0][1], len(clash))
    return None
