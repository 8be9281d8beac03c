"""Missions on the Earth: ``sensorsched export`` writes a QGroundControl plan and GeoJSON per schedule.

The plan is read back as QGroundControl's plan format (and MAVSDK's importer) read it, and flown with an
independent computation: geodesic or haversine distances between consecutive waypoints over the speed in
force, summed over the lap.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from pyproj import Geod

from sensorsched import GeoOrigin
from sensorsched._internal.cli import main
from sensorsched._internal.mission import MAV_CMD_DO_CHANGE_SPEED, MAV_CMD_NAV_WAYPOINT, mission_legs, simplify
from sensorsched.profile import VelocityProfile
from sensorsched.trajectory import limit

ROOT = Path(__file__).resolve().parents[2]
GEO_ROUTE = ROOT / "specs/examples/geo-route.yaml"
FIELD = ROOT / "specs/examples/data/field.geojson"
GEOD = Geod(ellps="WGS84")


def haversine(lat1, lon1, lat2, lon2, R=6_371_008.8):
    p1, p2 = math.radians(lat1), math.radians(lat2)
    a = math.sin((p2 - p1) / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(math.radians(lon2 - lon1) / 2) ** 2
    return 2 * R * math.asin(math.sqrt(a))


def fly(plan: dict, distance) -> tuple[float, list[float]]:
    """The lap time of a plan flown waypoint to waypoint at the speed in force, and the speeds used."""
    speed = plan["mission"]["hoverSpeed"]
    t, used, prev = 0.0, [], None
    for item in plan["mission"]["items"]:
        if item["command"] == MAV_CMD_DO_CHANGE_SPEED:
            speed = item["params"][1]
        elif item["command"] == MAV_CMD_NAV_WAYPOINT:
            lat, lon = item["params"][4:6]
            if prev is not None:
                t += distance(*prev, lat, lon) / speed
                used.append(speed)
            prev = (lat, lon)
    return t, used


def geodesic(lat1, lon1, lat2, lon2):
    return GEOD.inv(lon1, lat1, lon2, lat2)[2]


@pytest.fixture(scope="module")
def geo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("geo") / "out"
    assert main(["run", str(GEO_ROUTE), "--out", str(out), "--trials", "2", "--executor", "serial",
                 "--no-progress"]) == 0
    assert main(["export", str(out)]) == 0
    records = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    with open(out / "export" / "index.csv", newline="") as f:
        index = list(csv.DictReader(f))
    return out, records, index


def _route_bbox(eps=1e-9):
    """The route's bounding box from the file's coordinates, grown by ``eps`` degrees (0.1 mm) for the
    rounding of a corner's round trip through the plane."""
    doc = json.loads(FIELD.read_text())
    route = np.array(next(f for f in doc["features"] if f["id"] == "headland-route")["geometry"]["coordinates"])
    return route[:, 0].min() - eps, route[:, 0].max() + eps, route[:, 1].min() - eps, route[:, 1].max() + eps


def test_the_plan_is_a_qgroundcontrol_plan(geo_run):
    out, records, index = geo_run
    assert len(index) == 4 and all(r["plan"] == "mission.plan" and r["note"] == "" for r in index)
    lon_lo, lon_hi, lat_lo, lat_hi = _route_bbox()
    for r in index:
        plan = json.loads((out / "export" / r["directory"] / "mission.plan").read_text())
        assert plan["fileType"] == "Plan" and plan["version"] == 1 and plan["groundStation"] == "QGroundControl"
        assert plan["geoFence"] == {"circles": [], "polygons": [], "version": 2}
        assert plan["rallyPoints"] == {"points": [], "version": 2}
        m = plan["mission"]
        assert m["version"] == 2 and isinstance(m["firmwareType"], int) and isinstance(m["vehicleType"], int)
        assert m["cruiseSpeed"] > 0 and m["hoverSpeed"] > 0
        home = m["plannedHomePosition"]
        assert len(home) == 3 and lat_lo - 1e-3 < home[0] < lat_hi + 1e-3 and lon_lo - 1e-3 < home[1] < lon_hi + 1e-3
        items = m["items"]
        assert [i["doJumpId"] for i in items] == list(range(1, len(items) + 1))
        assert {i["command"] for i in items} == {MAV_CMD_NAV_WAYPOINT, MAV_CMD_DO_CHANGE_SPEED}
        assert items[0]["command"] == MAV_CMD_NAV_WAYPOINT and items[1]["command"] == MAV_CMD_DO_CHANGE_SPEED
        assert items[-1]["command"] == MAV_CMD_NAV_WAYPOINT
        for a, b in zip(items[:-1], items[1:], strict=True):  # a speed change sits between two waypoints
            assert not (a["command"] == b["command"] == MAV_CMD_DO_CHANGE_SPEED)
        for i in items:
            assert i["type"] == "SimpleItem" and i["autoContinue"] is True and len(i["params"]) == 7
            if i["command"] == MAV_CMD_NAV_WAYPOINT:
                assert i["frame"] == 3 and i["AltitudeMode"] == 1  # MAV_FRAME_GLOBAL_RELATIVE_ALT
                lat, lon, alt = i["params"][4:]
                assert lat_lo <= lat <= lat_hi and lon_lo <= lon <= lon_hi  # within the route's bounding box
                assert alt == i["Altitude"] == 15.0
            else:
                assert i["frame"] == 2 and i["params"][0] == 1 and i["params"][1] > 0  # ground speed, m/s
        wps = [i for i in items if i["command"] == MAV_CMD_NAV_WAYPOINT]
        assert wps[0]["params"][4:6] == wps[-1]["params"][4:6]  # one closed lap


def test_flown_at_the_listed_speeds_the_plan_takes_the_cycle_time(geo_run):
    out, records, index = geo_run
    for r in index:
        rec = next(x for x in records if x["trial"] == int(r["trial"]))
        sched = next(s for s in rec["schedules"] if s["scheduler"] == r["scheduler"])
        assert sched["trajectory"] is not None  # a_max: the vehicle flies a trajectory, not the plan
        plan = json.loads((out / "export" / r["directory"] / "mission.plan").read_text())
        for distance, rtol in ((geodesic, 1e-6), (haversine, 1e-2)):
            t, speeds = fly(plan, distance)
            assert t == pytest.approx(sched["cycle_time"], rel=rtol), (r["directory"], distance.__name__)
        assert 0.5 * 0.99 <= min(speeds) and max(speeds) <= 15.0 * (1 + 1e-9)
    # the knockdown schedules slow down and speed up: their plans change speed, at most 4 m/s^2 apart
    kd = [r for r in index if r["scheduler"] == "knockdown"]
    for r in kd:
        plan = json.loads((out / "export" / r["directory"] / "mission.plan").read_text())
        assert sum(i["command"] == MAV_CMD_DO_CHANGE_SPEED for i in plan["mission"]["items"]) > 4


def test_altitude_and_tolerance_options(geo_run, tmp_path, capsys):
    out, _, _ = geo_run
    assert main(["export", str(out), "--out", str(tmp_path / "high"), "--altitude", "30", "--tolerance", "0.1"]) == 0
    default = json.loads(next((out / "export").rglob("knockdown*/mission.plan")).read_text())
    high = json.loads(next((tmp_path / "high").rglob("knockdown*/mission.plan")).read_text())
    alts = {i["params"][6] for i in high["mission"]["items"] if i["command"] == MAV_CMD_NAV_WAYPOINT}
    assert alts == {30.0}
    assert len(high["mission"]["items"]) > len(default["mission"]["items"])  # a finer tolerance: more legs
    for bad in (["--altitude", "0"], ["--altitude", "nan"], ["--tolerance", "-1"]):
        capsys.readouterr()
        assert main(["export", str(out), "--out", str(tmp_path / "x"), *bad]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "must be a positive length" in err


def test_the_geojson_holds_path_points_and_speeds(geo_run):
    out, records, index = geo_run
    doc = json.loads(FIELD.read_text())
    names = [f["properties"]["name"] for f in doc["features"] if f["geometry"]["type"] == "Point"]
    lon_lo, lon_hi, lat_lo, lat_hi = _route_bbox()
    for r in index:
        d = out / "export" / r["directory"]
        gj = json.loads((d / "route.geojson").read_text())
        plan = json.loads((d / "mission.plan").read_text())
        rec = next(x for x in records if x["trial"] == int(r["trial"]))
        assert gj["type"] == "FeatureCollection" and gj["sensorsched"]["frame"].startswith("WGS 84")
        kinds = [f["properties"]["kind"] for f in gj["features"]]
        path = gj["features"][kinds.index("path")]
        coords = np.array(path["geometry"]["coordinates"])
        assert path["geometry"]["type"] == "LineString" and np.array_equal(coords[0], coords[-1])
        assert lon_lo <= coords[:, 0].min() and coords[:, 0].max() <= lon_hi
        assert lat_lo <= coords[:, 1].min() and coords[:, 1].max() <= lat_hi
        wps = [i["params"][4:6] for i in plan["mission"]["items"] if i["command"] == MAV_CMD_NAV_WAYPOINT]
        assert np.allclose(coords[:, ::-1], wps, rtol=0, atol=1e-12)
        # the points, with their index, W, V and the names of the file's Point features
        points = [f for f in gj["features"] if f["properties"]["kind"] == "point"]
        assert [p["properties"]["name"] for p in points] == names
        assert [p["properties"]["W"] for p in points] == pytest.approx(rec["W"])
        assert [p["properties"]["V"] for p in points] == [p["V"] for p in rec["points"]]
        origin = GeoOrigin(**gj["sensorsched"]["origin"])
        for p, rp in zip(points, rec["points"], strict=True):
            lat, lon = origin.to_wgs84(np.array(rp["xy"]))
            assert p["geometry"]["coordinates"] == pytest.approx([float(lon), float(lat)], abs=1e-12)
        # the speeds: one feature per speed command of the plan, in order, covering the lap
        speeds = [f for f in gj["features"] if f["properties"]["kind"] == "speed"]
        commands = [i["params"][1] for i in plan["mission"]["items"] if i["command"] == MAV_CMD_DO_CHANGE_SPEED]
        assert [f["properties"]["speed_mps"] for f in speeds] == commands
        assert speeds[0]["properties"]["theta_start_m"] == 0.0
        assert speeds[-1]["properties"]["theta_end_m"] == pytest.approx(rec["path_length"])
        assert all(a["properties"]["theta_end_m"] == b["properties"]["theta_start_m"]
                   for a, b in zip(speeds[:-1], speeds[1:], strict=True))


def test_without_an_origin_no_plan_and_local_geojson(tmp_path, capsys):
    spec = {"seed": 1, "trials": 1,
            "scenario": {"path": {"type": "polygon", "waypoints": [[0, 0], [200, 0], [200, 120], [0, 120]]},
                         "footprint": {"type": "disk", "radius": 12.0}, "points": {"count": 3, "sampler": "sequential"},
                         "vehicle": {"v_min": 0.5, "v_max": 20.0}},
            "schedulers": [{"type": "constant", "segments": 16}], "objectives": ["trace"],
            "evaluation": {"duration": 200.0, "window": 80.0}, "executor": "serial"}
    f = tmp_path / "spec.yaml"
    f.write_text(yaml.safe_dump(spec))
    out = tmp_path / "out"
    assert main(["run", str(f), "--out", str(out), "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["export", str(out)]) == 0
    console = capsys.readouterr().out
    assert "note: no mission.plan" in console and "scenario.path.origin" in console
    with open(out / "export" / "index.csv", newline="") as fh:
        (row,) = list(csv.DictReader(fh))
    assert row["plan"] == "" and "no mission.plan" in row["note"]
    d = out / "export" / row["directory"]
    assert not (d / "mission.plan").exists()
    gj = json.loads((d / "route.geojson").read_text())
    assert gj["sensorsched"]["origin"] is None and "not WGS 84" in gj["sensorsched"]["frame"]
    path = next(x for x in gj["features"] if x["properties"]["kind"] == "path")
    assert path["geometry"]["coordinates"] == [[0, 0], [200, 0], [200, 120], [0, 120], [0, 0]]  # the corners, m
    # with an origin the same run writes the plan, at the right place
    spec["scenario"]["path"]["origin"] = {"lat": 47.3977, "lon": 8.5456}
    f.write_text(yaml.safe_dump(spec))
    assert main(["run", str(f), "--out", str(tmp_path / "geo"), "--no-progress"]) == 0
    assert main(["export", str(tmp_path / "geo")]) == 0
    plan = json.loads(next((tmp_path / "geo" / "export").rglob("mission.plan")).read_text())
    wps = [i["params"][4:6] for i in plan["mission"]["items"] if i["command"] == MAV_CMD_NAV_WAYPOINT]
    assert wps[0] == pytest.approx([47.3977, 8.5456], abs=1e-12)
    assert geodesic(*wps[0], *wps[1]) == pytest.approx(200.0, rel=1e-9)  # the first edge, due east
    assert GEOD.inv(wps[0][1], wps[0][0], wps[1][1], wps[1][0])[0] == pytest.approx(90.0, abs=1e-6)
    t, _ = fly(plan, geodesic)
    assert t == pytest.approx(640.0 / 20.0, rel=1e-8)


# --- the legs themselves -------------------------------------------------------------------------------------
def _paths(registry):
    return {
        "circle": registry.get("path", "circle")(perimeter=500.0),
        "spline": registry.get("path", "spline")(waypoints=((0, 0), (120, 0), (150, 70), (40, 100), (-30, 40))),
        "polygon": registry.get("path", "polygon")(waypoints=((0, 0), (200, 0), (230, 140), (-20, 100))),
    }


def _fly_legs(legs, times):
    """Where a vehicle flying the legs at their commanded speeds is at ``times`` (s), (K, 2)."""
    tc = np.concatenate([[0.0], np.cumsum(legs.lengths / legs.speed)])
    k = np.clip(np.searchsorted(tc, times, side="right") - 1, 0, legs.speed.size - 1)
    f = (times - tc[k]) / (tc[k + 1] - tc[k])
    return legs.xy[k] + f[:, None] * (legs.xy[k + 1] - legs.xy[k])


def _distance_to_polyline(p, xy):
    best = np.full(len(p), np.inf)
    for a, b in zip(xy[:-1], xy[1:], strict=True):
        ab = b - a
        t = np.clip(((p - a) @ ab) / (ab @ ab), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(p - (a + t[:, None] * ab), axis=1))
    return best


@pytest.mark.parametrize("tolerance", [0.1, 0.5, 2.0])
@pytest.mark.parametrize("flown", ["profile", "trajectory", "s-curve"])
@pytest.mark.parametrize("name", ["circle", "spline", "polygon"])
def test_legs_stay_within_tolerance_of_the_path_and_of_the_schedule(registry, name, flown, tolerance):
    from sensorsched.scurve import jerk_limit
    from sensorsched.trajectory import plan_caps

    path = _paths(registry)[name]
    rng = np.random.default_rng(3)
    profile = VelocityProfile(1.0 / rng.choice([2.0, 5.0, 12.0, 25.0], 40), path.length)
    motion = {"profile": profile, "trajectory": limit(profile, 2.0),
              "s-curve": jerk_limit(*plan_caps(profile), 2.0, 1.0, path.length)}[flown]
    legs = mission_legs(path, motion, tolerance=tolerance)
    T = motion.cycle_time
    assert legs.theta[0] == 0 and legs.theta[-1] == path.length and np.all(np.diff(legs.theta) > 0)
    assert legs.time[0] == 0 and legs.time[-1] == T and legs.command[0]
    # across the track: the whole path within tolerance / 2 of the legs
    dense = path.position(np.linspace(0.0, path.length, 30_001))
    assert _distance_to_polyline(dense, legs.xy).max() <= tolerance / 2 * (1 + 1e-9)
    # and the vehicle flying the legs within tolerance of where the schedule puts it, at every instant
    t = np.linspace(0.0, T, 30_001)[:-1]
    off = np.linalg.norm(_fly_legs(legs, t) - path.position(motion.theta_at(t)), axis=1)
    assert off.max() <= tolerance
    # so the lap takes the cycle time, to within tolerance / 4 over the slowest speed
    assert abs(legs.flown_time - T) <= tolerance / 4 / legs.speed.min()
    assert legs.speed.max() <= 25.0 * (1 + 1e-12)


def test_a_profile_on_a_polygon_is_flown_at_its_speeds_with_commands_where_they_change(registry):
    path = _paths(registry)["polygon"]
    speeds = np.repeat([10.0, 10.0, 3.0, 20.0, 20.0, 20.0, 7.0, 10.0], 5)  # 40 segments, runs of equal speed
    profile = VelocityProfile(1.0 / speeds, path.length)
    legs = mission_legs(path, profile, tolerance=0.5)
    seg = path.length / 40
    corners = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(np.vstack([path._vertices,
                                                                              path._vertices[:1]]), axis=0), axis=1))])
    changes = [j * seg for j in range(1, 40) if speeds[j] != speeds[j - 1]]
    # waypoints: the corners and the speed changes, nothing else (straight legs need no more)
    assert np.allclose(np.sort(np.concatenate([corners, changes])), legs.theta, rtol=0, atol=1e-9)
    # each leg flown at the planned speed of its stretch; commands exactly where the speed changes
    mid = (legs.theta[:-1] + legs.theta[1:]) / 2
    assert np.allclose(legs.speed, speeds[(mid // seg).astype(int)], rtol=1e-12)
    assert np.allclose(legs.theta[:-1][legs.command], [0.0, *changes], atol=1e-9)
    assert legs.flown_time == pytest.approx(profile.cycle_time, rel=1e-12)


def test_accelerating_legs_are_short_in_time(registry):
    path = _paths(registry)["polygon"]
    profile = VelocityProfile(1.0 / np.repeat([20.0, 2.0], 20), path.length)
    a_max, tol = 1.5, 0.5
    traj = limit(profile, a_max)
    legs = mission_legs(path, traj, tolerance=tol)
    eps = 1e-7
    va, vb = traj.speed_at(legs.theta[:-1] + eps), traj.speed_at(legs.theta[1:] - eps)
    acc = (vb**2 - va**2) / (2 * (np.diff(legs.theta) - 2 * eps))  # each leg lies in one stretch
    dt = np.diff(legs.time)
    accelerating = np.abs(acc) > 1e-6
    assert accelerating.sum() > 10 and np.allclose(np.abs(acc[accelerating]), a_max, rtol=1e-6)
    # flown at its mean speed, a leg of tau seconds at acceleration a is off by a tau^2 / 8 <= tol / 4
    assert np.all(a_max * dt[accelerating] ** 2 / 8 <= tol / 4 * (1 + 1e-9))
    # a commanded speed is the leg's mean speed: between the speeds at its ends (straight legs)
    c = legs.command
    assert np.all((np.minimum(va, vb)[c] <= legs.speed[c] * (1 + 1e-12))
                  & (legs.speed[c] <= np.maximum(va, vb)[c] * (1 + 1e-12)))


def test_spacing_caps_the_legs(registry):
    path = _paths(registry)["polygon"]
    profile = VelocityProfile(np.full(8, 1 / 10.0), path.length)
    legs = mission_legs(path, profile, tolerance=0.5, spacing=25.0)
    assert np.diff(legs.theta).max() <= 25.0 + 1e-9
    assert legs.command.sum() == 1 and np.allclose(legs.speed, 10.0)


def test_douglas_peucker_keeps_every_sample_within_tolerance(registry):
    path = _paths(registry)["spline"]
    theta = np.linspace(0.0, path.length, 5001)
    for tol in (0.05, 0.5, 3.0):
        kept = simplify(path, theta, tol)
        assert kept[0] == 0.0 and kept[-1] == path.length and np.all(np.diff(kept) > 0)
        assert _distance_to_polyline(path.position(theta), path.position(kept)).max() <= tol * (1 + 1e-9)
    assert simplify(path, theta, 3.0).size < simplify(path, theta, 0.05).size
