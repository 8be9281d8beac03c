"""Spec files: schema, loading (YAML or TOML, never executing code), overrides and sweep expansion.

A spec names components by registered name (``type: circle``) and gives their parameters beside it.
Validation happens once, here: every error is a :class:`~sensorsched.errors.SpecError` whose message
names the file and the field path, e.g. ``spec.yaml: schedulers[2].segments: ...``.
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import itertools
import json
import math
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path as FsPath
from pathlib import PurePath
from typing import Any, Literal

import pydantic
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, field_validator, model_validator

from ..errors import ParameterError, SpecError
from .limits import MAX_SWEEP_POINTS, MAX_TRIALS, MAX_VEHICLES, max_workers
from .loader import MAX_BYTES, LimitError, check_depth, decode, load_toml, load_yaml
from .numbers import check_spec_numbers, number_problem

__all__ = ["Spec", "load_spec", "unit_of", "UNITS", "DOCS", "json_schema", "parse_spec", "apply_override", "read_raw",
           "parse_value", "sweep_overrides", "sweep_values", "with_values", "first_error", "blame", "override_path"]


class _Model(BaseModel):
    # infinities are meaningful (tau: .inf, a random walk): keep them as inf in every dump, never null
    model_config = ConfigDict(extra="forbid", frozen=True, ser_json_inf_nan="constants")


#: units of the spec's own numeric keys (dotted, ``scenario.`` left out), for tables, figures and the reference
UNITS: dict[str, str] = {
    "seed": "", "trials": "", "workers": "",
    "points.count": "", "points.max_attempts": "", "points.explicit[].position": "m", "points.explicit[].xy": "m",
    "points.explicit[].V": "state units^2",
    "sensor.rate": "Hz", "sensor.V": "state units^2",
    "vehicle.v_min": "m/s", "vehicle.v_max": "m/s",
    "vehicle.a_max": "m/s^2", "vehicle.a_lat": "m/s^2", "vehicle.j_max": "m/s^3",
    "evaluation.duration": "s", "evaluation.window": "s", "evaluation.initial_positions": "m",
    "evaluation.initial_covariance": "state units^2",
}


#: what each key of the spec's own sections means (the spec reference and the JSON Schema show these)
DOCS: dict[str, str] = {
    "name": "a name, stored with the results and used for the default output directory",
    "description": "free text", "notes": "free text (a string or a list of strings)",
    "seed": "the root seed: trial t draws from SeedSequence(seed).spawn(...)[t]",
    "trials": "trials per sweep point",
    "scenario": "the world: path, footprint, points, process, sensor, vehicle",
    "schedulers": "scheduler components, each {type: NAME, label, objectives, ...parameters}",
    "objectives": "planning objectives (registered names): each scheduler plans one schedule per objective",
    "evaluation": "how schedules are evaluated",
    "sweep": "a grid over spec values: {dotted.key: [values]}; every combination runs",
    "executor": "serial, processes (a local pool) or dask", "workers": "worker processes (default: the cores)",
    "dask_address": "an existing dask scheduler (tcp://host:8786); default a LocalCluster",
    "on_error": "record: a schedule that cannot be planned or evaluated is a failure row and the run goes on; "
                "stop: the run stops",
    "scenario.path": "a path component {type: NAME, ...parameters}",
    "scenario.footprint": "a footprint component {type: NAME, ...parameters}",
    "scenario.points": "random points {count, sampler} or {explicit: [...]}",
    "scenario.process": "a process model component (default the Wiener process)",
    "scenario.sensor": "sampling rate and observation noise", "scenario.vehicle": "speed limits",
    "scenario.overlap": "error: refuse overlapping sensing regions; allow: accept them",
    "points.count": "number of random points", "points.sampler": "whole-set (the paper's) or sequential",
    "points.max_attempts": "rejected draws before giving up", "points.explicit": "a list of points",
    "points.explicit[].position": "arc position on the path", "points.explicit[].xy": "planar coordinates",
    "points.explicit[].V": "this point's own observation noise",
    "sensor.rate": "sampling rate (samples at t_k = k / rate)",
    "sensor.V": "observation noise variance: one for all points, or one per point",
    "vehicle.v_min": "least speed (> 0)", "vehicle.v_max": "greatest speed (> v_min)",
    "vehicle.a_max": "largest change of speed per second along the path (absent: unlimited)",
    "vehicle.a_lat": "largest lateral acceleration v^2 kappa in turns: caps the speed at sqrt(a_lat / kappa), "
                     "corners flown as stop-and-turns at v_min (absent: unlimited)",
    "vehicle.j_max": "largest change of acceleration per second: every speed change an S-curve; needs a_max "
                     "(absent: unlimited)",
    "evaluation.method": "simulate, exact, or a list of both",
    "evaluation.duration": "length of each simulated run",
    "evaluation.window": "steady-state window at the end of the run: the maximum over its pre-update instants",
    "evaluation.initial_positions": "theta(0) of each run, arc lengths in [0, L)",
    "evaluation.initial_covariance": "V (diag V), a number c (c I), N variances, an N x N matrix, or {W: c}",
    "evaluation.objectives": "objectives evaluated (default: the planning objectives)",
    "evaluation.series": "record the objective at every sample of the first initial position (for the time series)",
    "evaluation.team_start": "where a team starts in a run from theta0: formation (the lead vehicle at theta0, the "
                             "others where the plan puts them relative to it in time) or arc-offset (vehicle v at "
                             "theta0 + start_v, which mis-times the team where the speed varies)",
}


def unit_of(key: str) -> str:
    """The unit of a (dotted, sweepable) spec key: ``vehicle.v_max`` -> ``m/s``; empty when unknown or none.

    Component parameters carry their unit in their documentation; common ones are recognised by name
    (``perimeter``, ``radius``, ... in m; ``*_deg`` in degrees; ``speed`` in m/s).
    """
    k = key.removeprefix("scenario.")
    if k in UNITS:
        return UNITS[k]
    last = k.rsplit(".", 1)[-1]
    if last.endswith("_deg"):
        return "deg"
    if last in {"perimeter", "radius", "turn_radius", "range", "along", "across", "altitude", "straight", "width",
                "correlation_length", "length"}:
        return "m"
    if last in {"speed", "v_min", "v_max"}:
        return "m/s"
    return ""


class PointSpec(_Model):
    """One explicit point: an arc ``position`` on the path (m) or planar ``xy`` (m); optional own ``V``."""

    position: float | None = None
    xy: tuple[float, float] | None = None
    V: float | None = Field(default=None, gt=0)

    @model_validator(mode="after")
    def _one_location(self) -> PointSpec:
        if (self.position is None) == (self.xy is None):
            raise ValueError("give exactly one of position (arc length, m) or xy (m)")
        if self.position is not None and not math.isfinite(self.position):
            raise ValueError("position must be finite")
        return self


class PointsSpec(_Model):
    """Random points (``count``, ``sampler``), an explicit list (``explicit``) or the path's own points of
    interest (``from_path: true``, e.g. the Point features of a ``geojson`` route's file)."""

    count: int | None = Field(default=None, ge=1)
    sampler: Literal["whole-set", "sequential"] = "whole-set"
    max_attempts: int = Field(default=10_000, ge=1)
    explicit: list[PointSpec] | None = None
    from_path: bool = False

    @model_validator(mode="after")
    def _one_source(self) -> PointsSpec:
        if (self.count is not None) + (self.explicit is not None) + self.from_path != 1:
            if not self.from_path:
                raise ValueError("give either count (random points) or explicit (a list of points)")
            raise ValueError("give one of count (random points), explicit (a list of points) or from_path: true "
                             "(the path's points of interest)")
        if self.explicit is not None and not self.explicit:
            raise ValueError("explicit needs at least one point")
        return self


class SensorSpec(_Model):
    """Sampling ``rate`` in Hz and observation noise ``V`` (one variance for all points, or one per point)."""

    rate: float = Field(default=1.0, gt=0, allow_inf_nan=False)
    V: float | list[float] = 10.0

    @field_validator("V")
    @classmethod
    def _positive(cls, v: float | list[float]) -> float | list[float]:
        vals = v if isinstance(v, list) else [v]
        if not vals or any(not (math.isfinite(x) and x > 0) for x in vals):
            raise ValueError("observation noise variances must be finite and > 0")
        return v


class VehicleSpec(_Model):
    """Speed limits in m/s: 0 < v_min < v_max; ``a_max`` (m/s^2, the largest change of speed per second
    along the path, braking and accelerating alike), ``a_lat`` (m/s^2, the largest lateral acceleration
    v^2 kappa on the path's curvature kappa: the speed is capped at sqrt(a_lat / kappa), and a corner is
    flown as a stop-and-turn at v_min) and ``j_max`` (m/s^3, the largest change of acceleration per second:
    every speed change is an S-curve; it needs ``a_max``), each absent or null for unlimited. Every plan is
    flown as the fastest trajectory within all of them (:func:`sensorsched.flying.fly`)."""

    v_min: float = Field(default=0.1, gt=0, allow_inf_nan=False)
    v_max: float = Field(default=30.0, gt=0, allow_inf_nan=False)
    a_max: float | None = Field(default=None, gt=0, allow_inf_nan=False)
    a_lat: float | None = Field(default=None, gt=0, allow_inf_nan=False)
    j_max: float | None = Field(default=None, gt=0, allow_inf_nan=False)

    @model_validator(mode="after")
    def _ordered(self) -> VehicleSpec:
        if not self.v_min < self.v_max:
            raise ValueError(f"v_min ({self.v_min}) must be below v_max ({self.v_max})")
        return self


ComponentSpec = dict[str, Any]


class TeamVehicleSpec(_Model):
    """One vehicle of a team: its own ``path``, ``footprint`` and limits, each defaulting to the scenario's."""

    path: ComponentSpec | None = None
    footprint: ComponentSpec | None = None
    v_min: float | None = Field(default=None, gt=0, allow_inf_nan=False)
    v_max: float | None = Field(default=None, gt=0, allow_inf_nan=False)
    a_max: float | None = Field(default=None, gt=0, allow_inf_nan=False)
    a_lat: float | None = Field(default=None, gt=0, allow_inf_nan=False)
    j_max: float | None = Field(default=None, gt=0, allow_inf_nan=False)


class TeamSpec(_Model):
    """``count`` identical vehicles on the scenario's path."""

    count: int = Field(ge=1)

    @field_validator("count")
    @classmethod
    def _holdable(cls, n: int) -> int:
        if n > MAX_VEHICLES:
            raise ValueError(f"a team of {n:,} vehicles is above the limit of {MAX_VEHICLES:,} a run holds (every "
                             "vehicle has its own sensing intervals of every point, plan and evaluation)")
        return n


class ScenarioSpec(_Model):
    path: ComponentSpec
    footprint: ComponentSpec
    points: PointsSpec
    process: ComponentSpec = Field(default_factory=lambda: {"type": "wiener"})
    sensor: SensorSpec = Field(default_factory=SensorSpec)
    vehicle: VehicleSpec = Field(default_factory=VehicleSpec)
    overlap: Literal["error", "allow"] = "error"
    vehicles: list[TeamVehicleSpec] | None = Field(default=None, min_length=1, max_length=MAX_VEHICLES)
    team: TeamSpec | None = None

    @model_validator(mode="after")
    def _one_team(self) -> ScenarioSpec:
        if self.vehicles is not None and self.team is not None:
            raise ValueError("give vehicles (a list) or team: {count: K}, not both")
        return self

    def team_entries(self) -> list[TeamVehicleSpec]:
        """One entry per vehicle: the list, K copies for ``team``, or the scenario's single vehicle."""
        if self.vehicles is not None:
            return list(self.vehicles)
        return [TeamVehicleSpec()] * (self.team.count if self.team is not None else 1)


class ScaledW(_Model):
    """An initial covariance proportional to the process noise: ``{W: 100}`` is 100 W (per-second W taken
    as a covariance, as the authors' code does)."""

    W: float = Field(gt=0, allow_inf_nan=False)


class EvaluationSpec(_Model):
    """How schedules are evaluated. ``initial_covariance``: ``V`` (diag(V)), a number times the identity,
    a list of N variances, an N x N matrix, or ``{W: c}`` for c W. ``objectives`` defaults to the spec's
    objectives. ``series: true`` records the objective at every sample of the first initial position.
    ``faults``: fault models (``{type: dropout, p: 0.05}``, ...) the time domain also runs every schedule
    under, ``repeats`` draws each per initial position. ``team_start`` says where a team's vehicles start in a
    run from theta0 (:func:`sensorsched.team.start_positions`)."""

    method: str | list[str] = "simulate"
    duration: float = Field(default=600.0, gt=0, allow_inf_nan=False)
    window: float = Field(default=150.0, ge=0, allow_inf_nan=False)
    initial_positions: list[float] = Field(default_factory=lambda: [0.0], min_length=1)
    initial_covariance: Literal["V"] | float | list[float] | list[list[float]] | ScaledW = "V"
    objectives: list[str] | None = None
    series: bool = False
    faults: list[ComponentSpec] = Field(default_factory=list)
    repeats: int = Field(default=1, ge=1, le=100_000)
    team_start: Literal["formation", "arc-offset"] = "formation"

    @model_validator(mode="after")
    def _window(self) -> EvaluationSpec:
        if self.window > self.duration:
            raise ValueError(f"window ({self.window} s) is longer than the run ({self.duration} s)")
        if isinstance(self.method, list) and not self.method:
            raise ValueError("method needs at least one evaluator")
        return self

    @property
    def methods(self) -> list[str]:
        return [self.method] if isinstance(self.method, str) else list(dict.fromkeys(self.method))


class Spec(_Model):
    """A whole experiment: a scenario, schedulers, objectives, evaluation, trials and a sweep."""

    name: str = "experiment"
    description: str = ""
    notes: str | list[str] = ""
    seed: int = Field(default=0, ge=0)
    trials: int = Field(default=1, ge=1)
    scenario: ScenarioSpec
    schedulers: list[ComponentSpec] = Field(min_length=1)
    objectives: list[str] = Field(default_factory=lambda: ["spectral-radius"], min_length=1)
    evaluation: EvaluationSpec = Field(default_factory=EvaluationSpec)
    sweep: dict[str, list[Any]] = Field(default_factory=dict)
    executor: Literal["serial", "processes", "dask"] = "processes"
    workers: int | None = Field(default=None, ge=1)
    dask_address: str | None = None
    on_error: Literal["record", "stop"] = "record"
    #: go on past the soft limits of the run's budget (memory of one trial's evaluation, random fault
    #: events per run) on a machine that can hold more; the hard limits stay (:mod:`.limits`)
    allow_large: bool = False
    #: the file (or ``<dict>``, ``<string>``) the spec came from; named in errors, not part of the spec
    _source: str = PrivateAttr(default="<spec>")
    #: the ``--set`` overrides applied, by the spec path they set: errors in those values blame ``--set``
    _overrides: dict[str, str] = PrivateAttr(default_factory=dict)

    @field_validator("dask_address")
    @classmethod
    def _dask_address(cls, v: str | None) -> str | None:
        if v is None:
            return v
        scheme, sep, rest = v.partition("://")
        if not sep:
            scheme, rest = "tcp", v
        if scheme not in _DASK_SCHEMES:
            raise ValueError(f"unknown scheme {scheme!r} in {v!r}: a dask scheduler's address is SCHEME://HOST:PORT "
                             f"with scheme {', '.join(_DASK_SCHEMES)} (e.g. tcp://10.0.0.5:8786)")
        host, colon, port = rest.rpartition(":")
        if scheme != "inproc" and (not colon or not host or not port.isdigit() or not 0 < int(port) < 65536):
            raise ValueError(f"{v!r} has no port: a dask scheduler's address is SCHEME://HOST:PORT (e.g. "
                             "tcp://10.0.0.5:8786)")
        return v

    @field_validator("sweep")
    @classmethod
    def _sweep_values(cls, v: dict[str, list[Any]]) -> dict[str, list[Any]]:
        for key, values in v.items():
            if not values:
                raise ValueError(f"sweep over {key!r} has no values")
        return v

    @property
    def source(self) -> str:
        """Where the spec came from (a file name, ``<dict>`` or ``<string>``)."""
        return self._source

    def blame(self, field: str | None) -> str | None:
        """``--set KEY=VALUE`` when the error at spec path ``field`` lies in a value an override set."""
        return blame(self._overrides, field)

    @property
    def eval_objectives(self) -> list[str]:
        return list(self.evaluation.objectives or self.objectives)

    def labels(self) -> list[str]:
        """The label of every scheduler entry (its ``label``, default its type)."""
        return [str(s.get("label", s.get("type"))) for s in self.schedulers]

    def __eq__(self, other: object) -> bool:  # the content; where it came from does not count
        return isinstance(other, Spec) and self.model_dump() == other.model_dump()

    def __hash__(self) -> int:
        return hash(self.digest())

    def _document(self) -> dict[str, Any]:
        """The spec as JSON data without the keys added by later versions while they hold their default
        (:data:`LATER_KEYS`): a spec that does not use them keeps its digests."""
        doc = self.model_dump(mode="json")
        sc = doc.get("scenario") or {}
        for path, default in LATER_KEYS.items():
            if path in TEAM_KEYS and (sc.get("vehicles") is not None or sc.get("team") is not None):
                continue  # a team's runs changed with this key's arrival: its digest names the convention
            node = doc
            *head, last = path.split(".")
            for k in head:
                node = node.get(k) if isinstance(node, dict) else None  # type: ignore[assignment]
            if isinstance(node, dict) and last in node and node[last] == default:
                del node[last]
        for entry in sc.get("vehicles") or []:  # a team's vehicles, one by one
            for key, default in LATER_VEHICLE_KEYS.items():
                if isinstance(entry, dict) and key in entry and entry[key] == default:
                    del entry[key]
        return doc

    def input_files(self) -> list[tuple[str, str]]:
        """(field, file name) of every file the spec's components read (their ``file`` parameters), in
        spec order; the names as the spec holds them (absolute once resolved)."""
        found: list[tuple[str, str]] = []
        sc = self.scenario
        entries: list[tuple[str, Any]] = [(f"scenario.{k}", getattr(sc, k)) for k in ("path", "footprint", "process")]
        for i, v in enumerate(sc.vehicles or []):
            entries += [(f"scenario.vehicles[{i}].{k}", getattr(v, k)) for k in ("path", "footprint")]
        entries += [(f"schedulers[{i}]", e) for i, e in enumerate(self.schedulers)]
        for where, e in entries:
            if isinstance(e, Mapping):
                found += [(f"{where}.{k}", e[k]) for k in INPUT_PARAMETERS if isinstance(e.get(k), str) and e[k]]
        return found

    def input_digests(self) -> dict[str, str]:
        """File name -> SHA-256 of its content (:func:`sensorsched.inputs.input_digest`) for every file the
        spec reads; a file that cannot be read (its component says why when it is built) gets the reason."""
        from ..inputs import input_digest

        out: dict[str, str] = {}
        for _, name in self.input_files():
            if name not in out:
                try:
                    out[name] = input_digest(name)
                except ValueError as e:
                    out[name] = f"unreadable: {e}"
        return out

    def _digest_document(self) -> dict[str, Any]:
        doc = self._document()
        inputs = self.input_digests()
        if inputs:  # the content of the files read counts, not only their names (a spec without keeps its digest)
            doc["inputs"] = inputs
        return doc

    def digest(self) -> str:
        """A hash of the resolved spec and of the content of the files it reads; equal specs give equal
        digests (keys added by later versions count only when they differ from their defaults)."""
        return _hash(self._digest_document())

    def store_digest(self) -> str:
        """A hash of what a trial's results depend on: the spec without ``trials`` (trial t does not depend
        on the trial count) and without how the run is carried out (executor, workers, on_error). A
        results directory of the same store digest is resumed, with more trials or fewer."""
        doc = self._digest_document()
        for key in _RUN_ONLY:
            doc.pop(key, None)
        return _hash(doc)


def _hash(doc: dict[str, Any]) -> str:
    """The first 16 hex digits of the SHA-256 of ``doc`` as canonical JSON (sorted keys, no spaces)."""
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


#: the schemes of dask's comm layer a scheduler's address may use
_DASK_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")

#: component parameters that name a file the component reads (their content counts in the digests)
INPUT_PARAMETERS = ("file",)

#: top-level keys that say how a run is carried out, not what its trials compute
_RUN_ONLY = ("trials", "executor", "workers", "dask_address", "on_error", "allow_large")


#: spec keys added after the first wave, with their defaults (left out of the digest while at them)
LATER_KEYS: dict[str, Any] = {"scenario.vehicle.a_max": None, "scenario.vehicles": None, "scenario.team": None,
                             "scenario.vehicle.a_lat": None, "scenario.vehicle.j_max": None,
                             "on_error": "record", "allow_large": False,
                             "scenario.points.from_path": False, "evaluation.faults": [],
                             "evaluation.repeats": 1, "evaluation.team_start": "formation"}
#: later keys that count in the digest of a spec with a team even at their default: the runs of a team changed
#: when they arrived (``evaluation.team_start``: before it, every team started as ``arc-offset``), so a results
#: folder of the old runs is not resumed with the new ones
TEAM_KEYS = {"evaluation.team_start"}

#: keys of a team's vehicle entry added after the team itself, left out of the digest while at their defaults
LATER_VEHICLE_KEYS: dict[str, Any] = {"a_lat": None, "j_max": None}

_KNOWN_KEYS = {f for m in (PointSpec, PointsSpec, SensorSpec, VehicleSpec, ScenarioSpec, ScaledW, EvaluationSpec,
                            TeamVehicleSpec, TeamSpec, Spec) for f in m.model_fields} | {"extends"}


# ----------------------------------------------------------------------------------------------------
# Paths into a spec: "scenario.points.count", "schedulers[1].segments", "points.count" (= scenario...).
_TOP = set(Spec.model_fields)


def _parse_key(key: str) -> list[str | int]:
    parts: list[str | int] = []
    for chunk in key.split("."):
        if not chunk:
            raise ValueError(f"empty component in key {key!r}")
        name, *idx = chunk.split("[")
        if name:
            parts.append(name)
        for i in idx:
            if not i.endswith("]") or not i[:-1].isdigit():
                raise ValueError(f"bad index in key {key!r}")
            parts.append(int(i[:-1]))
    if parts and parts[0] not in _TOP:
        parts.insert(0, "scenario")
    return parts


def _fmt_path(parts: Sequence[str | int]) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def apply_override(raw: dict[str, Any], key: str, value: Any, *, source: str = "--set") -> None:
    """Set ``key`` (a dotted path, e.g. ``vehicle.v_max``) to ``value`` in the raw spec mapping.

    ``sweep.KEY`` sets the sweep over KEY (``sweep.points.count=[5, 10]``): sweep keys are dotted paths
    themselves, so everything after ``sweep.`` is the key.
    """
    if key.startswith("sweep.") and len(key) > len("sweep."):
        sweep = raw.setdefault("sweep", {})
        if not isinstance(sweep, dict):
            raise SpecError("is not a mapping", source=source, field="sweep")
        sweep[key.removeprefix("sweep.")] = value if isinstance(value, list) else [value]
        return
    raw.update(_set_at(raw, _key_parts(key, source), 0, value, (source, source)))


def _key_parts(key: str, source: str, field: str | None = None) -> list[str | int]:
    """The parts of ``key`` (:func:`_parse_key`); a bad key is a :class:`SpecError` of ``source`` naming
    ``field`` (default the key itself)."""
    try:
        return _parse_key(key)
    except ValueError as e:
        raise SpecError(str(e), source=source, field=field or key) from None


def with_values(spec: Spec, settings: Sequence[tuple[str, Any]], *, source: str, label: str) -> Spec:
    """``spec`` at one sweep point: each (key, value) of ``settings`` set on the typed spec, without a sweep.

    Only the models on a key's path are validated again, with the new value and their other fields as they
    are: the spec is never dumped and parsed again. A key that reaches no value is a :class:`SpecError` of
    ``SOURCE: sweep`` (as :func:`apply_override` says it); a value the schema refuses, of ``SOURCE (sweep
    LABEL)`` naming the field."""
    out: Any = spec
    where = (f"{source}: sweep", f"{source} (sweep {label})")
    for key, value in settings:
        parts = _key_parts(key, where[0])
        bad = number_problem(value, _hint_at(parts), untyped=False)
        if bad is not None:
            raise SpecError(bad[1], source=where[1], field=_fmt_path(parts) + bad[0])
        out = _set_at(out, parts, 0, copy.deepcopy(value), where)
    result: Spec = out.model_copy(update={"sweep": {}})
    result._source = f"{source} (sweep {label})"
    return result


def _hint_at(parts: Sequence[str | int]) -> Any:
    """The declared type of the value at ``parts`` of a spec (``Any`` inside a component's settings)."""
    hint: Any = Spec
    for p in parts:
        members = [m for m in typing.get_args(hint) or (hint,) if m is not type(None)]
        model = next((m for m in members if isinstance(m, type) and issubclass(m, BaseModel)), None)
        if isinstance(p, str) and model is not None and p in model.model_fields:
            hint = model.model_fields[p].annotation
            continue
        items = [typing.get_args(m)[0] for m in members if typing.get_origin(m) is list]
        hint = items[0] if isinstance(p, int) and items else Any
        if hint is Any:
            return Any
    return hint


def _set_at(node: Any, parts: Sequence[str | int], k: int, value: Any, where: tuple[str, str]) -> Any:
    """``node`` (a spec model, a mapping, a list: a typed spec or a raw one) with ``value`` at ``parts[k:]``,
    copied along the way; each model on the way validated again with its new field. Missing keys of a
    mapping are made on the way (:func:`_made`). ``where``: the sources that errors of the key and errors
    of the value name."""
    if k == len(parts):
        return value
    p = parts[k]
    if isinstance(p, int):
        if not isinstance(node, list) or p >= len(node):
            raise SpecError("index out of range", source=where[0], field=_fmt_path(parts[: k + 1]))
        items = list(node)
        items[p] = _set_at(items[p], parts, k + 1, value, where)
        return items
    if isinstance(node, BaseModel):
        fields = {f: getattr(node, f) for f in type(node).model_fields}
        fields[p] = _set_at(fields.get(p, _made(parts, k)), parts, k + 1, value, where)
        try:
            return type(node).model_validate(fields)
        except pydantic.ValidationError as e:
            loc, msg = first_error(e)
            here = _fmt_path(parts[:k])
            field = here + ("" if not loc else loc if loc.startswith("[") or not here else f".{loc}")
            raise SpecError(msg, source=where[1], field=field or None) from None
    if not isinstance(node, dict):
        raise SpecError("is not a mapping", source=where[0], field=_fmt_path(parts[:k]))
    out = dict(node)
    out[p] = _set_at(out.get(p, _made(parts, k)), parts, k + 1, value, where)
    return out


def _made(parts: Sequence[str | int], k: int) -> Any:
    """What a missing key on the way is made as: a list before an index, else a mapping."""
    return [] if k + 1 < len(parts) and isinstance(parts[k + 1], int) else {} if k + 1 < len(parts) else None


def override_path(key: str) -> str:
    """The spec path an override key sets: ``vehicle.v_max`` -> ``scenario.vehicle.v_max``; a sweep key
    ``sweep.points.count`` -> ``scenario.points.count`` (the values it sweeps)."""
    k = key.removeprefix("sweep.")
    try:
        return _fmt_path(_parse_key(k))
    except ValueError:
        return k


def blame(overrides: Mapping[str, str], field: str | None) -> str | None:
    """The override (``--set KEY=VALUE``) whose value the error at ``field`` is about, if any: the field
    itself, a field inside it, or the mapping that holds it (a check across its keys)."""
    if not field or not overrides:
        return None
    for path, text in overrides.items():
        if field == path or field.startswith((path + ".", path + "[")) or path.startswith(field + "."):
            return f"--set {text}"
    return None


def _loc(loc: Sequence[Any]) -> str:
    return _fmt_path([p for p in loc if isinstance(p, (int, str))])


_TAG_TEXT = {"str": "a name", "list[str]": "a list of names", "float": "a number", "int": "a whole number",
             "list[float]": "a list of numbers", "list[list[float]]": "a matrix (a list of rows)", "ScaledW": "{W: c}",
             "bool": "true or false", "none": "null"}


def _is_tag(part: Any) -> bool:
    """Whether a location part is pydantic's tag of a union member (``literal['V']``, ``float``, ``ScaledW``),
    not a field of the spec."""
    if not isinstance(part, str):
        return False
    return (not part.isidentifier() or part in _TAG_TEXT or part in {"list", "dict"}
            or (part[:1].isupper() and len(part) > 1 and part not in _KNOWN_KEYS))


def _tag_text(tag: str) -> str:
    if tag.startswith("literal["):
        return " or ".join(x.strip() for x in tag[len("literal["):-1].split(","))
    return _TAG_TEXT.get(tag, tag)


def first_error(e: pydantic.ValidationError) -> tuple[str, str]:
    errs = e.errors()
    err = errs[0]
    cause = (err.get("ctx") or {}).get("error")
    if isinstance(cause, ParameterError):  # raised by a component's __post_init__
        loc = _loc(err["loc"])
        return (f"{loc}.{cause.field}" if loc else cause.field), cause.message
    if err.get("type") == "extra_forbidden" and err["loc"]:
        name = str(err["loc"][-1])
        close = difflib.get_close_matches(name, sorted(_KNOWN_KEYS), n=1)
        return _loc(err["loc"]), "unknown key" + (f"; did you mean {close[0]!r}?" if close else "")
    where = list(err["loc"])
    k = next((i for i, part in enumerate(where) if _is_tag(part)), None)
    if k is not None:  # a union (e.g. a number, a list of numbers or 'V'): say what each member wants
        base = where[:k]
        tags = list(dict.fromkeys(str(x["loc"][k]) for x in errs
                                  if list(x["loc"][:k]) == base and len(x["loc"]) > k and _is_tag(x["loc"][k])))
        # the input at the union's location, not inside one member
        got = next((x.get("input") for x in errs if list(x["loc"][:k]) == base and len(x["loc"]) == k + 1),
                   err.get("input"))
        return _loc(base), f"expected {', or '.join(_tag_text(t) for t in tags)}; got {got!r}"
    return _loc(err["loc"]), err["msg"].removeprefix("Value error, ")


def parse_spec(raw: Mapping[str, Any], *, source: str = "<spec>") -> Spec:
    """Validate a raw spec mapping against the schema; errors name ``source`` and the field.

    Components (``type: circle`` and their parameters) are checked when the spec is resolved
    (:func:`sensorsched._internal.resolve.resolve`), which builds them.
    """
    if not isinstance(raw, Mapping):
        raise SpecError("a spec must be a mapping at the top level", source=source)
    bad = check_spec_numbers(raw, Spec)
    if bad is not None:
        raise SpecError(bad[1], source=source, field=bad[0] or None)
    try:
        spec = Spec.model_validate(dict(raw))
    except pydantic.ValidationError as e:
        loc, msg = first_error(e)
        raise SpecError(msg, source=source, field=loc or None) from None
    spec._source = source
    _check_sweep(spec, source)
    _check_sizes(spec, source)
    return spec


#: top-level keys that belong to the whole run, not to one sweep point: a sweep over them cannot work
_WHOLE_RUN = ("name", "description", "notes", "trials", "sweep", "extends", "executor", "workers", "dask_address",
              "on_error")


def _check_sweep(spec: Spec, source: str) -> None:
    """Every sweep key names a per-point setting, and no two keys set the same value (one inside the other)."""
    paths: dict[str, str] = {}
    for key in spec.sweep:
        parts = _key_parts(key, source, f"sweep.{key}")
        if parts and parts[0] in _WHOLE_RUN:
            raise SpecError(f"{parts[0]} applies to the whole run, not to one sweep point; it cannot be swept "
                            f"(set it outside the sweep, or run once per value)", source=source, field=f"sweep.{key}")
        path = _fmt_path(parts)
        for other_key, other in paths.items():
            if path == other:
                raise SpecError(f"{key!r} and {other_key!r} both set {path}; sweep it once", source=source,
                                field=f"sweep.{key}")
            inner, outer = (path, other) if len(path) > len(other) else (other, path)
            if inner.startswith((outer + ".", outer + "[")):
                raise SpecError(f"{key!r} and {other_key!r} overlap: {outer} holds {inner}; sweep one of them",
                                source=source, field=f"sweep.{key}")
        paths[key] = path


def _check_sizes(spec: Spec, source: str) -> None:
    """The sweep grid, the run's trials and its worker processes within the stated limits (:mod:`.limits`)."""
    points = math.prod(len(v) for v in spec.sweep.values())
    if points > MAX_SWEEP_POINTS:
        sizes = " x ".join(str(len(v)) for v in spec.sweep.values())
        raise SpecError(f"the grid has {points:,} sweep points ({sizes} values), above the limit of "
                        f"{MAX_SWEEP_POINTS:,}; sweep fewer values", source=source, field="sweep")
    if points * spec.trials > MAX_TRIALS:
        raise SpecError(f"{points:,} sweep point(s) x {spec.trials:,} trials is {points * spec.trials:,} trials, above "
                        f"the limit of {MAX_TRIALS:,} per run (each is a task, a row of store.sqlite and a record "
                        "of trials.jsonl); run fewer trials or split the sweep over several runs", source=source,
                        field="trials")
    if spec.workers is not None and spec.workers > max_workers():
        raise SpecError(f"{spec.workers:,} worker processes is above the limit of {max_workers()} on this machine "
                        "(4 per core, at least 32)", source=source, field="workers")


def read_raw(path: str | FsPath) -> dict[str, Any]:
    """Read a YAML (safe loader) or TOML spec file into a mapping; one-line errors
    (:mod:`sensorsched._internal.loader` states the limits)."""
    p = FsPath(path)
    try:
        size = p.stat().st_size
        if size > MAX_BYTES:
            raise SpecError(f"is {size:,} bytes, above the limit of {MAX_BYTES:,} for a spec file", source=str(p))
        data = p.read_bytes()
    except IsADirectoryError:
        raise SpecError("is a folder, not a spec file", source=str(p)) from None
    except OSError as e:
        raise SpecError(f"cannot read: {e.strerror}", source=str(p)) from None
    return _parse_text(decode(data, str(p)), str(p), toml=p.suffix == ".toml")


def _parse_text(text: str, source: str, *, toml: bool) -> dict[str, Any]:
    data = load_toml(text, source) if toml else load_yaml(text, source)
    if not isinstance(data, dict):
        raise SpecError("a spec must be a mapping at the top level", source=source)
    return data


def _merge(base: Any, over: Any) -> Any:
    """``over`` on top of ``base``: mappings merge key by key (recursively); anything else replaces."""
    if isinstance(base, dict) and isinstance(over, dict):
        out = dict(base)
        for k, v in over.items():
            out[k] = _merge(base[k], v) if k in base else copy.deepcopy(v)
        return out
    return copy.deepcopy(over)


def _extended(raw: dict[str, Any], source: str, seen: tuple[FsPath, ...] = ()) -> dict[str, Any]:
    """``raw`` composed on the specs it ``extends`` (a file name or a list, relative to ``source``'s
    directory; later ones and then ``raw`` itself win; mappings merge, lists and values replace)."""
    raw = dict(raw)
    ext = raw.pop("extends")
    bases = ext if isinstance(ext, list) else [ext]
    here = FsPath(source).parent if not source.startswith("<") else FsPath.cwd()
    merged: dict[str, Any] = {}
    for k, b in enumerate(bases):
        field = "extends" if not isinstance(ext, list) else f"extends[{k}]"
        if not isinstance(b, str) or not b:
            raise SpecError(f"expected a spec file name (relative to this file), got {b!r}", source=source,
                            field=field)
        path = FsPath(b) if FsPath(b).is_absolute() else here / b
        key = path.resolve()
        if key in seen:
            raise SpecError(f"{b} is already being extended (a cycle of extends)", source=source, field=field)
        try:
            base = read_raw(path)
        except SpecError as e:
            raise SpecError(f"{b}: {e.message}", source=source, field=field) from None
        if "extends" in base:
            base = _extended(base, str(path), (*seen, key))
        merged = _merge(merged, base)
    return _merge(merged, raw)  # type: ignore[no-any-return]


def _absolute_files(raw: dict[str, Any], source: str) -> None:
    """Make the file parameters of the spec's components (fields typed ``pathlib.Path``) absolute, relative
    to the spec file's directory, in place; components the registry does not know are left to resolve."""
    here = FsPath.cwd() if source.startswith("<") else FsPath(source).resolve().parent
    entries: list[tuple[str, Any]] = []
    sc = raw.get("scenario")
    if isinstance(sc, dict):
        entries += [(k, sc.get(k)) for k in ("path", "footprint", "process")]
    if isinstance(raw.get("schedulers"), list):
        entries += [("scheduler", e) for e in raw["schedulers"]]
    files = [(kind, e) for kind, e in entries if isinstance(e, dict) and "type" in e]
    if not files:
        return
    from .registry import get_registry

    reg = get_registry()
    for kind, entry in files:
        try:
            cls = reg.get(kind, str(entry["type"]))
            hints = typing.get_type_hints(cls)
        except Exception:
            continue
        for name, hint in hints.items():
            value = entry.get(name)
            if isinstance(value, str) and _is_file_type(hint) and not FsPath(value).is_absolute():
                entry[name] = str(here / value)


def _is_file_type(hint: Any) -> bool:
    args = typing.get_args(hint) or (hint,)
    return any(isinstance(a, type) and issubclass(a, PurePath) for a in args)


def parse_value(text: str) -> Any:
    """A ``--set`` value: YAML scalar or flow collection (``30``, ``[1, 2]``, ``{type: disk}``), read by the
    safe loader; text that is not YAML is taken as a string, but a value beyond the loader's limits (an
    alias bomb, a key given twice) is an error."""
    try:
        return load_yaml(text, "--set")
    except LimitError:
        raise
    except SpecError:
        return text


def load_spec(
    source: str | FsPath | Mapping[str, Any],
    *,
    overrides: Sequence[str] = (),
    trials: int | None = None,
) -> Spec:
    """Load a spec from a file (YAML or TOML), YAML text, or a mapping; apply ``KEY=VALUE`` overrides.

    A string is a file name unless it holds a newline or a ``:`` followed by a space (then it is YAML
    text). Errors name the file (``<string>``, ``<dict>``) or ``--set`` and the field.
    """
    if isinstance(source, Mapping):
        check_depth(source, "<dict>")
        raw, name = copy.deepcopy(dict(source)), "<dict>"
    elif isinstance(source, str) and ("\n" in source or ": " in source) and not FsPath(source).exists():
        raw, name = _parse_text(source, "<string>", toml=False), "<string>"
    else:
        raw, name = read_raw(source), str(source)
    if "extends" in raw:
        raw = _extended(raw, name)
    applied: dict[str, str] = {}
    for item in overrides:
        if "=" not in item:
            raise SpecError(f"expected KEY=VALUE, got {item!r}", source="--set")
        key, value = item.split("=", 1)
        key, text = key.strip(), item.strip()
        if key == "extends":
            raise SpecError("extends is read before any --set applies: write it in the spec file",
                            source=f"--set {text}")
        try:
            parsed = parse_value(value)
        except SpecError as e:
            raise SpecError(e.message, source=f"--set {text if len(text) <= 60 else text[:57] + '...'}") from None
        apply_override(raw, key, parsed, source=f"--set {text}")
        applied[override_path(key)] = text
        if key.startswith("sweep.") or key == "sweep":
            applied.setdefault("sweep", text)
    if trials is not None:
        raw["trials"] = trials
    _absolute_files(raw, name)
    try:
        spec = parse_spec(raw, source=name)
    except SpecError as e:
        if trials is not None and e.field == "trials":  # the option is the field
            raise SpecError(e.message, source="--trials") from None
        who = blame(applied, e.field)
        if who is None:
            raise
        raise SpecError(e.message, source=who, field=e.field) from None
    spec._overrides = applied
    return spec


def _label_value(v: Any) -> str:
    return json.dumps(v, separators=(",", ":")) if isinstance(v, (dict, list)) else str(v)


def sweep_overrides(spec: Spec) -> list[tuple[str, list[tuple[str, Any]]]]:
    """The sweep grid in order (last key fastest): the label of each point (``points.count=6``, or
    ``base`` without a sweep) and the (key, value) pairs it sets."""
    if not spec.sweep:
        return [("base", [])]
    out = []
    for combo in itertools.product(*spec.sweep.values()):
        settings = list(zip(spec.sweep, combo, strict=True))
        out.append((",".join(f"{k}={_label_value(v)}" for k, v in settings), settings))
    return out


def sweep_values(spec: Spec) -> dict[str, dict[str, Any]]:
    """The value of every swept key at each sweep point, by sweep label (``{}`` without a sweep)."""
    return {label: dict(settings) for label, settings in sweep_overrides(spec)} if spec.sweep else {}


def _component_schema(kind: str, name: str, cls: type, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """The JSON Schema of one registered component as a spec names it: ``type`` and its parameters."""
    try:
        schema = pydantic.TypeAdapter(cls).json_schema()
    except Exception:  # a parameter type JSON Schema cannot express: parameters unchecked by the editor
        schema = {"type": "object"}
    props = {"type": {"const": name, "description": f"the registered {kind} name"}}
    props.update(schema.get("properties", {}))
    props.update(extra or {})
    doc = (cls.__doc__ or "").strip().splitlines()
    out: dict[str, Any] = {"type": "object", "title": f"{kind} {name}", "properties": props, "required": ["type"],
                           "additionalProperties": False}
    if doc:
        out["description"] = doc[0]
    if "$defs" in schema:
        out["$defs"] = schema["$defs"]
    return out


def json_schema(registry: Any | None = None) -> dict[str, Any]:
    """The JSON Schema of spec files (draft 2020-12), for editors' YAML completion: the spec's own keys
    with their types, defaults and units, and each registered component with its parameters."""
    doc = Spec.model_json_schema()
    doc["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    doc["title"] = "sensorsched spec file"
    doc["properties"]["extends"] = {"description": "spec file(s) this one builds on, relative to this file",
                                    "anyOf": [{"type": "string"}, {"type": "array", "items": {"type": "string"}}]}
    if registry is None:
        from .registry import get_registry

        registry = get_registry()
    defs = doc.setdefault("$defs", {})

    def choices(kind: str, extra: dict[str, Any] | None = None) -> dict[str, Any]:
        options = []
        for name in registry.names(kind):
            sch = _component_schema(kind, name, registry.get(kind, name), extra)
            defs.update(sch.pop("$defs", {}))
            ref = f"{kind}-{name}"
            defs[ref] = sch
            options.append({"$ref": f"#/$defs/{ref}"})
        return {"anyOf": options} if options else {"type": "object"}

    sc = defs["ScenarioSpec"]["properties"]
    for kind in ("path", "footprint", "process"):
        sc[kind] = {**{k: v for k, v in sc[kind].items() if k in ("default", "description", "title")}, **choices(kind)}
    sched_extra = {"label": {"type": "string", "description": "the schedule's name in the results (default: type)"},
                   "objectives": {"type": "array", "items": {"type": "string"},
                                  "description": "the objectives this entry plans for (default: the spec's)"}}
    doc["properties"]["schedulers"]["items"] = choices("scheduler", sched_extra)
    # a spec that extends another states only what differs: what is required applies to the whole only
    required = doc.pop("required", [])
    doc["if"] = {"not": {"required": ["extends"]}}
    doc["then"] = {"required": required}
    defs["ScenarioSpec"].pop("required", None)
    return doc
