"""Export planned schedules as inputs a flight controller can follow: a speed profile and timed waypoints.

For every trial and schedule of a results directory, :func:`export_results` writes

``speed_profile.csv``
    One row per segment j of the planned piecewise-constant profile: ``segment``, ``theta_start_m``,
    ``theta_end_m`` (arc length, m), ``speed_mps`` (m/s) and ``alpha_spm`` (inverse speed, s/m).
``waypoints.csv``
    One cycle of what the vehicle flies (the trajectory when one was flown, else the planned profile) as
    timed waypoints from theta = 0 at t = 0: ``t_s`` (s), ``theta_m`` (m), ``x_m``, ``y_m`` (m),
    ``heading_rad`` (direction of travel, radians counter-clockwise from +x), ``speed_mps``, the mean
    speed to fly from this waypoint to the next (arc over time), then the plan's own ``planned_t_s`` and
    ``planned_speed_mps`` (the planned profile's time and segment speed there) and ``v_mps``, the flown
    speed at the waypoint. Waypoints sit on every segment boundary and every knot of a flown trajectory
    and, in between, no further apart than ``spacing`` m (default: the path's resolution), so the straight
    legs between them follow a curved path closely and the speed varies uniformly along each. The last
    row is the return to theta = 0 at t = T (``theta_m`` = L) and carries the first leg's speeds for the
    next lap. Without a trajectory the flown columns equal the planned ones.
``route.geojson``
    The path, the points (index, ``W``, ``V``, arc ``position_m``, ``name`` where the path gave one) and
    the commanded speeds of the mission below as a GeoJSON FeatureCollection: WGS 84 when the path lies on
    the Earth, else the local plane's metres (:func:`sensorsched._internal.mission.route_geojson`).
``mission.plan``
    Only when the path lies on the Earth (``scenario.path.origin``, or a path with its own origin such as
    ``geojson``): one lap of what the vehicle flies as a QGroundControl plan, waypoints with speed-change
    commands, ``altitude`` m above home (:mod:`sensorsched._internal.mission`). Without an origin it is
    skipped, and ``index.csv`` says so.

The mission and the GeoJSON speeds follow the flown motion within ``tolerance`` m of the path and of the
schedule.

A team's schedule gets, besides these files of its first vehicle (as for one vehicle), one folder
``vehicle-<v>/`` per vehicle with the same four files for that vehicle on its own path, and a team index
``team.csv``: per vehicle its ``directory`` and ``plan``, ``start_m`` (where the schedule has it at the
team's t = 0, m along its path), ``delay_s`` (when, in the team's time, it leaves its theta = 0: the time
it takes from ``start_m`` to the end of its lap; 0 for a vehicle starting at theta = 0), its flown
``cycle_time_s`` and ``planned_cycle_time_s``. Each vehicle's mission starts at its theta = 0 and holds
there for ``delay_s`` (a MAV_CMD_NAV_DELAY item: relative, or with ``start_time`` until that UTC time
plus the delay); from the last departure on, the team flies the schedule's spacing.

The path is rebuilt from ``DIR/spec.resolved.yaml`` (the resolved spec under ``spec``, resolved once through
:class:`~.rundir.RunDirectory`) with the same registered components, one per sweep point. Files go to
``OUT/<sweep>/trial-<trial>/<scheduler>--<plan objective>/``, with ``OUT/index.csv`` listing them (default
OUT: ``DIR/export``): ``cycle_time_s`` is the flown lap's time (the first vehicle's), ``planned_cycle_time_s``
the planned profile's, ``vehicles`` the team's size and ``team`` the team index (empty for one vehicle).
Floats are written with ``repr`` so they read back exactly.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ResultsError, SensorschedError
from ..interfaces import Path
from ..profile import VelocityProfile
from ..record import ScheduleRecord, TrialRecord
from ..trajectory import Motion, Trajectory
from .limits import MAX_EXPORT_ROWS
from .mission import DEFAULT_ALTITUDE, DEFAULT_TOLERANCE, mission_legs, qgc_plan, route_geojson
from .report.figures import slug
from .results import clean_temporaries, rows_to_csv, write_atomic
from .rundir import RECORDS, RESOLVED, RunDirectory

if TYPE_CHECKING:
    from .resolve import SweepPoint

__all__ = ["SPEED_COLUMNS", "WAYPOINT_COLUMNS", "INDEX_COLUMNS", "TEAM_COLUMNS", "Exported", "speed_profile_rows",
           "waypoint_rows", "write_schedule", "export_results", "start_delay"]

SPEED_COLUMNS = ["segment", "theta_start_m", "theta_end_m", "speed_mps", "alpha_spm"]
WAYPOINT_COLUMNS = ["t_s", "theta_m", "x_m", "y_m", "heading_rad", "speed_mps", "planned_t_s", "planned_speed_mps",
                    "v_mps"]
INDEX_COLUMNS = ["sweep", "trial", "scheduler", "plan_objective", "cycle_time_s", "directory", "plan", "note",
                 "planned_cycle_time_s", "vehicles", "team"]
TEAM_COLUMNS = ["vehicle", "directory", "plan", "start_m", "delay_s", "cycle_time_s", "planned_cycle_time_s",
                "path_length_m"]


#: why a schedule has no mission.plan when its path does not lie on the Earth
NO_ORIGIN = "no mission.plan: the path has no origin on the Earth (set scenario.path.origin: {lat, lon})"


@dataclass(frozen=True)
class Exported:
    """One exported schedule: where it came from, the directory holding its files, its flown and planned
    cycle times (s; the first vehicle's), its QGroundControl plan (None when the path has no origin on the
    Earth), a note on what was left out and, for a team, its vehicles' plans (one per vehicle, None
    without an origin) and its team index."""

    sweep: str
    trial: int
    scheduler: str
    plan_objective: str
    cycle_time: float
    directory: FsPath
    plan: FsPath | None = None
    note: str = ""
    planned_cycle_time: float = math.nan
    vehicle_plans: tuple[FsPath | None, ...] = ()
    team: FsPath | None = None


def speed_profile_rows(profile: VelocityProfile) -> list[dict[str, Any]]:
    """The J rows of ``speed_profile.csv``: segment index, its arc range (m), speed (m/s), alpha (s/m)."""
    seg = profile.segment_length
    J = profile.segments
    return [
        {"segment": j, "theta_start_m": j * seg,
         "theta_end_m": profile.length if j == J - 1 else (j + 1) * seg,
         "speed_mps": float(1.0 / profile.alpha[j]), "alpha_spm": float(profile.alpha[j])}
        for j in range(J)
    ]


def waypoint_thetas(profile: VelocityProfile, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Arc positions of the waypoints over one cycle, 0 .. L inclusive, and the segment of each (the one
    flown from it; the last, at L, gets segment 0). Every boundary jL/J is a waypoint; ``spacing`` (m)
    caps the distance between consecutive waypoints."""
    if not (math.isfinite(spacing) and spacing > 0):
        raise SensorschedError(f"export: spacing must be a positive length in m, got {spacing}")
    J, seg = profile.segments, profile.segment_length
    per = max(1, int(math.ceil(min(seg / spacing, 1e18) - 1e-9)))
    check_export_rows(J * per + 1, spacing)
    j = np.repeat(np.arange(J), per)
    frac = np.tile(np.arange(per) / per, J)
    theta = (j + frac) * seg
    return np.append(theta, profile.length), np.append(j, 0)


def check_export_rows(rows: float, spacing: float) -> None:
    """Refuse a waypoint table longer than :data:`~.limits.MAX_EXPORT_ROWS` rows, with the estimate."""
    if rows > MAX_EXPORT_ROWS:
        raise SensorschedError(f"--spacing: {spacing:g} m between waypoints gives about {rows:.3g} waypoints per "
                               f"schedule, above the limit of {MAX_EXPORT_ROWS:,}; give a larger --spacing")


def waypoint_rows(path: Path, profile: VelocityProfile, spacing: float | None = None,
                  flown: Motion | None = None) -> list[dict[str, Any]]:
    """The rows of ``waypoints.csv`` for one cycle of ``flown`` (default: the planned ``profile``) on
    ``path`` (see the module docstring)."""
    if abs(path.length - profile.length) > 1e-9 * max(1.0, path.length):
        raise ResultsError(f"export: the path is {path.length!r} m long but the schedule was planned for "
                           f"{profile.length!r} m")
    theta, seg_of = waypoint_thetas(profile, float(spacing if spacing is not None else path.resolution))
    J, L, seg = profile.segments, profile.length, profile.segment_length
    traj = flown if isinstance(flown, Trajectory) else None
    if traj is not None:  # the knots too, so that the speed varies uniformly between waypoints
        extra = traj.theta[(traj.theta > 0) & (traj.theta < L)]
        near = np.abs(extra[:, None] - theta[None, :]).min(axis=1) <= 1e-9 * L if extra.size else extra
        theta = np.union1d(theta, extra[~near.astype(bool)]) if extra.size else theta
        check_export_rows(theta.size, float(spacing if spacing is not None else path.resolution))
        seg_of = np.minimum(np.floor(theta / seg).astype(np.int64), J - 1)
        seg_of[-1] = 0
    j = np.minimum(np.floor(theta / seg).astype(np.int64), J - 1)
    t = profile.boundary_times[j] + (theta - j * seg) * profile.alpha[j]
    t[-1] = profile.cycle_time
    xy = path.position(np.mod(theta, L))
    heading = path.heading(np.mod(theta, L))
    speed = 1.0 / profile.alpha[seg_of]
    if traj is None:
        t_f, speed_f, v_f = t, speed, speed
    else:
        t_f = np.asarray(traj.time_at(np.mod(theta, L)), dtype=float)
        t_f[0], t_f[-1] = 0.0, traj.cycle_time
        speed_f = np.empty_like(theta)
        speed_f[:-1] = np.diff(theta) / np.diff(t_f)
        speed_f[-1] = speed_f[0]
        v_f = np.asarray(traj.speed_at(np.mod(theta, L)), dtype=float)
    return [
        {"t_s": float(t_f[k]), "theta_m": float(theta[k]), "x_m": float(xy[k, 0]), "y_m": float(xy[k, 1]),
         "heading_rad": float(heading[k]), "speed_mps": float(speed_f[k]), "planned_t_s": float(t[k]),
         "planned_speed_mps": float(speed[k]), "v_mps": float(v_f[k])}
        for k in range(theta.size)
    ]


def write_schedule(directory: str | FsPath, path: Path, profile: VelocityProfile,
                   spacing: float | None = None, flown: Motion | None = None) -> tuple[FsPath, FsPath]:
    """Write ``speed_profile.csv`` (the plan) and ``waypoints.csv`` (``flown``, default the plan) for one
    schedule into ``directory``."""
    d = FsPath(directory)
    _mkdir(d)
    clean_temporaries(d)
    sp, wp = d / "speed_profile.csv", d / "waypoints.csv"
    write_atomic(sp, rows_to_csv(speed_profile_rows(profile), SPEED_COLUMNS))
    write_atomic(wp, rows_to_csv(waypoint_rows(path, profile, spacing, flown), WAYPOINT_COLUMNS))
    return sp, wp


def _slugs(names: Sequence[str]) -> dict[str, str]:
    """A folder name for each of ``names``: its :func:`~.report.figures.slug`, and where two names share one
    (``a,b`` and ``a;b``), each of those followed by a short hash of the name, so that no export replaces
    another."""
    plain = {n: slug(n) for n in names}
    shared = Counter(plain.values())
    return {n: s if shared[s] == 1 else f"{s}-{hashlib.sha256(n.encode()).hexdigest()[:8]}" for n, s in plain.items()}


def _mkdir(d: FsPath) -> None:
    """Create a folder of the export; a file in the way or a file-system error is one line."""
    try:
        d.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise ResultsError(f"{d}: is a file, not a folder; give export another --out folder") from None
    except OSError as e:
        raise ResultsError(f"{d}: cannot create the folder ({e.strerror or e})") from None


def _vehicle_files(d: FsPath, path: Path, origin: Any, profile: VelocityProfile, motion: Motion,
                   points: list[dict[str, Any]], meta: dict[str, Any], *, spacing: float | None, altitude: float,
                   tolerance: float, delay: float | None = None,
                   start_time: dt.datetime | None = None) -> FsPath | None:
    """Write one vehicle's files into ``d``: :func:`write_schedule`, ``route.geojson`` and, with an origin,
    ``mission.plan`` of its motion; returns the plan or None."""
    write_schedule(d, path, profile, spacing, motion)
    legs = mission_legs(path, motion, tolerance=tolerance, spacing=spacing)
    write_atomic(d / "route.geojson", json.dumps(route_geojson(legs, origin, points, meta)) + "\n")
    if origin is None:
        return None
    plan = d / "mission.plan"
    write_atomic(plan, json.dumps(qgc_plan(legs, origin, altitude=altitude, delay=delay, start_time=start_time),
                                  indent=4) + "\n")
    return plan


def _points(point: SweepPoint, rec: TrialRecord, on_path: bool = True) -> list[dict[str, Any]]:
    """The points of a trial as the route's GeoJSON lists them (``position_m`` on the first vehicle's path)."""
    W = np.asarray(rec.W, dtype=float)
    w = np.diag(W) if W.ndim == 2 else W
    pois = point.path.points_of_interest() if point.settings.scenario.points.from_path else ()
    return [{"index": i, "W": float(w[i]), "V": p.V, **({"position_m": p.position} if on_path else {}), "xy": p.xy,
             **({"name": pois[i].name} if i < len(pois) and pois[i].name is not None else {})}
            for i, p in enumerate(rec.points)]


def start_delay(motion: Motion, start: float) -> float:
    """When a vehicle that is at arc ``start`` (m) at the team's t = 0 leaves its theta = 0 (s): the time
    from ``start`` to the end of its lap, 0 when it starts at theta = 0."""
    L = float(motion.length)
    s = float(np.mod(start, L))
    t0 = float(np.asarray(motion.time_at(s)))
    return 0.0 if s == 0.0 or t0 <= 0.0 else float(motion.cycle_time) - t0


def _team(d: FsPath, dest: FsPath, point: SweepPoint, rec: TrialRecord, s: ScheduleRecord, meta: dict[str, Any],
          *, spacing: float | None, altitude: float, tolerance: float,
          start_time: dt.datetime | None) -> tuple[tuple[FsPath | None, ...], FsPath]:
    """The files of every vehicle of a team's schedule in ``d/vehicle-<v>/`` and the team index ``d/team.csv``."""
    assert s.vehicles is not None
    lengths = rec.path_lengths or [rec.path_length] * len(s.vehicles)
    rows, plans = [], []
    for v, (vr, L) in enumerate(zip(s.vehicles, lengths, strict=True)):
        path = point.fleet[v].path if point.fleet else point.path
        plan = vr.plan(float(L))
        motion = plan.flown
        delay = start_delay(motion, plan.start)
        dv = d / f"vehicle-{v}"
        mission = _vehicle_files(dv, path, point.origin, plan.profile, motion, _points(point, rec, on_path=v == 0),
                                 {**meta, "vehicle": v, "start_m": plan.start, "delay_s": delay,
                                  "cycle_time_s": motion.cycle_time}, spacing=spacing, altitude=altitude,
                                 tolerance=tolerance, delay=delay, start_time=start_time)
        plans.append(mission)
        rows.append({"vehicle": v, "directory": str(dv.relative_to(dest)), "plan": "" if mission is None
                     else mission.name, "start_m": plan.start, "delay_s": delay, "cycle_time_s": motion.cycle_time,
                     "planned_cycle_time_s": plan.profile.cycle_time, "path_length_m": float(L)})
    write_atomic(d / "team.csv", rows_to_csv(rows, TEAM_COLUMNS))
    return tuple(plans), d / "team.csv"


def _open(results_dir: FsPath) -> RunDirectory:
    """The results folder with its resolved spec and records, refused when a file the run read has changed."""
    run = RunDirectory.open(results_dir, needs=(RESOLVED, RECORDS))  # the spec first, as before records had forms
    run.require_spec()
    changed = run.changed_inputs()
    if changed:  # the route would be rebuilt from another file than the one flown
        raise ResultsError(f"{results_dir}: {changed[0]}; the export rebuilds the path from it, so restore the file "
                           "or run again")
    return run


def export_results(results_dir: str | FsPath, out: str | FsPath | None = None, spacing: float | None = None, *,
                   altitude: float = DEFAULT_ALTITUDE, tolerance: float = DEFAULT_TOLERANCE,
                   start_time: dt.datetime | None = None) -> list[Exported]:
    """Export every schedule of every trial in ``results_dir`` (see the module docstring).

    Parameters
    ----------
    results_dir
        A directory written by ``sensorsched run``.
    out
        Where to write; default ``results_dir/export``.
    spacing
        Largest distance (m) between consecutive waypoints; default the path's resolution for
        ``waypoints.csv`` and no limit but ``tolerance`` for the mission.
    altitude
        Height of the mission above home (m); default 15.
    tolerance
        Largest distance (m) of the mission's legs from the path, and of the vehicle flying them from
        where the schedule puts it; default 0.5.
    start_time
        The team's start (a datetime; naive is UTC): each vehicle's mission of a team then holds at its
        first waypoint until this time plus its delay; default None, a relative delay.

    Returns
    -------
    One :class:`Exported` per schedule, in trial order; ``OUT/index.csv`` lists the same.
    """
    for name, value in (("altitude", altitude), ("tolerance", tolerance), ("spacing", spacing)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise SensorschedError(f"export: {name} must be a positive length in m, got {value}")
    rd = FsPath(results_dir)
    run = _open(rd)
    records = run.records
    points = run.points()
    dest = FsPath(out) if out is not None else rd / "export"
    if dest.exists() and not dest.is_dir():
        raise ResultsError(f"{dest}: is a file, not a folder; give export another --out folder")
    if spacing is not None:  # every waypoint table within the limit before anything is written
        for rec in records:
            for s in rec.schedules:
                seg = rec.path_length / max(len(s.alpha), 1)
                check_export_rows(len(s.alpha) * math.ceil(min(seg / spacing, 1e18) - 1e-9) + 1, spacing)
    sweeps = _slugs([rec.sweep for rec in records])
    names = _slugs([f"{s.scheduler}--{s.plan_objective}" for rec in records for s in rec.schedules])
    done: list[Exported] = []
    for rec in records:
        sweep = rec.sweep
        if sweep not in points:
            raise ResultsError(f"{rd}: trial {rec.trial} is of sweep point {sweep!r}, not in the spec")
        point = points[sweep]
        for s in rec.schedules:
            profile = s.profile(rec.path_length)
            motion = s.flown(rec.path_length)
            d = dest / sweeps[sweep] / f"trial-{rec.trial:04d}" / names[f"{s.scheduler}--{s.plan_objective}"]
            meta = {"sweep": rec.sweep, "trial": rec.trial, "scheduler": s.scheduler,
                    "plan_objective": s.plan_objective, "cycle_time_s": s.cycle_time, "tolerance_m": tolerance}
            plan = _vehicle_files(d, point.path, point.origin, profile, motion, _points(point, rec), meta,
                                  spacing=spacing, altitude=altitude, tolerance=tolerance)
            vehicle_plans: tuple[FsPath | None, ...] = ()
            team = None
            if s.vehicles is not None and len(s.vehicles) > 1:
                vehicle_plans, team = _team(d, dest, point, rec, s, meta, spacing=spacing, altitude=altitude,
                                            tolerance=tolerance, start_time=start_time)
            done.append(Exported(sweep, rec.trial, s.scheduler, s.plan_objective, motion.cycle_time, d, plan,
                                 "" if plan is not None else NO_ORIGIN, profile.cycle_time, vehicle_plans, team))
    index = [{"sweep": e.sweep, "trial": e.trial, "scheduler": e.scheduler,
              "plan_objective": e.plan_objective, "cycle_time_s": e.cycle_time,
              "directory": str(e.directory.relative_to(dest)),
              "plan": "" if e.plan is None else e.plan.name, "note": e.note,
              "planned_cycle_time_s": e.planned_cycle_time, "vehicles": max(len(e.vehicle_plans), 1),
              "team": "" if e.team is None else str(e.team.relative_to(dest))} for e in done]
    _mkdir(dest)
    write_atomic(dest / "index.csv", rows_to_csv(index, INDEX_COLUMNS))
    return done
