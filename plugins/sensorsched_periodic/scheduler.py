"""The ``periodic-riccati`` scheduler: dwell counts by local search on the exact periodic steady state.

1. Start from the knockdown dwell counts of diag(W) (the registered ``knockdown`` scheduler, planned on
   the problem with W replaced by its diagonal, for the same objective).
2. Turn a dwell vector d into speeds with the robust LP (Eq. 19: least cycle time with d_i / rate
   seconds in every region), padded to a whole number of sampling periods on segments outside every
   region.
3. Score it exactly: the worst case over every sampling phase of the maximum of the objective over the
   cycle's pre-update covariances (:mod:`sensorsched.evaluate.periodic`; lifted DARE for a full W).
4. Hill-climb: add or remove one observation at one point, keep the best neighbour while it improves.
   With more than ``screen`` admissible moves the neighbourhood is screened by a cheap prediction and
   searched by first improvement with a line search (see :mod:`.search`); ``screen: null`` always
   scores every neighbour.

The start is knockdown's own schedule (same LP, same padding), so the result is never worse than
knockdown on the exact figure of the planning objective. It handles a full, correlated W, which the
paper's bound does not. Each score costs one LP and one DARE per distinct observation pattern, so the
scheduler refuses problems with more than ``MAX_POINTS`` = 200 points.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np

from sensorsched import (
    Objective,
    ParameterError,
    PlanningError,
    PluginError,
    Problem,
    Schedule,
    Scheduler,
    VelocityProfile,
)
from sensorsched.trajectory import Trajectory

from .search import DwellScorer, MovePredictor, local_search

__all__ = ["PeriodicRiccati", "MAX_POINTS"]

#: Largest number of points the scheduler accepts.
MAX_POINTS = 200


@dataclass(frozen=True, kw_only=True)
class PeriodicRiccati(Scheduler):
    """Local search on dwell counts against the exact worst-over-phase periodic steady state.

    Parameters
    ----------
    segments : int
        J, equal segments of the profile.
    lp : {"auto", "closed-form", "pulp"}
        How the robust LP is solved (:func:`sensorsched.lp.min_time_profile`).
    solver : {"highs", "cbc"}
        PuLP solver for the ``pulp`` path.
    max_steps : int
        Most moves of the local search (each strictly improves the objective).
    screen : int or None
        With more admissible moves than this, score only the ``screen`` best-ranked moves per step
        (first improvement, then a line search along it); None scores every neighbour every step.
    """

    name: ClassVar[str] = "periodic-riccati"
    lp: Literal["auto", "closed-form", "pulp"] = "auto"
    solver: Literal["highs", "cbc"] = "highs"
    max_steps: int = 1000
    screen: int | None = 24

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (isinstance(self.max_steps, int) and self.max_steps >= 0):
            raise ParameterError("max_steps", f"must be a whole number >= 0, got {self.max_steps!r}")
        if self.screen is not None and not (isinstance(self.screen, int) and self.screen >= 1):
            raise ParameterError("screen", f"must be a whole number >= 1 or null, got {self.screen!r}")

    def start(self, problem: Problem, objective: Objective) -> Schedule:
        """Knockdown's schedule for diag(W), the starting point of the search."""
        from sensorsched import get_registry

        try:
            cls = get_registry().get("scheduler", "knockdown")
        except PluginError:
            raise PlanningError("periodic-riccati starts from the knockdown dwell counts, but the knockdown "
                                "scheduler is not registered (is the plugin disabled?)") from None
        kd = cls(segments=self.segments, lp=self.lp, solver=self.solver)  # type: ignore[call-arg]
        try:
            return kd.plan(problem.replace(W=problem.W_diag), objective)  # type: ignore[attr-defined]
        except PlanningError as e:
            raise PlanningError(f"periodic-riccati cannot start from knockdown's dwell counts: {e}") from None

    def capacity(self, problem: Problem) -> np.ndarray:
        """The most observations per cycle each point can get at v_min; shape (N,)."""
        from sensorsched.lp import region_capacity

        cap = region_capacity(problem, self.segments) * problem.rate
        return np.floor(cap * (1 + 1e-12)).astype(np.int64)

    def floor(self, problem: Problem) -> np.ndarray:
        """Observations every phase gets at v_max: floor(rate |F_i| / v_max), at least 1; shape (N,).

        Dwell counts up to this value all give the same profile (the robust LP does not slow down), so
        the search never goes below it and does not wander on such plateaus.
        """
        from sensorsched.lp import region_times

        ov = problem.segment_overlaps(self.segments)
        t = region_times(ov, np.full(self.segments, 1.0 / problem.v_max)) * problem.rate
        return np.maximum(np.floor(t * (1 - 1e-9)), 1).astype(np.int64)

    def plan(self, problem: Problem, objective: Objective) -> Schedule:
        if problem.N > MAX_POINTS:
            raise PlanningError(f"periodic-riccati handles at most {MAX_POINTS} points (one DARE per "
                                f"observation pattern per candidate); this problem has {problem.N}")
        kd = self.start(problem, objective)
        if kd.dwell is None:
            raise PlanningError("periodic-riccati: the knockdown schedule carries no dwell counts")
        scorer = DwellScorer(problem, objective, self.segments, self.lp, self.solver)
        cap, low = self.capacity(problem), self.floor(problem)
        start = np.clip(np.asarray(kd.dwell, dtype=np.int64), np.minimum(low, cap), None)
        free = problem.length - problem.union_length
        res = local_search(scorer, start, np.minimum(low, cap), cap, self.max_steps, screen=self.screen,
                           rank=MovePredictor(problem, objective, free))
        best = res.best
        if best.profile is None or not np.isfinite(best.value):
            raise PlanningError("periodic-riccati: no dwell vector near the knockdown counts gives a bounded "
                                "steady state")
        diagnostics: dict[str, Any] = {
            "dwell": best.dwell.tolist(),
            "knockdown_dwell": np.asarray(kd.dwell).tolist(),
            "start_dwell": res.start.dwell.tolist(),
            "value": best.value,
            "start_value": res.start.value,
            "improvement": (res.start.value - best.value) / abs(res.start.value) if res.start.value else 0.0,
            "objective": objective.name,
            "steps": res.steps,
            "screen": self.screen,
            "evaluations": res.evaluations,
            "history": res.history,
            "cycle_time": best.profile.cycle_time,
            "padded": best.padded,
            "lp": best.lp.get("lp"),
            "solver": best.lp.get("solver"),
            "bounds": {objective.name: best.value},
        }
        flown = best.profile
        if isinstance(flown, VelocityProfile):  # no acceleration limit: the padded plan is flown as planned
            return Schedule(profile=flown, dwell=best.dwell.copy(), bounds={objective.name: best.value},
                            point_bounds=best.point_peaks, diagnostics=diagnostics)
        assert isinstance(flown, Trajectory) and best.plan is not None
        return Schedule(profile=best.plan, trajectory=flown, dwell=best.dwell.copy(),
                        bounds={objective.name: best.value}, point_bounds=best.point_peaks, diagnostics=diagnostics)
