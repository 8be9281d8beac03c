"""Resolve a spec once into an :class:`Experiment`: per sweep point, every component built and frozen.

``resolve(spec)`` validates each sweep point's spec, builds its path, footprint, process model,
schedulers, objectives and evaluators through the registry (the build is the check: a component's
errors name the spec field), and returns plain frozen objects. Workers receive the Experiment itself
and never parse or build anything again. :meth:`SweepPoint.scenario` turns a trial index into the
trial's scenario (random points, sensing intervals, W) with the trial's own seed.
"""

from __future__ import annotations

import copy
import difflib
import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
import pydantic

from ..errors import ParameterError, PluginError, ScenarioError, SpecError
from ..geometry import PathGrid
from ..interfaces import Component, Evaluator, Footprint, Objective, Path, ProcessModel, Scheduler
from ..intervals import find_overlaps
from ..problem import Point, PointSet, Problem
from ..scenario import Scenario
from ..scenario import check_W as _check_W
from .points import draw_positions
from .registry import Registry, get_registry
from .spec import Spec, apply_override, first_error, parse_spec, sweep_overrides

__all__ = ["Experiment", "SweepPoint", "PlannedScheduler", "resolve", "build_component", "trial_generators",
           "initial_covariance"]


def trial_generators(seed: int, trial: int) -> tuple[np.random.Generator, np.random.Generator]:
    """Generators for a trial's points and its process noise, derived by SeedSequence spawning.

    Trial ``t`` of seed ``s`` is ``SeedSequence(s).spawn(...)[t]``, whatever the number of trials, the
    sweep point or the order of execution; its two children drive the points and W respectively.
    """
    ss = np.random.SeedSequence(seed, spawn_key=(trial,))
    a, b = ss.spawn(2)
    return np.random.default_rng(a), np.random.default_rng(b)


@functools.lru_cache(maxsize=256)
def _adapter(cls: Any) -> pydantic.TypeAdapter:
    return pydantic.TypeAdapter(cls)


def build_component(kind: str, entry: Mapping[str, Any], *, registry: Registry, field: str,
                    source: str | None = None, ignore: Sequence[str] = ()) -> Component:
    """Instantiate the ``kind`` component named by ``entry['type']`` with the other keys as parameters.

    Errors are :class:`SpecError` naming ``field`` (and ``source`` when given).
    """
    if not isinstance(entry, Mapping):
        raise SpecError(f"must be a mapping with a 'type' key, got {entry!r}", source=source, field=field)
    if "type" not in entry:
        raise SpecError(f"needs a 'type' (a registered {kind} name)", source=source, field=field)
    try:
        cls = registry.get(kind, str(entry["type"]))
    except PluginError as e:
        raise SpecError(str(e), source=source, field=f"{field}.type") from None
    params = {k: v for k, v in entry.items() if k != "type" and k not in ignore}
    return _instantiate(cls, params, source=source, field=field)


def _instantiate(cls: type[Component], params: Mapping[str, Any], *, source: str | None, field: str) -> Component:
    known = [f.name for f in fields(cls) if f.init]  # type: ignore[arg-type]
    for k in params:
        if k not in known:
            close = difflib.get_close_matches(k, known, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise SpecError(f"{cls.name} has no parameter {k!r}{hint} (parameters: {', '.join(known) or 'none'})",
                            source=source, field=f"{field}.{k}")
    try:
        obj = _adapter(cls).validate_python(dict(params))  # type: ignore[arg-type]
    except pydantic.ValidationError as e:
        loc, msg = first_error(e)
        raise SpecError(msg, source=source, field=f"{field}.{loc}" if loc else field) from None
    except ParameterError as e:
        raise SpecError(e.message, source=source, field=f"{field}.{e.field}") from None
    except (ValueError, TypeError) as e:
        raise SpecError(str(e).splitlines()[0], source=source, field=field) from None
    except Exception as e:  # a bug in the component's own checks: still one line naming the field
        text = str(e).strip().splitlines()
        raise SpecError(f"{cls.name} raised {type(e).__name__}: {text[0] if text else 'no message'}",
                        source=source, field=field) from None
    return obj


@dataclass(frozen=True, eq=False)
class PlannedScheduler:
    """One scheduler entry of a sweep point: its ``label``, registered ``plugin`` name, the built
    ``scheduler`` and the objectives it plans for (one schedule each)."""

    label: str
    plugin: str
    scheduler: Scheduler
    objectives: tuple[Objective, ...]


@dataclass(frozen=True, eq=False)
class SweepPoint:
    """One point of the sweep grid, resolved: its spec and its built components.

    ``grid`` (the path sampled for sensing-interval searches) is made on first use in each process and
    never pickled.
    """

    index: int
    label: str
    spec: Spec
    path: Path
    footprint: Footprint
    process: ProcessModel
    schedulers: tuple[PlannedScheduler, ...]
    objectives: tuple[Objective, ...]
    evaluators: tuple[Evaluator, ...]
    _grid: list[PathGrid] = field(default_factory=list, init=False, repr=False)

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["_grid"] = []
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        for k, v in state.items():
            object.__setattr__(self, k, v)

    @property
    def grid(self) -> PathGrid:
        if not self._grid:
            self._grid.append(PathGrid(self.path, self.footprint))
        return self._grid[0]

    def scenario(self, trial: int) -> Scenario:
        """The scenario of ``trial``: explicit or random points, their sensing intervals, W and V."""
        return _build_scenario(self, trial)

    def problem(self, trial: int) -> Problem:
        """The problem of ``trial`` (its scenario without the components)."""
        return _build_scenario(self, trial).problem


@dataclass(frozen=True, eq=False)
class Experiment:
    """A resolved spec: the spec as validated, where it came from, its digest and its sweep points."""

    spec: Spec
    source: str
    digest: str
    points: tuple[SweepPoint, ...]

    @property
    def tasks(self) -> list[tuple[int, int]]:
        """Every (sweep index, trial) of the experiment, in order."""
        return [(p.index, t) for p in self.points for t in range(self.spec.trials)]


def _point_spec(spec: Spec, settings: list[tuple[str, Any]], label: str, source: str) -> Spec:
    if not settings:
        return spec
    raw = spec.model_dump(mode="json")
    raw["sweep"] = {}
    where = f"{source}: sweep"
    for k, v in settings:
        apply_override(raw, k, copy.deepcopy(v), source=where)
    out = parse_spec(raw, source=f"{source} (sweep {label})")
    return out


def _objective(registry: Registry, name: str, field: str) -> Objective:
    try:
        return registry.get("objective", name)()  # type: ignore[return-value]
    except PluginError as e:
        raise SpecError(str(e), field=field) from None


def _objectives(registry: Registry, names: Sequence[str], prefix: str) -> tuple[Objective, ...]:
    """The objectives of a list, each once: an alias of one already listed (``logdet`` after ``log-det``) is
    an error, as it would plan and evaluate the same objective twice."""
    out: list[Objective] = []
    for k, n in enumerate(names):
        obj = _objective(registry, n, f"{prefix}[{k}]")
        prior = next((i for i, o in enumerate(out) if o.name == obj.name), None)
        if prior is not None:
            raise SpecError(f"{n!r} is {obj.name!r}, already listed as {prefix}[{prior}]; list each objective once",
                            field=f"{prefix}[{k}]")
        out.append(obj)
    return tuple(out)


def _resolve_point(spec: Spec, index: int, label: str, registry: Registry) -> SweepPoint:
    sc = spec.scenario
    path = build_component("path", sc.path, registry=registry, field="scenario.path")
    footprint = build_component("footprint", sc.footprint, registry=registry, field="scenario.footprint")
    process = build_component("process", sc.process, registry=registry, field="scenario.process")
    labels = spec.labels()
    planned = []
    for i, entry in enumerate(spec.schedulers):
        where = f"schedulers[{i}]"
        sched = build_component("scheduler", entry, registry=registry, field=where, ignore=("label", "objectives"))
        if labels.count(labels[i]) > 1:
            raise SpecError(f"label {labels[i]!r} is used by two schedulers; give each a distinct label",
                            field=f"{where}.label")
        names = entry.get("objectives") or spec.objectives
        prefix = f"{where}.objectives" if entry.get("objectives") else "objectives"
        objs = _objectives(registry, names, prefix)
        planned.append(PlannedScheduler(labels[i], sched.name, sched, objs))  # type: ignore[arg-type]
    where_obj = "evaluation.objectives" if spec.evaluation.objectives else "objectives"
    objectives = _objectives(registry, spec.eval_objectives, where_obj)
    L = float(path.length)  # type: ignore[attr-defined]
    for k, theta in enumerate(spec.evaluation.initial_positions):
        if not (0.0 <= theta < L):
            raise SpecError(f"{theta:g} m is not on the path: initial positions are arc lengths in [0, L) and the "
                            f"path is {L:.6g} m long", field=f"evaluation.initial_positions[{k}]")
    ev = spec.evaluation.model_dump()
    evaluators = []
    for k, method in enumerate(spec.evaluation.methods):
        where = "evaluation.method" if isinstance(spec.evaluation.method, str) else f"evaluation.method[{k}]"
        try:
            cls = registry.get("evaluator", method)
        except PluginError as e:
            raise SpecError(str(e), field=where) from None
        params = {f.name: ev[f.name] for f in fields(cls) if f.init and f.name in ev}  # type: ignore[arg-type]
        evaluators.append(_instantiate(cls, params, source=None, field="evaluation"))
    pts = sc.points
    if isinstance(sc.sensor.V, list):
        n_points = len(pts.explicit) if pts.explicit is not None else pts.count
        if len(sc.sensor.V) != n_points:
            raise SpecError(f"has {len(sc.sensor.V)} variances for {n_points} points", field="scenario.sensor.V")
    ic = spec.evaluation.initial_covariance
    if isinstance(ic, (int, float)) and not (np.isfinite(ic) and ic >= 0):
        raise SpecError("must be >= 0", field="evaluation.initial_covariance")
    return SweepPoint(index, label, spec, path, footprint, process, tuple(planned),  # type: ignore[arg-type]
                      objectives, tuple(evaluators))  # type: ignore[arg-type]


def resolve(spec: Spec, registry: Registry | None = None, source: str | None = None) -> Experiment:
    """Resolve ``spec`` into an :class:`Experiment`: each sweep point's spec validated and its components
    built once. Errors are :class:`SpecError` naming the spec's file once and the field."""
    reg = registry or get_registry()
    src = source or spec.source
    points = []
    for index, (label, settings) in enumerate(sweep_overrides(spec)):
        try:
            point_spec = _point_spec(spec, settings, label, src)
        except SpecError as e:
            who = spec.blame(e.field)
            if who is None:
                raise
            raise SpecError(e.message, source=f"{who} (sweep {label})", field=e.field) from None
        where = src if not settings else f"{src} (sweep {label})"
        try:
            points.append(_resolve_point(point_spec, index, label, reg))
        except SpecError as e:
            if e.source is not None:
                raise
            raise SpecError(e.message, source=spec.blame(e.field) or where, field=e.field) from None
    return Experiment(spec, src, spec.digest(), tuple(points))


def _build_scenario(point: SweepPoint, trial: int) -> Scenario:
    """The scenario of ``trial``: explicit or random points, their sensing intervals, W and V."""
    spec = point.spec
    sc = spec.scenario
    rng_points, rng_process = trial_generators(spec.seed, trial)
    path, grid = point.path, point.grid
    L = float(path.length)
    pts = sc.points
    own_V: list[float | None]
    if pts.explicit is not None:
        xy, arc, own_V = [], [], []
        for p in pts.explicit:
            if p.position is not None:
                arc.append(float(np.mod(p.position, L)))
                xy.append(path.position(np.array(p.position)))
            else:
                arc.append(float("nan"))
                xy.append(np.asarray(p.xy, dtype=float))
            own_V.append(p.V)
        xy_a = np.array(xy, dtype=float).reshape(-1, 2)
        arc_a = np.array(arc)
        d = np.linalg.norm(xy_a[:, None] - xy_a[None, :], axis=-1)
        np.fill_diagonal(d, np.inf)
        if np.any(d < 1e-9):
            a, b = (int(x) for x in np.unravel_index(int(np.argmin(d)), d.shape))
            raise ScenarioError(f"scenario.points.explicit[{max(a, b)}]: duplicates point {min(a, b)}")
        intervals = grid.intervals(xy_a)
        for i, ivs in enumerate(intervals):
            if not ivs:
                raise ScenarioError(f"scenario.points.explicit[{i}]: no position on the path puts this point "
                                    "inside the footprint")
    else:
        n = int(pts.count)  # type: ignore[arg-type]
        arc_a, intervals = draw_positions(grid, n, rng_points, sampler=pts.sampler, max_attempts=pts.max_attempts)
        xy_a = path.position(arc_a)
        own_V = [None] * n
    n = len(intervals)
    if sc.overlap == "error":
        clash = find_overlaps(intervals, L)
        if clash:
            first, second = clash[0]
            raise ScenarioError(f"scenario.points: the sensing regions of points {first} and {second} overlap "
                                "(set scenario.overlap: allow to accept overlapping regions)")
    sv = sc.sensor.V
    V = [float(v) if v is not None else float(sv[i] if isinstance(sv, list) else sv) for i, v in enumerate(own_V)]
    W = _check_W(point.process.covariance(PointSet(xy_a, arc_a, L), rng_process), n)
    points = tuple(
        Point((float(xy_a[i, 0]), float(xy_a[i, 1])), float(arc_a[i]), tuple(intervals[i]), V[i]) for i in range(n)
    )
    problem = Problem.of(points, W, rate=sc.sensor.rate, length=L, v_min=sc.vehicle.v_min, v_max=sc.vehicle.v_max)
    return Scenario(path, point.footprint, problem)


def initial_covariance(spec: Spec, problem: Problem) -> np.ndarray:
    """The evaluation's initial covariance: (N,) variances or (N, N)."""
    ic = spec.evaluation.initial_covariance
    n = problem.N
    if ic == "V":
        return problem.V.copy()
    if hasattr(ic, "W"):
        return float(ic.W) * (problem.W_diag if problem.diagonal else problem.W_matrix)
    a = np.asarray(ic, dtype=float)
    if a.ndim == 0:
        return np.full(n, float(a))
    if a.shape not in ((n,), (n, n)):
        raise ScenarioError(f"evaluation.initial_covariance: shape {a.shape} does not fit {n} points")
    if a.ndim == 2 and np.linalg.eigvalsh(0.5 * (a + a.T))[0] < -1e-10 * max(1.0, float(np.abs(a).max())):
        raise ScenarioError("evaluation.initial_covariance: not positive semi-definite")
    if a.ndim == 1 and np.any(a < 0):
        raise ScenarioError("evaluation.initial_covariance: negative variance")
    return a
