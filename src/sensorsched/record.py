"""The trial record: one line of ``trials.jsonl``, everything needed to re-compute a trial's rows.

This module is the one reader and writer of records, and :class:`TrialRecord` the one model of them:
:func:`trial_record` builds a trial's record from its problem and schedules (validated as it is when
read), :meth:`TrialRecord.line` (or :func:`encode`) writes it as one compact JSON line,
:func:`read_records` reads a file back into :class:`TrialRecord` objects (validated, each error naming
the file's line), and :meth:`TrialRecord.problem` rebuilds the :class:`~sensorsched.problem.Problem` from
the record alone.
:func:`json_schema` is the published JSON Schema (``sensorsched schema record``).

Conventions: units as everywhere (m, s, m/s, W per second); a non-finite number is written as null (for
``bound`` and ``point_peaks`` that means "none" or "infinite"); later schema versions add keys and never
rename or drop one. Schema 1 (the first wave) had no ``schema`` key; schema 2 adds ``schema``, each
schedule's ``bounds`` (objective name -> bound), the vehicle's ``a_max`` (m/s^2, null when unlimited),
the vehicle's ``a_lat`` (m/s^2) and ``j_max`` (m/s^3) beside it (null when unlimited; per vehicle in
``vehicle_limits`` as ``a_max`` is) and, under ``a_lat`` only, its turn caps ``speed_caps`` [[start, end,
cap], ...] (m, m, m/s: the stretches where the speed may not exceed cap, a corner as start = end; per
vehicle in ``vehicle_limits`` likewise), the process's drift ``A`` (N numbers or an N x N matrix per second;
absent for the random walk, A = 0),
``path_lengths`` and each point's ``intervals_by_vehicle`` (one entry per vehicle of a team, the first
equal to ``path_length`` and ``intervals``), each schedule's ``vehicles`` (per vehicle its ``alpha``,
``start`` (m, where it is when the plan begins; a run places it by ``team_start``, below) and ``trajectory``
where it has one) and, for a
schedule that flies a trajectory, ``trajectory`` (knots [[theta, v], ...] over one cycle, v^2 linear in
theta between knots; under a jerk limit ``scurve`` instead: {knots [[t, theta, v, a, jerk], ...] with the
jerk constant between them, and the caps, a_max and j_max the limiter made them below},
:class:`SCurveRecord`) and ``bound_planned`` (the plan's bound without the limits); such a schedule's
``cycle_time`` and ``bound`` are those of the trajectory. ``failures`` (present only when a schedule of
the trial could not be planned or evaluated) lists each failure as {scheduler, plan_objective, stage,
kind, message} (and ``evaluator`` for the evaluate stage); each has a row with an ``error`` in
results.csv. ``runs`` (present only with ``evaluation.faults`` or a closed-loop schedule) lists every
faulty or closed-loop run with what re-computes its rows without the random generator
(:class:`RunRecord`: the lost sample instants and the realised trajectory); a closed-loop schedule has
``policy`` (its tuning). ``team_start`` (top level, present only for a team: ``formation`` or ``arc-offset``)
is the convention by which every run of the trial placed the team from its initial position
(:func:`sensorsched.team.start_positions`); a team record without it was written before the key existed,
when every run was ``arc-offset``.
"""

from __future__ import annotations

import gzip
import json
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import IO, Any, Literal

import numpy as np
import orjson
import pydantic
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from .errors import ResultsError
from .intervals import SensingInterval
from .problem import Point, Problem, Vehicle
from .profile import VelocityProfile
from .schedule import Schedule, VehiclePlan
from .scurve import SCurve
from .team import LEGACY_TEAM_START
from .trajectory import KNOT_TOL, Motion, Trajectory

__all__ = ["SCHEMA_VERSION", "PlannedSchedule", "trial_record", "encode", "TrialRecord", "ScheduleRecord",
           "PointRecord", "FailureRecord", "RunRecord", "SCurveRecord", "read_records", "record_texts",
           "records_source", "parse_record", "json_schema", "jsonable", "pack", "unpack", "RECORD_FILES"]

SCHEMA_VERSION = 2
#: the files a results directory keeps its records in, by the export's ``records`` form (``store``: none,
#: the records are only in ``store.sqlite``)
RECORD_FILES = {"jsonl": "trials.jsonl", "gz": "trials.jsonl.gz"}
#: gzip level of a packed record (level 6 is 12 % smaller than 1 for 1.6 times the time, about 0.1 ms a trial)
PACK_LEVEL = 6


@dataclass(frozen=True, eq=False)
class PlannedSchedule:
    """A schedule of a trial as the record lists it: scheduler ``label``, registered ``plugin`` name,
    planning objective, the schedule, and the time-domain per-point peaks when evaluated."""

    label: str
    plugin: str
    plan_objective: str
    schedule: Schedule
    point_peaks: np.ndarray | None = None


def _num(x: float | None) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def jsonable(x: Any) -> Any:
    """``x`` as plain JSON data: numpy arrays and scalars as numbers, non-finite floats as None,
    mappings with string keys; anything else as its ``str``."""
    if isinstance(x, Mapping):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        return _num(float(x))
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, (str, int, bool)) or x is None:
        return x
    return str(x)


def _list(a: np.ndarray | None) -> list[Any] | None:
    return None if a is None else np.asarray(a).tolist()


def trial_record(*, sweep: str, trial: int, problem: Problem, duration: float, window: float,
                 initial_positions: Sequence[float], initial_covariance: np.ndarray,
                 schedules: Sequence[PlannedSchedule], team_start: str | None = None,
                 series: Sequence[Mapping[str, Any]] = (), runs: Sequence[Mapping[str, Any]] = (),
                 failures: Sequence[Mapping[str, Any]] = ()) -> TrialRecord:
    """The record of one trial (schema :data:`SCHEMA_VERSION`): a :class:`TrialRecord`, validated as every
    reader validates it (a record that would not read back raises ``pydantic.ValidationError``, a
    ValueError); :meth:`TrialRecord.line` is its trials.jsonl line. ``team_start`` (the runs' convention for
    a team, :func:`sensorsched.team.start_positions`) is written for a team only; ``series``, ``runs``
    (JSON data, as :func:`jsonable` makes it) and ``failures`` only when there are any."""
    data = {
        "sweep": sweep,
        "trial": trial,
        "path_length": problem.length,
        "rate": problem.rate,
        "v_min": problem.v_min,
        "v_max": problem.v_max,
        "duration": duration,
        "window": window,
        "initial_positions": [float(t) for t in initial_positions],
        "initial_covariance": np.asarray(initial_covariance).tolist(),
        "W": problem.W.tolist(),
        "points": [
            {"position": _num(p.position), "xy": list(p.xy), "intervals": [[iv.start, iv.end] for iv in p.intervals],
             "V": p.V,
             "intervals_by_vehicle": [[[iv.start, iv.end] for iv in p.intervals_on(v)]
                                      for v in range(problem.team_size)]}
            for p in problem.points
        ],
        "path_lengths": [v.length for v in problem.vehicles],
        **({} if problem.team_size == 1 else {"vehicle_limits": [{"v_min": v.v_min, "v_max": v.v_max, "a_max": v.a_max,
                                                                "a_lat": v.a_lat, "j_max": v.j_max, **_caps(v)}
                                                               for v in problem.vehicles]}),
        "a_max": problem.a_max,
        "a_lat": problem.a_lat,
        "j_max": problem.j_max,
        **_caps(problem.vehicle),
        **({} if problem.A is None else {"A": problem.A.tolist()}),
        **({"team_start": team_start} if problem.team_size > 1 and team_start is not None else {}),
        "schedules": [
            {
                "scheduler": e.label,
                "plugin": e.plugin,
                "plan_objective": e.plan_objective,
                "alpha": e.schedule.alpha.tolist(),
                "dwell": _list(e.schedule.dwell),
                "bound": _num(e.schedule.bounds.get(SCHEMA_1_BOUND)),
                "bounds": {k: _num(v) for k, v in e.schedule.bounds.items()},
                "cycle_time": e.schedule.cycle_time,
                "point_bounds": _list(e.schedule.point_bounds),
                "diagnostics": jsonable(dict(e.schedule.diagnostics)),
                **({"point_peaks": jsonable(e.point_peaks)} if e.point_peaks is not None else {}),
                **_flown(e.schedule),
                "vehicles": [{"alpha": plan.profile.alpha.tolist(), "start": plan.start, **_knots(plan.trajectory)}
                             for plan in e.schedule.plans()],
                **({} if e.schedule.policy is None else {"policy": jsonable(dict(e.schedule.policy.describe()))}),
            }
            for e in schedules
        ],
        "schema": SCHEMA_VERSION,
    }
    for key, items in (("series", series), ("runs", runs), ("failures", failures)):
        if items:
            data[key] = list(items)
    return TrialRecord.model_validate(data)


def _caps(vehicle: Vehicle) -> dict[str, Any]:
    """A vehicle's turn caps as the record keeps them: ``speed_caps`` [[start, end, cap], ...] (m, m, m/s), only
    under a lateral-acceleration limit (so a record without one has the same bytes as before)."""
    if vehicle.a_lat is None:
        return {}
    return {"speed_caps": [list(c) for c in vehicle.speed_caps]}


def _knots(traj: Trajectory | None) -> dict[str, Any]:
    """A flown trajectory as the record keeps it: ``trajectory`` (knots [[theta, v], ...], v^2 linear in
    theta between them) or, under a jerk limit, ``scurve`` (:class:`SCurveRecord`); nothing for none."""
    if traj is None:
        return {}
    if isinstance(traj, SCurve):
        return {"scurve": traj.describe()}
    return {"trajectory": traj.knots()}
#: the objective whose bound a schedule's ``bound`` and ``bound_planned`` keys hold: the first schema's keys,
#: written as they were (the bounds on every objective are under ``bounds``)
SCHEMA_1_BOUND = "spectral-radius"


def _flown(schedule: Schedule) -> dict[str, Any]:
    """The keys of a schedule that flies a trajectory: its knots and the bound of the plan."""
    if schedule.trajectory is None:
        return {}
    return {**_knots(schedule.trajectory), "bound_planned": _num(schedule.bounds_planned.get(SCHEMA_1_BOUND))}


def _plain(x: Any) -> Any:
    # what orjson does not take itself: numpy scalars beyond its own (float16, longdouble, ...)
    if hasattr(x, "item") and hasattr(x, "dtype"):
        return x.item()
    raise TypeError(f"{type(x).__name__} is not JSON serializable")


def encode(record: Mapping[str, Any] | TrialRecord) -> str:
    """One trials.jsonl line (without the newline) of a record (a :class:`TrialRecord`, or its keys as a
    mapping): compact JSON, non-finite numbers as null; numpy scalars and arrays are written as the
    numbers they hold. Raises TypeError on anything else."""
    if isinstance(record, TrialRecord):
        return record.line()
    return orjson.dumps(record, default=_plain, option=orjson.OPT_SERIALIZE_NUMPY).decode()


def pack(text: str) -> bytes:
    """A record's JSON line as the store keeps it: one gzip member of ``text`` and its newline (no time
    stamp, so equal records pack equally); a sequence of them is a valid trials.jsonl.gz."""
    return gzip.compress((text + "\n").encode(), compresslevel=PACK_LEVEL, mtime=0)


def unpack(stored: str | bytes) -> str:
    """The record's JSON text (no newline) from what the store holds: a :func:`pack` member, or the text
    itself (stores written before records were packed)."""
    if isinstance(stored, str):
        return stored
    return gzip.decompress(stored).decode().rstrip("\n")


# --- reading -------------------------------------------------------------------------------------------
class _Model(BaseModel):
    model_config = ConfigDict(extra="allow", frozen=True)


def _inverse_speeds(v: list[float]) -> list[float]:
    """``alpha`` as a record holds it: positive finite inverse speeds (s/m)."""
    a = np.asarray(v, dtype=float)
    bad = ~(np.isfinite(a) & (a > 0))
    if bad.any():
        j = int(np.argmax(bad))
        raise ValueError(f"inverse speed {j} is {v[j]!r}: every inverse speed must be a positive finite number "
                         "of s/m")
    return v


class PointRecord(_Model):
    """A point of a record: arc ``position`` (null off the path), ``xy``, ``intervals`` [[start, end], ...]
    on the first vehicle's path (m) and its noise ``V``."""

    position: float | None
    xy: tuple[float, float] | None = None
    intervals: list[tuple[float, float]]
    V: float = Field(gt=0)
    intervals_by_vehicle: list[list[tuple[float, float]]] | None = None


class SCurveRecord(_Model):
    """The trajectory flown under a jerk limit (a schedule's ``scurve``, instead of ``trajectory``).

    ``knots`` [[t, theta, v, a, jerk], ...] (s, m, m/s, m/s^2, m/s^3) over one cycle, from (0, 0, v0, a0) to
    (T, L, v0, a0): on [t_k, t_{k+1}) the jerk is jerk_k and theta(t) = theta_k + v_k tau + a_k tau^2 / 2 +
    jerk_k tau^3 / 6 with tau = t - t_k, each knot continuing the motion of the one before. ``caps``
    [[start, end, cap], ...] (m, m, m/s), ``a_max`` and ``j_max``: what the limiter made it below (the plan,
    v_max and the turn caps), absent for an S-curve padded after it (:mod:`sensorsched.scurve`)."""

    knots: list[tuple[float, float, float, float, float]] = Field(min_length=2)
    caps: list[tuple[float, float, float]] | None = None
    a_max: float | None = None
    j_max: float | None = None


def _flown_of(trajectory: list[tuple[float, float]] | None, scurve: SCurveRecord | None,
              length: float) -> Trajectory | None:
    if scurve is not None:
        return SCurve.from_record(scurve.model_dump(), length)
    return None if trajectory is None else Trajectory.from_knots(trajectory, length)


class VehicleRecord(_Model):
    """One vehicle of a team's schedule: its ``alpha`` (s/m), ``start`` (m, its arc position when the plan
    begins) and, where it differs from the plan, its ``trajectory`` knots (``scurve`` under a jerk limit)."""

    alpha: list[float] = Field(min_length=1)
    start: float = 0.0
    trajectory: list[tuple[float, float]] | None = None
    scurve: SCurveRecord | None = None

    _alpha = field_validator("alpha")(_inverse_speeds)

    def plan(self, length: float) -> VehiclePlan:
        traj = _flown_of(self.trajectory, self.scurve, length)
        return VehiclePlan(VelocityProfile(np.asarray(self.alpha, dtype=float), length), self.start, traj)


#: the turn caps of a vehicle: [[start, end, cap], ...], m, m, m/s
SpeedCapsField = list[tuple[float, float, float]] | None


def _speed_caps(v: list[tuple[float, float, float]] | None) -> list[tuple[float, float, float]] | None:
    """``speed_caps`` as a record holds them: sorted stretches 0 <= start <= end, caps > 0."""
    if v is None:
        return v
    prev = 0.0
    for k, (a, b, c) in enumerate(v):
        if not (math.isfinite(a) and math.isfinite(b) and prev <= a <= b):
            raise ValueError(f"stretch {k} [{a!r}, {b!r}] is not a sorted stretch of arc (start <= end, after the "
                             "one before)")
        if not (math.isfinite(c) and c > 0):
            raise ValueError(f"stretch {k} has the cap {c!r}: a cap is a positive speed in m/s")
        prev = b
    return v


_SPEED_CAPS_DOC = ("Turn caps of the vehicle (present only under a lateral-acceleration limit): [[start, end, cap], "
                   "...] in m, m, m/s, sorted; on [start, end] the speed may not exceed cap = sqrt(a_lat / kappa) "
                   "(kappa the largest curvature there); a stretch with start = end is a corner, flown as a "
                   "stop-and-turn at v_min; no cap elsewhere. Only caps below v_max are listed.")


class LimitsRecord(_Model):
    """One vehicle's speed limits (m/s), acceleration limit ``a_max`` and lateral-acceleration limit
    ``a_lat`` (m/s^2) and jerk limit ``j_max`` (m/s^3), each null when unlimited, and its turn caps
    ``speed_caps`` (present only under ``a_lat``)."""

    v_min: float = Field(gt=0)
    v_max: float = Field(gt=0)
    a_max: float | None = None
    a_lat: float | None = None
    j_max: float | None = None
    speed_caps: SpeedCapsField = Field(default=None, description=_SPEED_CAPS_DOC)

    _caps = field_validator("speed_caps")(_speed_caps)


class ScheduleRecord(_Model):
    """A schedule of a record (``alpha`` in s/m on equal segments; ``bounds`` by objective, schema 2)."""

    scheduler: str
    plugin: str
    plan_objective: str
    alpha: list[float] = Field(min_length=1)
    dwell: list[int] | None = None
    bound: float | None = None
    bounds: dict[str, float | None] = Field(default_factory=dict)
    cycle_time: float
    point_bounds: list[float | None] | None = None
    diagnostics: dict[str, Any] = Field(default_factory=dict)
    point_peaks: list[float | None] | None = None
    trajectory: list[tuple[float, float]] | None = None
    scurve: SCurveRecord | None = None
    bound_planned: float | None = None
    vehicles: list[VehicleRecord] | None = None
    policy: dict[str, Any] | None = None

    _alpha = field_validator("alpha")(_inverse_speeds)

    def profile(self, length: float) -> VelocityProfile:
        """The planned profile on a path of ``length`` m."""
        return VelocityProfile(np.asarray(self.alpha, dtype=float), length)

    def flown(self, length: float) -> Motion:
        """What the vehicle flies: the recorded trajectory (knots, or an S-curve), else the planned profile."""
        traj = _flown_of(self.trajectory, self.scurve, length)
        return self.profile(length) if traj is None else traj

    def flown_trajectory(self, length: float) -> Trajectory | None:
        """The recorded trajectory (knots, or an S-curve), None when the plan is flown as planned."""
        return _flown_of(self.trajectory, self.scurve, length)

    def schedule(self, length: float, lengths: Sequence[float] | None = None) -> Schedule:
        """The schedule as evaluators take it (the plan and, where recorded, the flown trajectory); a team's
        with one plan per vehicle on paths of ``lengths`` m."""
        traj = _flown_of(self.trajectory, self.scurve, length)
        if self.vehicles is None or len(self.vehicles) == 1:
            return Schedule(profile=self.profile(length), trajectory=traj)
        assert lengths is not None
        plans = [v.plan(L) for v, L in zip(self.vehicles, lengths, strict=True)]
        return Schedule.team(plans)


class RunRecord(_Model):
    """A faulty or closed-loop run: the schedule (``scheduler``, ``plan_objective``), the fault's label
    (empty for none), the initial position (m), the Monte-Carlo ``repeat`` (null for a fault-free
    closed-loop run), the sample instants k (t_k = k / rate) lost while the vehicle saw a point
    (``dropped``; one list per vehicle for a team) and, when the motion differs from the plan, the realised
    ``trajectory`` knots [[distance, v], ...] in unwrapped arc length from the vehicle's start (one list
    per vehicle for a team)."""

    scheduler: str
    plan_objective: str
    fault: str = ""
    initial_position: float
    repeat: int | None = None
    # one vehicle's form first, tried before a team's (a smart union tries both on every knot: 8x slower)
    dropped: list[int] | list[list[int]] = Field(default_factory=list, union_mode="left_to_right")
    trajectory: list[tuple[float, float]] | list[list[tuple[float, float]]] | None = Field(
        default=None, union_mode="left_to_right")
    scurve: (list[tuple[float, float, float, float, float]] | list[list[tuple[float, float, float, float, float]]]
             | None) = Field(default=None, union_mode="left_to_right",
                             description="The realised run of an S-curve (instead of trajectory): "
                             "knots [[t, distance, v, a, jerk], ...] in unwrapped arc length from the start, the "
                             "S-curve law between them (a jump of v and a where the speed factor changes: two "
                             "knots at one instant); one list per vehicle for a team.")

    def run(self, vehicles: int, samples: int) -> Any:
        """The :class:`~sensorsched.evaluate.faulty.Run` this record describes."""
        from .evaluate import Run
        from .faults import stack_dropped

        dropped: list[Any] = [self.dropped] if vehicles == 1 else list(self.dropped)
        if len(dropped) != vehicles or any(not isinstance(d, list) for d in dropped):
            raise ValueError(f"dropped must hold one list of instants per vehicle ({vehicles})")
        if any(not isinstance(k, int) or k < 0 or k >= samples for d in dropped for k in d):
            raise ValueError(f"a dropped instant is outside the run's {samples} sample instants")
        motion: tuple[Trajectory, ...] | None = None
        if self.scurve is not None:
            runs: list[Any] = [self.scurve] if vehicles == 1 else list(self.scurve)
            if len(runs) != vehicles:
                raise ValueError(f"scurve must hold one list of knots per vehicle ({vehicles})")
            motion = tuple(SCurve.from_knots(k, float(np.asarray(k, dtype=float)[-1, 1])) for k in runs)
        elif self.trajectory is not None:
            knots: list[Any] = [self.trajectory] if vehicles == 1 else list(self.trajectory)
            if len(knots) != vehicles:
                raise ValueError(f"trajectory must hold one list of knots per vehicle ({vehicles})")
            motion = tuple(Trajectory.from_knots(k, float(np.asarray(k, dtype=float)[-1, 0])) for k in knots)
        return Run(self.initial_position, stack_dropped(dropped, samples), motion,  # type: ignore[arg-type]
                   self.fault, self.repeat)


class FailureRecord(_Model):
    """A schedule of the trial that could not be planned (``stage`` plan) or evaluated (``evaluate``):
    the scheduler ``label``, its planning objective, the error's class name and one-line message."""

    scheduler: str
    plan_objective: str
    stage: str
    kind: str
    message: str
    evaluator: str | None = None


class TrialRecord(_Model):
    """One trial: its problem, the evaluation's settings and its schedules."""

    sweep: str
    trial: int = Field(ge=0)
    path_length: float = Field(gt=0)
    rate: float = Field(gt=0)
    v_min: float = Field(gt=0)
    v_max: float = Field(gt=0)
    duration: float
    window: float
    initial_positions: list[float]
    initial_covariance: list[float] | list[list[float]] = Field(union_mode="left_to_right")
    W: list[float] | list[list[float]] = Field(union_mode="left_to_right")
    points: list[PointRecord]
    path_lengths: list[float] | None = None
    vehicle_limits: list[LimitsRecord] | None = None
    a_max: float | None = None
    a_lat: float | None = None
    j_max: float | None = None
    speed_caps: SpeedCapsField = Field(default=None, description=_SPEED_CAPS_DOC)
    A: list[float] | list[list[float]] | None = Field(default=None, union_mode="left_to_right")
    team_start: Literal["formation", "arc-offset"] | None = Field(
        default=None, description="a team's runs only: how each run placed the team from its initial position "
        "(formation: the lead vehicle at theta0, the others at the plan's spacing in time; arc-offset: vehicle v "
        "at theta0 + start_v); absent in a team's records written before the key, whose runs were arc-offset")
    schedules: list[ScheduleRecord]
    schema_version: int = Field(default=1, alias="schema")
    series: list[dict[str, Any]] | None = None
    runs: list[RunRecord] = Field(default_factory=list)
    failures: list[FailureRecord] = Field(default_factory=list)

    _caps = field_validator("speed_caps")(_speed_caps)

    @property
    def team_size(self) -> int:
        return len(self.path_lengths) if self.path_lengths else 1

    def line(self) -> str:
        """The record's trials.jsonl line (without the newline): the keys it was given or read with, in the
        schema's order (:func:`encode`). Read back from a line that :func:`trial_record` wrote, a record gives
        that line again (every record of the 31 specs, and of their runs at 59fad92)."""
        return encode(self.model_dump(exclude_unset=True, by_alias=True))

    @model_validator(mode="after")
    def _consistent(self) -> TrialRecord:
        """What the record's readers build from it, checked where it is read: shapes against the number
        of points and vehicles, trajectory knots (finite, positive speeds, arc length rising from 0 to the
        path length), the runs' knots and lost instants. Raises ValueError naming the key."""
        why = _record_problem(self)
        if why is not None:
            raise ValueError(why)
        return self

    @property
    def evaluation_settings(self) -> dict[str, Any]:
        """The evaluation's settings as the trial's rows were computed, by the names evaluators take them:
        ``duration`` and ``window`` (s), ``initial_positions`` (m) and ``team_start``."""
        return {"duration": self.duration, "window": self.window, "initial_positions": tuple(self.initial_positions),
                "team_start": self.team_start_used}

    @property
    def team_start_used(self) -> str:
        """The convention of the trial's runs: ``team_start``, or ``arc-offset`` for a record written before
        the key existed (a single vehicle starts at theta0 under both)."""
        return self.team_start if self.team_start is not None else LEGACY_TEAM_START

    def problem(self) -> Problem:
        """The trial's :class:`~sensorsched.problem.Problem`, rebuilt from the record alone."""
        team = self.team_size > 1

        def ivs(pairs: Sequence[Sequence[float]]) -> tuple[SensingInterval, ...]:
            return tuple(SensingInterval(float(a), float(b)) for a, b in pairs)

        pts = tuple(Point(tuple(p.xy) if p.xy is not None else (0.0, 0.0),  # type: ignore[arg-type]
                          p.position if p.position is not None else math.nan, ivs(p.intervals), float(p.V),
                          tuple(ivs(v) for v in p.intervals_by_vehicle)
                          if team and p.intervals_by_vehicle is not None else None)
                    for p in self.points)
        A = None if self.A is None else np.array(self.A, dtype=float)
        if not team:
            return Problem.of(pts, np.array(self.W, dtype=float), rate=self.rate, length=self.path_length,
                              v_min=self.v_min, v_max=self.v_max, a_max=self.a_max, A=A, a_lat=self.a_lat,
                              j_max=self.j_max, speed_caps=self.speed_caps or ())
        assert self.path_lengths is not None
        limits = self.vehicle_limits or [LimitsRecord(v_min=self.v_min, v_max=self.v_max, a_max=self.a_max,
                                                      a_lat=self.a_lat, j_max=self.j_max,
                                                      speed_caps=self.speed_caps)] * self.team_size
        vehicles = tuple(Vehicle(length=float(L), v_min=lim.v_min, v_max=lim.v_max, a_max=lim.a_max,
                                 a_lat=lim.a_lat, j_max=lim.j_max,
                                 speed_caps=tuple(tuple(float(x) for x in c) for c in lim.speed_caps or ()))  # type: ignore[misc]
                         for L, lim in zip(self.path_lengths, limits, strict=True))
        return Problem(pts, np.array(self.W, dtype=float), float(self.rate), vehicles, A)

    @property
    def P0(self) -> np.ndarray:
        """The initial covariance, (N,) or (N, N)."""
        return np.array(self.initial_covariance, dtype=float)

    def schedule(self, label: str, plan_objective: str) -> ScheduleRecord | None:
        """The schedule of scheduler ``label`` planned for ``plan_objective``, None when absent."""
        return next((s for s in self.schedules if s.scheduler == label and s.plan_objective == plan_objective),
                    None)


def _knots_problem(knots: Sequence[Sequence[float]], length: float | None, where: str) -> str | None:
    """What is wrong with trajectory knots [[theta, v], ...] on a path of ``length`` m (None: a run's
    unwrapped knots, which start at 0 and only rise), or None."""
    k = np.asarray(knots, dtype=float)
    if k.ndim != 2 or k.shape[1] != 2 or k.shape[0] < 2:
        return f"{where}: a trajectory needs at least two knots [theta, v]"
    th, v = k[:, 0], k[:, 1]
    if not (np.all(np.isfinite(k)) and np.all(v > 0)):
        j = int(np.argmax(~np.isfinite(k).all(axis=1) | ~(v > 0)))
        return f"{where}[{j}]: knot {list(knots[j])!r} must be finite with a positive speed (m/s)"
    if np.any(np.diff(th) < 0):
        j = int(np.argmax(np.diff(th) < 0)) + 1
        return f"{where}[{j}]: knot positions must not fall (theta {float(th[j - 1])!r} then {float(th[j])!r} m)"
    end = float(th[-1]) if length is None else float(length)
    if abs(th[0]) > KNOT_TOL * max(end, 1.0) or (length is not None and abs(th[-1] - end) > KNOT_TOL * end):
        return f"{where}: knot positions must rise from 0 to the path length {end!r} m (they go from " \
               f"{float(th[0])!r} to {float(th[-1])!r})"
    return None


def _shape_problem(value: Any, n: int, key: str, *, vector: bool = True, matrix: bool = True) -> str | None:
    a = np.asarray(value, dtype=float)
    if (vector and a.shape == (n,)) or (matrix and a.shape == (n, n)):
        return None
    forms = " or ".join(f for f, ok in ((f"{n} numbers", vector), (f"{n} x {n}", matrix)) if ok)
    return f"{key}: has shape {a.shape} for {n} points (expected {forms})"


def _scurve_problem(data: Any, length: float | None, where: str) -> str | None:
    """Why an S-curve of the record (a schedule's ``scurve``, or a run's knots) cannot be flown, or None."""
    try:
        knots = data.knots if isinstance(data, SCurveRecord) else data
        L = float(np.asarray(knots, dtype=float).reshape(-1, 5)[-1, 1]) if length is None else length
        SCurve.from_record(data.model_dump() if isinstance(data, SCurveRecord) else data, L)
    except (ValueError, IndexError) as e:
        return f"{where}: {e}"
    return None


def _record_problem(rec: TrialRecord) -> str | None:
    """The first inconsistency of a parsed record (see :meth:`TrialRecord._consistent`), or None."""
    n, team = len(rec.points), rec.team_size
    for key, value in (("W", rec.W), ("initial_covariance", rec.initial_covariance), ("A", rec.A)):
        if value is not None:
            try:
                why = _shape_problem(value, n, key)
            except ValueError:  # ragged lists
                why = f"{key}: is not {n} numbers nor an {n} x {n} matrix"
            if why is not None:
                return why
    lengths = list(rec.path_lengths) if rec.path_lengths else [rec.path_length]
    if any(not (math.isfinite(L) and L > 0) for L in lengths):
        return "path_lengths: every path length must be a positive number of m"
    if rec.vehicle_limits is not None and len(rec.vehicle_limits) != team:
        return f"vehicle_limits: holds {len(rec.vehicle_limits)} vehicles for a team of {team}"
    for i, s in enumerate(rec.schedules):
        where = f"schedules[{i}]"
        if s.trajectory is not None:
            why = _knots_problem(s.trajectory, lengths[0], f"{where}.trajectory")
            if why is not None:
                return why
        if s.scurve is not None:
            why = _scurve_problem(s.scurve, lengths[0], f"{where}.scurve")
            if why is not None:
                return why
        if s.vehicles is not None:
            if len(s.vehicles) != team:
                return f"{where}.vehicles: holds {len(s.vehicles)} vehicles for a team of {team}"
            for v, (veh, L) in enumerate(zip(s.vehicles, lengths, strict=True)):
                if veh.trajectory is not None:
                    why = _knots_problem(veh.trajectory, L, f"{where}.vehicles[{v}].trajectory")
                    if why is not None:
                        return why
                if veh.scurve is not None:
                    why = _scurve_problem(veh.scurve, L, f"{where}.vehicles[{v}].scurve")
                    if why is not None:
                        return why
                if not math.isfinite(veh.start):
                    return f"{where}.vehicles[{v}].start: must be a finite arc length in m"
    samples = int(math.floor(rec.duration * rec.rate * (1 + 1e-9) + 1e-9)) + 1 if rec.duration >= 0 else 0
    for r, run in enumerate(rec.runs):
        where = f"runs[{r}]"
        dropped: list[Any] = [run.dropped] if team == 1 else list(run.dropped)
        if len(dropped) != team or any(not isinstance(d, list) for d in dropped):
            return f"{where}.dropped: must hold one list of instants per vehicle ({team})"
        for d in dropped:
            bad = [k for k in d if not isinstance(k, int) or not 0 <= k < samples]
            if bad:
                return f"{where}.dropped: instant {bad[0]!r} is outside the run's {samples} sample instants"
        for key, check in (("trajectory", _knots_problem), ("scurve", _scurve_problem)):
            given = getattr(run, key)
            if given is None:
                continue
            per: list[Any] = [given] if team == 1 else list(given)
            if len(per) != team:
                return f"{where}.{key}: must hold one list of knots per vehicle ({team})"
            for v, kv in enumerate(per):
                why = check(kv, None, f"{where}.{key}" + (f"[{v}]" if team > 1 else ""))
                if why is not None:
                    return why
    return None


def parse_record(line: str, where: str = "trials.jsonl") -> TrialRecord:
    """One record from its JSON line; :class:`ResultsError` naming ``where`` and the first problem."""
    try:
        data = orjson.loads(line)
    except orjson.JSONDecodeError as e:
        raise ResultsError(f"{where}: not valid JSON ({e})") from None
    if not isinstance(data, dict):
        raise ResultsError(f"{where}: a record must be a JSON object, got {type(data).__name__}")
    try:
        return TrialRecord.model_validate(data)
    except pydantic.ValidationError as e:
        raise ResultsError(f"{where}: {first_problem(e)}") from None


def first_problem(e: pydantic.ValidationError) -> str:
    """``KEY: what is wrong`` of the first error a record's validation found (``KEY`` a dotted path)."""
    err = e.errors()[0]
    loc = ".".join(str(x) for x in err["loc"])
    msg = str(err["msg"]).removeprefix("Value error, ")
    return f"{loc}: {msg}" if loc else msg


def records_source(path: str | FsPath) -> FsPath:
    """Where the records of a results directory (or of a named trials.jsonl) are: ``trials.jsonl``, else
    ``trials.jsonl.gz``, else the directory's ``store.sqlite`` (a run exported with ``--records store``).
    Raises :class:`ResultsError` when there is none."""
    p = FsPath(path)
    d, name = (p, "trials.jsonl") if p.is_dir() else (p.parent, p.name)
    for c in [d / name] if name.endswith(".gz") else [d / name, d / f"{name}.gz"]:
        if c.is_file():
            return c
    if _exported_to_store(d / "store.sqlite"):
        return d / "store.sqlite"
    raise ResultsError(f"{d / name}: cannot read (no such file, no trials.jsonl.gz, and no store.sqlite of a run "
                       "exported with --records store)")


def _exported_to_store(db: FsPath) -> bool:
    """Whether ``db`` is the store of a run whose last export kept the records only there."""
    from ._internal.store import records_form

    return records_form(db) == "store"


def record_texts(path: str | FsPath) -> Iterator[tuple[str, str]]:
    """(where, JSON text) of every record of a results directory or records file, in order, streamed:
    ``where`` names the file and line (``trials.jsonl:3``) or the store and the trial."""
    src = records_source(path)
    if src.name == "store.sqlite":
        yield from _store_texts(src)
        return
    try:
        f: IO[str] = gzip.open(src, "rt", encoding="utf-8") if src.suffix == ".gz" else open(src, encoding="utf-8")
    except OSError as e:
        raise ResultsError(f"{src}: cannot read ({e.strerror})") from None
    with f:
        n = 0
        try:
            for n, line in enumerate(f, 1):
                if line.strip():
                    yield f"{src}:{n}", line.rstrip("\r\n")
        except UnicodeDecodeError as e:
            raise ResultsError(f"{src}:{n + 1}: not UTF-8 text ({e.reason}): a damaged file?") from None
        except (OSError, EOFError) as e:  # a damaged or cut gzip file
            raise ResultsError(f"{src}: cannot read ({e})") from None


def _store_texts(db: FsPath) -> Iterator[tuple[str, str]]:
    """The records of a store, in (sweep index, trial) order, within the extent its last export held."""
    from ._internal import store

    try:
        for s, t, rec in store.stored_records(db):
            yield f"{db}: sweep index {s} trial {t}", unpack(rec)
    except store.Error as e:
        raise ResultsError(f"{db}: cannot read the records ({e})") from None
    except (OSError, EOFError, UnicodeDecodeError) as e:
        raise ResultsError(f"{db}: cannot read the records ({e})") from None


def read_records(path: str | FsPath) -> Iterator[TrialRecord]:
    """The records of a results directory, in order, streamed: from ``trials.jsonl``, else
    ``trials.jsonl.gz``, else ``store.sqlite`` (:func:`records_source`); ``path`` is the directory or the
    records file. Blank lines are skipped; errors name the file's line (or the store's trial)."""
    for where, text in record_texts(path):
        yield parse_record(text, where)


def json_schema() -> dict[str, Any]:
    """The JSON Schema of a trials.jsonl record (draft 2020-12), from the reader's models."""
    schema = TrialRecord.model_json_schema(by_alias=True)
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "sensorsched trial record"
    schema["description"] = (f"One line of trials.jsonl, schema version {SCHEMA_VERSION}. Units: m, s, m/s; W per "
                             "second. Non-finite numbers are null. Later versions add keys, never rename or drop.")
    return schema


def schema_text() -> str:
    """:func:`json_schema` as indented JSON text."""
    return json.dumps(json_schema(), indent=2) + "\n"
