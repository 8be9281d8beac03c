"""The coordinated scheduler as of 9e46ddd, kept as the reference of benchmarks/coordinated_search.py (not
registered; its search re-plans and re-flies every vehicle and re-flies the exact evaluator for every candidate)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any, ClassVar, Literal

import numpy as np

from sensorsched import (
    EvaluationError,
    Objective,
    ParameterError,
    PlanningError,
    PluginError,
    Problem,
    Schedule,
    Scheduler,
    VehiclePlan,
    VelocityProfile,
    ceil_samples,
    get_registry,
)
from sensorsched.evaluate import steady_state
from sensorsched.intervals import pieces
from sensorsched.lp import min_time_profile, region_capacity, region_times
from sensorsched.profile import pad_to
from sensorsched.team import independent, spread
from sensorsched.trajectory import Motion, Trajectory, free_stretches, limit, slow_to

__all__ = ["Coordinated"]

Candidate = tuple[tuple[tuple[int, ...], ...], tuple[int, ...]]  # (dwell per vehicle, start shift per vehicle)


@dataclass(frozen=True, kw_only=True)
class Coordinated(Scheduler):
    """Dwell counts of every vehicle and the vehicles' relative starts, chosen together against the team's
    exact objective (see the module docstring).

    Parameters
    ----------
    segments : int
        J, equal segments of each vehicle's profile.
    lp, solver : str
        How each vehicle's robust LP is solved (:func:`sensorsched.lp.min_time_profile`).
    max_evaluations : int
        Most team schedules scored exactly (each costs one LP per vehicle and one exact evaluation).
    start_steps : int
        Start offsets tried per vehicle on the first pass: multiples of the common cycle / start_steps.
    """

    name: ClassVar[str] = "coordinated"
    teams: ClassVar[bool] = True
    lp: Literal["auto", "closed-form", "pulp"] = "auto"
    solver: Literal["highs", "cbc"] = "highs"
    max_evaluations: int = 300
    start_steps: int = 8

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (isinstance(self.max_evaluations, int) and self.max_evaluations >= 1):
            raise ParameterError("max_evaluations", f"must be a whole number >= 1, got {self.max_evaluations!r}")
        if not (isinstance(self.start_steps, int) and self.start_steps >= 1):
            raise ParameterError("start_steps", f"must be a whole number >= 1, got {self.start_steps!r}")

    def _knockdown(self) -> Scheduler:
        try:
            cls = get_registry().get("scheduler", "knockdown")
        except PluginError:
            raise PlanningError("coordinated starts from knockdown's dwell counts, but the knockdown scheduler "
                                "is not registered (is the plugin disabled?)") from None
        return cls(segments=self.segments, lp=self.lp, solver=self.solver)  # type: ignore[call-arg,return-value]

    def plan(self, problem: Problem, objective: Objective) -> Schedule:
        kd = self._knockdown()
        if problem.team_size == 1:
            return kd.plan(problem, objective)
        subs = [problem.for_vehicle(v) for v in range(problem.team_size)]
        starts: list[Schedule] = []
        for v, (sub, _) in enumerate(subs):
            if sub.N == 0:
                raise PlanningError(f"coordinated: vehicle {v} sees no point from its path")
            try:
                starts.append(kd.plan(sub.replace(W=sub.W_diag), objective))
            except PlanningError as e:
                raise PlanningError(f"coordinated: vehicle {v}: {e}") from None
        K = problem.team_size
        if problem.identical_vehicles:  # one plan flown by every vehicle, T / K apart
            baseline = spread(starts[0], K)
            per = int(ceil_samples(starts[0].cycle_time, problem.rate))
            shifts = tuple(int(round(v * per / K)) for v in range(K))
        else:
            baseline = independent(problem, starts, [idx for _, idx in subs])
            shifts = tuple(0 for _ in starts)
        base_value = self._value(problem, baseline, objective)
        search = _Search(self, problem, objective, subs)
        first: Candidate = (tuple(tuple(int(x) for x in s.dwell) for s in starts),  # type: ignore[union-attr]
                            shifts)
        fallbacks = [("spread" if problem.identical_vehicles else "independent", baseline, base_value)]
        if problem.identical_vehicles:
            # knockdown's own team plan (dwell counts re-planned for the pass period T / K): a second
            # fallback, and a second start for the search when it scores better than the first
            team = self._team_knockdown(kd, problem, objective)
            if team is not None:
                fallbacks.append(("team-knockdown", team, self._value(problem, team, objective)))
                per = int(ceil_samples(team.plans()[0].flown.cycle_time, problem.rate))
                other: Candidate = (tuple(tuple(int(x) for x in team.dwell) for _ in range(K)),  # type: ignore[union-attr]
                                    tuple(int(round(v * per / K)) for v in range(K)))
                if search.value(other) < search.value(first):
                    first = other
        best, value, evaluations = search.run(first)
        chosen, fallback, fallback_value = min(fallbacks, key=lambda f: f[2])
        diagnostics: dict[str, Any] = {"objective": objective.name, "evaluations": evaluations,
                                       "independent_value": base_value, "value": value}
        if len(fallbacks) > 1:
            diagnostics["team_knockdown_value"] = fallbacks[1][2]
        if not (value < fallback_value):  # nothing beats the single-vehicle or knockdown's team plans
            diagnostics["chosen"] = chosen
            return Schedule.team(fallback.plans(), dwell=None, bounds={objective.name: fallback_value}
                                 if np.isfinite(fallback_value) else {}, diagnostics=diagnostics)
        schedule = search.schedule(best)
        assert schedule is not None
        diagnostics.update(chosen="coordinated", dwell=[list(d) for d in best[0]], start_shifts=list(best[1]),
                           cycle_time=schedule.cycle_time)
        return Schedule.team(schedule.plans(), bounds={objective.name: value}, diagnostics=diagnostics)

    @staticmethod
    def _team_knockdown(kd: Scheduler, problem: Problem, objective: Objective) -> Schedule | None:
        """Knockdown's plan for the identical team (on diag(W)), or None when it refuses the team."""
        try:
            team = kd.plan(problem.replace(W=problem.W_diag), objective)
        except PlanningError:
            return None
        return team if team.dwell is not None else None

    @staticmethod
    def _value(problem: Problem, schedule: Schedule, objective: Objective) -> float:
        try:
            return float(steady_state(problem, schedule, [objective]).values[0])
        except EvaluationError:
            return float("inf")


class _Search:
    """Team schedules of candidates (kept), their exact values, and the coordinate search."""

    def __init__(self, owner: Coordinated, problem: Problem, objective: Objective,
                 subs: list[tuple[Problem, np.ndarray]]):
        self.owner, self.problem, self.objective, self.subs = owner, problem, objective, subs
        J, rate = owner.segments, problem.rate
        self.caps, self.floors, self.free, self.free_stretches = [], [], [], []
        for sub, _ in subs:
            self.caps.append(np.floor(region_capacity(sub, J) * rate * (1 + 1e-12)).astype(np.int64))
            t = region_times(sub.segment_overlaps(J), np.full(J, 1.0 / sub.v_max)) * rate
            self.floors.append(np.maximum(np.floor(t * (1 - 1e-9)), 1).astype(np.int64))
            ov = sub.segment_overlaps(J)
            self.free.append(np.bincount(ov.indices[ov.data > 0], minlength=J) == 0)
            a, b, _ = pieces(sub.intervals, sub.length)
            self.free_stretches.append(free_stretches([list(zip(a.tolist(), b.tolist(), strict=True))],
                                                      sub.length))
        self.cache: dict[Candidate, tuple[float, Schedule | None]] = {}
        self.evaluations = 0

    def flown(self, v: int, dwell: tuple[int, ...]) -> tuple[VelocityProfile, Motion] | None:
        sub = self.subs[v][0]
        try:
            alpha, _ = min_time_profile(sub, np.asarray(dwell, dtype=float) / sub.rate, self.owner.segments,
                                        self.owner.lp, self.owner.solver)
        except PlanningError:
            return None
        plan = VelocityProfile(alpha, sub.length)
        return plan, (plan if sub.a_max is None else limit(plan, sub.a_max))

    def schedule(self, cand: Candidate) -> Schedule | None:
        return self._score(cand)[1]

    def value(self, cand: Candidate) -> float:
        return self._score(cand)[0]

    def _score(self, cand: Candidate) -> tuple[float, Schedule | None]:
        if cand in self.cache:
            return self.cache[cand]
        self.evaluations += 1
        dwells, shifts = cand
        got = [self.flown(v, d) for v, d in enumerate(dwells)]
        if any(g is None for g in got):
            self.cache[cand] = (float("inf"), None)
            return self.cache[cand]
        rate = self.problem.rate
        target = float(ceil_samples(max(f.cycle_time for _, f in got), rate)) / rate  # type: ignore[misc]
        plans = []
        try:
            for v, (plan, flown) in enumerate(got):  # type: ignore[misc]
                sub = self.subs[v][0]
                if isinstance(flown, Trajectory):
                    traj = slow_to(flown, target, self.free_stretches[v], sub.v_min, sub.a_max, rate)
                    start = float(traj.theta_at(shifts[v] / rate))
                    plans.append(VehiclePlan(plan, start, traj))
                else:
                    padded = pad_to(plan, target, self.free[v], 1.0 / sub.v_min, rate)
                    plans.append(VehiclePlan(padded, float(padded.theta_at(shifts[v] / rate)), None))
        except ValueError:
            self.cache[cand] = (float("inf"), None)
            return self.cache[cand]
        schedule = Schedule.team(plans)
        value = Coordinated._value(self.problem, schedule, self.objective)
        self.cache[cand] = (value, schedule)
        return self.cache[cand]

    def run(self, first: Candidate) -> tuple[Candidate, float, int]:
        budget = self.owner.max_evaluations
        best, best_value = first, self.value(first)

        def better(c: Candidate) -> bool:
            nonlocal best, best_value
            if self.evaluations >= budget:
                return False
            v = self.value(c)
            if v < best_value * (1 - 1e-12) or (np.isinf(best_value) and np.isfinite(v)):
                best, best_value = c, v
                return True
            return False

        def moves() -> list[Callable[[Candidate], Candidate]]:
            out: list[Callable[[Candidate], Candidate]] = []
            K = int(ceil_samples(self._cycle(best), self.problem.rate))
            coarse = max(1, K // self.owner.start_steps)
            for v in range(1, len(self.subs)):
                for step in (coarse, -coarse, 1, -1):
                    out.append(partial(_move_start, v=v, step=step, K=K))
            for v, (sub, _) in enumerate(self.subs):
                for i in range(sub.N):
                    for delta in (1, -1):
                        out.append(partial(_move_dwell, v=v, i=i, delta=delta, floor=self.floors[v],
                                           cap=self.caps[v]))
            return out

        improved = True
        while improved and self.evaluations < budget:
            improved = False
            for move in moves():
                cand = move(best)
                if cand != best and better(cand):
                    improved = True
                    break
        return best, best_value, self.evaluations

    def _cycle(self, cand: Candidate) -> float:
        sched = self.schedule(cand)
        return sched.cycle_time if sched is not None else 1.0


def _move_start(c: Candidate, *, v: int, step: int, K: int) -> Candidate:
    return c[0], _shift(c[1], v, step, K)


def _move_dwell(c: Candidate, *, v: int, i: int, delta: int, floor: np.ndarray, cap: np.ndarray) -> Candidate:
    return _dwell(c[0], v, i, delta, floor, cap), c[1]


def _shift(shifts: tuple[int, ...], v: int, step: int, K: int) -> tuple[int, ...]:
    out = list(shifts)
    out[v] = (out[v] + step) % max(K, 1)
    return tuple(out)


def _dwell(dwells: tuple[tuple[int, ...], ...], v: int, i: int, delta: int, floor: np.ndarray,
           cap: np.ndarray) -> tuple[tuple[int, ...], ...]:
    d = list(dwells[v])
    d[i] = int(min(max(d[i] + delta, min(floor[i], cap[i])), cap[i]))
    out = list(dwells)
    out[v] = tuple(d)
    return tuple(out)
