"""The turn and jerk limits as vehicle data: ``vehicle.a_lat`` (m/s^2) and ``vehicle.j_max`` (m/s^3) through
the spec's number layer, the Vehicle value object and trials.jsonl (top-level keys beside ``a_max``, per
vehicle in ``vehicle_limits``); a jerk limit needs an acceleration limit."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sensorsched import SpecError
from sensorsched._internal.resolve import resolve
from sensorsched._internal.spec import parse_spec
from sensorsched.intervals import SensingInterval
from sensorsched.problem import Point, Problem, Vehicle
from sensorsched.record import encode, parse_record, trial_record

BASE = {
    "name": "limits", "seed": 1, "trials": 1,
    "scenario": {"path": {"type": "circle"}, "footprint": {"type": "disk"}, "points": {"count": 2}},
    "schedulers": [{"type": "constant"}], "objectives": ["spectral-radius"],
}


def _spec(**vehicle):
    raw = json.loads(json.dumps(BASE))
    raw["scenario"]["vehicle"] = vehicle
    return raw


def _problem(vehicles):
    pts = (Point((0.0, 0.0), 10.0, (SensingInterval(5.0, 15.0),), 10.0,
                 tuple((SensingInterval(5.0, 15.0),) for _ in vehicles) if len(vehicles) > 1 else None),)
    return Problem(pts, np.array([1.0]), 1.0, tuple(vehicles))


def _record(problem):
    """The record as written: its keys in the line's order."""
    return json.loads(trial_record(sweep="base", trial=0, problem=problem, duration=600.0, window=150.0,
                                   initial_positions=[0.0], initial_covariance=np.array([10.0]), schedules=[]).line())


@pytest.mark.parametrize("key", ["a_lat", "j_max"])
def test_the_spec_takes_the_limits_as_positive_numbers(key):
    assert getattr(parse_spec(_spec(**{key: 2.5})).scenario.vehicle, key) == 2.5
    assert getattr(parse_spec(BASE).scenario.vehicle, key) is None
    for bad, phrase in ((0.0, "greater than 0"), (-1.0, "greater than 0"), (1e101, "out of range"),
                        ("1e101", "out of range"), (float("nan"), "nan"), (float("inf"), "finite"),
                        (True, "boolean")):
        with pytest.raises(SpecError) as e:
            parse_spec(_spec(**{key: bad}))
        assert f"scenario.vehicle.{key}" in str(e.value) and phrase in str(e.value), str(e.value)
        assert "\n" not in str(e.value)


def test_absent_limits_keep_the_digests():
    """A spec without the new keys (or with them null) hashes as before they existed."""
    plain = parse_spec(BASE)
    assert parse_spec(_spec(a_lat=None, j_max=None)).digest() == plain.digest()
    team = json.loads(json.dumps(BASE))
    team["scenario"]["vehicles"] = [{}, {"v_max": 20.0}]
    a = parse_spec(team)
    doc = a._document()
    assert all("a_lat" not in v and "j_max" not in v for v in doc["scenario"]["vehicles"])
    assert "a_lat" not in doc["scenario"]["vehicle"] and "j_max" not in doc["scenario"]["vehicle"]
    assert parse_spec(_spec(a_lat=2.0)).digest() != plain.digest()


@pytest.mark.parametrize("where", ["vehicle", "vehicles"])
def test_a_jerk_limit_without_an_acceleration_limit_is_refused_in_one_line(where):
    """Both limits are flown (no refusal since issue 25); a jerk limit alone is refused: it shapes the
    speed changes that a_max allows."""
    raw = _spec(j_max=2.0) if where == "vehicle" else json.loads(json.dumps(BASE))
    if where == "vehicles":
        raw["scenario"]["vehicles"] = [{}, {"j_max": 2.0}]
        raw["scenario"]["overlap"] = "allow"
    with pytest.raises(SpecError) as e:
        resolve(parse_spec(raw))
    msg = str(e.value)
    field = "scenario.vehicle.j_max" if where == "vehicle" else "scenario.vehicles[1].j_max"
    assert field in msg and "a jerk limit needs an acceleration limit" in msg and "\n" not in msg, msg
    for vehicle in ({"a_lat": 2.0}, {"a_max": 1.0, "j_max": 2.0}, {"a_max": 1.0, "a_lat": 2.0, "j_max": 2.0}):
        resolve(parse_spec(_spec(**vehicle)))  # flown


def test_the_vehicle_and_the_problem_carry_the_limits():
    p = Problem.of([], [], rate=1.0, length=100.0, v_min=0.1, v_max=10.0, a_max=2, a_lat=3, j_max=4)
    assert (p.a_max, p.a_lat, p.j_max) == (2.0, 3.0, 4.0)
    assert isinstance(p.a_lat, float) and isinstance(p.j_max, float)
    q = Problem.of([], [], rate=1.0, length=100.0, v_min=0.1, v_max=10.0)
    assert (q.a_lat, q.j_max) == (None, None) and q.vehicle == Vehicle(length=100.0, v_min=0.1, v_max=10.0)


def test_the_record_has_the_limits_beside_a_max_and_rebuilds_them():
    one = _problem([Vehicle(length=100.0, v_min=0.1, v_max=10.0, a_max=2.0, a_lat=3.0, j_max=4.0)])
    rec = _record(one)
    keys = list(rec)
    assert keys[keys.index("a_max") + 1: keys.index("a_max") + 3] == ["a_lat", "j_max"]
    assert (rec["a_max"], rec["a_lat"], rec["j_max"]) == (2.0, 3.0, 4.0)
    back = parse_record(encode(rec)).problem()
    assert back.vehicle == one.vehicle
    free = _record(_problem([Vehicle(length=100.0, v_min=0.1, v_max=10.0)]))
    assert free["a_max"] is None and free["a_lat"] is None and free["j_max"] is None
    assert '"a_max":null,"a_lat":null,"j_max":null' in encode(free)


def test_a_team_record_has_the_limits_per_vehicle():
    team = _problem([Vehicle(length=100.0, v_min=0.1, v_max=10.0, a_lat=3.0),
                     Vehicle(length=80.0, v_min=0.1, v_max=12.0, j_max=5.0)])
    rec = _record(team)
    assert [(v["a_max"], v["a_lat"], v["j_max"]) for v in rec["vehicle_limits"]] == [(None, 3.0, None),
                                                                                    (None, None, 5.0)]
    assert rec["a_lat"] == 3.0 and rec["j_max"] is None  # the top-level keys are the first vehicle's
    back = parse_record(encode(rec)).problem()
    assert back.vehicles == team.vehicles


def test_a_record_written_before_the_limits_reads_as_unlimited():
    rec = _record(_problem([Vehicle(length=100.0, v_min=0.1, v_max=10.0, a_max=2.0)]))
    del rec["a_lat"], rec["j_max"]
    back = parse_record(encode(rec)).problem()
    assert (back.a_max, back.a_lat, back.j_max) == (2.0, None, None)


def test_a_run_without_the_limits_records_them_as_null(tmp_path):
    from sensorsched._internal.experiment import run

    spec = parse_spec(BASE | {"executor": "serial"})
    run(spec, out=tmp_path / "out", progress=False)
    rec = json.loads((tmp_path / "out" / "trials.jsonl").read_text().splitlines()[0])
    assert rec["a_lat"] is None and rec["j_max"] is None and rec["a_max"] is None
