"""Trials, end to end: problem -> plans -> evaluations -> results rows and the trial record.

A worker receives the resolved :class:`~sensorsched._internal.resolve.Experiment` (pickled once per run
and kept per process) and a chunk of (sweep index, trial) tasks; the trials of one sweep point are
planned one by one and then evaluated together, each evaluator taking all of their schedules at once.
Each task ends as a :class:`TrialOutput` (the rows and the record, already encoded as the store keeps
them) or a :class:`TrialFailure` (the error's type and one-line message).
"""

from __future__ import annotations

import json
import pickle
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import errors
from ..errors import PlanningError, SensorschedError
from ..evaluation import Case, Evaluation
from ..interfaces import Objective
from ..problem import Problem
from ..record import PlannedSchedule, encode, jsonable, trial_record
from ..schedule import Schedule, VehiclePlan
from ..team import independent, spread
from ..trajectory import limit
from .resolve import Experiment, PlannedScheduler, SweepPoint, initial_covariance

__all__ = ["TrialOutput", "TrialFailure", "Plan", "plan_all", "run_point", "run_chunk", "experiment_payload"]


@dataclass(frozen=True)
class TrialOutput:
    """A finished trial: its results rows and its record, as the JSON texts the store keeps."""

    rows_json: str
    record_json: str


@dataclass(frozen=True)
class TrialFailure:
    """A trial that could not finish: the error's class name and its one-line message."""

    kind: str
    message: str

    def error(self) -> SensorschedError:
        """The error as the framework's exception type (``SensorschedError`` when the name is unknown)."""
        cls = getattr(errors, self.kind, None)
        if not (isinstance(cls, type) and issubclass(cls, SensorschedError)) or cls is errors.SpecError:
            cls = SensorschedError
        return cls(self.message)


@dataclass(frozen=True, eq=False)
class Plan:
    """One planned schedule of a trial: which scheduler entry and objective it came from."""

    entry: PlannedScheduler
    objective: str
    schedule: Schedule


def _check_schedule(schedule: object, entry: PlannedScheduler, problem: Problem) -> Schedule:
    """The boundary check of a plugin's schedule: a Schedule, one plan per vehicle, J inverse speeds within
    each vehicle's limits, for each vehicle's path; trajectories within the limits, or else (an acceleration
    limit) the plans flown through :func:`sensorsched.trajectory.limit`."""
    label = entry.label
    if not isinstance(schedule, Schedule):
        raise PlanningError(f"scheduler {label!r} returned {type(schedule).__name__}, not a Schedule")
    plans = schedule.plans()
    if len(plans) != problem.team_size:
        raise PlanningError(f"scheduler {label!r} planned {len(plans)} vehicle(s) for a team of {problem.team_size}")
    limited = []
    for v, (plan, vehicle) in enumerate(zip(plans, problem.vehicles, strict=True)):
        who = f"scheduler {label!r}" + (f" (vehicle {v})" if problem.team_size > 1 else "")
        a = plan.profile.alpha
        if a.size != entry.scheduler.segments:
            raise PlanningError(f"{who} returned {a.size} inverse speeds for {entry.scheduler.segments} segments")
        lo, hi = 1.0 / vehicle.v_max, 1.0 / vehicle.v_min
        if np.any(a < lo * (1 - 1e-9)) or np.any(a > hi * (1 + 1e-9)):
            raise PlanningError(f"{who} returned inverse speeds outside [1/v_max, 1/v_min]")
        if abs(plan.profile.length - vehicle.length) > 1e-9 * vehicle.length:
            raise PlanningError(f"{who} planned for a path of another length")
        if not (np.isfinite(plan.start)):
            raise PlanningError(f"{who} returned a start that is not a finite arc length")
        if plan.trajectory is not None:
            if abs(plan.trajectory.length - vehicle.length) > 1e-9 * vehicle.length:
                raise PlanningError(f"{who} returned a trajectory for a path of another length")
            why = plan.trajectory.within(vehicle.v_min, vehicle.v_max, vehicle.a_max)
            if why is not None:
                raise PlanningError(f"{who} returned a trajectory outside the vehicle's limits: {why}")
        limited.append(plan.trajectory is None and vehicle.a_max is not None)
    if any(limited):
        schedule = flown_within_limits(schedule, problem)
    return schedule


def flown_within_limits(schedule: Schedule, problem: Problem) -> Schedule:
    """A plan made without the acceleration limit, flown as the fastest trajectory within it by every
    vehicle that has one (:func:`sensorsched.trajectory.limit`). Its bounds were for the plan: they become
    ``bounds_planned`` and the flown schedule guarantees nothing."""
    plans = []
    for plan, vehicle in zip(schedule.plans(), problem.vehicles, strict=True):
        traj = plan.trajectory
        if traj is None and vehicle.a_max is not None:
            traj = limit(plan.profile, vehicle.a_max)
        plans.append(VehiclePlan(plan.profile, plan.start, traj))
    common = {"dwell": schedule.dwell, "bounds": {}, "point_bounds": None, "diagnostics": schedule.diagnostics,
              "bounds_planned": schedule.bounds}
    if schedule.vehicles is None:
        return Schedule(profile=plans[0].profile, trajectory=plans[0].trajectory, **common)  # type: ignore[arg-type]
    return Schedule.team(plans, **common)


def _plan_one(entry: PlannedScheduler, problem: Problem, obj: Objective) -> Schedule:
    try:
        return entry.scheduler.plan(problem, obj)
    except SensorschedError:
        raise
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as e:
        raise PlanningError(f"scheduler {entry.label!r} failed: {e}") from e


def plan_all(point: SweepPoint, problem: Problem) -> list[Plan]:
    """Plan every scheduler entry of ``point`` for each of its planning objectives.

    A team of vehicles goes to a scheduler that declares ``teams = True`` as it is; any other scheduler
    plans for one vehicle and the team flies that plan (:mod:`sensorsched.team`): spread over identical
    vehicles, or one plan per vehicle on the points its path sees.
    """
    plans = []
    for entry in point.schedulers:
        for obj in entry.objectives:
            if problem.team_size == 1 or getattr(entry.scheduler, "teams", False):
                schedule = _plan_one(entry, problem, obj)
            elif problem.identical_vehicles:
                schedule = spread(_plan_one(entry, problem.for_vehicle(0)[0], obj), problem.team_size)
            else:
                subs = [problem.for_vehicle(v) for v in range(problem.team_size)]
                schedule = independent(problem, [_plan_one(entry, sub, obj) for sub, _ in subs],
                                       [idx for _, idx in subs])
            plans.append(Plan(entry, obj.name, _check_schedule(schedule, entry, problem)))
    return plans


@dataclass(eq=False)
class _Prepared:
    trial: int
    problem: Problem
    P0: np.ndarray
    plans: list[Plan]


def _prepare(point: SweepPoint, trial: int) -> _Prepared:
    problem = point.problem(trial)
    P0 = initial_covariance(point.spec, problem)
    return _Prepared(trial, problem, P0, plan_all(point, problem))


def _finish(point: SweepPoint, p: _Prepared, evaluations: list[list[Evaluation]]) -> TrialOutput:
    """Rows and record of a prepared trial; ``evaluations[e][k]``: evaluator e's result for plan k."""
    objectives = point.objectives
    rows: list[dict[str, Any]] = []
    peaks: list[np.ndarray | None] = [None] * len(p.plans)
    series: list[dict[str, Any]] = []
    diagonal = p.problem.diagonal
    for k, plan in enumerate(p.plans):
        schedule = plan.schedule
        bounds = [schedule.bound_on(o, diagonal) for o in objectives]
        for evaluator, results in zip(point.evaluators, evaluations, strict=True):
            ev = results[k]
            if ev.point_peaks is not None:
                prior = peaks[k]
                peaks[k] = ev.point_peaks if prior is None else np.maximum(prior, ev.point_peaks)
            for v in ev.values:
                extra = dict(v.columns)
                row = {
                    "sweep": point.label,
                    "trial": p.trial,
                    "scheduler": plan.entry.label,
                    "plan_objective": plan.objective,
                    "evaluator": evaluator.name,
                    "objective": objectives[v.objective].name,
                    "initial_position": v.initial_position,
                    "value": v.value,
                    "bound": bounds[v.objective],
                    "cycle_time": extra.pop("cycle_time", schedule.cycle_time),
                    "plugin": plan.entry.plugin,
                }
                row.update(extra)
                rows.append(row)
    for k, plan in enumerate(p.plans):  # series entries plan by plan, in evaluator order
        for results in evaluations:
            for s in results[k].series:
                series.append({"scheduler": plan.entry.label, "plan_objective": plan.objective, **jsonable(s)})
    ev_spec = point.spec.evaluation
    record = trial_record(
        sweep=point.label, trial=p.trial, problem=p.problem, duration=ev_spec.duration, window=ev_spec.window,
        initial_positions=ev_spec.initial_positions, initial_covariance=p.P0,
        schedules=[PlannedSchedule(plan.entry.label, plan.entry.plugin, plan.objective, plan.schedule, pk)
                   for plan, pk in zip(p.plans, peaks, strict=True)])
    if series:
        record["series"] = series
    try:
        return TrialOutput(json.dumps(rows), encode(record))
    except (TypeError, ValueError) as e:  # a plugin put something into its rows or record that JSON cannot hold
        raise errors.ResultsError(f"the trial's results cannot be stored as JSON: {e}") from None


def _failure(e: SensorschedError) -> TrialFailure:
    return TrialFailure(type(e).__name__, str(e))


def run_point(point: SweepPoint, trials: Sequence[int]) -> dict[int, TrialOutput | TrialFailure]:
    """Run trials of one sweep point: plan each, evaluate all schedules per evaluator in one batch."""
    out: dict[int, TrialOutput | TrialFailure] = {}
    ready: list[_Prepared] = []
    for t in trials:
        try:
            ready.append(_prepare(point, t))
        except SensorschedError as e:
            out[t] = _failure(e)
    cases = [Case(p.problem, plan.schedule, p.P0) for p in ready for plan in p.plans]
    per_evaluator: list[list[Evaluation | SensorschedError]] = []
    for evaluator in point.evaluators:
        try:
            got: list[Evaluation | SensorschedError] = list(evaluator.evaluate_many(cases, point.objectives))
        except SensorschedError:  # find the cases that fail, one by one
            got = []
            for c in cases:
                try:
                    got.append(evaluator.evaluate(c, point.objectives))
                except SensorschedError as e:
                    got.append(e)
        per_evaluator.append(got)
    k = 0
    for p in ready:
        n = len(p.plans)
        mine = [results[k : k + n] for results in per_evaluator]
        k += n
        failed = next((r for results in mine for r in results if isinstance(r, SensorschedError)), None)
        if failed is not None:
            out[p.trial] = _failure(failed)
            continue
        try:
            out[p.trial] = _finish(point, p, mine)  # type: ignore[arg-type]
        except SensorschedError as e:
            out[p.trial] = _failure(e)
    return out


# --- workers: the experiment arrives pickled, once per run, and is kept per process ----------------------
_EXPERIMENTS: dict[str, Experiment] = {}


def experiment_payload(experiment: Experiment) -> tuple[str, bytes]:
    """What a chunk carries to a worker: the experiment's digest and its pickle."""
    return experiment.digest, pickle.dumps(experiment, protocol=pickle.HIGHEST_PROTOCOL)


def _experiment(payload: tuple[str, bytes] | Experiment) -> Experiment:
    if isinstance(payload, Experiment):
        return payload
    digest, blob = payload
    if digest not in _EXPERIMENTS:
        _EXPERIMENTS.clear()
        _EXPERIMENTS[digest] = pickle.loads(blob)
    return _EXPERIMENTS[digest]


def run_chunk(payload: tuple[str, bytes] | Experiment,
              tasks: list[tuple[int, int]]) -> list[tuple[int, int, TrialOutput | TrialFailure]]:
    """Run a chunk of (sweep index, trial) tasks of the experiment; results in task order."""
    experiment = _experiment(payload)
    by_point: dict[int, list[int]] = {}
    for s, t in tasks:
        by_point.setdefault(s, []).append(t)
    done: dict[tuple[int, int], TrialOutput | TrialFailure] = {}
    for s, trials in by_point.items():
        for t, result in run_point(experiment.points[s], trials).items():
            done[(s, t)] = result
    return [(s, t, done[(s, t)]) for s, t in tasks]
