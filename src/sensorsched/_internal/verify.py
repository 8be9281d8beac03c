"""Re-compute every result of a run directory from its trial records alone.

``verify`` reads ``trials.jsonl`` through :mod:`sensorsched.record` (the problem, the evaluation's
duration, window, initial positions and covariance, each schedule's inverse speeds), re-evaluates each
schedule from scratch with the evaluator each row names (the registered ``simulate`` and ``exact``
evaluators, built from the record's settings), and compares with every row of ``results.csv``. It never
reads the spec, so it checks that the records are complete and that the table follows from them.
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
from ..interfaces import Objective
from ..record import TrialRecord, read_records
from ..trajectory import Trajectory
from .registry import get_registry
from .results import read_results_csv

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
class RecordIssue:
    """A trial record that is not what the run could have produced (e.g. knots outside the limits)."""

    line: int
    message: str

    def __str__(self) -> str:
        return f"trials.jsonl:{self.line}: {self.message}"


def _check_flown(rec: TrialRecord, line: int) -> list[RecordIssue]:
    """Every recorded trajectory within the record's vehicle limits and of the recorded cycle time."""
    out = []
    for s in rec.schedules:
        if s.trajectory is None:
            continue
        who = f"{s.scheduler!r} (planned for {s.plan_objective})"
        try:
            traj = Trajectory.from_knots(s.trajectory, rec.path_length)
        except ValueError as e:
            out.append(RecordIssue(line, f"{who}: trajectory: {e}"))
            continue
        why = traj.within(rec.v_min, rec.v_max, rec.a_max)
        if why is not None:
            out.append(RecordIssue(line, f"{who}: trajectory outside the vehicle's limits: {why}"))
        if not _same(traj.cycle_time, s.cycle_time, 1e-9):
            out.append(RecordIssue(line, f"{who}: trajectory takes {traj.cycle_time!r} s, recorded cycle_time "
                                         f"{s.cycle_time!r} s"))
    return out


def _same(a: float, b: float, rtol: float) -> bool:
    if math.isinf(a) or math.isinf(b) or math.isnan(a) or math.isnan(b):
        return a == b or (math.isnan(a) and math.isnan(b))
    return abs(a - b) <= rtol * max(abs(a), abs(b), 1e-300)


def _evaluator(name: str, rec: TrialRecord) -> Any:
    """The registered evaluator ``name`` with the record's evaluation settings as its parameters."""
    reg = get_registry()
    try:
        cls = reg.get("evaluator", name)
    except PluginError as e:
        raise ResultsError(f"results.csv names evaluator {name!r}: {e}") from None
    settings = {"duration": rec.duration, "window": rec.window, "initial_positions": tuple(rec.initial_positions)}
    return cls(**{f.name: settings[f.name] for f in fields(cls) if f.init and f.name in settings})


def _expected_failure(row: dict[str, Any], rec: TrialRecord | None) -> bool:
    """A failure row is expected when its trial's record lists the same failure; a trial without a record
    (its scenario could not be built) may have exactly one failure row, with no scheduler."""
    if rec is None:
        return not row["scheduler"]
    return any(f.scheduler == row["scheduler"] and f.plan_objective == row["plan_objective"]
               and (f.evaluator or "") == (row["evaluator"] or "") and f.message == row["error"]
               for f in rec.failures)


def verify_directory(directory: str | Path, *, rtol: float = 1e-9) -> tuple[int, list[Mismatch | RecordIssue]]:
    """Re-compute every row of ``directory``'s results.csv and check the records' trajectories; returns
    (rows checked, problems found)."""

    d = Path(directory)
    try:
        rows = read_results_csv(d / "results.csv")
    except (OSError, ValueError, KeyError) as e:
        raise ResultsError(f"{d}: cannot read results.csv ({e})") from None
    records = list(read_records(d / "trials.jsonl"))
    bad: list[Mismatch | RecordIssue] = []
    for line, one in enumerate(records, 1):
        bad += _check_flown(one, line)
    by_trial = {(r.sweep, r.trial): r for r in records}
    groups: dict[tuple, list[tuple[int, dict[str, Any]]]] = defaultdict(list)
    runs: dict[tuple, list[tuple[int, dict[str, Any]]]] = defaultdict(list)
    checked = 0
    for n, row in enumerate(rows, 2):
        if row.get("error"):  # a failure row: expected when the trial's record lists it
            checked += 1
            if not _expected_failure(row, by_trial.get((row["sweep"], row["trial"]))):
                bad.append(Mismatch(n, (row["sweep"], row["trial"], row["scheduler"], row["plan_objective"],
                                        "failure", None), None, None))
            continue
        rec = by_trial.get((row["sweep"], row["trial"]))
        sched = None if rec is None else rec.schedule(row["scheduler"], row["plan_objective"])
        if row.get("fault") or (row["evaluator"] == "simulate" and sched is not None and sched.policy is not None):
            runs[(row["sweep"], row["trial"], row["scheduler"], row["plan_objective"], row.get("fault") or "",
                  row["initial_position"], row.get("repeat"))].append((n, row))
            continue
        groups[(row["evaluator"], row["sweep"], row["trial"], row["scheduler"], row["plan_objective"])].append((n, row))
    reg = get_registry()
    n_runs, found_bad = _verify_runs(runs, by_trial, rtol)
    checked += n_runs
    bad += found_bad
    for (method, sw, tr, label, po), items in groups.items():
        rec = by_trial.get((sw, tr))
        sched = None if rec is None else rec.schedule(label, po)
        if rec is None or sched is None:
            bad += [Mismatch(n, (sw, tr, label, po, r["objective"], r["initial_position"]), r["value"], None)
                    for n, r in items]
            continue
        names = sorted({r["objective"] for _, r in items})
        objectives = [reg.get("objective", o)() for o in names]
        problem = rec.problem()
        case = Case(problem, sched.schedule(problem.length, [v.length for v in problem.vehicles]), rec.P0)
        ev = _evaluator(method, rec).evaluate(case, objectives)
        found = {(names[v.objective], v.initial_position): v.value for v in ev.values}
        for n, r in items:
            checked += 1
            theta = r["initial_position"]
            key = (sw, tr, label, po, r["objective"], theta if method != "exact" else "exact")
            v = found.get((r["objective"], None if theta is None else float(theta)))
            if v is None:
                bad.append(Mismatch(n, key, r["value"], None))
            elif not _same(float(r["value"]), float(v), rtol):
                bad.append(Mismatch(n, key, r["value"], float(np.float64(v))))
    return checked, bad


def _verify_runs(runs: dict[tuple, list[tuple[int, dict[str, Any]]]], by_trial: dict[tuple, TrialRecord],
                 rtol: float) -> tuple[int, list[Mismatch | RecordIssue]]:
    """Faulty and closed-loop rows, each re-computed from its run's record (the lost instants and the
    realised trajectory), never from a random generator."""
    reg = get_registry()
    bad: list[Mismatch | RecordIssue] = []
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
        schedule = sched.schedule(problem.length, [v.length for v in problem.vehicles])
        times = sample_instants(rec.duration, problem.rate)
        try:
            run = run_rec.run(problem.team_size, times.size)
        except ValueError as e:
            bad.append(RecordIssue(0, f"run of {label!r} (planned for {po}) fault {fault!r} repeat {repeat}: {e}"))
            continue
        names = sorted({r["objective"] for _, r in items})
        objectives: list[Objective] = [reg.get("objective", o)() for o in names]  # type: ignore[misc]
        res, _ = simulate_runs(problem, schedule, rec.P0, [run], duration=rec.duration, window=rec.window,
                               objectives=objectives)
        for (n, r), k in zip(items, keys, strict=True):
            checked += 1
            v = float(res.values[0, names.index(r["objective"])])
            if not _same(float(r["value"]), v, rtol):
                bad.append(Mismatch(n, k, r["value"], v))
    return checked, bad
