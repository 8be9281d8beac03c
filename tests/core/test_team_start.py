"""Where a run puts a team (``evaluation.team_start``): under ``formation`` theta0 places the lead vehicle and
the others keep the plan's spacing in time, so every row of a team stays within its schedule's bound; the
old ``arc-offset`` convention (vehicle v at theta0 + start_v) stays available and is what a team record
without the key used. The two cases of issue 24 are here: a team of 2 (``team: {count: 2}``) at theta0 = 100
and ``vehicles: [{}, {}]`` at theta0 = 9."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from sensorsched._internal.cli import main
from sensorsched._internal.spec import load_spec, parse_spec
from sensorsched.problem import Problem, Vehicle
from sensorsched.profile import VelocityProfile
from sensorsched.record import json_schema, parse_record
from sensorsched.schedule import Schedule, VehiclePlan
from sensorsched.team import start_positions
from sensorsched.testing import tiny_problem

ROOT = Path(__file__).resolve().parents[2]
KNOCKDOWN = ROOT / "specs" / "examples" / "knockdown.yaml"
RTOL = 1e-9


def _run(tmp_path: Path, name: str, scenario: dict, positions: list[float], team_start: str | None = None,
         methods: tuple[str, ...] = ("simulate", "exact"), extra: dict | None = None) -> list[dict[str, str]]:
    ev = {"method": list(methods), "duration": 3000.0, "window": 1000.0, "initial_positions": positions}
    if team_start is not None:
        ev["team_start"] = team_start
    if extra:
        ev.update(extra)
    doc = {"extends": str(KNOCKDOWN), "name": name, "trials": 1, "executor": "serial",
           "scenario": scenario, "schedulers": [{"type": "knockdown", "segments": 200}], "evaluation": ev}
    spec = tmp_path / f"{name}.yaml"
    spec.write_text(yaml.safe_dump(doc))
    out = tmp_path / name
    assert main(["run", str(spec), "--out", str(out), "--no-progress", "-q"]) == 0
    with open(out / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


def _over(rows: list[dict[str, str]]) -> list[tuple[str, str, float, float]]:
    return [(r["evaluator"], r["initial_position"], float(r["value"]), float(r["bound"])) for r in rows
            if r["bound"] and float(r["value"]) > float(r["bound"]) * (1 + RTOL)]


@pytest.mark.parametrize(("name", "scenario", "theta0"), [
    ("count-2", {"team": {"count": 2}}, 100.0),
    ("two-entries", {"vehicles": [{}, {}]}, 9.0),
], ids=["team-count-2-at-100", "vehicles-list-at-9"])
def test_every_team_row_is_within_its_bound_in_formation(tmp_path, capsys, name, scenario, theta0):
    """Issue 24's cases: under the default (formation) no row of team knockdown is above its bound, at
    theta0 = 0 or at the issue's theta0; under arc-offset the row at that theta0 is above it (the finding,
    reproduced: the test can fail), while its exact row is the same."""
    rows = _run(tmp_path, name, scenario, [0.0, theta0])
    assert len(rows) == 3 and not _over(rows)
    old = _run(tmp_path, name + "-old", scenario, [0.0, theta0], "arc-offset")
    over = _over(old)
    assert [(ev, th) for ev, th, _, _ in over] == [("simulate", str(theta0))]
    assert over[0][2] > over[0][3] * 1.03  # well above, not a rounding
    exact = [r for r in rows if r["evaluator"] == "exact"]
    assert exact[0]["value"] == next(r for r in old if r["evaluator"] == "exact")["value"]
    # verify reproduces both, each from its own record's convention, and fails the mis-timed row: the
    # formation that theta0 made under arc-offset has a steady state above the plan's bound
    assert main(["verify", str(tmp_path / name)]) == 0
    capsys.readouterr()
    assert main(["verify", str(tmp_path / (name + "-old"))]) == 1
    text = capsys.readouterr()
    lines = [ln for ln in (text.out + text.err).splitlines() if "above its bound" in ln]
    assert len(lines) == 1 and f"theta0={theta0}" in lines[0] and "arc-offset" in lines[0], lines
    recs = [json.loads((tmp_path / d / "trials.jsonl").read_text()) for d in (name, name + "-old")]
    assert [r["team_start"] for r in recs] == ["formation", "arc-offset"]


def test_faulty_runs_start_the_team_by_the_same_convention(tmp_path, capsys):
    """A fault that does nothing (dropout p = 0) flies the faulty-run path (faulty.py): its rows equal the
    fault-free rows under either convention, so both paths place the team the same way."""
    for conv in ("formation", "arc-offset"):
        rows = _run(tmp_path, f"faulty-{conv}", {"team": {"count": 2}}, [0.0, 100.0], conv, ("simulate",),
                    {"faults": [{"type": "dropout", "p": 0.0}], "duration": 600.0, "window": 200.0})
        plain = {r["initial_position"]: r["value"] for r in rows if not r.get("fault")}
        faulty = {r["initial_position"]: r["value"] for r in rows if r.get("fault")}
        assert plain == faulty and len(plain) == 2
        # reproduced either way; the mis-timed fault-free row is above its bound (a faulty row is not checked)
        assert main(["verify", str(tmp_path / f"faulty-{conv}")]) == (conv == "arc-offset")
        out = capsys.readouterr().out
        assert out.count("above its bound") == (conv == "arc-offset")


def _two_vehicle_problem(L2: float = 300.0) -> Problem:
    base = tiny_problem()
    v = base.vehicles[0]
    return Problem(base.points, base.W, base.rate, (v, Vehicle(length=L2, v_min=v.v_min, v_max=v.v_max)), base.A)


def test_formation_keeps_the_planned_spacing_in_time(rng):
    """Vehicle v starts t_v(start_v) + t_0(theta0) - t_0(start_0) into its own cycle, whatever theta0 and
    the profiles; the lead is at theta0 itself. Arc-offset is theta0 + start_v mod L_v; one vehicle is at
    theta0 under both."""
    problem = _two_vehicle_problem()
    L0, L1 = problem.vehicles[0].length, problem.vehicles[1].length
    p0 = VelocityProfile(rng.uniform(1 / 30, 1 / 2, 40), L0)
    p1 = VelocityProfile(rng.uniform(1 / 30, 1 / 2, 30), L1)
    s0, s1 = 17.0, 123.0
    team = Schedule.team([VehiclePlan(p0, s0), VehiclePlan(p1, s1)])
    theta0 = rng.uniform(0, L0, 25)
    lead, other = start_positions(problem, team, theta0)
    np.testing.assert_array_equal(lead, theta0)
    lag = p0.time_at(theta0) - p0.time_at(s0)
    got = np.mod(p1.time_at(other) - p1.time_at(s1) - lag + 0.5 * p1.cycle_time, p1.cycle_time) - 0.5 * p1.cycle_time
    np.testing.assert_allclose(got, 0.0, atol=1e-9)
    lead, other = start_positions(problem, team, theta0, "arc-offset")
    np.testing.assert_allclose(lead, np.mod(theta0 + s0, L0))
    np.testing.assert_allclose(other, np.mod(theta0 + s1, L1))
    one = Schedule(profile=p0)
    for conv in ("formation", "arc-offset"):
        np.testing.assert_array_equal(start_positions(problem, one, theta0, conv)[0], theta0)
    with pytest.raises(ValueError, match="team_start"):
        start_positions(problem, team, theta0, "sideways")


def test_record_key_schema_and_legacy_records(tmp_path):
    """``team_start`` is a top-level key of a team's record only (a single vehicle's record is as before), in
    the published JSON Schema; a team record without it reads as arc-offset (the runs before the key)."""
    assert "team_start" in json_schema()["properties"]
    one = _run(tmp_path, "single", {}, [0.0], methods=("simulate",), extra={"duration": 600.0, "window": 150.0})
    assert one
    rec = json.loads((tmp_path / "single" / "trials.jsonl").read_text())
    assert "team_start" not in rec
    assert parse_record(json.dumps(rec)).team_start_used == "arc-offset"  # irrelevant for one vehicle
    # the same record as a team of two on one circle (the reader checks each schedule has both vehicles)
    team = dict(rec, path_lengths=[500.0, 500.0],
                schedules=[dict(s, vehicles=2 * s["vehicles"]) if s.get("vehicles") else s for s in rec["schedules"]])
    assert parse_record(json.dumps(team)).team_start_used == "arc-offset"
    assert parse_record(json.dumps(dict(team, team_start="formation"))).team_start_used == "formation"


def test_spec_key_digest_and_errors():
    """A single-vehicle spec keeps its digest (the key at its default counts nowhere); a team spec's digest
    names the convention (its runs changed: an old results folder is not resumed with new runs); a bad value
    is one line naming the field."""
    single = load_spec(KNOCKDOWN)
    raw = yaml.safe_load(KNOCKDOWN.read_text())
    raw.pop("extends")
    raw = {**yaml.safe_load((KNOCKDOWN.parent / "constant.yaml").read_text()), **raw}
    assert parse_spec(raw).digest() == single.digest()
    same = parse_spec({**raw, "evaluation": {**raw["evaluation"], "team_start": "formation"}})
    assert same.digest() == single.digest()
    team = {**raw, "scenario": {**raw["scenario"], "team": {"count": 2}}}
    a = parse_spec(team)
    b = parse_spec({**team, "evaluation": {**team["evaluation"], "team_start": "arc-offset"}})
    assert a.digest() != b.digest()
    assert "team_start" in json.dumps(a._document())
    with pytest.raises(Exception, match=r"evaluation\.team_start"):
        parse_spec({**team, "evaluation": {**team["evaluation"], "team_start": "sideways"}})
