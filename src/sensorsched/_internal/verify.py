"""Re-compute every result of a run directory from its trial records alone.

``verify`` reads ``trials.jsonl`` through :mod:`sensorsched.record` (the problem, the evaluation's
duration, window, initial positions and covariance, each schedule's inverse speeds), re-evaluates each
schedule from scratch with the evaluator each row names (the registered ``simulate`` and ``exact``
evaluators, built from the record's settings), and compares with every row of ``results.csv``. It never
reads the spec, so it checks that the records are complete and that the table follows from them.

It also fails every row above its bound at steady state: a row whose value exceeds its bound by more than
:data:`~sensorsched._internal.boundary.BOUND_RTOL` relative while the steady state of what it flew does too.
That steady state is the row's own value for a steady-state evaluator (``exact``) and, for a fault-free
time-domain row, the exact periodic steady state (worst case over the sampling phase) of the team as the
row flew it: the schedule itself (one vehicle, or a team placed in ``formation``), or under ``arc-offset``
the formation that row's initial position made. A time-domain row above its bound whose steady state is
within it is above only in its transient (the window came too early) and passes. Faulty rows are not
checked (a bound is a claim about the fault-free run), nor closed-loop ones (a policy has no periodic
steady state). The tolerance: two exact computations of one steady state in this package agree to about
1e-12 relative (the Mobius fixed points and the lifted DARE to 1e-9, docs/baselines.md), so 1e-9 is above
their rounding and below any excess found so far (the smallest, 2.8e-8 relative).
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import PluginError, ResultsError
from ..evaluate import sample_instants, simulate_runs
from ..evaluation import Case
from ..flying import flown_limits_broken
from ..interfaces import Objective
from ..record import ScheduleRecord, TrialRecord, parse_record
from ..schedule import Schedule, VehiclePlan
from ..team import start_positions
from .boundary import BOUND_RTOL, bound_broken, exceeds
from .eta import LoopEstimate
from .registry import evaluator_for, get_registry, time_domain
from .rundir import RunDirectory

__all__ = ["Mismatch", "verify_directory"]


@dataclass(frozen=True)
class Mismatch:
    """A results row that the records do not reproduce."""

    line: int
    key: tuple
    recorded: float | None
    recomputed: float | None

    def __str__(self) -> str:
        sw, tr, sched, po, obj, th = self.key
        if obj == "failure":
            return (f"results.csv:{self.line}: sweep {sw!r} trial {tr} {sched!r} (planned for {po}): a failure row "
                    "that the trial's record does not list")
        return (f"results.csv:{self.line}: sweep {sw!r} trial {tr} {sched!r} (planned for {po}) {obj} at "
                f"theta0={th}: recorded {self.recorded!r}, re-simulated {self.recomputed!r}")


@dataclass(frozen=True)
class RowIssue:
    """A row of results.csv that is wrong as a row (a duplicate, a bound that is not its schedule's)."""

    line: int
    message: str

    def __str__(self) -> str:
        return f"results.csv:{self.line}: {self.message}"


@dataclass(frozen=True)
class NotRecomputed(RowIssue):
    """Rows of an evaluator that cannot evaluate a case rebuilt from the record alone
    (:attr:`~sensorsched.interfaces.Evaluator.from_record` False: a flight simulator needs the paths
    themselves). Listed, never counted as re-computed; not a difference."""

    fails = False


@dataclass(frozen=True)
class RecordIssue:
    """A trial record that is not what the run could have produced (e.g. knots outside the limits)."""

    line: int
    message: str

    def __str__(self) -> str:
        return f"trials.jsonl:{self.line}: {self.message}"


def _check_flown(rec: TrialRecord, line: int) -> list[RecordIssue]:
    """Every recorded trajectory within the record's vehicle limits and of the recorded cycle time."""
    out = []
    flown = [s for s in rec.schedules if s.trajectory is not None or s.scurve is not None]
    vehicle = rec.problem().vehicle if flown else None
    for s in flown:
        who = f"{s.scheduler!r} (planned for {s.plan_objective})"
        try:
            traj = s.flown_trajectory(rec.path_length)
        except ValueError as e:
            out.append(RecordIssue(line, f"{who}: {'scurve' if s.scurve is not None else 'trajectory'}: {e}"))
            continue
        assert traj is not None
        assert vehicle is not None
        why = flown_limits_broken(traj, vehicle)
        if why is not None:
            out.append(RecordIssue(line, f"{who}: trajectory outside the vehicle's limits: {why}"))
        if not _same(traj.cycle_time, s.cycle_time, 1e-9):
            out.append(RecordIssue(line, f"{who}: trajectory takes {traj.cycle_time!r} s, recorded cycle_time "
                                         f"{s.cycle_time!r} s"))
    team = [s for s in rec.schedules if s.vehicles is not None and len(s.vehicles) > 1]
    vehicles = rec.problem().vehicles if team else ()
    for s in team:  # every other vehicle of a team within its own limits
        assert s.vehicles is not None
        for v, (vr, limits) in enumerate(zip(s.vehicles, vehicles, strict=False)):
            if v == 0 or (vr.trajectory is None and vr.scurve is None):
                continue
            where = f"{s.scheduler!r} (planned for {s.plan_objective}) vehicle {v}"
            try:
                plan = vr.plan(limits.length)
            except ValueError as e:
                out.append(RecordIssue(line, f"{where}: trajectory: {e}"))
                continue
            assert plan.trajectory is not None
            why = flown_limits_broken(plan.trajectory, limits)
            if why is not None:
                out.append(RecordIssue(line, f"{where}: trajectory outside the vehicle's limits: {why}"))
    return out


def _same(a: float, b: float, rtol: float) -> bool:
    if math.isinf(a) or math.isinf(b) or math.isnan(a) or math.isnan(b):
        return a == b or (math.isnan(a) and math.isnan(b))
    return abs(a - b) <= rtol * max(abs(a), abs(b), 1e-300)


def _evaluator(name: str, rec: TrialRecord) -> Any:
    """The registered evaluator ``name`` with the record's evaluation settings as its parameters."""
    try:
        return evaluator_for(name, rec.evaluation_settings)
    except PluginError as e:
        raise ResultsError(f"results.csv names evaluator {name!r}: {e}") from None


def _from_record(name: str) -> bool:
    """Whether the registered evaluator ``name`` evaluates a case rebuilt from a record (True when unknown:
    the re-computation then names it)."""
    try:
        return bool(getattr(get_registry().get("evaluator", name), "from_record", True))
    except PluginError:
        return True


def _expected_failure(row: dict[str, Any], rec: TrialRecord | None) -> bool:
    """A failure row is expected when its trial's record lists the same failure; a trial without a record
    (its scenario could not be built) may have exactly one failure row, with no scheduler."""
    if rec is None:
        return not row["scheduler"]
    return any(f.scheduler == row["scheduler"] and f.plan_objective == row["plan_objective"]
               and (f.evaluator or "") == (row["evaluator"] or "") and f.message == row["error"]
               for f in rec.failures)


def _read_records(run: RunDirectory) -> list[tuple[int, TrialRecord]]:
    """(line number, record) of every record of the directory (trials.jsonl, trials.jsonl.gz or the store:
    :func:`~sensorsched.record.record_texts`); a line that is not a record is a :class:`ResultsError`
    naming it. For records kept only in the store the number is the record's position."""
    out = []
    for k, (where, text) in enumerate(run.record_texts(), 1):
        line = where.rsplit(":", 1)[-1]
        out.append((int(line) if line.isdigit() else k, parse_record(text, where)))
    return out


def _cell(row: dict[str, Any]) -> tuple:
    """What identifies a row: its schedule, evaluator, objective and run (initial position, fault, repeat)."""
    rep = row.get("repeat")
    repeat = None if rep in (None, "") else int(float(rep))
    th = row["initial_position"]
    return (row["sweep"], row["trial"], row["scheduler"], row["plan_objective"], row["evaluator"] or "",
            row["objective"], None if th is None else float(th), str(row.get("fault") or ""), repeat)


def _describe(key: tuple) -> str:
    sw, tr, label, po, ev, obj, th, fault, repeat = key
    run = "" if th is None else f" at theta0={th}"
    run += f" fault {fault!r}" if fault else ""
    run += f" repeat {repeat}" if repeat is not None else ""
    return f"sweep {sw!r} trial {tr} {label!r} (planned for {po}) {ev} {obj}{run}"


def verify_directory(directory: str | Path | RunDirectory, *,
                     rtol: float = 1e-9) -> tuple[int, list[Mismatch | RecordIssue | RowIssue]]:
    """Re-compute every row of ``directory``'s results.csv, check the table's completeness and bounds and
    the records' trajectories; returns (rows checked, problems found)."""

    run = directory if isinstance(directory, RunDirectory) else RunDirectory(directory)
    rows = run.rows
    bad: list[Mismatch | RecordIssue | RowIssue] = []
    by_trial: dict[tuple, TrialRecord] = {}
    line_of: dict[tuple, int] = {}
    for line, one in _read_records(run):
        trial = (one.sweep, one.trial)
        if trial in by_trial:
            differs = "" if one == by_trial[trial] else " with other contents (which of the two the rows came " \
                "from cannot be told)"
            bad.append(RecordIssue(line, f"sweep {one.sweep!r} trial {one.trial} is recorded again{differs}; first at "
                                         f"line {line_of[trial]}"))
            continue
        by_trial[trial], line_of[trial] = one, line
        bad += _check_flown(one, line)
    groups: dict[tuple, list[tuple[int, dict[str, Any]]]] = defaultdict(list)
    runs: dict[tuple, list[tuple[int, dict[str, Any]]]] = defaultdict(list)
    seen: dict[tuple, int] = {}
    checked = 0
    for n, row in enumerate(rows, 2):
        cell = (*_cell(row)[:5], "failure", row["error"]) if row.get("error") else _cell(row)
        if cell in seen:
            bad.append(RowIssue(n, f"{_describe(_cell(row))}: the same row as line {seen[cell]}"))
            continue
        seen[cell] = n
        if row.get("error"):  # a failure row: expected when the trial's record lists it
            checked += 1
            if not _expected_failure(row, by_trial.get((row["sweep"], row["trial"]))):
                bad.append(Mismatch(n, (row["sweep"], row["trial"], row["scheduler"], row["plan_objective"],
                                        "failure", None), None, None))
            continue
        rec = by_trial.get((row["sweep"], row["trial"]))
        sched = None if rec is None else rec.schedule(row["scheduler"], row["plan_objective"])
        if row.get("fault") or (time_domain(row["evaluator"]) and sched is not None and sched.policy is not None):
            runs[(row["sweep"], row["trial"], row["scheduler"], row["plan_objective"], row.get("fault") or "",
                  row["initial_position"], row.get("repeat"))].append((n, row))
            continue
        groups[(row["evaluator"], row["sweep"], row["trial"], row["scheduler"], row["plan_objective"])].append((n, row))
    n_runs, found_bad = _verify_runs(runs, by_trial, line_of, rtol)
    n_groups, group_bad = _verify_groups(groups, by_trial, rtol)
    checked += n_runs + n_groups
    bad += found_bad + group_bad
    bad += _check_bounds(rows, by_trial, rtol)
    bad += _check_above_bounds(rows, by_trial)
    bad += _check_complete(rows, seen, by_trial, line_of, _spec_evaluation(run))
    return checked, bad


def _verify_groups(groups: dict[tuple, list[tuple[int, dict[str, Any]]]], by_trial: dict[tuple, TrialRecord],
                   rtol: float) -> tuple[int, list[Mismatch | RecordIssue | RowIssue]]:
    """Re-compute each group of rows (one evaluator, trial and schedule) from its record; rows of an evaluator
    that cannot evaluate a case rebuilt from the record are listed (:class:`NotRecomputed`), not checked.
    Returns (rows checked, problems found)."""
    reg = get_registry()
    checked = 0
    bad: list[Mismatch | RecordIssue | RowIssue] = []
    unchecked: dict[str, list[int]] = defaultdict(list)
    eta = LoopEstimate(len(groups), "schedules to re-compute")
    for done, ((method, sw, tr, label, po), items) in enumerate(groups.items()):
        eta.step(done)
        if not _from_record(method):
            unchecked[method] += [n for n, _ in items]
            continue
        rec = by_trial.get((sw, tr))
        sched = None if rec is None else rec.schedule(label, po)
        case = None
        if rec is not None and sched is not None:
            problem = rec.problem()
            try:
                case = Case(problem, sched.schedule(problem.length, [v.length for v in problem.vehicles]), rec.P0)
            except ValueError:  # a trajectory the record cannot hold (reported by _check_flown)
                case = None
        if rec is None or case is None:
            bad += [Mismatch(n, (sw, tr, label, po, r["objective"], r["initial_position"]), r["value"], None)
                    for n, r in items]
            continue
        names = sorted({r["objective"] for _, r in items})
        ev = _evaluator(method, rec).evaluate(case, [reg.get("objective", o)() for o in names])
        found = {(names[v.objective], v.initial_position): v.value for v in ev.values}
        for n, r in items:
            checked += 1
            theta = r["initial_position"]
            key = (sw, tr, label, po, r["objective"], theta if theta is not None else method)
            v = found.get((r["objective"], None if theta is None else float(theta)))
            if v is None:
                bad.append(Mismatch(n, key, r["value"], None))
            elif not _same(float(r["value"]), float(v), rtol):
                bad.append(Mismatch(n, key, r["value"], float(np.float64(v))))
    for method, lines in unchecked.items():
        bad.append(NotRecomputed(min(lines), f"{len(lines)} row(s) of evaluator {method!r} not re-computed: it needs "
                                             "the vehicles' paths, which a trial record does not hold"))
    return checked, bad


def _spec_evaluation(run: RunDirectory) -> dict[str, list[str]]:
    """Evaluator -> evaluated objectives (registered names) as the run's resolved spec gives them; empty
    when it is missing or unreadable (the table alone then says which there are)."""
    try:
        spec = run.spec
        if spec is None:
            return {}
        reg = get_registry()
        objectives = list(dict.fromkeys(str(reg.get("objective", o).name) for o in spec.eval_objectives))
        return {str(reg.get("evaluator", m).name): objectives for m in spec.evaluation.methods}
    except Exception:  # no spec to go by: the table's own evaluators and objectives
        return {}


def _timed(evaluator: str, rows_say: bool) -> bool:
    """Whether an evaluator gives one row per initial position (it takes ``initial_positions``)."""
    try:
        cls = get_registry().get("evaluator", evaluator)
    except PluginError:
        return rows_say
    return "initial_positions" in {f.name for f in fields(cls)}  # type: ignore[arg-type]


def _check_bounds(rows: list[dict[str, Any]], by_trial: dict[tuple, TrialRecord],
                  rtol: float) -> list[RowIssue]:
    """Each row's bound is its schedule's recorded bound on the row's objective, and ``bound_exceeded`` is
    set exactly on the schedules whose claimed bound is below their own steady state (as the run decides
    it: :func:`~sensorsched._internal.boundary.bound_broken`)."""
    out: list[RowIssue] = []
    reg = get_registry()
    groups: dict[tuple, list[tuple[int, dict[str, Any]]]] = defaultdict(list)
    for n, row in enumerate(rows, 2):
        if row.get("error") or row.get("value") is None:
            continue
        rec = by_trial.get((row["sweep"], row["trial"]))
        sched = None if rec is None else rec.schedule(row["scheduler"], row["plan_objective"])
        if sched is None:
            continue  # reported as a row the records do not reproduce
        b = row.get("bound")
        if row["objective"] in sched.bounds:
            want = sched.bounds[row["objective"]]
            same = (b is None or math.isinf(b)) if want is None else (b is not None and _same(b, want, rtol))
            if not same:
                out.append(RowIssue(n, f"{_describe(_cell(row))}: bound {b!r}, but the record's bound is {want!r}"))
                continue
        groups[(row["sweep"], row["trial"], row["scheduler"], row["plan_objective"], row["objective"])].append((n, row))
    for (sw, tr, label, po, obj), items in groups.items():
        rec = by_trial[(sw, tr)]
        bound = items[0][1].get("bound")
        flagged = [n for n, r in items if r.get("bound_exceeded") in (True, "true")]
        if bound is None or not math.isfinite(bound):
            broken = None
        else:
            problem = rec.problem()
            sched = rec.schedule(label, po)
            assert sched is not None
            try:
                objective = reg.get("objective", obj)()
            except PluginError:
                continue
            try:
                flown = sched.schedule(problem.length, [v.length for v in problem.vehicles])
            except ValueError:  # a trajectory the record cannot hold (reported by _check_flown)
                continue
            broken = bound_broken(problem, flown, objective, bound, rec.P0, [float(r["value"]) for _, r in items])
        n0, r0 = items[0]
        if broken is not None and len(flagged) < len(items):
            n1 = next(n for n, r in items if n not in flagged)
            out.append(RowIssue(n1, f"{_describe(_cell(r0))}: bound {bound!r} is below the schedule's own steady "
                                    f"state {broken!r}, and the row does not say so (bound_exceeded)"))
        elif broken is None and flagged:
            out.append(RowIssue(flagged[0], f"{_describe(_cell(r0))}: marked bound_exceeded, but the steady state "
                                            f"is within the bound {bound!r}"))
    return out


def _check_above_bounds(rows: list[dict[str, Any]], by_trial: dict[tuple, TrialRecord]) -> list[RowIssue]:
    """Every row above its bound (by more than :data:`BOUND_RTOL` relative) whose steady state is above it too
    (the module docstring says which steady state): one issue per such row."""
    out: list[RowIssue] = []
    reg = get_registry()
    cache: dict[tuple, float | None] = {}
    timed: dict[str, bool] = {}
    for n, row in enumerate(rows, 2):
        if row.get("error") or row.get("value") is None or row.get("fault"):
            continue
        b, v = row.get("bound"), float(row["value"])
        if b is None or not math.isfinite(b) or math.isnan(v) or not exceeds(v, b):
            continue
        rec = by_trial.get((row["sweep"], row["trial"]))
        sched = None if rec is None else rec.schedule(row["scheduler"], row["plan_objective"])
        if rec is None or sched is None:
            continue  # reported as a row the records do not reproduce
        ev = row["evaluator"] or ""
        if ev not in timed:
            timed[ev] = _timed(ev, row["initial_position"] is not None)
        if not timed[ev]:
            steady: float | None = v
            how = ""
        elif sched.policy is not None:
            continue
        else:
            theta = row["initial_position"]
            mis_timed = rec.team_size > 1 and rec.team_start_used == "arc-offset" and theta is not None
            key = (row["sweep"], row["trial"], row["scheduler"], row["plan_objective"], row["objective"],
                   float(theta) if mis_timed else None)
            if key not in cache:
                cache[key] = _steady(rec, sched, row["objective"], float(theta) if mis_timed else None, reg)
            steady = cache[key]
            how = (" (the formation flown from this initial position: team_start arc-offset)" if mis_timed
                   else " (exact, worst case over the sampling phase)")
        if steady is not None and exceeds(steady, b):
            out.append(RowIssue(n, f"{_describe(_cell(row))}: value {v!r} is above its bound {b!r} at steady state: "
                                   f"the steady state{how} is {steady!r} (tolerance {BOUND_RTOL:g} relative)"))
    return out


def _steady(rec: TrialRecord, sched: ScheduleRecord, objective: str, theta0: float | None, reg: Any) -> float | None:
    """The exact steady state of ``objective`` for the schedule as flown: by its plan, or (``theta0``) by the
    team placed from ``theta0`` under arc-offset; None when the exact evaluator cannot find it."""
    from ..evaluate import steady_state

    try:
        obj = reg.get("objective", objective)()
    except PluginError:
        return None
    problem = rec.problem()
    schedule = sched.schedule(problem.length, [v.length for v in problem.vehicles])
    if theta0 is not None:
        starts = start_positions(problem, schedule, theta0, "arc-offset")
        schedule = Schedule.team([VehiclePlan(p.profile, float(s[0]), p.trajectory)
                                  for p, s in zip(schedule.plans(), starts, strict=True)])
    try:
        return float(steady_state(problem, schedule, [obj], initial_covariance=rec.P0).values[0])
    except Exception:  # the exact evaluator's limits (a team that is not periodic, ...): nothing to confirm
        return None


def _check_complete(rows: list[dict[str, Any]], seen: dict[tuple, int], by_trial: dict[tuple, TrialRecord],
                    line_of: dict[tuple, int], spec: dict[str, list[str]]) -> list[RecordIssue]:
    """Every row the records imply is in the table: each schedule of each record, for every evaluator and
    objective of the run's spec (``spec``) and of the table, once (a steady-state evaluator) or at every
    initial position and every run the record lists for the schedule (a time-domain one); unless the
    record lists the schedule's failure for that evaluator."""
    timed: dict[str, bool] = {}
    objectives: dict[str, dict[str, None]] = defaultdict(dict)
    for r in rows:
        if r.get("error") or not r.get("evaluator"):
            continue
        timed[r["evaluator"]] = timed.get(r["evaluator"], False) or r["initial_position"] is not None
        objectives[r["evaluator"]][r["objective"]] = None
    for ev, names in spec.items():
        timed.setdefault(ev, False)
        objectives[ev].update(dict.fromkeys(names))
    timed = {ev: _timed(ev, t) for ev, t in timed.items()}
    out: list[RecordIssue] = []
    for key, rec in by_trial.items():
        failed = {(f.scheduler, f.plan_objective, f.evaluator) for f in rec.failures}
        runs: dict[tuple, list[tuple]] = defaultdict(list)
        for u in rec.runs:
            runs[(u.scheduler, u.plan_objective)].append((float(u.initial_position), u.fault, u.repeat))
        missing = []
        for s in rec.schedules:
            for ev, is_timed in timed.items():
                if (s.scheduler, s.plan_objective, ev) in failed:
                    continue
                if not is_timed:
                    cells: list[tuple] = [(None, "", None)]
                else:  # the fault-free run from every initial position, and every recorded run
                    cells = list(dict.fromkeys([(float(t), "", None) for t in rec.initial_positions]
                                               + runs.get((s.scheduler, s.plan_objective), [])))
                for obj in objectives[ev]:
                    for th, fault, repeat in cells:
                        cell = (rec.sweep, rec.trial, s.scheduler, s.plan_objective, ev, obj, th, fault, repeat)
                        if cell not in seen:
                            missing.append(cell)
        if missing:
            more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
            out.append(RecordIssue(line_of[key], f"results.csv has no row for {_describe(missing[0])}{more}"))
    return out


def _verify_runs(runs: dict[tuple, list[tuple[int, dict[str, Any]]]], by_trial: dict[tuple, TrialRecord],
                 line_of: dict[tuple, int], rtol: float) -> tuple[int, list[Mismatch | RecordIssue | RowIssue]]:
    """Faulty and closed-loop rows, each re-computed from its run's record (the lost instants and the
    realised trajectory), never from a random generator."""
    reg = get_registry()
    bad: list[Mismatch | RecordIssue | RowIssue] = []
    checked = 0
    index: dict[tuple, dict[tuple, Any]] = {}
    for (sw, tr, label, po, fault, theta, repeat), items in runs.items():
        rec = by_trial.get((sw, tr))
        sched = None if rec is None else rec.schedule(label, po)
        keys = [(sw, tr, label, po, r["objective"], theta) for _, r in items]
        if rec is None or sched is None:
            bad += [Mismatch(n, k, r["value"], None) for (n, r), k in zip(items, keys, strict=True)]
            continue
        if (sw, tr) not in index:
            index[(sw, tr)] = {(u.scheduler, u.plan_objective, u.fault, u.initial_position, u.repeat): u
                               for u in rec.runs}
        want_repeat = None if repeat in (None, "") else int(repeat)
        run_rec = index[(sw, tr)].get((label, po, fault, None if theta is None else float(theta), want_repeat))
        if run_rec is None:
            bad += [Mismatch(n, k, r["value"], None) for (n, r), k in zip(items, keys, strict=True)]
            continue
        problem = rec.problem()
        try:
            schedule = sched.schedule(problem.length, [v.length for v in problem.vehicles])
        except ValueError:  # a trajectory the record cannot hold (reported by _check_flown)
            bad += [Mismatch(n, k, r["value"], None) for (n, r), k in zip(items, keys, strict=True)]
            continue
        times = sample_instants(rec.duration, problem.rate)
        try:
            run = run_rec.run(problem.team_size, times.size)
        except ValueError as e:
            bad.append(RecordIssue(line_of[(sw, tr)], f"run of {label!r} (planned for {po}) fault {fault!r} repeat "
                                                      f"{repeat}: {e}"))
            continue
        names = sorted({r["objective"] for _, r in items})
        objectives: list[Objective] = [reg.get("objective", o)() for o in names]  # type: ignore[misc]
        res, _ = simulate_runs(problem, schedule, rec.P0, [run], duration=rec.duration, window=rec.window,
                               objectives=objectives, team_start=rec.team_start_used)
        for (n, r), k in zip(items, keys, strict=True):
            checked += 1
            v = float(res.values[0, names.index(r["objective"])])
            if not _same(float(r["value"]), v, rtol):
                bad.append(Mismatch(n, k, r["value"], v))
    return checked, bad
