"""``sensorsched export`` of what is flown: one mission per vehicle of a team with its start, a team index,
and ``index.csv`` / ``waypoints.csv`` on the flown trajectory with the planned values beside it.

Checked against independent computations: the start delay by quadrature of 1 / v along the recorded
trajectory, the team's spacing by flying each vehicle's mission clock against the schedule's positions, and
the plans read back by MAVSDK's own QGroundControl importer (a MAVSDK autopilot and ground station on
localhost, no vehicle).
"""

from __future__ import annotations

import csv
import json
import socket
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from sensorsched._internal.cli import main
from sensorsched._internal.export import INDEX_COLUMNS, WAYPOINT_COLUMNS
from sensorsched._internal.mission import MAV_CMD_DO_CHANGE_SPEED, MAV_CMD_NAV_DELAY, MAV_CMD_NAV_WAYPOINT
from sensorsched.record import read_records
from sensorsched.trajectory import Trajectory

ROOT = Path(__file__).resolve().parents[2]
GEO_ROUTE = ROOT / "specs/examples/geo-route.yaml"

#: the columns of index.csv and waypoints.csv before the flown/planned split: kept first, in order
OLD_INDEX = ["sweep", "trial", "scheduler", "plan_objective", "cycle_time_s", "directory", "plan", "note"]
OLD_WAYPOINTS = ["t_s", "theta_m", "x_m", "y_m", "heading_rad", "speed_mps"]

TEAM_SPEC = """
name: team-export
seed: 5
trials: 1
scenario:
  path: {type: circle, perimeter: 400.0, origin: {lat: 47.3769, lon: 8.5417}}
  footprint: {type: camera-rectangle, along: 30.0, across: 17.32}
  points: {count: 5, sampler: sequential}
  sensor: {rate: 1.0, V: 10.0}
  vehicle: {v_min: 0.5, v_max: 20.0, a_max: 2.0}
  team: {count: 3}
schedulers:
  - {type: constant, segments: 80}
  - {type: knockdown, segments: 80}
objectives: [spectral-radius]
evaluation: {duration: 300.0, window: 100.0}
executor: serial
"""


def _csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def team_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("team")
    spec = d / "spec.yaml"
    spec.write_text(TEAM_SPEC)
    out = d / "out"
    assert main(["run", str(spec), "--out", str(out), "--no-progress"]) == 0
    assert main(["export", str(out)]) == 0
    return out, list(read_records(out)), _csv(out / "export" / "index.csv")


def test_the_index_keeps_its_columns_and_adds_the_planned_ones(team_run):
    out, records, index = team_run
    with open(out / "export" / "index.csv", newline="") as f:
        header = next(csv.reader(f))
    assert header[: len(OLD_INDEX)] == OLD_INDEX and header == INDEX_COLUMNS
    assert {"planned_cycle_time_s", "vehicles", "team"} <= set(header)
    for r in index:
        s = records[0].schedule(r["scheduler"], r["plan_objective"])
        assert int(r["vehicles"]) == 3 and r["team"].endswith("team.csv")
        assert float(r["cycle_time_s"]) == pytest.approx(s.cycle_time, rel=1e-12)  # the flown lap
        assert float(r["planned_cycle_time_s"]) == pytest.approx(s.profile(400.0).cycle_time, rel=1e-12)
        assert float(r["cycle_time_s"]) >= float(r["planned_cycle_time_s"]) * (1 - 1e-12)


def _time_to(traj: Trajectory, theta: float) -> float:
    """Time from theta = 0 to ``theta`` along the knots: quadrature of 1 / v (not the class's closed form)."""
    knots = np.append(traj.theta[(traj.theta > 0) & (traj.theta < theta)], theta)
    total, a = 0.0, 0.0
    for b in knots:
        if b > a:
            total += quad(lambda x: 1.0 / float(traj.speed_at(x)), a, b, epsabs=1e-12, epsrel=1e-12, limit=200)[0]
        a = b
    return total


def test_every_vehicle_has_a_mission_with_its_start(team_run):
    out, records, index = team_run
    rec = records[0]
    for r in index:
        s = rec.schedule(r["scheduler"], r["plan_objective"])
        team = _csv(out / "export" / r["team"])
        assert [int(t["vehicle"]) for t in team] == [0, 1, 2]
        starts = []
        for t, vr in zip(team, s.vehicles, strict=True):
            plan_of = vr.plan(400.0)
            traj = plan_of.flown if isinstance(plan_of.flown, Trajectory) else Trajectory.from_profile(plan_of.flown)
            assert float(t["start_m"]) == vr.start
            T = traj.cycle_time
            want = 0.0 if vr.start == 0 else T - _time_to(traj, vr.start)
            assert float(t["delay_s"]) == pytest.approx(want, abs=1e-7)
            assert float(t["cycle_time_s"]) == pytest.approx(T, rel=1e-12)
            plan = json.loads((out / "export" / t["directory"] / t["plan"]).read_text())
            items = plan["mission"]["items"]
            assert items[0]["command"] == MAV_CMD_NAV_WAYPOINT
            assert items[1]["command"] == MAV_CMD_NAV_DELAY and items[1]["params"][:4] == [float(t["delay_s"]), -1,
                                                                                              -1, -1]
            assert sum(i["command"] == MAV_CMD_NAV_DELAY for i in items) == 1
            assert items[2]["command"] == MAV_CMD_DO_CHANGE_SPEED
            starts.append((float(t["delay_s"]), traj, vr.start))
        # flying each mission clock (leave theta = 0 at the delay) puts every vehicle where the schedule does
        # once the last has left
        t_team = max(d for d, _, _ in starts) + np.linspace(0.0, 60.0, 241)
        for delay, traj, start in starts:
            mission = traj.theta_at(t_team - delay)
            schedule = traj.positions(np.array([start]), t_team)[0]
            gap = np.abs(np.angle(np.exp(2j * np.pi * (mission - schedule) / 400.0))) * 400.0 / (2 * np.pi)
            assert gap.max() < 1e-6


def test_waypoints_follow_the_flown_trajectory_with_the_plan_beside(team_run):
    out, records, index = team_run
    rec = records[0]
    kd = next(r for r in index if r["scheduler"] == "knockdown")
    s = rec.schedule(kd["scheduler"], kd["plan_objective"])
    traj = s.flown(400.0)
    profile = s.profile(400.0)
    assert isinstance(traj, Trajectory)
    rows = _csv(out / "export" / kd["directory"] / "waypoints.csv")
    assert list(rows[0])[: len(OLD_WAYPOINTS)] == OLD_WAYPOINTS and list(rows[0]) == WAYPOINT_COLUMNS
    col = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
    th, t = col["theta_m"], col["t_s"]
    assert t[0] == 0 and t[-1] == pytest.approx(traj.cycle_time, rel=1e-12)
    assert col["planned_t_s"][-1] == pytest.approx(profile.cycle_time, rel=1e-12)
    assert t[-1] > col["planned_t_s"][-1]  # braking costs time
    # every knot is a waypoint, so the speed is linear in time between waypoints: theta(t) from the rows'
    # speeds at their ends matches the trajectory
    inner = traj.theta[(traj.theta > 0) & (traj.theta < 400.0)]
    assert all(np.isclose(th, k, rtol=0, atol=1e-9 * 400).any() for k in inner)
    q = np.random.default_rng(3).uniform(0, traj.cycle_time, 400)
    k = np.clip(np.searchsorted(t, q, side="right") - 1, 0, t.size - 2)
    tau = q - t[k]
    dur = t[k + 1] - t[k]
    v_end = 2 * (th[k + 1] - th[k]) / dur - col["v_mps"][k]  # the speed arriving at the next waypoint
    pos = th[k] + tau * col["v_mps"][k] + 0.5 * (v_end - col["v_mps"][k]) / dur * tau ** 2
    np.testing.assert_allclose(pos, traj.theta_at(q), atol=1e-7)
    assert np.allclose(np.diff(th) / np.diff(t), col["speed_mps"][:-1], rtol=1e-9)
    assert np.all(col["planned_speed_mps"] <= 20.0 * (1 + 1e-12)) and np.all(col["v_mps"] <= 20.0 * (1 + 1e-9))


def test_an_unlimited_single_vehicle_export_has_equal_flown_and_planned_columns(tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text(TEAM_SPEC.replace("a_max: 2.0", "a_max: null").replace("team: {count: 3}", "team: {count: 1}"))
    out = tmp_path / "out"
    assert main(["run", str(spec), "--out", str(out), "--no-progress"]) == 0
    assert main(["export", str(out)]) == 0
    for r in _csv(out / "export" / "index.csv"):
        assert r["cycle_time_s"] == r["planned_cycle_time_s"] and r["vehicles"] == "1" and r["team"] == ""
        rows = _csv(out / "export" / r["directory"] / "waypoints.csv")
        assert all(w["t_s"] == w["planned_t_s"] and w["speed_mps"] == w["planned_speed_mps"] == w["v_mps"]
                   for w in rows)
        plan = json.loads((out / "export" / r["directory"] / "mission.plan").read_text())
        assert MAV_CMD_NAV_DELAY not in {i["command"] for i in plan["mission"]["items"]}
        assert not (out / "export" / r["directory"] / "vehicle-0").exists()


def test_a_start_time_makes_the_delays_absolute(team_run, tmp_path):
    out, _, index = team_run
    dest = tmp_path / "abs"
    assert main(["export", str(out), "--out", str(dest), "--start-time", "2025-06-01T09:30:00Z"]) == 0
    r = index[0]
    for t in _csv(dest / r["team"]):
        plan = json.loads((dest / t["directory"] / "mission.plan").read_text())
        p = plan["mission"]["items"][1]["params"]
        leave = 9 * 3600 + 30 * 60 + float(t["delay_s"])
        assert p[0] == -1 and p[1] == int(leave // 3600) and p[2] == int(leave % 3600 // 60)
        assert p[3] == pytest.approx(leave % 60, abs=1e-6)
    assert main(["export", str(out), "--out", str(dest), "--start-time", "half past nine"]) == 2


def test_the_field_route_index_gives_the_flown_cycle_time(tmp_path):
    """The geo-route example: knockdown plans 92.684 s but flies 93.800 s under a_max = 4 m/s^2."""
    out = tmp_path / "geo"
    assert main(["run", str(GEO_ROUTE), "--out", str(out), "--trials", "1", "--executor", "serial",
                 "--no-progress"]) == 0
    assert main(["export", str(out)]) == 0
    kd = next(r for r in _csv(out / "export" / "index.csv") if r["scheduler"] == "knockdown")
    assert float(kd["planned_cycle_time_s"]) == pytest.approx(92.684, abs=5e-4)
    assert float(kd["cycle_time_s"]) == pytest.approx(93.800, abs=5e-4)
    rows = _csv(out / "export" / kd["directory"] / "waypoints.csv")
    assert float(rows[-1]["t_s"]) == pytest.approx(93.800, abs=5e-4)


# --- MAVSDK -------------------------------------------------------------------------------------------
def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def mavsdk_mission_raw():
    """MAVSDK's mission_raw plugin of a ground station that sees a MAVSDK autopilot component over UDP on
    localhost (no vehicle, no simulator)."""
    mavsdk = pytest.importorskip("mavsdk", reason="MAVSDK's Python wheel is not installed (pip install mavsdk)")
    if not hasattr(mavsdk, "Mavsdk") or not hasattr(mavsdk, "Configuration"):
        pytest.skip("the installed mavsdk is the gRPC wrapper (mavsdk < 4); this test uses the native binding")
    try:
        from mavsdk.plugins.mission_raw.mission_raw import MissionRaw
    except (ImportError, OSError) as e:  # the wheel without its native library
        pytest.skip(f"MAVSDK's native library cannot be loaded: {e}")
    port = _free_udp_port()
    autopilot = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.AUTOPILOT))
    station = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
    station.add_any_connection(f"udpin://127.0.0.1:{port}")
    autopilot.add_any_connection(f"udpout://127.0.0.1:{port}")
    autopilot.server_component()  # starts its heartbeats
    system = station.first_autopilot(10.0)
    if system is None:
        autopilot.destroy()
        station.destroy()
        pytest.skip("no MAVSDK autopilot component was seen on localhost within 10 s")
    yield MissionRaw(system)
    autopilot.destroy()
    station.destroy()


def test_mavsdk_imports_every_vehicle_plan(team_run, mavsdk_mission_raw):
    out, _, index = team_run
    checked = 0
    for r in index:
        for t in _csv(out / "export" / r["team"]):
            f = out / "export" / t["directory"] / t["plan"]
            plan = json.loads(f.read_text())
            items = mavsdk_mission_raw.import_qgroundcontrol_mission(str(f)).mission_items
            assert len(items) == len(plan["mission"]["items"])
            assert [i.command for i in items] == [i["command"] for i in plan["mission"]["items"]]
            assert items[1].command == MAV_CMD_NAV_DELAY and items[1].param1 == pytest.approx(float(t["delay_s"]),
                                                                                               rel=1e-6, abs=1e-5)
            wps = [(i, p) for i, p in zip(items, plan["mission"]["items"], strict=True)
                   if p["command"] == MAV_CMD_NAV_WAYPOINT]
            for i, p in wps:  # MAVLink's integer degrees * 1e7
                assert i.x == round(p["params"][4] * 1e7) and i.y == round(p["params"][5] * 1e7)
                assert i.z == pytest.approx(15.0)
            checked += 1
    assert checked == 6
