"""The ``periodic-riccati`` scheduler: dwell counts by local search on the exact periodic steady state.

1. Start from the knockdown dwell counts of diag(W) (the registered ``knockdown`` scheduler, planned on
   the problem with W replaced by its diagonal, for the same objective); when the drift A couples points,
   knockdown plans on its diagonal part (each point's own dynamics). When knockdown cannot plan there
   either, the search starts from constant speed: the observations every phase gets at v_max.
2. Turn a dwell vector d into speeds with the robust LP (Eq. 19: least cycle time with d_i / rate
   seconds in every region), flown a whole number of sampling periods a cycle (:mod:`.flight`): padded on
   segments outside every region; with an acceleration limit the time-optimal trajectory below the
   (padded) plan.
3. Score it exactly: the worst case over every sampling phase of the maximum of the objective over the
   cycle's pre-update covariances (:mod:`sensorsched.evaluate.periodic`; lifted DARE for a full W, with the
   drift where there is one, coupled or not).
4. Hill-climb: add or remove one observation at one point, keep the best neighbour while it improves.
   With more than ``screen`` admissible moves the neighbourhood is screened by a cheap prediction and
   searched by first improvement with a line search (see :mod:`.search`, which also says what one
   candidate costs); ``screen: null`` always scores every neighbour.
5. Keep the best of the search's result and the baselines it can see (:mod:`sensorsched.evaluate.periodic.
   choose`): constant speed and knockdown (on the diagonal part of a coupled drift), each scored on the
   planning objective by the exact evaluator. A baseline is kept only when it is strictly better; the
   diagnostics say which (``baseline``, and ``candidates`` with every value), and a kept baseline is
   flown padded to a whole number of sampling periods as the exact evaluator pads it (its value is
   unchanged), so that the bound recorded is the bound of what is flown.

Without a limit the start is knockdown's own schedule (same LP, same padding), so the search alone is
never worse than knockdown on the exact figure of the planning objective. It handles a full, correlated W
and a drift that couples points, which the paper's bound does not. What is flown under a_max: the
time-optimal trajectory below the plan, the plan padded on the segments outside every region so that the
cycle is a whole number of sampling periods (less than one sampling period longer than the time-optimal
trajectory below the LP's own plan; ``flown`` and ``padding`` in the diagnostics, :mod:`.flight`). Each
score costs at most one LP and one DARE per distinct observation pattern, so the scheduler refuses
problems with more than ``MAX_POINTS`` = 200 points.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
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

from .baselines import baseline_schedulers
from .search import Candidate, DwellScorer, MovePredictor, local_search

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

    def start(self, problem: Problem, objective: Objective) -> tuple[Schedule | None, str]:
        """Knockdown's schedule for diag(W) (and the diagonal part of a drift that couples points), the
        starting point of the search, and what it is; None when knockdown cannot plan it (the search then
        starts from constant speed)."""
        from sensorsched import get_registry

        try:
            cls = get_registry().get("scheduler", "knockdown")
        except PluginError:
            return None, "constant speed (the knockdown scheduler is not registered)"
        kd = cls(segments=self.segments, lp=self.lp, solver=self.solver)  # type: ignore[call-arg]
        on = problem.replace(W=problem.W_diag)
        what = "knockdown on diag(W)"
        if not problem.drift_diagonal:
            on = on.replace(A=problem.A_diag)
            what = "knockdown on diag(W) and the diagonal part of the drift"
        try:
            return kd.plan(on, objective), what  # type: ignore[attr-defined]
        except PlanningError as e:
            return None, f"constant speed (knockdown cannot plan: {e})"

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
        from sensorsched.evaluate import Scored, baselines, best_of

        if problem.N == 0:
            raise PlanningError("periodic-riccati: no point is seen from the path (nothing to dwell on)")
        if problem.N > MAX_POINTS:
            raise PlanningError(f"periodic-riccati handles at most {MAX_POINTS} points (one DARE per "
                                f"observation pattern per candidate); this problem has {problem.N}")
        kd, started = self.start(problem, objective)
        scorer = DwellScorer(problem, objective, self.segments, self.lp, self.solver)
        cap, low = self.capacity(problem), self.floor(problem)
        low = np.minimum(low, cap)
        start = low if kd is None or kd.dwell is None else np.clip(np.asarray(kd.dwell, dtype=np.int64), low, None)
        free = problem.length - problem.union_length
        res = local_search(scorer, start, low, cap, self.max_steps, screen=self.screen,
                           rank=MovePredictor(problem, objective, free))
        best, first = scorer.exact(res.best), scorer.exact(res.start)
        own = None
        if best.profile is not None and np.isfinite(best.value):
            own = Scored("periodic-riccati", self._schedule(problem, objective, best), best.value, None)
        # knockdown's baseline is the start (planned on diag(W) and the diagonal part of the drift, which is
        # the schedule knockdown plans on the problem itself: it uses diag(W) and refuses a coupled drift)
        options = baselines(problem, objective, baseline_schedulers(self.segments, lp=self.lp, solver=self.solver),
                            known={} if kd is None else {"knockdown": kd})
        chosen, scored = best_of(problem, objective, ([own] if own is not None else []) + list(options.items()))
        if not np.isfinite(chosen.value):
            raise PlanningError("periodic-riccati: no dwell vector near the start, nor constant speed or "
                                "knockdown, gives a bounded steady state")
        diagnostics: dict[str, Any] = {
            "dwell": best.dwell.tolist(),
            "knockdown_dwell": None if kd is None or kd.dwell is None else np.asarray(kd.dwell).tolist(),
            "start": started,
            "start_dwell": res.start.dwell.tolist(),
            "value": chosen.value,
            "search_value": best.value,
            "start_value": first.value,
            "improvement": (first.value - best.value) / abs(first.value) if first.value else 0.0,
            "objective": objective.name,
            "steps": res.steps,
            "screen": self.screen,
            "evaluations": res.evaluations,
            "lp_solves": scorer.regions.solved if scorer.regions is not None else None,
            "point_solves": scorer.points.solved if scorer.points is not None and scorer.points.enabled else None,
            "history": res.history,
            "baseline": None if chosen is own else chosen.name,
            "candidates": {c.name: c.value for c in scored},
            "bounds": {objective.name: chosen.value},
        }
        if chosen is own:
            assert best.flight is not None
            diagnostics.update(cycle_time=best.flight.flown.cycle_time, padded=best.padded, flown=best.flight.how,
                               cycle_time_unpadded=best.flight.optimal_cycle_time, padding=best.flight.padding,
                               lp=best.lp.get("lp"), solver=best.lp.get("solver"))
            return replace(own.schedule, diagnostics=diagnostics)  # type: ignore[union-attr]
        return self._baseline(problem, chosen, diagnostics)

    def _schedule(self, problem: Problem, objective: Objective, best: Candidate) -> Schedule:
        """The search's own schedule (diagnostics are filled in by :meth:`plan`)."""
        assert best.flight is not None
        flown = best.flight.flown
        bounds = {objective.name: best.value}
        if isinstance(flown, VelocityProfile):  # no acceleration limit: the padded plan is flown as planned
            return Schedule(profile=flown, dwell=best.dwell.copy(), bounds=bounds, point_bounds=best.point_peaks)
        assert isinstance(flown, Trajectory)
        return Schedule(profile=best.flight.plan, trajectory=flown, dwell=best.dwell.copy(), bounds=bounds,
                        point_bounds=best.point_peaks)

    def _baseline(self, problem: Problem, chosen: Any, diagnostics: dict[str, Any]) -> Schedule:
        """A baseline kept: flown padded to a whole number of sampling periods as the exact evaluator pads
        it (the same exact value), with that value as its bound."""
        from sensorsched.evaluate import pad_profile

        sched = chosen.schedule
        flown, padded = pad_profile(problem, sched.flown)
        assert chosen.result is not None
        diagnostics.update(cycle_time=flown.cycle_time, padded=padded, cycle_time_unpadded=sched.flown.cycle_time,
                           padding=flown.cycle_time - sched.flown.cycle_time,
                           flown=f"the {chosen.name} schedule" + (", padded as the exact evaluator pads it"
                                                                  if padded else ""))
        bounds = {diagnostics["objective"]: chosen.value}
        dwell = None if sched.dwell is None else np.asarray(sched.dwell).copy()
        if isinstance(flown, VelocityProfile):
            return Schedule(profile=flown, dwell=dwell, bounds=bounds, point_bounds=chosen.result.point_peaks,
                            diagnostics=diagnostics)
        assert isinstance(flown, Trajectory)
        return Schedule(profile=sched.profile, trajectory=flown, dwell=dwell, bounds=bounds,
                        point_bounds=chosen.result.point_peaks, diagnostics=diagnostics)
