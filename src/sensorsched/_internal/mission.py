"""A schedule as a mission on the Earth: waypoints along the flown motion, a QGroundControl plan, GeoJSON.

:func:`mission_legs` turns what the vehicle flies (a piecewise-constant profile or a trajectory with
constant acceleration between knots) on a path into straight legs between waypoints, each flown at one
commanded speed, such that the vehicle flying them is never more than ``tolerance`` m from where the
schedule puts it. The tolerance is spent in three parts:

- *across the track*, half of it: every point of the path lies within ``tolerance / 2`` m of the legs. The
  path is sampled every h <= tolerance / 8 m and the samples are simplified (Douglas-Peucker) to within
  ``tolerance / 2 - h`` m, each kept sample moved to the point of the path farthest from the chord near it
  (so a polyline's corners are waypoints exactly, and no sample is more than 2 h from the next): straight
  edges need no waypoints and curves get as many as they need;
- *speed changes*, a quarter: every place where the flown speed jumps or its acceleration changes is a
  waypoint, and where the speed changes continuously (constant acceleration a) a leg lasts at most
  sqrt(2 tolerance / |a|) s, so flying it at its mean speed strays at most |a| tau^2 / 8 <= ``tolerance / 4``
  m along the track;
- *timing*, a quarter: a leg's natural speed is its length over the time the schedule takes for it, so
  flown at that speed it arrives when the schedule does. Within a stretch of constant acceleration (a
  constant speed is the case a = 0) the previous command is kept while the vehicle stays within
  ``tolerance / 4`` m of its schedule by doing so; a new speed is commanded at every speed change of the
  motion. So the lap takes the cycle time to within ``tolerance / 4`` m over the slowest commanded speed.

:func:`qgc_plan` writes the legs as a QGroundControl plan (JSON, ``fileType`` "Plan", version 1; mission
version 2 of SimpleItems): MAV_CMD_NAV_WAYPOINT (16) at each waypoint, in MAV_FRAME_GLOBAL_RELATIVE_ALT
(3) at a fixed altitude above home, and MAV_CMD_DO_CHANGE_SPEED (178, ground speed) after a waypoint
wherever the commanded speed changes, so it applies to the leg that follows. :func:`route_geojson` writes
the path, the points and the commanded speeds as a GeoJSON FeatureCollection.

A vehicle of a team gets its start in its plan: MAV_CMD_NAV_DELAY (93) right after the first waypoint
(theta = 0 of its path) holds it there until it is due to leave, so that the team flies the schedule's
spacing. The delay is either relative (param1 = ``delay`` s, counted from the vehicle's arrival at its
first waypoint: start the vehicles' missions together while they hover at their first waypoints) or,
with a team start time, absolute (param1 = -1 and params 2-4 the UTC hour, minute and second at which to
leave: the start time plus ``delay``, whenever the vehicle arrived).
"""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ResultsError, SensorschedError
from ..geo import GeoOrigin
from ..interfaces import Path
from ..profile import VelocityProfile
from ..trajectory import Motion, Trajectory

__all__ = ["MissionLegs", "mission_legs", "qgc_plan", "route_geojson", "DEFAULT_ALTITUDE", "DEFAULT_TOLERANCE",
           "MAV_CMD_NAV_WAYPOINT", "MAV_CMD_DO_CHANGE_SPEED", "MAV_CMD_NAV_DELAY"]

#: default flight altitude above home (m): the paper's camera altitude
DEFAULT_ALTITUDE = 15.0
#: default largest deviation (m) of the mission from the path and from the schedule
DEFAULT_TOLERANCE = 0.5

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_DO_CHANGE_SPEED = 178
MAV_CMD_NAV_DELAY = 93
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_AUTOPILOT_PX4 = 12
MAV_TYPE_QUADROTOR = 2
SPEED_TYPE_GROUND = 1
QGC_ALTITUDE_MODE_RELATIVE = 1


@dataclass(frozen=True, eq=False)
class MissionLegs:
    """Waypoints k = 0 .. n over one lap and the n legs between them.

    ``theta`` (n + 1,) arc positions (m) from 0 to L; ``xy`` (n + 1, 2) positions (m; the last equals the
    first); ``time`` (n + 1,) when the schedule passes each (s; 0 .. the cycle time); ``speed`` (n,) the
    speed commanded on each leg (m/s); ``command`` (n,) whether a speed command starts leg k (the first
    always does).
    """

    theta: np.ndarray
    xy: np.ndarray
    time: np.ndarray
    speed: np.ndarray
    command: np.ndarray

    @property
    def lengths(self) -> np.ndarray:
        """Leg lengths (m), straight, (n,)."""
        return np.linalg.norm(np.diff(self.xy, axis=0), axis=1)

    @property
    def flown_time(self) -> float:
        """The lap's time (s) flying every leg at its commanded speed."""
        return float(np.sum(self.lengths / self.speed))


def as_trajectory(motion: Motion) -> Trajectory:
    """A profile as knots (a jump at each segment boundary), a trajectory as itself."""
    if isinstance(motion, Trajectory):
        return motion
    if isinstance(motion, VelocityProfile):
        return Trajectory.from_profile(motion)
    raise TypeError(f"cannot fly a {type(motion).__name__}")


def _stretches(traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Breaks b (m, 0 .. L) between stretches of constant acceleration with a continuous speed, and each
    stretch's acceleration (m/s^2): a new stretch starts wherever the speed jumps or the acceleration
    changes. An S-curve (:class:`~sensorsched.scurve.SCurve`) is cut into its cruises (no acceleration, no
    jerk: a = 0) and the runs of speed changes between them, each with the largest |a| of its knots (the
    acceleration is linear in time between knots); a cruise shorter than a millionth of the path is part of
    the change around it."""
    th, v = traj.theta, traj.v
    if traj.law == "jerk":
        acc_k = np.asarray(traj.acc, dtype=float)  # type: ignore[attr-defined,type-var]
        jerk_k = np.asarray(traj.jerk, dtype=float)  # type: ignore[attr-defined,type-var]
        live = np.flatnonzero(np.diff(th) > 0)
        cruise = (acc_k[live] == 0) & (jerk_k[live] == 0) & (np.diff(th)[live] > 1e-6 * traj.length)
        top = np.maximum(np.abs(acc_k[live]), np.abs(acc_k[live + 1]))
        first = np.concatenate([[True], cruise[1:] != cruise[:-1]])  # where a run of one kind starts
        starts = np.flatnonzero(first)
        ends = np.append(starts[1:], live.size)
        run_acc = np.array([0.0 if cruise[i] else float(np.max(top[i:j])) for i, j in zip(starts, ends, strict=True)])
        return np.append(th[live][starts], traj.length), run_acc
    acc = traj.accelerations()
    live = np.flatnonzero(np.diff(th) > 0)
    prev, k = live[:-1], live[1:]  # consecutive knots that start a stretch of positive length
    jump = np.abs(v[k] - v[prev + 1]) > 1e-12 * np.maximum(v[k], v[prev + 1])
    scale = np.maximum(1.0, np.maximum(np.abs(acc[k]), np.abs(acc[prev])))
    new = k[jump | (np.abs(acc[k] - acc[prev]) > 1e-9 * scale)]
    return np.concatenate([[0.0], th[new], [traj.length]]), np.concatenate([[float(acc[live[0]])], acc[new]])


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    ll = float(ab @ ab)
    if ll == 0.0:
        return np.linalg.norm(p - a, axis=1)
    t = np.clip(((p - a) @ ab) / ll, 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def _farthest(path: Path, lo: float, hi: float, a: np.ndarray, b: np.ndarray) -> float:
    """The arc position in [lo, hi] farthest from the segment a-b (a grid search narrowed 8-fold per round,
    to 1e-11 of the interval): on a polyline path a corner, to rounding."""
    L = float(path.length)
    for _ in range(12):
        grid = np.linspace(lo, hi, 17)
        k = int(np.argmax(_segment_distance(path.position(np.mod(grid, L)), a, b)))
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, 16)]
    return float(grid[k])


def simplify(path: Path, theta: np.ndarray, tol: float) -> np.ndarray:
    """The arc positions among the samples ``theta`` (increasing, m) that Douglas-Peucker keeps at tolerance
    ``tol`` (m), each moved to the farthest point of the path between its neighbouring samples (so a
    polyline's corners are kept exactly). Every sample lies within ``tol`` of the polyline through the
    kept positions; the ends are kept."""
    th = np.array(theta, dtype=float)
    xy = path.position(np.mod(th, path.length))
    n = th.size
    keep = np.zeros(n, dtype=bool)
    keep[[0, n - 1]] = True
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        d = _segment_distance(xy[i + 1 : j], xy[i], xy[j])
        m = int(np.argmax(d))
        if d[m] > tol:
            k = i + 1 + m
            t = _farthest(path, th[k - 1], th[k + 1], xy[i], xy[j])
            if th[k - 1] < t < th[k + 1]:
                th[k], xy[k] = t, path.position(np.array(t % path.length))
            keep[k] = True
            stack.extend([(i, k), (k, j)])
    return th[keep]


def mission_legs(path: Path, motion: Motion, *, tolerance: float = DEFAULT_TOLERANCE,
                 spacing: float | None = None) -> MissionLegs:
    """The waypoints and legs of one lap of ``motion`` on ``path`` (see the module docstring).

    ``spacing`` (m), when given, also caps every leg's length (arc length between its waypoints).
    """
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise SensorschedError(f"export: tolerance must be a positive length in m, got {tolerance}")
    if spacing is not None and not (math.isfinite(spacing) and spacing > 0):
        raise SensorschedError(f"export: spacing must be a positive length in m, got {spacing}")
    traj = as_trajectory(motion)
    L = float(path.length)
    if abs(L - traj.length) > 1e-9 * max(1.0, L):
        raise ResultsError(f"export: the path is {L!r} m long but the schedule was planned for {traj.length!r} m")
    h = min(float(path.resolution), tolerance / 8.0)
    breaks, accs = _stretches(traj)
    T = float(motion.cycle_time)
    thetas: list[np.ndarray] = []
    for r in range(accs.size):
        lo, hi = breaks[r], breaks[r + 1]
        dense = np.linspace(lo, hi, max(2, int(math.ceil((hi - lo) / h)) + 1))
        kept = simplify(path, dense, tolerance / 2.0 - h)
        a = abs(accs[r])
        if a > 0:  # legs short enough in time that flying them at their mean speed strays <= tolerance / 4
            kept = _cut(kept, _times(traj, kept, T), math.sqrt(2.0 * tolerance / a), 1e-12, traj.theta_at)
        if spacing is not None:
            kept = _cut(kept, kept, spacing, 1e-9)
        thetas.append(kept if r == 0 else kept[1:])
    theta = np.concatenate(thetas)
    theta = theta[np.concatenate([[True], np.diff(theta) > 0])]
    theta[-1] = L
    xy = path.position(np.mod(theta, L))
    xy[-1] = xy[0]
    time = _times(traj, theta, T)
    chord = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    dt = np.diff(time)
    if np.any(chord <= 0) or np.any(dt <= 0):
        k = int(np.argmin(np.minimum(chord, dt)))
        raise SensorschedError(f"export: waypoints {k} and {k + 1} (theta {theta[k]:.6g} and {theta[k + 1]:.6g} m) "
                               "coincide; the path is too small for the tolerance")
    natural = chord / dt
    starts = set(np.searchsorted(theta, breaks[:-1]).tolist())  # legs that begin a stretch
    speed = np.empty_like(natural)
    command = np.zeros(natural.size, dtype=bool)
    drift = 0.0  # commanded minus scheduled time at the current waypoint, s
    for k in range(natural.size):
        if k not in starts:
            held = drift + chord[k] / speed[k - 1] - dt[k]
            if abs(held) * natural[k] <= tolerance / 4.0:
                speed[k], drift = speed[k - 1], held
                continue
        speed[k], command[k] = natural[k], True
    return MissionLegs(theta, xy, time, speed, command)


def _cut(kept: np.ndarray, x: np.ndarray, step: float, slack: float,
         to_arc: Callable[[np.ndarray], np.ndarray] | None = None) -> np.ndarray:
    """``kept`` (arcs, m) with leg k cut into the fewest equal parts of ``x`` (the arc or time at each of
    ``kept``) no longer than ``step``; ``to_arc`` turns cuts in time into arcs (kept within the leg)."""
    pieces = [kept[:1]]
    for k in range(kept.size - 1):
        m = int(math.ceil((x[k + 1] - x[k]) / step - slack))
        if m > 1:
            cuts = x[k] + (x[k + 1] - x[k]) * np.arange(1, m) / m
            pieces.append(cuts if to_arc is None else np.clip(to_arc(cuts), kept[k], kept[k + 1]))
        pieces.append(kept[k + 1 : k + 2])
    return np.concatenate(pieces)


def _times(traj: Trajectory, theta: np.ndarray, T: float) -> np.ndarray:
    t = np.asarray(traj.time_at(np.minimum(theta, np.nextafter(traj.length, 0.0))), dtype=float)
    return np.where(theta >= traj.length, T, t)


# --- QGroundControl ---------------------------------------------------------------------------------------
def _waypoint(seq: int, lat: float, lon: float, altitude: float) -> dict[str, Any]:
    return {"AMSLAltAboveTerrain": None, "Altitude": altitude, "AltitudeMode": QGC_ALTITUDE_MODE_RELATIVE,
            "autoContinue": True, "command": MAV_CMD_NAV_WAYPOINT, "doJumpId": seq,
            "frame": MAV_FRAME_GLOBAL_RELATIVE_ALT,
            # hold 0 s, acceptance radius 0 (the autopilot's default), pass through, yaw unchanged (NaN)
            "params": [0, 0, 0, None, lat, lon, altitude], "type": "SimpleItem"}


def _speed(seq: int, speed: float) -> dict[str, Any]:
    return {"autoContinue": True, "command": MAV_CMD_DO_CHANGE_SPEED, "doJumpId": seq, "frame": MAV_FRAME_MISSION,
            # speed type ground speed, speed m/s, throttle unchanged (-1), absolute
            "params": [SPEED_TYPE_GROUND, speed, -1, 0, 0, 0, 0], "type": "SimpleItem"}


def _delay(seq: int, delay: float, start_time: dt.datetime | None) -> dict[str, Any]:
    if start_time is None:  # relative: delay s after reaching the item; time of day ignored (-1)
        params: list[float] = [delay, -1, -1, -1, 0, 0, 0]
    else:  # absolute: leave at the UTC time of day start_time + delay
        at = start_time.astimezone(dt.UTC) + dt.timedelta(seconds=delay)
        params = [-1, at.hour, at.minute, at.second + at.microsecond / 1e6, 0, 0, 0]
    return {"autoContinue": True, "command": MAV_CMD_NAV_DELAY, "doJumpId": seq, "frame": MAV_FRAME_MISSION,
            "params": params, "type": "SimpleItem"}


def qgc_plan(legs: MissionLegs, origin: GeoOrigin, *, altitude: float = DEFAULT_ALTITUDE,
             delay: float | None = None, start_time: dt.datetime | None = None) -> dict[str, Any]:
    """The QGroundControl plan (a JSON mapping) of ``legs`` placed on the Earth by ``origin``, at
    ``altitude`` m above home; home is planned at the origin.

    ``delay`` (s, >= 0): a vehicle of a team waits at its first waypoint, a MAV_CMD_NAV_DELAY item after
    it (see the module docstring): relative without ``start_time``, else until ``start_time`` (an aware
    datetime; a naive one is taken as UTC) plus ``delay``. None (a single vehicle): no delay item.
    """
    if not (math.isfinite(altitude) and altitude > 0):
        raise SensorschedError(f"export: altitude must be a positive height in m above home, got {altitude}")
    if delay is not None and not (math.isfinite(delay) and delay >= 0):
        raise SensorschedError(f"export: a start delay must be a time >= 0 in s, got {delay}")
    if start_time is not None and start_time.tzinfo is None:
        start_time = start_time.replace(tzinfo=dt.UTC)
    lat, lon = origin.to_wgs84(legs.xy)
    items: list[dict[str, Any]] = []
    for k in range(legs.theta.size):
        items.append(_waypoint(len(items) + 1, float(lat[k]), float(lon[k]), altitude))
        if k == 0 and delay is not None:
            items.append(_delay(len(items) + 1, float(delay), start_time))
        if k < legs.speed.size and legs.command[k]:
            items.append(_speed(len(items) + 1, float(legs.speed[k])))
    first = float(legs.speed[0])
    return {
        "fileType": "Plan",
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "groundStation": "QGroundControl",
        "mission": {
            "cruiseSpeed": first,
            "firmwareType": MAV_AUTOPILOT_PX4,
            "globalPlanAltitudeMode": QGC_ALTITUDE_MODE_RELATIVE,
            "hoverSpeed": first,
            "items": items,
            "plannedHomePosition": [origin.lat, origin.lon, 0],
            "vehicleType": MAV_TYPE_QUADROTOR,
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }


# --- GeoJSON ----------------------------------------------------------------------------------------------
def _coords(xy: np.ndarray, origin: GeoOrigin | None) -> list[list[float]]:
    if origin is None:
        return [[float(x), float(y)] for x, y in np.asarray(xy).reshape(-1, 2)]
    lat, lon = origin.to_wgs84(np.asarray(xy).reshape(-1, 2))
    return [[float(a), float(b)] for a, b in zip(lon, lat, strict=True)]


def route_geojson(legs: MissionLegs, origin: GeoOrigin | None, points: Sequence[Mapping[str, Any]],
                  meta: Mapping[str, Any]) -> dict[str, Any]:
    """A FeatureCollection of the path (a closed LineString through the waypoints, ``kind: path``), the
    points (Point features, ``kind: point``, with the properties given in ``points`` and their ``xy``
    position) and the speeds (``kind: speed``: one LineString per run of legs flown at one commanded
    speed, with ``speed_mps``, the run's arc and time span and the schedule's mean speed there).

    Coordinates are WGS 84 longitude, latitude with an ``origin``; without one they are the local plane's
    metres (x east, y north), which no GeoJSON reader takes for WGS 84 unless told: the top-level member
    ``sensorsched.frame`` says which.
    """
    feats: list[dict[str, Any]] = [{
        "type": "Feature",
        "properties": {"kind": "path", "length_m": float(legs.theta[-1])},
        "geometry": {"type": "LineString", "coordinates": _coords(legs.xy, origin)},
    }]
    for p in points:
        props = {"kind": "point", **{k: v for k, v in p.items() if k != "xy"}}
        where = _coords(np.asarray(p["xy"], dtype=float), origin)[0]
        feats.append({"type": "Feature", "properties": props, "geometry": {"type": "Point", "coordinates": where}})
    runs = np.append(np.flatnonzero(legs.command), legs.speed.size)
    for a, b in zip(runs[:-1], runs[1:], strict=True):
        th0, th1, t0, t1 = (float(legs.theta[a]), float(legs.theta[b]), float(legs.time[a]), float(legs.time[b]))
        feats.append({"type": "Feature",
                      "properties": {"kind": "speed", "speed_mps": float(legs.speed[a]), "theta_start_m": th0,
                                     "theta_end_m": th1, "t_start_s": t0, "t_end_s": t1,
                                     "mean_speed_mps": (th1 - th0) / (t1 - t0)},
                      "geometry": {"type": "LineString", "coordinates": _coords(legs.xy[a : b + 1], origin)}})
    frame = ("WGS 84 longitude, latitude (degrees)" if origin is not None
             else "local metres: x east, y north of an unspecified origin (not WGS 84)")
    return {"type": "FeatureCollection",
            "sensorsched": {"frame": frame, "origin": None if origin is None else origin.as_dict(), **meta},
            "features": feats}
