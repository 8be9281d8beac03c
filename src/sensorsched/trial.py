"""One trial, end to end: problem -> plans -> evaluations -> results rows and the trial record.

Everything a trial needs arrives as plain data (the resolved spec as JSON, the sweep index, the trial
index), so trials run the same in this process, a worker process or a dask worker.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .build import World, build_scenario, initial_covariance, world_of
from .errors import PlanningError, SensorschedError
from .evaluate.simulate import SimulationResult, WindowWarning, simulate, simulate_many
from .interfaces import Objective, Scheduler
from .problem import Problem
from .registry import Registry, get_registry
from .results import encode_record
from .schedule import Schedule
from .spec import Spec, SweepPoint, build_component, expand_sweep, parse_spec

__all__ = ["TrialOutput", "run_trial", "plan_all", "EVALUATORS", "register_evaluator"]

TrialOutput = tuple[list[dict[str, Any]], dict[str, Any]]

#: evaluator name -> function(problem, schedule, spec, objectives, P0) -> list of
#: (initial_position or None, objective index, value, extra columns). The extra key ``point_peaks``
#: ((N,) per-point peak variances) is not a column: the time-domain evaluator's are folded into the
#: schedule's trials.jsonl record (max over initial positions, key ``point_peaks``).
EvaluatorFn = Callable[[Problem, Schedule, Spec, list[Objective], np.ndarray], list[tuple[Any, int, float, dict]]]
EVALUATORS: dict[str, EvaluatorFn] = {}


def register_evaluator(name: str, fn: EvaluatorFn) -> None:
    EVALUATORS[name] = fn


def simulation_tuples(res: SimulationResult, initial_positions: list[float],
                      n_objectives: int) -> list[tuple[Any, int, float, dict]]:
    """Evaluator tuples of a time-domain result over the initial positions."""
    out = []
    avg = res.time_average if res.time_average is not None else res.mean_values
    for b, theta0 in enumerate(initial_positions):
        for m in range(n_objectives):
            extra: dict[str, Any] = {"time_average": float(avg[b, m])}
            if m == 0:
                extra["point_peaks"] = res.point_peaks[b]
            out.append((float(theta0), m, float(res.values[b, m]), extra))
    return out


def _simulate_eval(problem: Problem, schedule: Schedule, spec: Spec, objectives: list[Objective],
                   P0: np.ndarray) -> list[tuple[Any, int, float, dict]]:
    ev = spec.evaluation
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WindowWarning)  # reported once per run by the experiment
        res = simulate(problem, schedule.profile, initial_positions=ev.initial_positions, duration=ev.duration,
                       window=ev.window, objectives=objectives, initial_covariance=P0)
    return simulation_tuples(res, ev.initial_positions, len(objectives))


register_evaluator("simulate", _simulate_eval)


def _evaluator(name: str) -> EvaluatorFn:
    if name == "exact" and name not in EVALUATORS:
        from .evaluate import periodic  # registers "exact" on import

        assert periodic
    if name not in EVALUATORS:
        raise SensorschedError(f"evaluation.method: evaluator {name!r} is not available")
    return EVALUATORS[name]


def _check_schedule(schedule: Schedule, scheduler: Scheduler, problem: Problem, label: str) -> None:
    a = schedule.alpha
    if a.size != scheduler.segments:
        raise PlanningError(f"scheduler {label!r} returned {a.size} inverse speeds for {scheduler.segments} segments")
    lo, hi = 1.0 / problem.v_max, 1.0 / problem.v_min
    if np.any(a < lo * (1 - 1e-9)) or np.any(a > hi * (1 + 1e-9)):
        raise PlanningError(f"scheduler {label!r} returned inverse speeds outside [1/v_max, 1/v_min]")
    if abs(schedule.profile.length - problem.length) > 1e-9 * problem.length:
        raise PlanningError(f"scheduler {label!r} planned for a path of another length")


def plan_all(spec: Spec, problem: Problem, registry: Registry,
             world: World | None = None) -> list[tuple[str, str, str, Schedule]]:
    """Plan every scheduler entry for each of its planning objectives: (label, plugin, objective, schedule).

    Scheduler instances are built once per sweep point when ``world`` is given (they are frozen).
    """
    plans = []
    cache = world.cache if world is not None else {}
    for i, entry in enumerate(spec.schedulers):
        label = str(entry.get("label", entry["type"]))
        if ("scheduler", i) not in cache:
            cache[("scheduler", i)] = build_component("scheduler", entry, registry=registry, source="spec",
                                                      field=f"schedulers[{i}]", ignore=("label", "objectives"))
        sched = cache[("scheduler", i)]
        assert isinstance(sched, Scheduler)
        for oname in entry.get("objectives") or spec.objectives:
            obj = registry.get("objective", oname)()
            try:
                schedule = sched.plan(problem, obj)  # type: ignore[arg-type]
            except SensorschedError:
                raise
            except (ValueError, ArithmeticError, np.linalg.LinAlgError) as e:
                raise PlanningError(f"scheduler {label!r} failed: {e}") from e
            _check_schedule(schedule, sched, problem, label)
            plans.append((label, sched.name, oname, schedule))
    return plans


def _num(x: float | None) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _list(a: np.ndarray | None) -> list | None:
    if a is None:
        return None
    return np.asarray(a).tolist()


def trial_record(sweep: SweepPoint, trial: int, problem: Problem, P0: np.ndarray,
                 plans: list[tuple[str, str, str, Schedule]],
                 point_peaks: list[np.ndarray | None] | None = None) -> dict[str, Any]:
    """The trials.jsonl record. ``point_peaks[k]`` (optional): per-point peaks of plan k, (N,), inf -> null."""
    spec = sweep.spec
    peaks = point_peaks or [None] * len(plans)
    ev = spec.evaluation
    return {
        "sweep": sweep.label,
        "trial": trial,
        "path_length": problem.length,
        "rate": problem.rate,
        "v_min": problem.v_min,
        "v_max": problem.v_max,
        "duration": ev.duration,
        "window": ev.window,
        "initial_positions": [float(t) for t in ev.initial_positions],
        "initial_covariance": P0.tolist(),
        "W": problem.W.tolist(),
        "points": [
            {"position": _num(p.position), "xy": list(p.xy), "intervals": [[iv.start, iv.end] for iv in p.intervals],
             "V": p.V}
            for p in problem.points
        ],
        "schedules": [
            {
                "scheduler": label,
                "plugin": plugin,
                "plan_objective": oname,
                "alpha": s.alpha.tolist(),
                "dwell": _list(s.dwell),
                "bound": _num(s.bound),
                "bounds": {k: _num(v) for k, v in s.bounds.items()},
                "cycle_time": s.cycle_time,
                "point_bounds": _list(s.point_bounds),
                "diagnostics": _jsonable(dict(s.diagnostics)),
                **({"point_peaks": _jsonable(pk)} if pk is not None else {}),
            }
            for (label, plugin, oname, s), pk in zip(plans, peaks, strict=True)
        ],
    }


def _jsonable(x: Any) -> Any:
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        return _num(float(x))
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (str, int, bool)) or x is None:
        return x
    return str(x)


@dataclass(eq=False)
class _Prepared:
    sweep: SweepPoint
    trial: int
    problem: Problem
    P0: np.ndarray
    plans: list[tuple[str, str, str, Schedule]]
    objectives: list[Objective]


def _prepare(sweep: SweepPoint, trial: int, world: World, registry: Registry) -> _Prepared:
    spec = sweep.spec
    problem = build_scenario(spec, trial, world).problem
    P0 = initial_covariance(spec, problem)
    plans = plan_all(spec, problem, registry, world)
    objectives = [registry.get("objective", n)() for n in spec.eval_objectives]
    return _Prepared(sweep, trial, problem, P0, plans, objectives)  # type: ignore[arg-type]


def _finish(p: _Prepared, simulated: list[SimulationResult] | None) -> TrialOutput:
    """Rows and record of a prepared trial; ``simulated`` holds its plans' time-domain results."""
    spec, problem, objectives = p.sweep.spec, p.problem, p.objectives
    rows: list[dict[str, Any]] = []
    peaks: list[np.ndarray | None] = []
    for k, (label, plugin, oname, schedule) in enumerate(p.plans):
        bounds = [schedule.bound_on(o, problem.diagonal) for o in objectives]
        peak: np.ndarray | None = None
        for method in spec.evaluation.methods:
            if method == "simulate" and simulated is not None:
                tuples = simulation_tuples(simulated[k], spec.evaluation.initial_positions, len(objectives))
            else:
                tuples = _evaluator(method)(problem, schedule, spec, objectives, p.P0)
            for theta0, m, value, extra in tuples:
                pp = extra.pop("point_peaks", None)
                if pp is not None and method == "simulate":
                    peak = np.asarray(pp, dtype=float) if peak is None else np.maximum(peak, pp)
                row = {
                    "sweep": p.sweep.label,
                    "trial": p.trial,
                    "scheduler": label,
                    "plan_objective": oname,
                    "evaluator": method,
                    "objective": objectives[m].name,
                    "initial_position": theta0,
                    "value": value,
                    "bound": bounds[m],
                    "cycle_time": extra.pop("cycle_time", schedule.cycle_time),
                    "plugin": plugin,
                }
                row.update(extra)
                rows.append(row)
        peaks.append(peak)
    record = trial_record(p.sweep, p.trial, problem, p.P0, p.plans, peaks)
    if spec.evaluation.series:
        record["series"] = _series(spec, problem, p.plans, objectives, p.P0)
    return rows, record


def _simulate_prepared(items: list[_Prepared]) -> list[list[SimulationResult]]:
    """Time-domain results of every plan of every prepared trial (of one sweep point), batched."""
    if not items or "simulate" not in items[0].sweep.spec.evaluation.methods:
        return [None] * len(items)  # type: ignore[list-item]
    ev = items[0].sweep.spec.evaluation
    cases = [(p.problem, s.profile, p.P0) for p in items for (_, _, _, s) in p.plans]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WindowWarning)
        res = simulate_many(cases, initial_positions=ev.initial_positions, duration=ev.duration,
                            window=ev.window, objectives=items[0].objectives)
    out, k = [], 0
    for p in items:
        out.append(res[k : k + len(p.plans)])
        k += len(p.plans)
    return out


def evaluate_trial(sweep: SweepPoint, trial: int, world: World, registry: Registry) -> TrialOutput:
    """Run one trial of one sweep point: rows for results.csv and the record for trials.jsonl."""
    p = _prepare(sweep, trial, world, registry)
    return _finish(p, _simulate_prepared([p])[0])


def _series(spec: Spec, problem: Problem, plans: list[tuple[str, str, str, Schedule]],
            objectives: list[Objective], P0: np.ndarray) -> list[dict[str, Any]]:
    """Objective at every sample instant, before and after its update, from the first initial position."""
    ev = spec.evaluation
    out = []
    for label, _plugin, oname, schedule in plans:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", WindowWarning)
            res = simulate(problem, schedule.profile, initial_positions=ev.initial_positions[:1],
                           duration=ev.duration, window=ev.window, objectives=objectives, initial_covariance=P0,
                           series=True)
        assert res.series is not None and res.series_post is not None
        for m, o in enumerate(objectives):
            out.append({"scheduler": label, "plan_objective": oname, "objective": o.name,
                        "initial_position": float(ev.initial_positions[0]), "t": res.times.tolist(),
                        "pre": _jsonable(res.series[0, :, m]), "post": _jsonable(res.series_post[0, :, m])})
    return out


# --- worker-side cache: a process keeps the parsed spec and the worlds of its sweep points ----------
_CACHE: dict[str, tuple[list[SweepPoint], dict[int, World]]] = {}


def run_trial(spec_json: dict[str, Any], digest: str, sweep_index: int, trial: int) -> TrialOutput:
    """Worker entry point: parse (once per process) and run one trial."""
    registry = get_registry()
    points, worlds = _sweep_state(spec_json, digest, registry)
    sweep = points[sweep_index]
    if sweep_index not in worlds:
        worlds[sweep_index] = world_of(sweep.spec, registry)
    return evaluate_trial(sweep, trial, worlds[sweep_index], registry)


def _sweep_state(spec_json: dict[str, Any], digest: str, registry: Registry) -> tuple[list[SweepPoint], dict]:
    if digest not in _CACHE:
        spec = parse_spec(spec_json, source="spec", registry=registry)
        _CACHE.clear()
        _CACHE[digest] = (expand_sweep(spec, source="spec", registry=registry), {})
    return _CACHE[digest]


def run_chunk(spec_json: dict[str, Any], digest: str, tasks: list[tuple[int, int]]) -> list[tuple[int, int, Any]]:
    """Run several trials; each result is (sweep_index, trial, (rows JSON, record JSON)) or (.., .., error
    message). The JSON texts are what :meth:`ResultStore.add_encoded` stores.

    The trials of one sweep point are planned one by one and then simulated together in one batch.
    """
    registry = get_registry()
    points, worlds = _sweep_state(spec_json, digest, registry)
    results: dict[tuple[int, int], Any] = {}
    by_sweep: dict[int, list[int]] = {}
    for s, t in tasks:
        by_sweep.setdefault(s, []).append(t)
    for s, trials in by_sweep.items():
        if s not in worlds:
            try:
                worlds[s] = world_of(points[s].spec, registry)
            except SensorschedError as e:
                for t in trials:
                    results[(s, t)] = f"{type(e).__name__}: {e}"
                continue
        ready: list[_Prepared] = []
        for t in trials:
            try:
                ready.append(_prepare(points[s], t, worlds[s], registry))
            except SensorschedError as e:
                results[(s, t)] = f"{type(e).__name__}: {e}"
        try:
            sims = _simulate_prepared(ready)
            for p, sim in zip(ready, sims, strict=True):
                results[(s, p.trial)] = _finish(p, sim)
        except SensorschedError as e:
            for p in ready:
                results.setdefault((s, p.trial), f"{type(e).__name__}: {e}")
    return [(s, t, _encode(results[(s, t)])) for s, t in tasks]


def _encode(output: TrialOutput | str) -> tuple[str, str] | str:
    """A finished trial as the JSON texts the store keeps (rows, record), encoded here in the worker so
    that the parent only writes them; an error message stays as it is."""
    if isinstance(output, str):
        return output
    rows, record = output
    try:
        return json.dumps(rows), encode_record(record)
    except (TypeError, ValueError) as e:  # a plugin put something into its rows or record that JSON cannot hold
        return f"ResultsError: the trial's results cannot be stored as JSON: {e}"
