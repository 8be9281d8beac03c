"""Local search on dwell counts against the exact periodic steady state.

A dwell vector d (observations per cycle per point) is turned into a schedule by the robust LP
(:func:`sensorsched.lp.min_time_profile` with required time d_i / rate), padded to a whole number of
sampling periods (:func:`sensorsched.evaluate.periodic.pad_profile`), and scored by the exact worst case
over sampling phases of the objective (:func:`sensorsched.evaluate.periodic.steady_state`).

The search is best-improvement hill climbing: from the current d, score every neighbour d +- e_i
(floor_i <= d_i <= capacity_i, the floor being what every phase gets at v_max anyway), move to the
best one if it is strictly better (relative 1e-12), stop otherwise. Every score is cached, so no dwell
vector is evaluated twice.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from sensorsched import EvaluationError, Objective, PlanningError, Scenario, VelocityProfile

__all__ = ["Candidate", "SearchResult", "DwellScorer", "local_search"]

_IMPROVE = 1e-12


@dataclass(frozen=True, eq=False)
class Candidate:
    """One scored dwell vector: its padded profile, exact worst-case value and per-point peaks."""

    dwell: np.ndarray
    profile: VelocityProfile | None
    value: float
    point_peaks: np.ndarray | None = None
    padded: bool = False
    lp: dict = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class SearchResult:
    best: Candidate
    start: Candidate
    steps: int
    evaluations: int
    history: list[float]


class DwellScorer:
    """Scores dwell vectors on one scenario and objective; caches by dwell vector.

    Parameters
    ----------
    scenario : Scenario
    objective : Objective
    segments : int
        J of the robust LP.
    lp, solver : str
        Passed to :func:`sensorsched.lp.min_time_profile`.
    """

    def __init__(self, scenario: Scenario, objective: Objective, segments: int, lp: str, solver: str):
        self.scenario, self.objective = scenario, objective
        self.segments, self.lp, self.solver = segments, lp, solver
        self.cache: dict[tuple[int, ...], Candidate] = {}

    def __call__(self, dwell: np.ndarray) -> Candidate:
        key = tuple(int(x) for x in dwell)
        if key not in self.cache:
            self.cache[key] = self._score(np.array(key, dtype=np.int64))
        return self.cache[key]

    def _score(self, dwell: np.ndarray) -> Candidate:
        from sensorsched.evaluate.periodic import pad_profile, steady_state
        from sensorsched.lp import min_time_profile

        sc = self.scenario
        try:
            alpha, info = min_time_profile(sc, dwell / sc.rate, self.segments, self.lp, self.solver)  # type: ignore[arg-type]
            prof, padded = pad_profile(sc, VelocityProfile(alpha, sc.length))
            res = steady_state(sc, prof, [self.objective])
        except (PlanningError, EvaluationError):
            return Candidate(dwell, None, np.inf)
        return Candidate(dwell, prof, float(res.values[0]), res.point_peaks, padded, info)


def local_search(score: Callable[[np.ndarray], Candidate], start: np.ndarray, lower: np.ndarray,
                 capacity: np.ndarray, max_steps: int) -> SearchResult:
    """Best-improvement hill climbing over dwell vectors lower <= d <= capacity (see module docstring)."""
    cur = score(np.asarray(start, dtype=np.int64))
    first = cur
    history = [cur.value]
    evaluations = 1
    steps = 0
    n = cur.dwell.size
    while steps < max_steps:
        best = cur
        for i in range(n):
            for delta in (1, -1):
                d = cur.dwell.copy()
                d[i] += delta
                if d[i] < lower[i] or d[i] > capacity[i]:
                    continue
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
    return SearchResult(cur, first, steps, evaluations, history)
