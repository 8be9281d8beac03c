"""Local search on dwell counts against the exact periodic steady state.

A dwell vector d (observations per cycle per point) is turned into a schedule by the robust LP
(:func:`sensorsched.lp.min_time_profile` with required time d_i / rate), flown within the vehicle's
limits a whole number of sampling periods a cycle (:mod:`.flight`), and scored by the exact worst case
over sampling phases of the objective (:func:`sensorsched.evaluate.periodic.steady_state`).

The search is best-improvement hill climbing: from the current d, score every neighbour d +- e_i
(floor_i <= d_i <= capacity_i, the floor being what every phase gets at v_max anyway), move to the
best one if it is strictly better (relative 1e-12), stop otherwise. Every score is cached, so no dwell
vector is evaluated twice.

With more admissible moves than ``screen``, the search is screened instead: the moves are ranked by a
cheap prediction (the current exact per-point peaks, each scaled by how the closed-form diagonal bound
of Lemma 3 with the Eq. 18 cycle time changes under the move), scored exactly in that order, and the
first strict improvement among the ``screen`` best-ranked moves is taken; a line search then repeats
the same move with doubling steps while it keeps improving. It stops when none of the ``screen``
best-ranked moves improves: a local optimum of the screened neighbourhood, reached with a few exact
scores per step instead of 2 N.

What one candidate costs (N points, J segments, K samples a cycle, P phase patterns). A candidate
differs from the current dwell vector at one point, and the scorer keeps what that does not change
(:mod:`.reuse`):

- the LP: when no segment is shared by two regions, only the moved point's region is solved (O(J_i),
  its J_i segments), once per (point, dwell count); otherwise the whole LP (one HiGHS solve, O(J N));
- the motion: O(J) for the plan and its padding without a limit; with a_max the time-optimal
  trajectory (:func:`sensorsched.trajectory.limit`, O(J^2)) and its padding
  (:func:`~sensorsched.trajectory.pad_trajectory`, a few passes over its knots), whole for every candidate;
- the exact value, for a diagonal W and drift with the spectral radius (every point's worst phase is its
  own): the times its 2 N region boundaries are crossed (O(N log knots)), and the exact evaluator on each
  point alone only for the points whose sensing window or whose K changed: O(P_i K) for point i, so
  O(K) per candidate when K stays, O(N K) when it changes. Otherwise (a full W, trace or log-det) the
  whole exact evaluation: O(P K log J) for the sensing instants and O(P N + P K) Mobius products for a
  diagonal W; for a full W per undominated pattern one lifted DARE by doubling per block of correlated
  points (O(n^3 + m^3), batched) and the eigenvalues at its observation instants (O(m n^3)).

The best candidate, the start and the baselines are scored again by the whole exact evaluator, so the
value reported is the exact evaluator's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from sensorsched import EvaluationError, Objective, PlanningError, Problem, VelocityProfile
from sensorsched.trajectory import Motion

from .flight import Flight, fly, free_segments
from .reuse import PointPeaks, RegionPlans

__all__ = ["Candidate", "SearchResult", "DwellScorer", "local_search", "diagonal_peaks", "MovePredictor"]

_IMPROVE = 1e-12


@dataclass(frozen=True, eq=False)
class Candidate:
    """One scored dwell vector: what is flown (the padded profile, or with an acceleration limit the
    time-optimal trajectory below its padded plan), its exact worst-case value and per-point peaks, and
    the plan it flies (:class:`.flight.Flight`)."""

    dwell: np.ndarray
    profile: Motion | None
    value: float
    point_peaks: np.ndarray | None = None
    padded: bool = False
    lp: dict = field(default_factory=dict)
    plan: VelocityProfile | None = None
    flight: Flight | None = None


@dataclass(frozen=True, eq=False)
class SearchResult:
    best: Candidate
    start: Candidate
    steps: int
    evaluations: int
    history: list[float]


class DwellScorer:
    """Scores dwell vectors on one problem and objective; caches by dwell vector and keeps, across
    candidates, each region's LP and each point's exact peak where they do not change (:mod:`.reuse`).

    Parameters
    ----------
    problem : Problem
    objective : Objective
    segments : int
        J of the robust LP.
    lp, solver : str
        Passed to :func:`sensorsched.lp.min_time_profile`.
    reuse : bool
        Keep the per-region LPs and per-point peaks (default); False solves the whole LP and runs the
        whole exact evaluator for every candidate (the reference the tests compare with).
    """

    def __init__(self, problem: Problem, objective: Objective, segments: int, lp: str, solver: str,
                 reuse: bool = True):
        self.problem, self.objective = problem, objective
        self.segments, self.lp, self.solver = segments, lp, solver
        self.cache: dict[tuple[int, ...], Candidate] = {}
        self.regions = RegionPlans(problem, segments, lp, solver) if reuse else None
        self.points = PointPeaks(problem, objective) if reuse else None
        self.free = free_segments(problem, segments)

    def __call__(self, dwell: np.ndarray) -> Candidate:
        key = tuple(int(x) for x in dwell)
        if key not in self.cache:
            self.cache[key] = self._score(np.array(key, dtype=np.int64))
        return self.cache[key]

    def _score(self, dwell: np.ndarray) -> Candidate:
        from sensorsched.evaluate import steady_state
        from sensorsched.lp import min_time_profile

        problem = self.problem
        try:
            if self.regions is not None:
                alpha, info = self.regions(dwell)
            else:
                alpha, info = min_time_profile(problem, dwell / problem.rate, self.segments, self.lp,  # type: ignore[arg-type]
                                               self.solver)
            flight = fly(problem, alpha, info, self.free)
            if self.points is not None and self.points.enabled:
                value, peaks = self.points(flight.flown)
            else:
                res = steady_state(problem, flight.flown, [self.objective])
                value, peaks = float(res.values[0]), res.point_peaks
        except (PlanningError, EvaluationError):
            return Candidate(dwell, None, np.inf)
        return Candidate(dwell, flight.flown, value, peaks, flight.padded, info, flight.plan, flight)

    def exact(self, cand: Candidate) -> Candidate:
        """``cand`` scored by the whole exact evaluator (its value and point peaks as the evaluator gives
        them; the same numbers as the per-point scores up to the evaluator's event merging)."""
        from sensorsched.evaluate import steady_state

        if cand.profile is None:
            return cand
        try:
            res = steady_state(self.problem, cand.profile, [self.objective])
        except EvaluationError:
            return Candidate(cand.dwell, None, np.inf)
        return Candidate(cand.dwell, cand.profile, float(res.values[0]), res.point_peaks, cand.padded, cand.lp,
                         cand.plan, cand.flight)


def local_search(score: Callable[[np.ndarray], Candidate], start: np.ndarray, lower: np.ndarray,
                 capacity: np.ndarray, max_steps: int, *, screen: int | None = None,
                 rank: Callable[[Candidate, np.ndarray, np.ndarray], np.ndarray] | None = None) -> SearchResult:
    """Hill climbing over dwell vectors lower <= d <= capacity (see module docstring).

    ``rank(current, points, deltas)`` predicts the objective after each move (lower is better); it is
    used, with ``screen`` moves scored per step, when there are more admissible moves than ``screen``.
    """
    cur = score(np.asarray(start, dtype=np.int64))
    first = cur
    history = [cur.value]
    evaluations = 1
    steps = 0
    n = cur.dwell.size
    while steps < max_steps:
        pts = np.repeat(np.arange(n), 2)
        dl = np.tile(np.array([1, -1]), n)
        nd = cur.dwell[pts] + dl
        ok = (nd >= lower[pts]) & (nd <= capacity[pts])
        pts, dl = pts[ok], dl[ok]
        screened = screen is not None and rank is not None and pts.size > screen and np.isfinite(cur.value)
        best = cur
        if not screened:
            for i, delta in zip(pts.tolist(), dl.tolist(), strict=True):
                d = cur.dwell.copy()
                d[i] += delta
                cand = score(d)
                evaluations += 1
                rescue = np.isinf(best.value) and np.isfinite(cand.value)
                if cand.value < best.value * (1 - _IMPROVE) or rescue:
                    best = cand
            if best is cur:
                break
            cur = best
            steps += 1
            history.append(cur.value)
            continue
        assert rank is not None and screen is not None
        order = np.argsort(rank(cur, pts, dl), kind="stable")[:screen]
        move = None
        for t in order.tolist():
            d = cur.dwell.copy()
            d[pts[t]] += dl[t]
            cand = score(d)
            evaluations += 1
            if cand.value < cur.value * (1 - _IMPROVE):
                best, move = cand, (int(pts[t]), int(dl[t]))
                break
        if move is None:
            break
        cur = best
        steps += 1
        history.append(cur.value)
        # line search: the same move again, doubling the step while it improves
        i, delta = move
        step = 1
        while steps < max_steps:
            d = cur.dwell.copy()
            d[i] += step * delta
            if d[i] < lower[i] or d[i] > capacity[i]:
                if step == 1:
                    break
                step = max(1, step // 2)
                continue
            cand = score(d)
            evaluations += 1
            if cand.value < cur.value * (1 - _IMPROVE):
                cur = cand
                steps += 1
                history.append(cur.value)
                step *= 2
            elif step == 1:
                break
            else:
                step = max(1, step // 2)
    return SearchResult(cur, first, steps, evaluations, history)


# --- the screening prediction ---------------------------------------------------------------------------
def diagonal_peaks(W: np.ndarray, V: np.ndarray, dwell: np.ndarray, samples: np.ndarray, rate: float) -> np.ndarray:
    """Lemma 3's worst-case peak (corrected gap) of independent points; broadcasts over all inputs.

    The fixed point of G((c + 1 - d) / rate) U (G(1 / rate) U)^(d - 1), c = ``samples``, with the
    determinant-one Mobius matrices of docs/paper-notes.md, the power by repeated squaring with rescaling.
    """
    W, V, d, c = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (W, V, dwell, samples)))
    d = np.minimum(np.maximum(d, 1.0), np.maximum(c, 1.0))
    iv, sw = 1.0 / V, W / rate

    def mul(x, y):
        return (x[0] * y[0] + x[1] * y[2], x[0] * y[1] + x[1] * y[3], x[2] * y[0] + x[3] * y[2],
                x[2] * y[1] + x[3] * y[3])

    def rescale(x):
        s = np.maximum(np.maximum(np.abs(x[0]), np.abs(x[1])), np.maximum(np.abs(x[2]), np.abs(x[3])))
        s = np.where(s > 0, s, 1.0)
        return tuple(a / s for a in x)

    one, zero = np.ones(W.shape), np.zeros(W.shape)
    power = rescale((1.0 + sw * iv, sw, iv, one))
    res: tuple[np.ndarray, ...] = (one, zero, zero, one)
    e = d.astype(np.int64) - 1
    while np.any(e > 0):
        odd = (e & 1).astype(bool)
        if odd.any():
            prod = rescale(mul(res, power))
            res = tuple(np.where(odd, p, r) for p, r in zip(prod, res, strict=True))
        e >>= 1
        if np.any(e > 0):
            power = rescale(mul(power, power))
    r11, r12, r21, r22 = res
    x = (r11, r12, r11 * iv + r21, r12 * iv + r22)
    aw = (c + 1.0 - d) / rate * W
    m11, m12, m21, m22 = rescale((x[0] + aw * x[2], x[1] + aw * x[3], x[2], x[3]))
    diff = np.maximum(m11 - m22, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (diff + np.sqrt(diff * diff + 4.0 * m12 * m21)) / (2.0 * m21)
    return np.where(W > 0, lam, 0.0)


class MovePredictor:
    """Ranks dwell moves for the screened search: the current exact per-point peaks, each scaled by the
    change of its diagonal bound (Lemma 3, Eq. 18 cycle time), through the objective of the peaks."""

    def __init__(self, problem: Problem, objective: Objective, free_length: float):
        self.W, self.V = problem.W_diag, problem.V
        self.rate, self.v_max = problem.rate, problem.v_max
        self.cross = np.asarray(problem.region_lengths, dtype=float) / problem.v_max
        self.free = free_length / problem.v_max
        self.objective = objective

    def samples(self, T: np.ndarray) -> np.ndarray:
        from sensorsched import ceil_samples

        return np.asarray(ceil_samples(T, self.rate), dtype=float)

    def __call__(self, cur: Candidate, pts: np.ndarray, deltas: np.ndarray) -> np.ndarray:
        d = cur.dwell.astype(float)
        own = np.maximum(self.cross, d / self.rate)
        T = self.free + own.sum()
        base = diagonal_peaks(self.W, self.V, d, self.samples(T), self.rate)
        peaks = np.asarray(cur.point_peaks if cur.point_peaks is not None else base, dtype=float)
        nd = d[pts] + deltas
        Tm = T - own[pts] + np.maximum(self.cross[pts], nd / self.rate)
        D = np.broadcast_to(d, (pts.size, d.size)).copy()
        D[np.arange(pts.size), pts] = nd
        new = diagonal_peaks(self.W[None], self.V[None], D, self.samples(Tm)[:, None], self.rate)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(base[None] > 0, new / base[None], 1.0)
        pred = peaks[None] * ratio
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.asarray(self.objective.of_diagonal(pred), dtype=float)
