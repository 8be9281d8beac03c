"""Trials, end to end: problem -> plans -> evaluations -> results rows and the trial record.

A worker receives the sweep points of the resolved :class:`~sensorsched._internal.experiment_model.Experiment`
(pickled once per run and kept per process) and a chunk of (sweep index, trial) tasks; the trials of one
sweep point are planned one by one and then evaluated together, each evaluator taking all of their schedules at once.
Each task ends as a :class:`TrialOutput` (the rows and the record, already encoded as the store keeps
them) or a :class:`TrialFailure` (the error's type and one-line message).

A scheduler that refuses a problem, a plugin that raises, or an evaluator that cannot evaluate one
schedule does not end the trial: it becomes a :class:`Failure` (a results row with an ``error`` and an
entry of the record's ``failures``) and the trial's other schedules go on. A trial whose scenario
cannot be built has one failure and no record. With ``on_error: stop`` the experiment stops at the
first failure instead (:func:`sensorsched._internal.experiment.run`).
"""

from __future__ import annotations

import json
import pickle
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pydantic

from .. import errors
from ..errors import PluginFailure, SensorschedError
from ..evaluation import Case, Evaluation
from ..interfaces import Evaluator, Objective
from ..problem import Problem
from ..record import PlannedSchedule, first_problem, jsonable, pack, trial_record
from ..schedule import Schedule
from ..team import independent, spread
from .boundary import BOUND_RTOL, bound_broken, check_schedule, evaluation_problem, plan_failure, reason_of
from .experiment_model import Experiment, PlannedScheduler, SweepPoint, initial_covariance
from .rows import ResultRow

__all__ = ["TrialOutput", "TrialFailure", "Failure", "Plan", "plan_all", "run_point", "run_chunk",
           "experiment_payload"]


@dataclass(frozen=True)
class Failure:
    """A schedule (or a whole trial, ``stage == "scenario"``) that could not be planned or evaluated.

    ``kind`` is the error's class name, ``message`` its one-line reason; ``traceback`` is kept for the
    run's log (``errors.log``) when the error is not one the framework raises on purpose.
    """

    stage: str  # "scenario", "plan" or "evaluate"
    kind: str
    message: str
    scheduler: str = ""
    plugin: str = ""
    plan_objective: str = ""
    evaluator: str = ""
    traceback: str = ""

    def entry(self) -> dict[str, Any]:
        """The failure as the record's ``failures`` list holds it."""
        d = {"scheduler": self.scheduler, "plan_objective": self.plan_objective, "stage": self.stage,
             "kind": self.kind, "message": self.message}
        if self.evaluator:
            d["evaluator"] = self.evaluator
        return d

    def row(self, sweep: str, trial: int) -> ResultRow:
        """The failure as a results row: the normal columns where they apply, and ``error``."""
        return ResultRow(sweep, trial, self.scheduler, self.plan_objective, self.evaluator, None, None, None, None,
                         None, self.plugin, {"error": self.message})

    def error(self) -> SensorschedError:
        """The failure as the framework's exception type (as :meth:`TrialFailure.error`)."""
        return TrialFailure(self.kind, self.message).error()


@dataclass(frozen=True)
class TrialOutput:
    """A finished trial: its results rows and its record as the store keeps them (the rows' JSON text; the
    record's JSON text or, from :func:`run_chunk`, packed by :func:`sensorsched.record.pack`), the
    failures among its schedules (their rows are in ``rows_json``), how many rows are results rather
    than failures, and the wall time it took (s; a batch's time shared among its trials; not stored).
    ``record_json`` is empty when the trial's scenario could not be built."""

    rows_json: str
    record_json: str | bytes
    failures: tuple[Failure, ...] = ()
    values: int = 0
    seconds: float = 0.0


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


def _plan_raw(entry: PlannedScheduler, obj: Objective, problem: Problem) -> Schedule:
    """The plugin's own plan (unchecked). A :class:`~sensorsched.errors.SensorschedError` it raises is its
    refusal; anything else it raises (SystemExit too; a KeyboardInterrupt stays the user's) is a
    :class:`PluginFailure` naming it, the exception kept as the cause for the run's log."""
    try:
        return entry.scheduler.plan(problem, obj)
    except (SensorschedError, KeyboardInterrupt):
        raise
    except BaseException as e:
        raise PluginFailure.of(entry.plugin, entry.package, "plan", reason_of(e)) from e


def _plan_vehicle(entry: PlannedScheduler, obj: Objective, sub: Problem, vehicle: int) -> Schedule:
    """One vehicle's own plan of a team flown independently; a refusal names the vehicle."""
    try:
        return _plan_raw(entry, obj, sub)
    except errors.PlanningError as e:
        raise errors.PlanningError(f"vehicle {vehicle}: {e}") from None


def _plan_one(entry: PlannedScheduler, obj: Objective, problem: Problem,
              objectives: Sequence[Objective] = ()) -> Schedule:
    """One checked schedule. A team of vehicles goes to a scheduler that declares ``teams = True`` as it
    is; any other scheduler plans for one vehicle and the team flies that plan (:mod:`sensorsched.team`):
    spread over identical vehicles, or one plan per vehicle on the points its path sees, with the team's
    own bounds on ``obj`` and ``objectives`` (the evaluated ones) where the plan bounds them."""
    if problem.team_size == 1 or getattr(entry.scheduler, "teams", False):
        schedule = _plan_raw(entry, obj, problem)
    else:
        from ..evaluate import bound_team

        K = problem.team_size
        subs = [problem.for_vehicle(v) for v in range(1 if problem.identical_vehicles else K)]
        singles = [_plan_vehicle(entry, obj, sub, v) for v, (sub, _) in enumerate(subs)]
        for s in singles:
            if not isinstance(s, Schedule):
                raise plan_failure(entry, f"returned {type(s).__name__}, not a Schedule")
        if problem.identical_vehicles:
            team = spread(singles[0], K)
            plain = spread(Schedule(profile=singles[0].profile), K)
        else:
            seen = [idx for _, idx in subs]
            team = independent(problem, singles, seen)
            plain = independent(problem, [Schedule(profile=s.profile) for s in singles], seen)
        wanted = list({o.name: o for o in [obj, *objectives]}.values())
        schedule = bound_team(problem, team, singles, wanted,
                              plain if any(s.trajectory is not None for s in singles) else None)
    return check_schedule(schedule, entry, problem, objectives)


def _caught(e: BaseException, stage: str, **where: str) -> Failure:
    """A failure from an exception: one line; the traceback of a plugin's own exception kept for the log."""
    cause = e.__cause__ if isinstance(e, PluginFailure) else e
    tb = ""
    if cause is not None and not isinstance(cause, SensorschedError):
        tb = "".join(traceback.format_exception(cause))
    if isinstance(e, SensorschedError):
        return Failure(stage, type(e).__name__, str(e), **where, traceback=tb)
    who = f"scheduler {where['scheduler']!r}" if where.get("scheduler") else "a plugin"
    if stage == "evaluate":
        who = f"evaluator {where.get('evaluator', '')!r}"
    return Failure(stage, type(e).__name__, f"{who} raised {reason_of(e)}", **where,
                   traceback=tb)


def plan_all(point: SweepPoint, problem: Problem) -> list[Plan]:
    """Plan every scheduler entry of ``point`` for each of its planning objectives (the first error raises)."""
    return [Plan(entry, obj.name, _plan_one(entry, obj, problem, point.objectives)) for entry in point.schedulers
            for obj in entry.objectives]


def plan_each(point: SweepPoint, problem: Problem, *, stop: bool = False,
              trial: int | None = None) -> tuple[list[Plan], list[Failure]]:
    """Plan every scheduler entry for each objective; a refusal or an exception becomes a :class:`Failure`
    and planning goes on (``stop``: planning ends at the first failure)."""
    plans: list[Plan] = []
    failures: list[Failure] = []
    for entry in point.schedulers:
        for obj in entry.objectives:
            try:
                plans.append(Plan(entry, obj.name, _plan_one(entry, obj, problem, point.objectives)))
            except Exception as e:  # a plugin's bug must not end the experiment
                if isinstance(e, PluginFailure) and trial is not None:
                    who = f"scheduler {entry.label!r} " if entry.label != entry.plugin else ""
                    e = _with_cause(e.at(point.label, trial, f"{who}planning for {obj.name}"), e)
                failures.append(_caught(e, "plan", scheduler=entry.label, plugin=entry.plugin,
                                        plan_objective=obj.name))
                if stop:
                    return plans, failures
    return plans, failures


@dataclass(eq=False)
class _Prepared:
    trial: int
    problem: Problem
    P0: np.ndarray
    plans: list[Plan]
    failures: list[Failure]


def _with_cause(new: PluginFailure, old: BaseException) -> PluginFailure:
    new.__cause__ = old.__cause__
    return new


def _prepare(point: SweepPoint, trial: int) -> _Prepared:
    problem = point.problem(trial)
    P0 = initial_covariance(point.settings, problem)
    plans, failures = plan_each(point, problem, stop=point.settings.on_error == "stop", trial=trial)
    return _Prepared(trial, problem, P0, plans, failures)


def _finish(point: SweepPoint, p: _Prepared, evaluations: list[list[Evaluation | Failure]]) -> TrialOutput:
    """Rows and record of a prepared trial; ``evaluations[e][k]``: evaluator e's result for plan k (or
    the failure to evaluate it)."""
    objectives = point.objectives
    rows: list[ResultRow] = []
    peaks: list[np.ndarray | None] = [None] * len(p.plans)
    series: list[dict[str, Any]] = []
    runs: list[dict[str, Any]] = []
    diagonal = p.problem.diagonal
    for k, plan in enumerate(p.plans):
        schedule = plan.schedule
        bounds = [schedule.bound_on(o, diagonal) for o in objectives]
        for evaluator, results in zip(point.evaluators, evaluations, strict=True):
            ev = results[k]
            if isinstance(ev, Failure):
                continue
            if ev.point_peaks is not None:
                prior = peaks[k]
                peaks[k] = ev.point_peaks if prior is None else np.maximum(prior, ev.point_peaks)
            for v in ev.values:
                extra = dict(v.columns)
                cycle_time = extra.pop("cycle_time", schedule.cycle_time)
                rows.append(ResultRow(point.label, p.trial, plan.entry.label, plan.objective, evaluator.name,
                                      objectives[v.objective].name, v.initial_position, v.value, bounds[v.objective],
                                      cycle_time, plan.entry.plugin, extra))
    _flag_broken_bounds(point, p, rows)
    failures = list(p.failures) + [ev for results in evaluations for ev in results if isinstance(ev, Failure)]
    rows += [f.row(point.label, p.trial) for f in failures]
    for k, plan in enumerate(p.plans):  # series entries plan by plan, in evaluator order
        for results in evaluations:
            ev = results[k]
            for s in ([] if isinstance(ev, Failure) else ev.series):
                series.append({"scheduler": plan.entry.label, "plan_objective": plan.objective, **jsonable(s)})
            for r in ([] if isinstance(ev, Failure) else ev.runs):
                runs.append({"scheduler": plan.entry.label, "plan_objective": plan.objective, **jsonable(r)})
    ev_spec = point.settings.evaluation
    try:
        record = trial_record(
            sweep=point.label, trial=p.trial, problem=p.problem, duration=ev_spec.duration, window=ev_spec.window,
            initial_positions=ev_spec.initial_positions, initial_covariance=p.P0,
            schedules=[PlannedSchedule(plan.entry.label, plan.entry.plugin, plan.objective, plan.schedule, pk)
                       for plan, pk in zip(p.plans, peaks, strict=True)],
            team_start=ev_spec.team_start, series=series, runs=runs, failures=[f.entry() for f in failures])
        return TrialOutput(json.dumps([r.as_dict() for r in rows]), record.line(), tuple(failures),
                           len(rows) - len(failures))
    except pydantic.ValidationError as e:  # what the trial gave would not read back as a record
        raise errors.ResultsError(f"the trial's record would not read back: {first_problem(e)}") from None
    except (TypeError, ValueError) as e:  # a plugin put something into its rows or record that JSON cannot hold
        raise errors.ResultsError(f"the trial's results cannot be stored as JSON: {e}") from None


def _flag_broken_bounds(point: SweepPoint, p: _Prepared, rows: list[ResultRow]) -> None:
    """Mark ``bound_exceeded: true`` on the rows of every schedule whose claimed bound on an objective is
    below its own steady-state value (:func:`~sensorsched._internal.boundary.bound_broken`); rows of
    honest schedules get no such key, so a table without broken claims has no such column."""
    by_objective = {o.name: o for o in point.objectives}
    for plan in p.plans:
        mine = [r for r in rows if r.scheduler == plan.entry.label and r.plan_objective == plan.objective]
        for name in dict.fromkeys(str(r.objective) for r in mine):
            of = [r for r in mine if r.objective == name]
            if bound_broken(p.problem, plan.schedule, by_objective[name], of[0].bound, p.P0,
                            [r.value for r in of]) is not None:
                for r in of:
                    r.extra["bound_exceeded"] = True


def bound_notes(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The run's warning about schedules whose claimed bound is below their own steady state, or none."""
    broken = [r for r in rows if r.get("bound_exceeded") in (True, "true")]
    if not broken:
        return []
    keys = dict.fromkeys((r["sweep"], r["trial"], r["scheduler"], r["plan_objective"], r["objective"]) for r in broken)
    sw, t, name, po, obj = next(iter(keys))
    first = [r for r in broken if (r["sweep"], r["trial"], r["scheduler"], r["plan_objective"], r["objective"])
             == (sw, t, name, po, obj)]
    worst = max(float(r["value"]) for r in first)
    return [f"{len(keys)} schedule(s) claim a bound below their own steady-state value (first: sweep {sw!r} trial "
            f"{t} {name!r} (planned for {po}) on {obj}: bound {first[0]['bound']!r}, value up to {worst!r}; "
            f"tolerance {BOUND_RTOL:g} relative); their rows have bound_exceeded = true"]


def _failure(e: SensorschedError) -> TrialFailure:
    return TrialFailure(type(e).__name__, str(e))


#: Where the work of a chunk reports how far it is, in trials (a trial's planning is one share of it and
#: each evaluator one more): the progress bar of a long trial moves with it. None: nobody listens.
progress: Callable[[float], None] | None = None


def _advance(trials: float) -> None:
    if progress is not None and trials > 0:
        progress(trials)


def run_point(point: SweepPoint, trials: Sequence[int]) -> dict[int, TrialOutput | TrialFailure]:
    """Run trials of one sweep point: plan each, evaluate all schedules per evaluator in one batch."""
    started = time.perf_counter()
    out: dict[int, TrialOutput | TrialFailure] = {}
    ready: list[_Prepared] = []
    share = 1.0 / (1 + len(point.evaluators))  # of a trial: its planning, then each evaluator
    for t in trials:
        try:
            ready.append(_prepare(point, t))
        except Exception as e:  # the scenario cannot be built: one failure, no record
            f = _caught(e, "scenario")
            out[t] = TrialOutput(json.dumps([f.row(point.label, t).as_dict()]), "", (f,))
        _advance(share)
    paths = tuple(fv.path for fv in point.fleet) if point.fleet else (point.path,)  # for evaluators that fly them
    seed = point.settings.seed
    cases = [Case(p.problem, plan.schedule, p.P0, (seed, p.trial), paths) for p in ready for plan in p.plans]
    who = [(p.trial, plan) for p in ready for plan in p.plans]
    per_evaluator: list[list[Evaluation | Failure]] = []
    for evaluator in point.evaluators:
        package = point.packages.get(f"evaluator:{evaluator.name}", "unknown package")

        def failure(trial: int, plan: Plan, reason: str, cause: BaseException | None = None,
                    evaluator: Evaluator = evaluator, package: str = package) -> Failure:
            e = PluginFailure.of(evaluator.name, package, "evaluate", reason, sweep=point.label, trial=trial,
                                 detail=f"schedule {plan.entry.label!r} planned for {plan.objective}")
            e.__cause__ = cause
            return _caught(e, "evaluate", scheduler=plan.entry.label, plugin=plan.entry.plugin,
                           plan_objective=plan.objective, evaluator=evaluator.name)

        try:
            got: list[Evaluation | Failure] = list(evaluator.evaluate_many(cases, point.objectives))
            if len(got) != len(cases):
                raise ValueError(f"evaluate_many returned {len(got)} evaluations for {len(cases)} cases")
        except (Exception, SystemExit):  # find the cases that fail, one by one
            got = []
            for c, (t, plan) in zip(cases, who, strict=True):
                try:
                    got.append(evaluator.evaluate(c, point.objectives))
                except SensorschedError as e:  # the evaluator's own refusal (an EvaluationError)
                    got.append(_caught(e, "evaluate", scheduler=plan.entry.label, plugin=plan.entry.plugin,
                                       plan_objective=plan.objective, evaluator=evaluator.name))
                except (Exception, SystemExit) as e:
                    got.append(failure(t, plan, reason_of(e), e))
        for i, ev in enumerate(got):
            if not isinstance(ev, Failure):
                why = evaluation_problem(ev, point.objectives)
                if why is not None:
                    got[i] = failure(who[i][0], who[i][1], why)
        per_evaluator.append(got)
        _advance(share * len(ready))
    k = 0
    for p in ready:
        n = len(p.plans)
        mine = [results[k : k + n] for results in per_evaluator]
        k += n
        try:
            out[p.trial] = _finish(point, p, mine)
        except SensorschedError as e:
            out[p.trial] = _failure(e)
    each = (time.perf_counter() - started) / max(1, len(trials))
    return {t: replace(o, seconds=each) if isinstance(o, TrialOutput) else o for t, o in out.items()}


# --- workers: the sweep points arrive pickled, once per run, and are kept per process --------------------
_POINTS: dict[str, tuple[SweepPoint, ...]] = {}


def experiment_payload(experiment: Experiment) -> tuple[str, bytes]:
    """What a chunk carries to a worker: the experiment's digest and the pickle of its sweep points (their
    typed settings and built components; the Spec stays here)."""
    return experiment.digest, pickle.dumps(experiment.points, protocol=pickle.HIGHEST_PROTOCOL)


def _points(payload: tuple[str, bytes] | Experiment) -> tuple[SweepPoint, ...]:
    if isinstance(payload, Experiment):
        return payload.points
    digest, blob = payload
    if digest not in _POINTS:
        _POINTS.clear()
        _POINTS[digest] = pickle.loads(blob)
    return _POINTS[digest]


def run_chunk(payload: tuple[str, bytes] | Experiment,
              tasks: list[tuple[int, int]]) -> list[tuple[int, int, TrialOutput | TrialFailure]]:
    """Run a chunk of (sweep index, trial) tasks of the experiment; results in task order, each record
    packed for the store here, in the worker (:func:`sensorsched.record.pack`)."""
    points = _points(payload)
    by_point: dict[int, list[int]] = {}
    for s, t in tasks:
        by_point.setdefault(s, []).append(t)
    done: dict[tuple[int, int], TrialOutput | TrialFailure] = {}
    for s, trials in by_point.items():
        for t, result in run_point(points[s], trials).items():
            if isinstance(result, TrialOutput) and isinstance(result.record_json, str) and result.record_json:
                result = replace(result, record_json=pack(result.record_json))
            done[(s, t)] = result
    return [(s, t, done[(s, t)]) for s, t in tasks]
