"""Turns flown: the lateral-acceleration limit ``vehicle.a_lat`` as speed caps on the Problem and the record,
and every plan flown below them (:func:`sensorsched.flying.fly`), checked against brute force and the
closed forms of a circle."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sensorsched import SpecError
from sensorsched._internal.resolve import resolve
from sensorsched._internal.spec import parse_spec
from sensorsched.flying import caps_arrays, flies_as_planned, flown_limits_broken, fly, turn_envelope
from sensorsched.problem import Vehicle
from sensorsched.profile import VelocityProfile
from sensorsched.record import encode, parse_record
from sensorsched.trajectory import Trajectory, hold_caps, min_caps

BASE = {
    "name": "turns", "seed": 3, "trials": 1,
    "scenario": {"path": {"type": "circle", "perimeter": 500.0},
                 "footprint": {"type": "camera-rectangle", "along": 30.0, "across": 17.32},
                 "points": {"count": 4, "sampler": "whole-set"}, "sensor": {"rate": 1.0, "V": 10.0},
                 "vehicle": {"v_min": 0.1, "v_max": 30.0}},
    "schedulers": [{"type": "constant", "segments": 50}], "objectives": ["spectral-radius"],
}
RECT = [[0.0, 0.0], [100.0, 0.0], [100.0, 50.0], [0.0, 50.0]]


def _spec(**vehicle):
    raw = json.loads(json.dumps(BASE))
    raw["scenario"]["vehicle"].update(vehicle)
    return raw


def _grid_fastest(L: float, breaks: np.ndarray, caps: np.ndarray, a_max: float | None, n: int = 6000):
    """Brute force: the fastest v^2 on a fine grid below every cap (a stretch of length 0 caps the grid point
    nearest it... exactly: the grid holds every breakpoint) by forward and backward passes, three laps."""
    x = np.unique(np.concatenate([np.linspace(0.0, L, n + 1)[:-1], breaks[:-1]]))
    v2 = np.full(x.size, np.inf)
    for a, b, c in zip(breaks[:-1], breaks[1:], caps, strict=True):
        on = ((x >= a) & (x <= b)) | ((b >= L) & (x == 0.0)) if b > a else (x == np.mod(a, L))  # closed
        v2[on] = np.minimum(v2[on], c * c)
    if a_max is None:
        return x, v2
    h = np.diff(np.append(x, L))
    for _ in range(3):
        for i in range(x.size):
            v2[i] = min(v2[i], v2[i - 1] + 2 * a_max * h[i - 1])
        for i in range(x.size - 1, -1, -1):
            v2[i] = min(v2[i], v2[(i + 1) % x.size] + 2 * a_max * h[i])
    return x, v2


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1), st.sampled_from([None, 0.5, 3.0]))
def test_the_limiter_under_plan_and_turn_caps_is_the_brute_force_fastest(seed, a_max):
    """fly() = the fastest motion below the plan and the turn caps (corners: stretches of length 0) within
    a_max, against forward and backward passes on a grid that holds every breakpoint."""
    rng = np.random.default_rng(seed)
    L, J = float(rng.uniform(100.0, 800.0)), int(rng.integers(1, 30))
    plan = VelocityProfile(1.0 / np.where(rng.random(J) < 0.4, rng.uniform(2.0, 20.0, J), 20.0), L)
    corners = np.sort(rng.uniform(0.0, L, int(rng.integers(0, 4))))
    turns = [(a, b, float(rng.uniform(1.0, 15.0))) for a, b in np.sort(rng.uniform(0.0, L, (int(rng.integers(0, 4)),
                                                                                            2)), axis=1)]
    stretches = []
    for s in sorted([(c, c, 0.5) for c in corners] + [t for t in turns if t[1] > t[0]]):
        if not stretches or s[0] > stretches[-1][1]:  # disjoint
            stretches.append(s)
    vehicle = Vehicle(length=L, v_min=0.5, v_max=20.0, a_max=a_max, a_lat=1.0, speed_caps=tuple(stretches))
    flown = fly(plan, vehicle)
    assert isinstance(flown, Trajectory) or not stretches and a_max is None
    if not isinstance(flown, Trajectory):
        return
    assert flown_limits_broken(flown, vehicle) is None
    b, c = min_caps((np.linspace(0.0, L, J + 1), 1.0 / plan.alpha), caps_arrays(stretches, L))
    x, want = _grid_fastest(L, b, c, a_max)
    if a_max is None:  # the speed jumps at the ends of the stretches: compare between them and at the corners
        ends = np.concatenate([b[:-1][np.diff(b) > 0], b[1:][np.diff(b) > 0], [L]])
        inside = ~np.isin(x, ends) | np.isin(x, corners)
        x, want = x[inside], want[inside]
    got = flown.point_speeds(x) ** 2  # the least speed where a jump passes a corner
    if a_max is None:
        assert np.allclose(got, want, rtol=1e-12, atol=0)
    else:  # the grid's passes are exact at the grid points: v^2 is linear in theta between the caps' ends
        assert np.allclose(got, want, rtol=1e-9, atol=1e-9)
    # never faster than the plan anywhere, so no region is crossed faster than planned
    mid = np.linspace(0.0, L, 4001)[:-1] + 0.5 * L / 4000
    assert np.all(flown.speed_at(mid) <= 1.0 / plan.alpha[(mid / plan.segment_length).astype(int)] * (1 + 1e-12))


def test_a_circle_at_a_lat_is_flown_at_sqrt_a_lat_r():
    """The paper's circle (r = 500 / 2 pi m) at a_lat: the constant plan at 30 m/s is flown at sqrt(a_lat r)
    exactly, any a_max (no speed change is needed); the record carries the one cap."""
    r = 500.0 / (2 * np.pi)
    for a_lat in (1.0, 5.0, 11.0):
        for a_max in (None, 1.0):
            exp = resolve(parse_spec(_spec(a_lat=a_lat, a_max=a_max)))
            problem = exp.points[0].problem(0)
            (start, end, cap), = problem.vehicle.speed_caps
            assert (start, end) == (0.0, 500.0) and cap == pytest.approx(np.sqrt(a_lat * r), rel=1e-15)
            flown = fly(VelocityProfile(np.full(50, 1 / 30.0), 500.0), problem.vehicle)
            assert np.all(flown.v == cap) if isinstance(flown, Trajectory) else False
            assert flown.cycle_time == pytest.approx(500.0 / np.sqrt(a_lat * r), rel=1e-14)
    # 11.3 m/s^2 already allows 29.99 m/s; at 11.4 the cap is above v_max = 30 and nothing changes
    problem = resolve(parse_spec(_spec(a_lat=11.4))).points[0].problem(0)
    assert problem.vehicle.speed_caps == () and flies_as_planned(problem.vehicle)


def test_a_polygon_route_caps_its_corners_at_v_min():
    """Sharp corners are stop-and-turns: the speed falls to v_min at every vertex, braking at a_max."""
    raw = _spec(a_lat=2.0, a_max=1.0, v_min=0.5)
    raw["scenario"]["path"] = {"type": "polygon", "waypoints": RECT}
    problem = resolve(parse_spec(raw)).points[0].problem(0)
    assert problem.vehicle.speed_caps == ((0.0, 0.0, 0.5), (100.0, 100.0, 0.5), (150.0, 150.0, 0.5),
                                          (250.0, 250.0, 0.5))
    env = turn_envelope(problem.vehicle)
    assert env.point_speeds(np.array([0.0, 100.0, 150.0, 250.0])).tolist() == [0.5] * 4
    # between corners: accelerate at 1 m/s^2 to 30 m/s, cruise, brake: each edge of length D takes
    # 2 (v_max - v_min) / a + (D - (v_max^2 - v_min^2) / a) / v_max when it is long enough to reach v_max
    D = np.array([100.0, 50.0, 100.0, 50.0])
    ramp = (30.0 ** 2 - 0.5 ** 2) / 1.0  # both ramps together, m
    peak = np.sqrt(0.25 + D / 2 * 2 * 1.0)  # where an edge is too short to reach v_max
    t = np.where(D >= ramp, 2 * 29.5 + (D - ramp) / 30.0, 2 * (peak - 0.5) / 1.0)
    assert env.cycle_time == pytest.approx(float(t.sum()), rel=1e-12)


def test_a_filleted_route_caps_its_arcs():
    raw = _spec(a_lat=2.0, v_min=0.5)
    raw["scenario"]["path"] = {"type": "polygon", "waypoints": RECT, "turn_radius": 10.0}
    problem = resolve(parse_spec(raw)).points[0].problem(0)
    caps = problem.vehicle.speed_caps
    # four quarter circles of 10 m at sqrt(a_lat r); theta = 0 is the middle of the first one
    assert len(caps) == 5 and all(c == pytest.approx(np.sqrt(20.0), rel=1e-12) for _, _, c in caps)
    assert sum(b - a for a, b, _ in caps) == pytest.approx(4 * np.pi / 2 * 10.0, rel=1e-12)


def test_limits_the_vehicle_cannot_fly_are_refused_in_one_line():
    raw = _spec(a_lat=0.0001)  # sqrt(1e-4 * 79.6) = 0.089 m/s, below v_min
    with pytest.raises(SpecError) as e:
        resolve(parse_spec(raw))
    msg = str(e.value)
    assert "scenario.vehicle.a_lat" in msg and "below v_min = 0.1 m/s" in msg and "\n" not in msg, msg
    team = _spec()
    team["scenario"]["vehicles"] = [{}, {"a_lat": 0.0001}]
    team["scenario"]["overlap"] = "allow"
    with pytest.raises(SpecError) as e:
        resolve(parse_spec(team))
    assert "scenario.vehicles[1].a_lat" in str(e.value)


def test_hold_caps_is_the_cap_with_jumps():
    L = 100.0
    traj = hold_caps(np.array([0.0, 20.0, 20.0, 50.0, L]), np.array([5.0, 1.0, 10.0, 5.0]), L)
    assert traj.cycle_time == pytest.approx(20 / 5 + 30 / 10 + 50 / 5, rel=1e-15)
    assert traj.point_speeds(np.array([20.0]))[0] == 1.0
    assert traj.within(1.0, 10.0, None) is None and "jump" in traj.within(1.0, 10.0, 1.0)


def test_a_run_under_turn_caps_records_them_and_verifies(tmp_path):
    """The caps are in trials.jsonl (speed_caps, the Problem rebuilt from it has them); every schedule
    flown below them carries its trajectory; verify re-computes every row and fails a trajectory edited
    above a cap."""
    import sensorsched
    from sensorsched._internal.verify import verify_directory

    raw = _spec(a_lat=2.0, a_max=1.0)
    raw["scenario"]["path"] = {"type": "polygon", "waypoints": [[0, 0], [200, 0], [200, 100], [0, 100]]}
    raw["schedulers"] = [{"type": "constant", "segments": 60}, {"type": "knockdown", "segments": 60}]
    raw["evaluation"] = {"method": ["simulate", "exact"], "duration": 900.0, "window": 300.0,
                         "initial_positions": [0.0, 7.0]}
    out = tmp_path / "run"
    sensorsched.run(parse_spec(raw), out=out, executor="serial", progress=False)
    line = (out / "trials.jsonl").read_text().splitlines()[0]
    rec = parse_record(line)
    assert rec.speed_caps == [(0.0, 0.0, 0.1), (200.0, 200.0, 0.1), (300.0, 300.0, 0.1), (500.0, 500.0, 0.1)]
    assert rec.problem().vehicle.speed_caps == tuple(tuple(c) for c in rec.speed_caps)
    assert all(s.trajectory is not None for s in rec.schedules)
    checked, bad = verify_directory(out)
    assert checked and not bad, bad
    data = json.loads(line)
    knots = data["schedules"][0]["trajectory"]
    k = next(i for i, (th, _) in enumerate(knots) if th == 200.0)
    knots[k][1] = 5.0  # through the corner at 5 m/s
    (out / "trials.jsonl").write_text(encode(data) + "\n" + "\n".join(
        (out / "trials.jsonl").read_text().splitlines()[1:]))
    _, bad = verify_directory(out)
    assert any("above its cap 0.1 m/s" in str(i) for i in bad), bad


def test_a_team_flies_each_vehicle_below_its_own_turn_caps(tmp_path):
    """Two vehicles on the same circle, the second with a_lat: the record keeps its caps in vehicle_limits,
    its trajectory keeps them, and verify fails a hand-edit of it."""
    import sensorsched
    from sensorsched._internal.verify import verify_directory

    raw = _spec(a_max=1.0)
    raw["scenario"]["vehicles"] = [{}, {"a_lat": 2.0}]
    raw["scenario"]["overlap"] = "allow"
    raw["schedulers"] = [{"type": "knockdown", "segments": 50}]
    raw["evaluation"] = {"method": ["simulate"], "duration": 600.0, "window": 200.0, "initial_positions": [0.0]}
    out = tmp_path / "team"
    sensorsched.run(parse_spec(raw), out=out, executor="serial", progress=False)
    data = json.loads((out / "trials.jsonl").read_text().splitlines()[0])
    limits = data["vehicle_limits"]
    cap = float(np.sqrt(2 * 500 / 2 / np.pi))
    assert "speed_caps" not in limits[0] and limits[1]["speed_caps"] == [[0.0, 500.0, pytest.approx(cap)]]
    rec = parse_record(encode(data))
    problem = rec.problem()
    plan = rec.schedules[0].vehicles[1].plan(problem.vehicles[1].length)
    assert flown_limits_broken(plan.trajectory, problem.vehicles[1]) is None
    assert np.max(plan.trajectory.v) <= cap * (1 + 1e-12)
    checked, bad = verify_directory(out)
    assert checked and not bad, bad
    data["schedules"][0]["vehicles"][1]["trajectory"][1][1] = 20.0  # above the cap of 12.6 m/s
    (out / "trials.jsonl").write_text(encode(data) + "\n")
    _, bad = verify_directory(out)
    assert any("vehicle 1: trajectory outside the vehicle's limits" in str(b) for b in bad), bad
