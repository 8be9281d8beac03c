"""What one candidate of the search does not change, computed once and kept.

Two neighbouring dwell vectors differ at one point. Their robust LPs differ only on that point's region
(when no segment is shared by two regions, the LP separates by region), and, for a diagonal W with a
diagonal drift and an objective that is the maximum over points (the spectral radius), their exact
values differ only through the points whose own sampling changed:

- :class:`RegionPlans`: the LP's inverse speeds on each region's segments for each dwell count, solved
  once per (point, count) by :func:`sensorsched.lp.min_time_profile` on that point alone, and assembled
  (the same numbers, bit for bit, as the LP of the whole problem: each region's fill and exact-row
  nudges read only that region's segments). With shared segments every candidate solves the whole LP.
- :class:`PointPeaks`: each point's worst case over the sampling phases of its own peak variance
  (:func:`~sensorsched.evaluate.periodic.point_separable`), computed by the exact evaluator on that
  point alone and kept per (K, the times the point's sensing intervals open and close relative to its
  first opening, to 1e-10 of a sampling period): the point's observation pattern at every phase, so its
  per-pattern Mobius cycle products and their fixed points, depends on nothing else. A candidate that
  leaves a point's sensing window and the cycle's sample count as they were reuses that point's peak.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sensorsched import Objective, Problem
from sensorsched.intervals import pieces
from sensorsched.lp import min_time_profile, shared_segments
from sensorsched.profile import ceil_samples
from sensorsched.trajectory import Motion

__all__ = ["RegionPlans", "PointPeaks"]

#: Sensing windows closer than this fraction of a sampling period share their point's peak.
_WINDOW_QUANTUM = 1e-10


def _alone(problem: Problem, i: int) -> Problem:
    """``problem`` restricted to point i (its intervals, noise and drift)."""
    return _only(problem, np.array([i]))


def _only(problem: Problem, idx: np.ndarray) -> Problem:
    """``problem`` restricted to the points ``idx`` (their intervals, noise and drift)."""
    W = problem.W[idx] if problem.W.ndim == 1 else problem.W[np.ix_(idx, idx)]
    A = problem.A
    if A is not None:
        A = A[idx] if A.ndim == 1 else A[np.ix_(idx, idx)]
    return problem.replace(points=tuple(problem.points[i] for i in idx.tolist()), W=W, A=A)


class RegionPlans:
    """The robust LP of dwell vectors, one region at a time (see the module docstring)."""

    def __init__(self, problem: Problem, segments: int, lp: str, solver: str):
        self.problem, self.segments, self.lp, self.solver = problem, segments, lp, solver
        ov = problem.segment_overlaps(segments)
        self.separable = lp in ("auto", "closed-form") and not bool(shared_segments(ov).any())
        self.cols = [ov.indices[ov.indptr[i] : ov.indptr[i + 1]] for i in range(problem.N)]
        self.alone = [_alone(problem, i) for i in range(problem.N)] if self.separable else []
        self.kept: dict[tuple[int, int], tuple[np.ndarray, int]] = {}
        self.solved = 0

    def __call__(self, dwell: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        p = self.problem
        if not self.separable:
            self.solved += 1
            return min_time_profile(p, dwell / p.rate, self.segments, self.lp, self.solver)  # type: ignore[arg-type]
        alpha = np.full(self.segments, 1.0 / float(p.v_max))
        nudges = 0
        for i, d in enumerate(dwell.tolist()):
            got = self.kept.get((i, d))
            if got is None:
                a, info = min_time_profile(self.alone[i], np.array([d / p.rate]), self.segments, "closed-form")
                got = self.kept[(i, d)] = (a[self.cols[i]].copy(), int(info["nudges"]))
                self.solved += 1
            alpha[self.cols[i]] = got[0]
            nudges += got[1]
        info = {"lp": "closed-form", "solver": None, "cycle_time": float(p.length / self.segments * alpha.sum()),
                "solver_cycle_time": None, "shared_segments": 0, "nudges": nudges}
        return alpha, info


class PointPeaks:
    """Per-point worst peaks of flown motions, each point computed alone and kept (module docstring)."""

    def __init__(self, problem: Problem, objective: Objective):
        from sensorsched.evaluate import point_separable

        self.problem, self.objective = problem, objective
        self.enabled = point_separable(problem, objective)
        a, b, owner = pieces(problem.intervals, problem.length)
        self.starts, self.ends, self.owner = a, b, owner
        self.pieces_of = [np.flatnonzero(owner == i) for i in range(problem.N)]
        self.first = np.array([m[0] if m.size else 0 for m in self.pieces_of], dtype=np.int64)
        self.kept: dict[tuple, float] = {}
        self.solved = 0

    def __call__(self, flown: Motion) -> tuple[float, np.ndarray]:
        """The exact worst case of the objective and every point's worst peak, (N,), of ``flown`` (a whole
        number of sampling periods a cycle). The points not kept are computed together, by the exact
        evaluator on the problem restricted to them (its point peaks are each point's own worst case)."""
        from sensorsched.evaluate import steady_state

        p = self.problem
        dt = 1.0 / p.rate
        T = flown.cycle_time
        K = int(ceil_samples(T, p.rate))
        t0 = np.asarray(flown.time_at(self.starts), dtype=float)
        dur = np.asarray(flown.time_at(self.ends), dtype=float) - t0
        dur = np.where(dur < 0, dur + T, dur)
        q = _WINDOW_QUANTUM * dt
        opens = np.rint(np.mod(t0 - t0[self.first[self.owner]], T) / q).astype(np.int64)
        lasts = np.rint(dur / q).astype(np.int64)
        peaks = np.empty(p.N)
        keys: list[tuple] = []
        missing = []
        for i in range(p.N):
            mine = self.pieces_of[i]
            key = (i, K, *opens[mine].tolist(), *lasts[mine].tolist())
            keys.append(key)
            got = self.kept.get(key)
            if got is None:
                missing.append(i)
            else:
                peaks[i] = got
        if missing:
            idx = np.array(missing)
            res = steady_state(_only(p, idx), flown, [self.objective])
            peaks[idx] = res.point_peaks
            for i, v in zip(missing, res.point_peaks.tolist(), strict=True):
                self.kept[keys[i]] = float(v)
            self.solved += len(missing)
        return float(self.objective.of_diagonal(peaks)), peaks
