"""Export planned schedules as inputs a flight controller can follow: a speed profile and timed waypoints.

For every trial and schedule of a results directory, :func:`export_results` writes

``speed_profile.csv``
    One row per segment j of the piecewise-constant profile: ``segment``, ``theta_start_m``,
    ``theta_end_m`` (arc length, m), ``speed_mps`` (m/s) and ``alpha_spm`` (inverse speed, s/m).
``waypoints.csv``
    One cycle as timed waypoints from theta = 0 at t = 0: ``t_s`` (s), ``theta_m`` (m), ``x_m``,
    ``y_m`` (m), ``heading_rad`` (direction of travel, radians counter-clockwise from +x) and
    ``speed_mps``, the speed to fly from this waypoint to the next. Waypoints sit on every segment
    boundary and, in between, no further apart than ``spacing`` m (default: the path's resolution), so
    the straight legs between them follow a curved path closely. The last row is the return to
    theta = 0 at t = T (``theta_m`` = L) and carries the first segment's speed for the next lap.
``route.geojson``
    The path, the points (index, ``W``, ``V``, arc ``position_m``, ``name`` where the path gave one) and
    the commanded speeds of the mission below as a GeoJSON FeatureCollection: WGS 84 when the path lies on
    the Earth, else the local plane's metres (:func:`sensorsched._internal.mission.route_geojson`).
``mission.plan``
    Only when the path lies on the Earth (``scenario.path.origin``, or a path with its own origin such as
    ``geojson``): one lap of what the vehicle flies (the trajectory when one was flown, else the planned
    profile) as a QGroundControl plan, waypoints with speed-change commands, ``altitude`` m above home
    (:mod:`sensorsched._internal.mission`). Without an origin it is skipped, and ``index.csv`` says so.

Unlike the two CSV files, which list the planned profile, the mission and the GeoJSON speeds follow the
flown motion, within ``tolerance`` m of the path and of the schedule.

The path is rebuilt from ``DIR/spec.resolved.yaml`` (the resolved spec under ``spec``) with the same
registered components, one per sweep point. Files go to ``OUT/<sweep>/trial-<trial>/<scheduler>--<plan
objective>/``, with ``OUT/index.csv`` listing them (default OUT: ``DIR/export``). Floats are written
with ``repr`` so they read back exactly.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ResultsError, SensorschedError
from ..interfaces import Path
from ..profile import VelocityProfile
from ..record import ScheduleRecord, TrialRecord, read_records
from .limits import MAX_EXPORT_ROWS
from .mission import DEFAULT_ALTITUDE, DEFAULT_TOLERANCE, mission_legs, qgc_plan, route_geojson
from .results import clean_temporaries, format_cell, read_resolved, write_atomic

if TYPE_CHECKING:
    from .resolve import SweepPoint

__all__ = ["SPEED_COLUMNS", "WAYPOINT_COLUMNS", "Exported", "speed_profile_rows", "waypoint_rows",
           "write_schedule", "export_results"]

SPEED_COLUMNS = ["segment", "theta_start_m", "theta_end_m", "speed_mps", "alpha_spm"]
WAYPOINT_COLUMNS = ["t_s", "theta_m", "x_m", "y_m", "heading_rad", "speed_mps"]


#: why a schedule has no mission.plan when its path does not lie on the Earth
NO_ORIGIN = "no mission.plan: the path has no origin on the Earth (set scenario.path.origin: {lat, lon})"


@dataclass(frozen=True)
class Exported:
    """One exported schedule: where it came from, the directory holding its files, its QGroundControl
    plan (None when the path has no origin on the Earth) and a note on what was left out."""

    sweep: str
    trial: int
    scheduler: str
    plan_objective: str
    cycle_time: float
    directory: FsPath
    plan: FsPath | None = None
    note: str = ""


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


def waypoint_rows(path: Path, profile: VelocityProfile, spacing: float | None = None) -> list[dict[str, Any]]:
    """The rows of ``waypoints.csv`` for one cycle of ``profile`` on ``path`` (see the module docstring)."""
    if abs(path.length - profile.length) > 1e-9 * max(1.0, path.length):
        raise ResultsError(f"export: the path is {path.length!r} m long but the schedule was planned for "
                           f"{profile.length!r} m")
    theta, seg_of = waypoint_thetas(profile, float(spacing if spacing is not None else path.resolution))
    J, L, seg = profile.segments, profile.length, profile.segment_length
    j = np.minimum(np.floor(theta / seg).astype(np.int64), J - 1)
    t = profile.boundary_times[j] + (theta - j * seg) * profile.alpha[j]
    t[-1] = profile.cycle_time
    xy = path.position(np.mod(theta, L))
    heading = path.heading(np.mod(theta, L))
    speed = 1.0 / profile.alpha[seg_of]
    return [
        {"t_s": float(t[k]), "theta_m": float(theta[k]), "x_m": float(xy[k, 0]), "y_m": float(xy[k, 1]),
         "heading_rad": float(heading[k]), "speed_mps": float(speed[k])}
        for k in range(theta.size)
    ]


def _csv(rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([format_cell(r[c]) for c in columns])
    return buf.getvalue()


def write_schedule(directory: str | FsPath, path: Path, profile: VelocityProfile,
                   spacing: float | None = None) -> tuple[FsPath, FsPath]:
    """Write ``speed_profile.csv`` and ``waypoints.csv`` for one schedule into ``directory``."""
    d = FsPath(directory)
    _mkdir(d)
    clean_temporaries(d)
    sp, wp = d / "speed_profile.csv", d / "waypoints.csv"
    write_atomic(sp, _csv(speed_profile_rows(profile), SPEED_COLUMNS))
    write_atomic(wp, _csv(waypoint_rows(path, profile, spacing), WAYPOINT_COLUMNS))
    return sp, wp


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._=+-]+", "_", text).strip("_") or "_"


def _slugs(names: Sequence[str]) -> dict[str, str]:
    """A folder name for each of ``names``: its :func:`_slug`, and where two names share one (``a,b`` and
    ``a;b``), each of those followed by a short hash of the name, so that no export replaces another."""
    plain: dict[str, list[str]] = {}
    for n in dict.fromkeys(names):
        plain.setdefault(_slug(n), []).append(n)
    out = {}
    for slug, group in plain.items():
        for n in group:
            out[n] = slug if len(group) == 1 else f"{slug}-{hashlib.sha256(n.encode()).hexdigest()[:8]}"
    return out


def _mkdir(d: FsPath) -> None:
    """Create a folder of the export; a file in the way or a file-system error is one line."""
    try:
        d.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise ResultsError(f"{d}: is a file, not a folder; give export another --out folder") from None
    except OSError as e:
        raise ResultsError(f"{d}: cannot create the folder ({e.strerror or e})") from None


def _points_by_sweep(spec_doc: dict[str, Any], source: str) -> dict[str, SweepPoint]:
    from .resolve import resolve
    from .spec import parse_spec

    return {p.label: p for p in resolve(parse_spec(spec_doc, source=source)).points}


def _geo_files(d: FsPath, point: SweepPoint, rec: TrialRecord, s: ScheduleRecord, *, spacing: float | None,
               altitude: float, tolerance: float) -> FsPath | None:
    """Write ``route.geojson`` and, with an origin, ``mission.plan`` of one schedule; the plan's file or None."""
    legs = mission_legs(point.path, s.flown(rec.path_length), tolerance=tolerance, spacing=spacing)
    W = np.asarray(rec.W, dtype=float)
    w = np.diag(W) if W.ndim == 2 else W
    pois = point.path.points_of_interest() if point.spec.scenario.points.from_path else ()
    points = [{"index": i, "W": float(w[i]), "V": p.V, "position_m": p.position, "xy": p.xy,
               **({"name": pois[i].name} if i < len(pois) and pois[i].name is not None else {})}
              for i, p in enumerate(rec.points)]
    meta = {"sweep": rec.sweep, "trial": rec.trial, "scheduler": s.scheduler, "plan_objective": s.plan_objective,
            "cycle_time_s": s.cycle_time, "tolerance_m": tolerance}
    write_atomic(d / "route.geojson", json.dumps(route_geojson(legs, point.origin, points, meta)) + "\n")
    if point.origin is None:
        return None
    plan = d / "mission.plan"
    write_atomic(plan, json.dumps(qgc_plan(legs, point.origin, altitude=altitude), indent=4) + "\n")
    return plan


def _read(results_dir: FsPath) -> tuple[dict[str, Any], list[TrialRecord]]:
    from ..record import records_source

    spec_file = results_dir / "spec.resolved.yaml"
    missing = None if spec_file.exists() else spec_file.name  # the spec first, as before the records had forms
    if missing is None:
        try:
            records_source(results_dir)
        except ResultsError:
            missing = "trials.jsonl"
    if missing:
        raise ResultsError(f"{results_dir}: no {missing} (is this a finished sensorsched run directory? "
                           "rerun the same command to finish and export it)")
    doc = read_resolved(results_dir)
    if not isinstance(doc.get("spec"), dict):
        raise ResultsError(f"{spec_file}: holds no resolved spec under 'spec'")
    return doc["spec"], list(read_records(results_dir))


def export_results(results_dir: str | FsPath, out: str | FsPath | None = None, spacing: float | None = None, *,
                   altitude: float = DEFAULT_ALTITUDE, tolerance: float = DEFAULT_TOLERANCE) -> list[Exported]:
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

    Returns
    -------
    One :class:`Exported` per schedule, in trial order; ``OUT/index.csv`` lists the same.
    """
    for name, value in (("altitude", altitude), ("tolerance", tolerance)) + ((("spacing", spacing),) if spacing
                                                                                 is not None else ()):
        if not (math.isfinite(value) and value > 0):
            raise SensorschedError(f"export: {name} must be a positive length in m, got {value}")
    rd = FsPath(results_dir)
    if not rd.is_dir():
        raise ResultsError(f"{rd}: no such results directory")
    spec_doc, records = _read(rd)
    points = _points_by_sweep(spec_doc, str(rd / "spec.resolved.yaml"))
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
            d = dest / sweeps[sweep] / f"trial-{rec.trial:04d}" / names[f"{s.scheduler}--{s.plan_objective}"]
            write_schedule(d, point.path, profile, spacing)
            plan = _geo_files(d, point, rec, s, spacing=spacing, altitude=altitude, tolerance=tolerance)
            done.append(Exported(sweep, rec.trial, s.scheduler, s.plan_objective, profile.cycle_time, d, plan,
                                 "" if plan is not None else NO_ORIGIN))
    index = [{"sweep": e.sweep, "trial": e.trial, "scheduler": e.scheduler,
              "plan_objective": e.plan_objective, "cycle_time_s": e.cycle_time,
              "directory": str(e.directory.relative_to(dest)),
              "plan": "" if e.plan is None else e.plan.name, "note": e.note} for e in done]
    _mkdir(dest)
    columns = ["sweep", "trial", "scheduler", "plan_objective", "cycle_time_s", "directory", "plan", "note"]
    write_atomic(dest / "index.csv", _csv(index, columns))
    return done
