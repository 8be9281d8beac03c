"""What every row of a run is measured against, beside the normalisation: the lower bound and constant speed.

- **Gap to the lower bound.** :func:`add_gaps` puts on every row with a value the certified lower bound of
  its trial and objective (:func:`sensorsched.lower_bound`, recomputed from the trial record: no schedule
  within the vehicles' speed limits does better) and the row's gap to it: 100 (v - LB) / LB % on a linear
  objective, and for a logarithmic one (log-det) the change of the geometric-mean variance of the N points,
  100 (exp((v - LB) / N) - 1) %, as the normalisation does. A ``simulate`` row uses the bound certified
  for its window (``after`` = the window's first sample index: it holds from any initial covariance); any
  other evaluator the steady-state bound. No gap where the bound is not positive (linear) or not finite.
- **Worse than constant speed.** :func:`compare_with_constant` marks every row whose schedule was planned
  for the row's objective and whose value exceeds that of constant speed in the same trial, sweep point,
  evaluator, initial position and fault (and Monte-Carlo repeat), by more than 1e-9 relative. Constant
  speed is every vehicle at its v_max everywhere. It is the trial's first schedule that flies so
  (:func:`full_speed`, read from the record: the constant scheduler, or any other that ends up there, such
  as first-order on the paper's circle; those rows are the baseline and are not flagged). A trial without
  one gets it flown from its record: inverse speed 1 / v_max on as many segments as the trial's first
  schedule has, spread over identical vehicles as the run spreads a single-vehicle plan, each vehicle on
  its own path otherwise, flown through the acceleration limit like any plan, and evaluated by the row's
  evaluator with the record's settings; rows under a fault get no such comparison (their fault draws are
  not rebuilt here).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ...interfaces import Objective
from ...record import TrialRecord
from ..eta import LoopEstimate
from ..registry import evaluator_for, time_domain
from .tables import _logarithmic, change

__all__ = ["add_gaps", "compare_with_constant", "flag_rows", "constant_note", "constant_schedule", "full_speed", "gap",
           "WORSE_RTOL"]

#: A value is worse than constant speed's when it exceeds it by more than this, relative (|c| at least 1 for
#: a logarithmic objective).
WORSE_RTOL = 1e-9


def gap(value: float, bound: float, logarithmic: bool, n_points: int) -> float | None:
    """The gap (%) of ``value`` to the lower ``bound`` (module docstring); None where it is undefined."""
    if not math.isfinite(bound) or math.isnan(value) or (not logarithmic and bound <= 0):
        return None
    return change(value, bound, logarithmic, n_points)  # +inf for an unbounded value


def add_gaps(rows: list[dict[str, Any]], records: Sequence[TrialRecord] | Callable[[], Sequence[TrialRecord]]) -> None:
    """Add ``lower_bound`` and ``gap`` (%) to every row with a value, in place (module docstring)."""
    need: dict[tuple[str, int], set[str]] = defaultdict(set)
    timing: dict[tuple[str, int], set[bool]] = defaultdict(set)  # which of the two bounds a trial's rows use
    for r in rows:
        if r.get("value") is not None and r.get("objective"):
            need[(r["sweep"], int(r["trial"]))].add(r["objective"])
            timing[(r["sweep"], int(r["trial"]))].add(time_domain(r.get("evaluator")))
    if not need:
        return
    from ...evaluate.simulate import window_start
    from ...lowerbound import lower_bounds
    from ..registry import get_registry

    reg = get_registry()
    recs = records() if callable(records) else records
    bounds: dict[tuple[str, int, str, bool], float] = {}
    n_points: dict[tuple[str, int], int] = {}
    eta = LoopEstimate(len(need), "trials' lower bounds")  # a run of 10^6 trials takes minutes here
    for rec in recs:
        key = (rec.sweep, rec.trial)
        if key not in need:
            continue
        eta.step(len(n_points))
        names = sorted(need[key])
        objs: list[Objective | None] = []
        for name in names:
            try:
                objs.append(reg.get("objective", name)())  # type: ignore[arg-type]
            except Exception:  # an objective whose plugin is not installed here: no bound
                objs.append(None)
        known = [ob for ob in objs if ob is not None]
        problem = rec.problem()
        n_points[key] = problem.N
        k0 = window_start(rec.duration, rec.window, problem.rate)
        for timed in sorted(timing[key]):
            vals = iter(lower_bounds(problem, known, after=k0 if timed else None))
            for name, ob in zip(names, objs, strict=True):
                bounds[(rec.sweep, rec.trial, name, timed)] = next(vals) if ob is not None else math.nan
    logs = {o: _logarithmic(o) for o in {r["objective"] for r in rows if r.get("objective")}}
    for r in rows:
        if r.get("value") is None or not r.get("objective"):
            continue
        key = (r["sweep"], int(r["trial"]))
        lb = bounds.get((*key, r["objective"], time_domain(r.get("evaluator"))))
        if lb is None:
            continue
        r["lower_bound"] = lb
        g = gap(float(r["value"]), lb, logs[r["objective"]], n_points[key])
        if g is not None:
            r["gap"] = g


def _key(r: dict[str, Any]) -> tuple[Any, ...]:
    theta = r.get("initial_position")
    return (r["sweep"], int(r["trial"]), r["evaluator"], r["objective"], None if theta is None else float(theta),
            r.get("fault") or "", r.get("repeat"))


def full_speed(rec: TrialRecord) -> list[tuple[str, str]]:
    """(label, planning objective) of the trial's schedules that fly every vehicle at its v_max everywhere
    (inverse speeds and any recorded trajectory knots within 1e-9 of v_max; no closed-loop policy), in
    the record's order: constant speed, whichever scheduler planned it."""
    limits = [lim.v_max for lim in rec.vehicle_limits] if rec.vehicle_limits else None
    out = []
    for sch in rec.schedules:
        if sch.policy is not None:
            continue
        plans = [(v.alpha, v.trajectory) for v in sch.vehicles] if sch.vehicles else [(sch.alpha, sch.trajectory)]
        v_max = limits if limits and len(limits) == len(plans) else [rec.v_max] * len(plans)
        ok = all(np.allclose(np.asarray(a, dtype=float) * vm, 1.0, rtol=0, atol=1e-9)
                 and (t is None or np.allclose(np.asarray(t, dtype=float).reshape(-1, 2)[:, 1] / vm, 1.0, rtol=0,
                                               atol=1e-9))
                 for (a, t), vm in zip(plans, v_max, strict=True))
        if ok:
            out.append((sch.scheduler, sch.plan_objective))
    return out


def compare_with_constant(rows: list[dict[str, Any]],
                          records: Sequence[TrialRecord] | Callable[[], Sequence[TrialRecord]],
                          *, on_the_fly: bool = True) -> dict[str, int]:
    """Add ``constant_value`` and ``worse_than_constant`` (bool) to every row planned for its own objective
    whose schedule is not itself constant speed, in place (module docstring).

    Constant speed of a trial is its first schedule that flies v_max everywhere (:func:`full_speed`); a
    trial without one gets it flown from its record (``on_the_fly``) or no comparison. Returns how many
    trials took it from the run (``"run"``), flew it (``"records"``) or have none (``"none"``).
    """
    recs = records() if callable(records) else records
    trials = {(r["sweep"], int(r["trial"])) for r in rows if r.get("value") is not None}
    baseline: dict[tuple[str, int], set[tuple[str, str]]] = {}
    first: dict[tuple[str, int], tuple[str, str]] = {}
    for rec in recs:
        if (rec.sweep, rec.trial) in trials:
            fs = full_speed(rec)
            baseline[(rec.sweep, rec.trial)] = set(fs)
            if fs:
                first[(rec.sweep, rec.trial)] = fs[0]
    const: dict[tuple[Any, ...], float] = {}
    for r in rows:
        t = (r["sweep"], int(r["trial"])) if r.get("value") is not None else None
        if t is not None and first.get(t) == (r["scheduler"], r["plan_objective"]):
            const.setdefault(_key(r), float(r["value"]))
    missing = trials - set(first)
    counts = {"run": len(trials & set(first)), "records": 0, "none": len(missing)}
    if missing and on_the_fly:
        flown = _constant_on_the_fly([r for r in rows if r.get("value") is not None
                                      and (r["sweep"], int(r["trial"])) in missing],
                                     [rec for rec in recs if (rec.sweep, rec.trial) in missing])
        const.update(flown)
        counts["records"] = len({k[:2] for k in flown})
        counts["none"] = len(missing) - counts["records"]
    flag_rows(rows, const, baseline)
    return counts


def flag_rows(rows: list[dict[str, Any]], const: dict[tuple[Any, ...], float],
              baseline: dict[tuple[str, int], set[tuple[str, str]]]) -> None:
    """The flag itself: ``const`` holds constant speed's value by (sweep, trial, evaluator, objective, initial
    position, fault, repeat); ``baseline`` the (label, planning objective) of each trial that are constant
    speed themselves (never flagged). Rows planned for another objective than theirs are not compared."""
    logs = {o: _logarithmic(o) for o in {r["objective"] for r in rows if r.get("objective")}}
    for r in rows:
        if r.get("value") is None or r.get("objective") != r.get("plan_objective"):
            continue
        if (r["scheduler"], r["plan_objective"]) in baseline.get((r["sweep"], int(r["trial"])), set()):
            continue  # constant speed itself, under whatever label
        c = const.get(_key(r))
        if c is None:
            continue
        r["constant_value"] = c
        r["worse_than_constant"] = _worse(float(r["value"]), c, logs.get(r["objective"], False))


def _worse(v: float, c: float, logarithmic: bool) -> bool:
    if math.isnan(v):
        return True
    if c == math.inf or v == c:
        return False
    if v == math.inf:
        return True
    scale = max(abs(c), 1.0) if logarithmic else abs(c)
    return v > c + WORSE_RTOL * scale


def _constant_on_the_fly(rows: list[dict[str, Any]], records: Sequence[TrialRecord]) -> dict[tuple[Any, ...], float]:
    """Constant speed's value for every fault-free (trial, evaluator, objective, initial position) that a row
    planned for its own objective needs, evaluated from the record (module docstring)."""
    from ...evaluation import Case
    from ..registry import get_registry

    need: dict[tuple[str, int], dict[str, set[str]]] = defaultdict(lambda: defaultdict(set))
    for r in rows:
        if r.get("value") is None or r.get("fault") or r.get("objective") != r.get("plan_objective"):
            continue
        need[(r["sweep"], int(r["trial"]))][r["evaluator"]].add(r["objective"])
    reg = get_registry()
    out: dict[tuple[Any, ...], float] = {}
    eta, done = LoopEstimate(len(need), "trials of constant speed to fly"), 0
    for rec in records:
        asks = need.get((rec.sweep, rec.trial))
        if not asks:
            continue
        eta.step(done)
        done += 1
        problem = rec.problem()
        # as many segments as the trial's first schedule: the same arithmetic as a constant scheduler of the spec
        schedule = constant_schedule(problem, len(rec.schedules[0].alpha) if rec.schedules else 1)
        for method, names in asks.items():
            try:
                evaluator = evaluator_for(method, rec.evaluation_settings)  # the team placed as the run placed it
                objs = sorted(names)
                objectives: list[Any] = [reg.get("objective", o)() for o in objs]
                ev = evaluator.evaluate(Case(problem, schedule, rec.P0), objectives)
            except Exception:  # an evaluator that cannot fly it (or is not installed here): no comparison
                continue
            for val in ev.values:
                theta = val.initial_position
                out[(rec.sweep, rec.trial, method, objs[val.objective], None if theta is None else float(theta), "",
                     None)] = float(val.value)
    return out


def constant_schedule(problem: Any, segments: int = 1) -> Any:
    """Constant speed on ``problem``: every vehicle at its v_max everywhere (``segments`` equal segments of
    inverse speed 1 / v_max), flown as the run flies a single-vehicle plan (spread over identical vehicles,
    one plan per path otherwise, through the acceleration limit)."""
    from ...flying import fly_schedule
    from ...profile import VelocityProfile
    from ...schedule import Schedule
    from ...team import independent, spread

    def one(sub: Any) -> Any:
        return Schedule.from_alpha(np.full(segments, 1.0 / sub.v_max), sub.length, diagnostics={"speed": sub.v_max})

    if problem.team_size == 1:
        schedule = one(problem)
    elif problem.identical_vehicles:
        schedule = spread(one(problem.for_vehicle(0)[0]), problem.team_size)
    else:
        subs = [problem.for_vehicle(v) for v in range(problem.team_size)]
        schedule = independent(problem, [one(sub) for sub, _ in subs], [idx for _, idx in subs])
    schedule = fly_schedule(schedule, problem)
    assert isinstance(schedule.profile, VelocityProfile)
    return schedule


def constant_note(rows: Sequence[dict[str, Any]], counts: dict[str, int]) -> str:
    """One line on the comparison with constant speed: how many rows are worse, and where constant speed
    came from (``counts`` as :func:`compare_with_constant` returns them)."""
    compared = [r for r in rows if r.get("worse_than_constant") is not None]
    worse = sum(1 for r in compared if r["worse_than_constant"])
    parts = []
    if counts.get("run"):
        parts.append(f"a schedule of the run that flies v_max everywhere in {counts['run']} trial(s)")
    if counts.get("records"):
        parts.append(f"v_max everywhere flown from the trial records in {counts['records']} trial(s) "
                     "(fault-free rows)")
    if counts.get("none"):
        parts.append(f"none in {counts['none']} trial(s) (`sensorsched report` flies it from the records)")
    how = "; ".join(parts) or "no trial"
    return (f"worse_than_constant: {worse} of {len(compared)} row(s) planned for their objective are worse than "
            f"constant speed in the same trial, sweep point, evaluator, initial position and fault (constant "
            f"speed: {how})")
