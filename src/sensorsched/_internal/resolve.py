"""Resolve a spec once into an :class:`~.experiment_model.Experiment`: per sweep point, every component
built and frozen.

``resolve(spec)`` sets each sweep point's values on the typed spec, builds its path, footprint, process
model, schedulers, objectives and evaluators through the registry (the build is the check: a component's
errors name the spec field), checks what a trial would allocate against the stated limits, and returns
the experiment as data (:mod:`.experiment_model`: typed settings and built components per sweep point).
"""

from __future__ import annotations

import difflib
import functools
import os
from collections.abc import Mapping, Sequence
from dataclasses import fields
from pathlib import Path as FsPath
from typing import Any

import numpy as np
import pydantic

from ..errors import ParameterError, PluginError, ScenarioError, SpecError
from ..geo import GeoOrigin
from ..interfaces import Component, Evaluator, Footprint, Objective, Path
from ..problem import PointSet
from .boundary import call as plugin_call
from .boundary import guard, probe_footprint, probe_objective, probe_path
from .experiment_model import (
    Experiment,
    FleetVehicle,
    PlannedScheduler,
    PointSettings,
    SweepPoint,
    initial_covariance,
    trial_generators,
)
from .limits import (
    MAX_CYCLE_SAMPLES,
    MAX_FAULT_EVENTS,
    MAX_SEGMENTS,
    MAX_SIMULATION_BYTES,
    dense_bytes,
    human_bytes,
    simulation_bytes,
)
from .numbers import check_component_numbers
from .registry import Registry, get_registry
from .spec import INPUT_PARAMETERS, Spec, first_error, sweep_overrides, with_values

__all__ = ["Experiment", "SweepPoint", "PointSettings", "PlannedScheduler", "resolve", "build_component",
           "trial_generators", "initial_covariance"]


@functools.lru_cache(maxsize=256)
def _adapter(cls: Any) -> pydantic.TypeAdapter:
    return pydantic.TypeAdapter(cls)


#: the most faulty runs one trial may hold: each stores its lost instants and realised trajectory in the
#: trial's record (10,000 runs of a 200-segment schedule under speed errors: ~100 MB of JSON, ~1 GB while built)
MAX_FAULTY_RUNS = 10_000


def build_component(kind: str, entry: Mapping[str, Any], *, registry: Registry, field: str,
                    source: str | None = None, ignore: Sequence[str] = (), built: Built | None = None) -> Component:
    """Instantiate the ``kind`` component named by ``entry['type']`` with the other keys as parameters.

    Errors are :class:`SpecError` naming ``field`` (and ``source`` when given). ``built``: the components
    built so far by this resolve, by class and parameters: an equal entry is the same object (a sweep
    builds each component once, not once per sweep point).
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
    return _build(cls, params, source=source, field=field, built=built)


#: components built by one resolve, by (class, parameters as a hashable key)
Built = dict[tuple[Any, Any], Component]


def _key(x: Any) -> Any:
    """A hashable stand-in for parameters that tells apart what pydantic may build differently (1 and 1.0,
    a list and a tuple); TypeError for a value that is not hashable."""
    if isinstance(x, Mapping):
        return ("map", tuple(sorted((str(k), _key(v)) for k, v in x.items())))
    if isinstance(x, (list, tuple)):
        return (type(x).__name__, tuple(_key(v) for v in x))
    hash(x)
    return (type(x).__name__, x)


def _build(cls: type[Component], params: Mapping[str, Any], *, source: str | None, field: str,
           built: Built | None) -> Component:
    """:func:`_instantiate`, once per class and parameters when ``built`` keeps what was built."""
    if built is None:
        return _instantiate(cls, params, source=source, field=field)
    try:
        key = (cls, _key(params))
    except TypeError:  # a parameter that is not hashable: built each time
        return _instantiate(cls, params, source=source, field=field)
    if key not in built:
        built[key] = _instantiate(cls, params, source=source, field=field)
    return built[key]


def _instantiate(cls: type[Component], params: Mapping[str, Any], *, source: str | None, field: str) -> Component:
    known = [f.name for f in fields(cls) if f.init]  # type: ignore[arg-type]
    for k in params:
        if k not in known:
            close = difflib.get_close_matches(k, known, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise SpecError(f"{cls.name} has no parameter {k!r}{hint} (parameters: {', '.join(known) or 'none'})",
                            source=source, field=f"{field}.{k}")
    bad = check_component_numbers(cls, params)
    if bad is not None:
        raise SpecError(bad[1], source=source, field=f"{field}.{bad[0]}")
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


def _fleet(spec: Spec, path: Path, footprint: Footprint, registry: Registry,
           built: Built | None = None) -> tuple[FleetVehicle, ...]:
    sc = spec.scenario
    out = []
    for k, e in enumerate(sc.team_entries()):
        where = f"scenario.vehicles[{k}]"
        p = path if e.path is None else build_component("path", e.path, registry=registry, field=f"{where}.path",
                                                        built=built)
        f = footprint if e.footprint is None else build_component("footprint", e.footprint, registry=registry,
                                                                    field=f"{where}.footprint", built=built)
        # each limit the entry's own, else the scenario's
        v_min, v_max, a_max, a_lat, j_max = (getattr(sc.vehicle, k) if getattr(e, k) is None else getattr(e, k)
                                             for k in ("v_min", "v_max", "a_max", "a_lat", "j_max"))
        if not v_min < v_max:
            raise SpecError(f"v_min ({v_min}) must be below v_max ({v_max})", field=where)
        if j_max is not None and a_max is None:  # a jerk limit shapes the speed changes a_max allows (S-curves)
            raise SpecError("a jerk limit needs an acceleration limit: set vehicle.a_max too (the S-curves change the "
                            "acceleration at j_max up to a_max)", field=_limit_field(sc, e, where, "j_max"))
        caps = () if a_lat is None else _turn_caps(p, a_lat, v_min, v_max,  # type: ignore[arg-type]
                                                   field=_limit_field(sc, e, where, "a_lat"))
        out.append(FleetVehicle(p, f, v_min, v_max, a_max, a_lat, j_max, caps))  # type: ignore[arg-type]
    return tuple(out)


def _turn_caps(path: Path, a_lat: float, v_min: float, v_max: float, *,
               field: str) -> tuple[tuple[float, float, float], ...]:
    """The speed caps ``a_lat`` puts on ``path`` (:func:`sensorsched.geometry.speed_caps`, corners at
    ``v_min``), those below ``v_max`` as ((start, end, cap), ...); a cap below ``v_min`` (a turn the vehicle
    cannot fly) or a path that does not give its curvature is refused, naming ``field``."""
    from ..geometry import speed_caps

    try:
        breaks, caps = speed_caps(path, a_lat, corner_speed=v_min)
    except NotImplementedError:
        raise SpecError(f"the {path.name} path does not give its curvature, which a lateral-acceleration limit needs",
                        field=field) from None
    except Exception as e:  # the path plugin's own failure: one line naming the field
        text = str(e).strip().splitlines()
        raise SpecError(f"the {path.name} path's curvature raised {type(e).__name__}: "
                        f"{text[0] if text else 'no message'}", field=field) from None
    lo, hi = breaks[:-1], breaks[1:]
    slow = np.flatnonzero((caps < v_min * (1 - 1e-12)) & (hi > lo))
    if slow.size:
        m = int(slow[0])
        kappa = a_lat / caps[m] ** 2
        raise SpecError(f"a_lat = {a_lat:g} m/s^2 caps the speed at {caps[m]:.6g} m/s on the turn over "
                        f"[{lo[m]:.6g}, {hi[m]:.6g}] m of the path (curvature {kappa:.6g} 1/m), below v_min = "
                        f"{v_min:g} m/s: the vehicle cannot fly it", field=field)
    keep = caps < v_max
    return tuple((float(a), float(b), float(c)) for a, b, c in zip(lo[keep], hi[keep], caps[keep], strict=True))


def _limit_field(sc: Any, entry: Any, where: str, key: str) -> str:
    """The field a vehicle's limit ``key`` is set in: its own entry ``where`` of ``vehicles``, else
    ``scenario.vehicle``."""
    own = getattr(entry, key) is not None and sc.vehicles is not None
    return f"{where}.{key}" if own else f"scenario.vehicle.{key}"


def _spec_directory(source: str) -> FsPath:
    """The directory relative file names of a spec are taken from: its file's, else the working directory."""
    p = FsPath(source)
    return p.absolute().parent if p.is_file() else FsPath.cwd()


def _absolute_files(spec: Spec, base: FsPath) -> Spec:
    """``spec`` with every relative file parameter (:data:`~.spec.INPUT_PARAMETERS`) of its components made
    absolute against ``base``, so that the resolved spec (``spec.resolved.yaml``) names the same files
    from anywhere. The same spec object when there is none."""

    def fix(entry: Any) -> Any:
        if not isinstance(entry, Mapping):
            return entry
        out = dict(entry)
        for k in INPUT_PARAMETERS:
            f = entry.get(k)
            if isinstance(f, str) and f and not os.path.isabs(os.path.expanduser(f)):
                out[k] = os.path.normpath(base / f)
        return out if out != entry else entry

    sc = spec.scenario
    scenario = {k: fix(getattr(sc, k)) for k in ("path", "footprint", "process")}
    scenario = {k: v for k, v in scenario.items() if v is not getattr(sc, k)}
    schedulers = [fix(e) for e in spec.schedulers]
    if not scenario and all(a is b for a, b in zip(schedulers, spec.schedulers, strict=True)):
        return spec
    return spec.model_copy(update={"scenario": sc.model_copy(update=scenario), "schedulers": schedulers})


def _as_origin(value: Any, who: str) -> GeoOrigin | None:
    if value is None or isinstance(value, GeoOrigin):
        return value
    try:
        lat, lon = value
        return GeoOrigin(lat, lon)
    except (TypeError, ValueError):
        raise PluginError(f"path {who!r}: geo_origin must be a GeoOrigin or (lat, lon), got {value!r}") from None


def _build_path(entry: Mapping[str, Any], registry: Registry,
                built: Built | None = None) -> tuple[Path, GeoOrigin | None]:
    """The path component and its origin on the Earth. ``origin`` is a spec key of every path: it is taken
    out of the parameters (and handed to a path class that declares an ``origin`` field of its own, such
    as ``geojson``, which then projects its data about it)."""
    where = "scenario.path"
    origin = None
    if isinstance(entry, Mapping) and "origin" in entry:
        if entry["origin"] is not None:
            try:
                origin = GeoOrigin.parse(entry["origin"])
            except ParameterError as e:
                raise SpecError(e.message, field=f"{where}.origin" + (f".{e.field}" if e.field else "")) from None
        entry = {k: v for k, v in entry.items() if k != "origin"}
        try:
            cls = registry.get("path", str(entry.get("type")))
        except PluginError:
            cls = None  # build_component names the unknown type
        if origin is not None and cls is not None and "origin" in {f.name for f in fields(cls) if f.init}:  # type: ignore[arg-type]
            entry["origin"] = origin
    path: Path = build_component("path", entry, registry=registry, field=where, built=built)  # type: ignore[assignment]
    try:
        own = plugin_call(path.name, _package(registry, "path", path.name), "geo_origin", getattr, path, "geo_origin")
    except PluginError as e:
        raise SpecError(str(e), field=where) from None
    return path, origin if origin is not None else _as_origin(own, path.name)


def _objectives(registry: Registry, names: Sequence[str], prefix: str) -> tuple[Objective, ...]:
    """The objectives of a list, each once: an alias of one already listed (``logdet`` after ``log-det``) is
    an error, as it would plan and evaluate the same objective twice."""
    out: list[Objective] = []
    for k, n in enumerate(names):
        try:
            obj: Objective = registry.get("objective", n)()  # type: ignore[assignment]
        except PluginError as e:
            raise SpecError(str(e), field=f"{prefix}[{k}]") from None
        prior = next((i for i, o in enumerate(out) if o.name == obj.name), None)
        if prior is not None:
            raise SpecError(f"{n!r} is {obj.name!r}, already listed as {prefix}[{prior}]; list each objective once",
                            field=f"{prefix}[{k}]")
        try:
            probe_objective(obj, registry.registration("objective", obj.name).package)
        except PluginError as e:
            raise SpecError(str(e), field=f"{prefix}[{k}]") from None
        out.append(obj)
    return tuple(out)


def _faults(spec: Spec, registry: Registry, built: Built | None = None) -> list[Component]:
    out = [build_component("fault", entry, registry=registry, field=f"evaluation.faults[{k}]", built=built)
           for k, entry in enumerate(spec.evaluation.faults)]
    labels = [f.display for f in out]  # type: ignore[attr-defined]
    for k, lab in enumerate(labels):
        if labels.index(lab) != k:
            raise SpecError(f"label {lab!r} is also evaluation.faults[{labels.index(lab)}]'s; give each fault a "
                            "distinct label", field=f"evaluation.faults[{k}].label")
    return out


def _resolve_point(spec: Spec, index: int, label: str, registry: Registry, built: Built | None = None) -> SweepPoint:
    sc = spec.scenario
    path, origin = _build_path(sc.path, registry, built)
    footprint = build_component("footprint", sc.footprint, registry=registry, field="scenario.footprint", built=built)
    fleet = _fleet(spec, path, footprint, registry, built)  # type: ignore[arg-type]
    path, footprint = fleet[0].path, fleet[0].footprint
    process = build_component("process", sc.process, registry=registry, field="scenario.process", built=built)
    labels = spec.labels()
    planned = []
    for i, entry in enumerate(spec.schedulers):
        where = f"schedulers[{i}]"
        sched = build_component("scheduler", entry, registry=registry, field=where, ignore=("label", "objectives"),
                                built=built)
        if labels.count(labels[i]) > 1:
            raise SpecError(f"label {labels[i]!r} is used by two schedulers; give each a distinct label",
                            field=f"{where}.label")
        names = entry.get("objectives") or spec.objectives
        prefix = f"{where}.objectives" if entry.get("objectives") else "objectives"
        objs = _objectives(registry, names, prefix)
        package = _package(registry, "scheduler", sched.name)  # type: ignore[attr-defined]
        planned.append(PlannedScheduler(labels[i], sched.name, sched, objs, package))  # type: ignore[arg-type]
    where_obj = "evaluation.objectives" if spec.evaluation.objectives else "objectives"
    objectives = _objectives(registry, spec.eval_objectives, where_obj)
    packages = _packages(registry, [("path", fv.path) for fv in fleet] + [("footprint", fv.footprint) for fv in fleet]
                         + [("process", process)] + [("scheduler", p.scheduler) for p in planned]
                         + [("objective", o) for p in planned for o in p.objectives])
    _probe(fleet, packages)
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
        if "faults" in params:
            params["faults"] = tuple(_faults(spec, registry, built))
        evaluators.append(_build(cls, params, source=None, field="evaluation", built=built))
    if spec.evaluation.faults and not any(hasattr(e, "faults") for e in evaluators):
        raise SpecError("no evaluator of evaluation.method runs faults; add the time domain (simulate)",
                        field="evaluation.faults")
    runs = (sum(len(p.objectives) for p in planned) * len(spec.evaluation.faults)
            * len(spec.evaluation.initial_positions) * spec.evaluation.repeats)
    if runs > MAX_FAULTY_RUNS:
        raise SpecError(f"{runs} faulty runs per trial (schedules x faults x initial positions x repeats) is more "
                        f"than one trial's record can hold ({MAX_FAULTY_RUNS}); draw fewer repeats and more trials",
                        field="evaluation.repeats")
    pts = sc.points
    if pts.from_path and not path.points_of_interest():
        raise SpecError(f"the {path.name} path offers no points of interest", field="scenario.points.from_path")
    if isinstance(sc.sensor.V, list):
        n_points = _point_count(pts, path)
        if len(sc.sensor.V) != n_points:
            raise SpecError(f"has {len(sc.sensor.V)} variances for {n_points} points", field="scenario.sensor.V")
    ic = spec.evaluation.initial_covariance
    if isinstance(ic, (int, float)) and not (np.isfinite(ic) and ic >= 0):
        raise SpecError("must be >= 0", field="evaluation.initial_covariance")
    _check_sizes(spec, fleet, planned, evaluators, process)  # type: ignore[arg-type]
    packages.update(_packages(registry, [("objective", o) for o in objectives]
                              + [("evaluator", e) for e in evaluators]))
    return SweepPoint(index, label, PointSettings.of(spec), path, footprint, process, tuple(planned),  # type: ignore[arg-type]
                      objectives, tuple(evaluators), fleet, origin=origin, packages=packages)  # type: ignore[arg-type]


_GO_ON = "; or set allow_large: true (sensorsched run --allow-large) on a machine that holds it"


def _dense(process: Any, length: float) -> bool:
    """Whether ``process`` gives a full W (an N x N matrix), asked of a draw on two points (a model whose
    draw fails on them is left to the trials, which say why)."""
    pts = PointSet(np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([0.0, 1.0]), float(length))
    try:
        W, _ = process.dynamics(pts, np.random.default_rng(0))
        return bool(np.ndim(W) == 2)
    except Exception:
        return False


def _check_sizes(spec: Spec, fleet: Sequence[FleetVehicle], planned: Sequence[PlannedScheduler],
                 evaluators: Sequence[Evaluator], process: Any = None) -> None:
    """What one trial of this sweep point would allocate, against the stated limits (:mod:`.limits`); and a
    steady-state window that holds a sample instant. ``allow_large`` lifts the soft limits."""
    from ..evaluate.simulate import window_start

    sc, ev = spec.scenario, spec.evaluation
    rate = float(sc.sensor.rate)
    for k, entry in enumerate(planned):
        J = int(getattr(entry.scheduler, "segments", 0) or 0)
        if J > MAX_SEGMENTS:
            raise SpecError(f"{J:,} segments is above the limit of {MAX_SEGMENTS:,}: every trial's record would hold "
                            f"{J:,} inverse speeds per schedule (about {human_bytes(20.0 * J)})",
                            field=f"schedulers[{k}].segments")
    samples = ev.duration * rate
    if any("window" in {f.name for f in fields(e)} for e in evaluators):  # type: ignore[arg-type]
        k_max = int(np.floor(samples * (1 + 1e-9) + 1e-9)) if samples < 1e18 else None
        if k_max is not None and window_start(ev.duration, ev.window, rate) > k_max:
            raise SpecError(f"no sample instant falls in the steady-state window of {ev.window:g} s (the last "
                            f"{ev.window:g} s of {ev.duration:g} s) at {rate:g} Hz, one sample every {1 / rate:g} s: "
                            "every value would be infinite; lengthen evaluation.window or raise scenario.sensor.rate",
                            field="evaluation.window")
    n = _point_count(sc.points, fleet[0].path)
    schedules = sum(len(p.objectives) for p in planned)
    # the runs of one fault are simulated together: initial positions x repeats
    runs = len(ev.initial_positions) * (ev.repeats if ev.faults else 1)
    need = simulation_bytes(samples + 1, runs, schedules, n * len(fleet))
    soft = not spec.allow_large
    if soft and need > MAX_SIMULATION_BYTES:
        how = (f"{len(ev.initial_positions)} initial position(s)" if not ev.faults else
               f"{runs:,} run(s) per fault ({len(ev.initial_positions)} initial position(s) x {ev.repeats} "
               "repeat(s))")
        raise SpecError(f"one trial's simulation needs about {human_bytes(need)} ({samples + 1:.3g} samples of "
                        f"{ev.duration:g} s at {rate:g} Hz x {how} x "
                        f"{schedules} schedule(s) x {n} point(s)), above the limit of "
                        f"{human_bytes(MAX_SIMULATION_BYTES)}; lower evaluation.duration or scenario.sensor.rate"
                        f"{_GO_ON}", field="evaluation.duration")
    dense = dense_bytes(n, runs)
    if soft and dense > MAX_SIMULATION_BYTES and process is not None and _dense(process, fleet[0].path.length):
        raise SpecError(f"the process gives a full covariance W of {n:,} x {n:,} points: one schedule's evaluation "
                        f"needs about {human_bytes(dense)} (W and {runs} run(s) of N x N covariances), above the "
                        f"limit of {human_bytes(MAX_SIMULATION_BYTES)}; use fewer points or a diagonal W{_GO_ON}",
                        field="scenario.process")
    vehicles = len(fleet)
    faults: Sequence[Any] = next((e.faults for e in evaluators if getattr(e, "faults", None)), ())  # type: ignore[attr-defined]
    for k, fault in enumerate(faults):
        events = float(fault.events(ev.duration, vehicles))
        if soft and events > MAX_FAULT_EVENTS:
            raise SpecError(f"{fault.display} draws about {events:.3g} random events in one run of {ev.duration:g} s "
                            f"({vehicles} vehicle(s)), above the limit of {MAX_FAULT_EVENTS:,}; lower its rate"
                            f"{_GO_ON}", field=f"evaluation.faults[{k}]")
    for v, fv in enumerate(fleet):
        fastest = float(fv.path.length) / fv.v_max * rate
        if fastest > MAX_CYCLE_SAMPLES:
            where = "scenario.sensor.rate" if len(fleet) == 1 else f"scenario.vehicles[{v}]"
            raise SpecError(f"even the fastest cycle ({float(fv.path.length):g} m at {fv.v_max:g} m/s) holds "
                            f"{fastest:.3g} sample instants at {rate:g} Hz, above the limit of {MAX_CYCLE_SAMPLES:,} "
                            "that an evaluation of one cycle may take", field=where)


def _point_count(pts: Any, path: Path) -> int:
    """The number of points of ``scenario.points`` (explicit, the path's own or ``count``) on ``path``."""
    return (len(pts.explicit) if pts.explicit is not None else len(path.points_of_interest()) if pts.from_path
            else int(pts.count or 0))


def _packages(registry: Registry, items: Sequence[tuple[str, Any]]) -> dict[str, str]:
    """``KIND:NAME`` -> the package that registered it, for built components."""
    out = {}
    for kind, comp in items:
        name = getattr(type(comp), "name", "")
        out[f"{kind}:{name}"] = _package(registry, kind, name)
    return out


def _package(registry: Registry, kind: str, name: str) -> str:
    """The package that registered the ``kind`` component ``name``; ``unknown package`` when none did."""
    try:
        return registry.registration(kind, name).package
    except PluginError:
        return "unknown package"


def _probe(fleet: Sequence[FleetVehicle], packages: Mapping[str, str]) -> None:
    """Each vehicle's path and footprint tried once through the boundary: a plugin that fails on every
    input, or gives what its interface does not allow, is refused before any trial runs."""
    for k, fv in enumerate(fleet):
        where = f"scenario.vehicles[{k}]" if len(fleet) > 1 else "scenario"
        for kind, comp, probe in (("path", fv.path, probe_path), ("footprint", fv.footprint, probe_footprint)):
            try:
                probe(guard(comp, kind, packages, f"{where}.{kind}"))
            except PluginError as e:
                raise SpecError(str(e), field=f"{where}.{kind}") from None
            except ScenarioError as e:  # a parameter error, already naming its field
                raise SpecError(str(e)) from None


def resolve(spec: Spec, registry: Registry | None = None, source: str | None = None) -> Experiment:
    """Resolve ``spec`` into an :class:`Experiment`: each sweep point's spec validated and its components
    built once. Errors are :class:`SpecError` naming the spec's file once and the field."""
    reg = registry or get_registry()
    src = source or spec.source
    base = _spec_directory(src)
    spec = _absolute_files(spec, base)
    points, point_specs = [], []
    built: Built = {}
    for index, (label, settings) in enumerate(sweep_overrides(spec)):
        try:
            point_spec = spec if not settings else with_values(spec, settings, source=src, label=label)
            point_spec = _absolute_files(point_spec, base)
        except SpecError as e:
            who = spec.blame(e.field)
            if who is None:
                raise
            raise SpecError(e.message, source=f"{who} (sweep {label})", field=e.field) from None
        where = src if not settings else f"{src} (sweep {label})"
        try:
            points.append(_resolve_point(point_spec, index, label, reg, built))
            point_specs.append(point_spec)
        except SpecError as e:
            if e.source is not None:
                raise
            raise SpecError(e.message, source=spec.blame(e.field) or where, field=e.field) from None
    return Experiment(spec, src, spec.digest(), tuple(points), tuple(point_specs))
