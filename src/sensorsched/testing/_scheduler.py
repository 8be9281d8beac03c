"""The Scheduler contract: plan returns a valid, deterministic Schedule whose bounds hold, or refuses clearly.

The checks share one :class:`SchedulerContext`: it plans every (problem, objective) pair once, each on a
fresh copy of the problem whose state it records before and after, and simulates a schedule only when
a check needs its steady state.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..errors import PlanningError
from ..evaluate.simulate import SimulationResult, simulate
from ..interfaces import Objective, Scheduler
from ..problem import Problem
from ..schedule import Schedule
from ._common import TOL, is_component
from ._core import fail, register, register_context, relative_excess, tol
from ._fixtures import default_objectives, default_problems

__all__ = ["SchedulerContext", "Plan", "BOUND_ATOL", "DEFAULT_INITIAL_POSITIONS"]

#: Absolute slack added to the relative tolerance of the bound check.
BOUND_ATOL = 1e-12
#: Initial arc positions (m) the bound check simulates from.
DEFAULT_INITIAL_POSITIONS = (0.0, 3.3, 7.1, 11.9, 17.5)


@dataclass(eq=False)
class Plan:
    """One call of ``plan``: on which problem and objective, and what came of it."""

    index: int  # of the problem in the context's list
    problem: Problem  # the problem as given (never handed to the scheduler)
    objective: Objective
    seen: Problem  # the fresh copy the scheduler planned on
    result: Any = None  # whatever plan returned
    refusal: PlanningError | None = None
    error: Exception | None = None
    changed: list[str] = field(default_factory=list)  # what planning changed in its inputs

    @property
    def schedule(self) -> Schedule | None:
        return self.result if isinstance(self.result, Schedule) else None

    def where(self) -> str:
        return f"problem {self.index} (N={self.problem.N}), planned for {self.objective.name!r}"


def _state(problem: Problem, objective: Objective, segments: int) -> dict[str, Any]:
    """Everything a scheduler can reach in its inputs, copied (derived quantities first computed, so the
    scheduler receives them cached and a change to a cached array shows)."""
    out: dict[str, Any] = {}
    for name in ("W", "V", "positions", "W_diag", "W_matrix", "region_lengths"):
        out[name] = np.array(getattr(problem, name), copy=True)
    try:
        out[f"segment_overlaps({segments})"] = problem.segment_overlaps(segments).toarray()
    except Exception:
        pass
    out["points"] = copy.deepcopy(problem.points)
    out["rate"] = problem.rate
    out["vehicles"] = copy.deepcopy(problem.vehicles)
    out["objective"] = repr(objective)
    return out


def _compare(before: dict[str, Any], problem: Problem, objective: Objective, segments: int) -> list[str]:
    after: dict[str, Any] = {}
    for name in ("W", "V", "positions", "W_diag", "W_matrix", "region_lengths"):
        after[name] = np.asarray(getattr(problem, name))
    if f"segment_overlaps({segments})" in before:
        after[f"segment_overlaps({segments})"] = problem.segment_overlaps(segments).toarray()
    after["points"], after["rate"], after["vehicles"] = problem.points, problem.rate, problem.vehicles
    after["objective"] = repr(objective)
    changed = []
    for name, old in before.items():
        new = after[name]
        if isinstance(old, np.ndarray):
            same = old.shape == np.shape(new) and bool(np.array_equal(old, new, equal_nan=True))
        else:
            same = bool(old == new)
        if not same:
            changed.append("the objective" if name == "objective" else f"problem.{name}")
    return changed


@register_context("scheduler", ("problems", "objectives", "initial_positions"))
class SchedulerContext:
    """The plans of one scheduler on every (problem, objective) pair, made once and shared by its checks.

    Parameters
    ----------
    scheduler : Scheduler
    problems : sequence of Problem, optional
        Default: two tiny problems (:func:`~sensorsched.testing.tiny_problem`).
    objectives : sequence of Objective, optional
        Default: every registered objective (the reference spectral radius and trace when none is).
    initial_positions : sequence of float
        Initial arc positions (m) the bound check simulates from.
    """

    def __init__(self, scheduler: Scheduler, *, problems: Sequence[Problem] | None = None,
                 objectives: Sequence[Objective] | None = None,
                 initial_positions: Sequence[float] = DEFAULT_INITIAL_POSITIONS):
        if problems is not None:
            problems = list(problems)
            if not problems or not all(isinstance(p, Problem) for p in problems):
                raise TypeError("problems must be a non-empty sequence of sensorsched.Problem")
        if objectives is not None:
            objectives = list(objectives)
            if not objectives or not all(isinstance(o, Objective) for o in objectives):
                raise TypeError("objectives must be a non-empty sequence of sensorsched.Objective instances")
        self.scheduler = scheduler
        self._problems = problems
        self._objectives = objectives
        self.initial_positions = tuple(float(x) for x in initial_positions)
        if not self.initial_positions:
            raise TypeError("initial_positions must hold at least one arc position")
        self._sims: dict[int, SimulationResult] = {}

    @cached_property
    def problems(self) -> list[Problem]:
        return self._problems if self._problems is not None else default_problems()

    @cached_property
    def objectives(self) -> list[Objective]:
        return self._objectives if self._objectives is not None else default_objectives()

    @property
    def segments(self) -> int:
        return int(self.scheduler.segments)

    def plan_once(self, problem: Problem, objective: Objective, index: int) -> Plan:
        """Plan ``problem`` for ``objective`` on a fresh copy, recording what planning changed."""
        seen = problem.replace()
        before = _state(seen, objective, self.segments)
        p = Plan(index, problem, objective, seen)
        try:
            p.result = self.scheduler.plan(seen, objective)
        except PlanningError as e:
            p.refusal = e
        except Exception as e:
            p.error = e
        p.changed = _compare(before, seen, objective, self.segments)
        return p

    @cached_property
    def plans(self) -> list[Plan]:
        return [self.plan_once(pr, ob, i) for i, pr in enumerate(self.problems) for ob in self.objectives]

    @property
    def planned(self) -> list[Plan]:
        """The plans that returned a Schedule."""
        return [p for p in self.plans if p.schedule is not None]

    def simulation(self, plan: Plan) -> SimulationResult:
        """The steady state of a plan's schedule under every objective, from every initial position: a run
        of 40 cycles + 200 s, its last 10 cycles + 10 s the window."""
        key = id(plan)
        if key not in self._sims:
            s = plan.schedule
            assert s is not None
            T = s.cycle_time
            self._sims[key] = simulate(plan.problem, s.profile, initial_positions=self.initial_positions,
                                       duration=40 * T + 200, window=10 * T + 10, objectives=self.objectives)
        return self._sims[key]


def _bounds(s: Schedule) -> dict[str, float]:
    return {str(k): float(v) for k, v in dict(s.bounds).items()}


@register("scheduler:is-component")
def check_scheduler_is_component(scheduler: Scheduler, ctx: SchedulerContext) -> None:
    """Subclasses sensorsched.Scheduler, is a frozen dataclass with a non-empty class attribute ``name`` and
    a whole number of ``segments`` >= 1."""
    is_component(scheduler, "scheduler")
    J = scheduler.segments
    if not (isinstance(J, int) and not isinstance(J, bool) and J >= 1):
        fail(f"segments must be a whole number >= 1, got {J!r}")


@register("scheduler:returns-schedule")
def check_scheduler_returns_schedule(scheduler: Scheduler, ctx: SchedulerContext) -> None:
    """``plan`` returns a Schedule or raises PlanningError; any other exception or return value fails."""
    for p in ctx.plans:
        if p.error is not None:
            fail(f"{p.where()}: plan raised {type(p.error).__name__}: {p.error} (refuse with "
                 "sensorsched.PlanningError and a one-line reason instead)")
        if p.refusal is None and p.schedule is None:
            fail(f"{p.where()}: plan returned {type(p.result).__name__}, not a sensorsched.Schedule")


@register("scheduler:plans-something")
def check_scheduler_plans_something(scheduler: Scheduler, ctx: SchedulerContext) -> None:
    """At least one of the (problem, objective) pairs is planned: refusing everything fails."""
    if not ctx.planned:
        reasons = [f"{p.where()}: {p.refusal or p.error or type(p.result).__name__}" for p in ctx.plans]
        fail(f"planned none of the {len(ctx.plans)} (problem, objective) pairs; first: {reasons[0]}")


@register("scheduler:refusal-one-line")
def check_scheduler_refusal_one_line(scheduler: Scheduler, ctx: SchedulerContext) -> None:
    """A PlanningError has a non-empty one-line message (the CLI prints it as the run's error)."""
    for p in ctx.plans:
        if p.refusal is not None:
            text = str(p.refusal)
            if not text.strip():
                fail(f"{p.where()}: refused with an empty PlanningError message")
            if "\n" in text.strip():
                fail(f"{p.where()}: refused with a message of {text.strip().count(chr(10)) + 1} lines, not one: "
                     f"{text!r}")


@register("scheduler:segments")
def check_scheduler_segments(scheduler: Scheduler, ctx: SchedulerContext) -> None:
    """The profile has exactly ``segments`` inverse speeds, for a path of the problem's length (to 1e-9
    relative)."""
    J = ctx.segments
    for p in ctx.planned:
        s = p.schedule
        assert s is not None
        if s.alpha.shape != (J,):
            fail(f"{p.where()}: alpha has shape {s.alpha.shape}, not ({J},) for segments = {J}")
        L, got = p.problem.length, float(s.profile.length)
        if not abs(got - L) <= TOL * L:
            fail(f"{p.where()}: the profile is for a path of {got!r} m, not the problem's {L!r} m "
                 f"(off by {relative_excess(got, L)}; tolerance {tol(TOL)} relative)")


@register("scheduler:alpha-within-limits")
def check_scheduler_alpha_within_limits(scheduler: Scheduler, ctx: SchedulerContext) -> None:
    """Every inverse speed lies in [1/v_max, 1/v_min] (to 1e-9 relative): never faster than v_max nor
    slower than v_min."""
    for p in ctx.planned:
        s = p.schedule
        assert s is not None
        a = np.asarray(s.alpha, dtype=float)
        lo, hi = 1.0 / p.problem.v_max, 1.0 / p.problem.v_min
        fast, slow = a < lo * (1 - TOL), a > hi * (1 + TOL)
        n_out = int(fast.sum() + slow.sum())
        if fast.any():
            j = int(np.argmin(a))
            fail(f"{p.where()}: segment {j} has inverse speed {a[j]:.6g} s/m ({1 / a[j]:.6g} m/s), faster than "
                 f"v_max = {p.problem.v_max:g} m/s by {relative_excess(1 / a[j], p.problem.v_max)} (tolerance "
                 f"{tol(TOL)} relative); {n_out} of {a.size} segments are outside [1/v_max, 1/v_min]")
        if slow.any():
            j = int(np.argmax(a))
            fail(f"{p.where()}: segment {j} has inverse speed {a[j]:.6g} s/m ({1 / a[j]:.6g} m/s), slower than "
                 f"v_min = {p.problem.v_min:g} m/s by {relative_excess(1 / a[j], p.problem.v_min)} (tolerance "
                 f"{tol(TOL)} relative); {n_out} of {a.size} segments are outside [1/v_max, 1/v_min]")


def _difference(first: Plan, again: Plan) -> str | None:
    """How two plans of the same problem and objective differ, or None when they agree."""
    if (first.refusal is None) != (again.refusal is None) or (first.error is None) != (again.error is None):
        def outcome(p: Plan) -> str:
            if p.refusal is not None:
                return f"refused ({p.refusal})"
            if p.error is not None:
                return f"raised {type(p.error).__name__}"
            return "planned"
        return f"{outcome(first)} the first time and {outcome(again)} the second"
    a, b = first.schedule, again.schedule
    if a is None or b is None:
        return None
    if a.alpha.shape != b.alpha.shape:
        return f"profiles of {a.alpha.size} and {b.alpha.size} segments"
    if not np.array_equal(a.alpha, b.alpha):
        d = np.abs(a.alpha - b.alpha)
        return (f"{int((d > 0).sum())} of {d.size} segments differ, by up to {d.max():.3g} s/m (the profile "
                "must repeat bit for bit)")
    da, db = a.dwell, b.dwell
    if (da is None) != (db is None) or (da is not None and not np.array_equal(np.asarray(da), np.asarray(db))):
        def show(d: Any) -> Any:
            return None if d is None else np.asarray(d).tolist()
        return f"dwell {show(da)} then {show(db)}"
    ba, bb = _bounds(a), _bounds(b)
    if set(ba) != set(bb):
        return f"bounds for {sorted(ba)} then for {sorted(bb)}"
    for k in ba:
        if not (ba[k] == bb[k] or abs(ba[k] - bb[k]) <= 1e-12 * max(1.0, abs(ba[k]))):
            return f"bound on {k!r} {ba[k]!r} then {bb[k]!r} (tolerance 1e-12 relative)"
    pa, pb = a.point_bounds, b.point_bounds
    if (pa is None) != (pb is None):
        return "point bounds given only once"
    if pa is not None and pb is not None:
        x, y = np.asarray(pa, dtype=float), np.asarray(pb, dtype=float)
        if x.shape != y.shape or not np.allclose(x, y, rtol=1e-12, atol=0, equal_nan=True):
            return "point bounds differ (tolerance 1e-12 relative)"
    return None


@register("scheduler:deterministic")
def check_scheduler_deterministic(scheduler: Scheduler, ctx: SchedulerContext) -> None:
    """Planning again, on the same problem and on an equal, freshly built one, gives the same outcome: the
    same profile bit for bit, the same dwell, bounds equal to 1e-12 relative, or the same refusal."""
    for p in ctx.plans:
        again = ctx.plan_once(p.problem, p.objective, p.index)
        same_object = Plan(p.index, p.problem, p.objective, p.seen)
        try:
            same_object.result = scheduler.plan(p.seen, p.objective)
        except PlanningError as e:
            same_object.refusal = e
        except Exception as e:
            same_object.error = e
        for what, other in (("the same problem again", same_object), ("an equal, freshly built problem", again)):
            diff = _difference(p, other)
            if diff is not None:
                fail(f"{p.where()}: planning {what} gave a different result: {diff}")


@register("scheduler:dwell-whole")
def check_scheduler_dwell_whole(scheduler: Scheduler, ctx: SchedulerContext) -> None:
    """``dwell``, when given, has one non-negative whole number of observations per point."""
    for p in ctx.planned:
        s = p.schedule
        assert s is not None
        if s.dwell is None:
            continue
        d = np.asarray(s.dwell)
        if d.shape != (p.problem.N,):
            fail(f"{p.where()}: dwell has shape {d.shape}, not one entry per point ({p.problem.N},)")
        if not np.issubdtype(d.dtype, np.number):
            fail(f"{p.where()}: dwell must be numbers, got dtype {d.dtype}")
        d = d.astype(float)
        bad = ~(np.isfinite(d) & (d >= 0) & (d == np.round(d)))
        if bad.any():
            k = int(np.argmax(bad))
            fail(f"{p.where()}: dwell[{k}] = {float(d[k]):g} is not a non-negative whole number of observations")


@register("scheduler:bound-holds")
def check_scheduler_bound_holds(scheduler: Scheduler, ctx: SchedulerContext) -> None:
    """Every bound the schedule gives holds: the simulated steady state, from several initial positions,
    never exceeds ``bound_on(objective)`` for any objective checked (``bounds``, or for a diagonal W the
    objective of ``point_bounds``), nor a point's variance its point bound (diagonal W); to 1e-9 relative
    plus 1e-12."""
    for p in ctx.planned:
        s = p.schedule
        assert s is not None
        diagonal = p.problem.diagonal
        bounds = _bounds(s)
        for name, b in bounds.items():
            if math.isnan(b):
                fail(f"{p.where()}: the bound on {name!r} is NaN")
        pb = None
        if s.point_bounds is not None:
            pb = np.asarray(s.point_bounds, dtype=float)
            if pb.shape != (p.problem.N,):
                fail(f"{p.where()}: point_bounds has shape {pb.shape}, not one bound per point ({p.problem.N},)")
        given = [(k, o, s.bound_on(o, diagonal)) for k, o in enumerate(ctx.objectives)]
        checked = [(k, o, float(b)) for k, o, b in given if b is not None]
        if not checked and not (diagonal and pb is not None):
            continue
        res = ctx.simulation(p)
        for k, o, b in checked:
            peaks = res.values[:, k]
            i = int(np.argmax(peaks))
            if not peaks[i] <= b + TOL * abs(b) + BOUND_ATOL:
                source = "its bound" if o.name in bounds else "the objective of its point bounds"
                fail(f"{p.where()}: the simulated steady-state peak of {o.name!r}, {peaks[i]:.6g}, exceeds "
                     f"{source} {b:.6g} by {relative_excess(peaks[i], b)} (tolerance {tol(TOL)} relative), from "
                     f"initial position {ctx.initial_positions[i]:g} m")
        if diagonal and pb is not None:
            over = res.point_peaks - (pb + TOL * np.abs(pb) + BOUND_ATOL)
            if np.any(over > 0):
                run, j = (int(x) for x in np.unravel_index(int(np.argmax(over)), over.shape))
                peak = float(res.point_peaks[run, j])
                fail(f"{p.where()}: the simulated steady-state peak variance of point {j}, {peak:.6g}, exceeds "
                     f"its point bound {pb[j]:.6g} by {relative_excess(peak, float(pb[j]))} (tolerance {tol(TOL)} "
                     f"relative), from initial position {ctx.initial_positions[run]:g} m")


def _json_problem(x: Any, where: str) -> str | None:
    if isinstance(x, Mapping):
        for k, v in x.items():
            if not isinstance(k, str):
                return f"{where} has a key {k!r} that is not a string"
            found = _json_problem(v, f"{where}[{k!r}]")
            if found:
                return found
        return None
    if isinstance(x, (list, tuple)):
        for i, v in enumerate(x):
            found = _json_problem(v, f"{where}[{i}]")
            if found:
                return found
        return None
    if isinstance(x, np.ndarray):
        if x.dtype.kind not in "biuf":
            return f"{where} is an array of dtype {x.dtype}"
        return None
    if x is None or isinstance(x, (str, bool, int, float, np.bool_, np.integer, np.floating)):
        return None
    return f"{where} is of type {type(x).__name__}"


@register("scheduler:diagnostics-json")
def check_scheduler_diagnostics_json(scheduler: Scheduler, ctx: SchedulerContext) -> None:
    """``diagnostics`` is JSON data (it is stored in trials.jsonl): mappings with string keys, lists,
    strings, numbers, booleans, None, numpy numbers and numeric arrays."""
    for p in ctx.planned:
        s = p.schedule
        assert s is not None
        if not isinstance(s.diagnostics, Mapping):
            fail(f"{p.where()}: diagnostics is a {type(s.diagnostics).__name__}, not a mapping")
        found = _json_problem(s.diagnostics, "diagnostics")
        if found:
            fail(f"{p.where()}: {found}, not JSON data")


@register("scheduler:does-not-mutate-input")
def check_scheduler_does_not_mutate_input(scheduler: Scheduler, ctx: SchedulerContext) -> None:
    """``plan`` changes neither the problem (its arrays, points, vehicles, cached derived quantities such
    as ``segment_overlaps``) nor the objective."""
    for p in ctx.plans:
        if p.changed:
            fail(f"{p.where()}: plan changed {', '.join(p.changed)}")


def _blind(problem: Problem) -> Problem:
    """``problem`` with no point at all: what a scheduler is asked for a team vehicle whose path sees none."""
    return problem.replace(points=(), W=np.zeros(0), A=None)


@register("scheduler:sees-no-point")
def check_scheduler_sees_no_point(scheduler: Scheduler, ctx: SchedulerContext) -> None:
    """On a path from which no point is seen (a team vehicle far from every point), ``plan`` returns a
    Schedule or refuses with a one-line PlanningError; any other exception fails."""
    problem = _blind(ctx.problems[0])
    objective = ctx.objectives[0]
    try:
        result = scheduler.plan(problem, objective)
    except PlanningError as e:
        if not str(e).strip() or "\n" in str(e).strip():
            fail(f"on a path that sees no point: refused with a message that is not one line: {str(e)!r}")
        return
    except Exception as e:
        fail(f"on a path that sees no point: plan raised {type(e).__name__}: {e} (refuse with "
             "sensorsched.PlanningError naming the reason instead)")
    if not isinstance(result, Schedule):
        fail(f"on a path that sees no point: plan returned {type(result).__name__}, not a sensorsched.Schedule")
