"""``sensorsched export``: each schedule as a speed profile and as timed waypoints a controller can follow."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from sensorsched import ResultsError
from sensorsched._internal.cli import main
from sensorsched._internal.export import SPEED_COLUMNS, WAYPOINT_COLUMNS, export_results, write_schedule
from sensorsched.profile import VelocityProfile


def _read(path):
    """Rows as text, and the numeric columns as float arrays."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    cols = {}
    for k in rows[0]:
        try:
            cols[k] = np.array([float(r[k]) for r in rows])
        except ValueError:
            pass
    return rows, cols


@pytest.fixture
def spline(registry):
    return registry.get("path", "spline")(waypoints=((0, 0), (120, 0), (150, 70), (40, 100), (-30, 40)))


def test_waypoints_replay_the_profile(spline, tmp_path):
    rng = np.random.default_rng(5)
    profile = VelocityProfile(1.0 / rng.uniform(2.0, 25.0, 37), spline.length)
    sp_file, wp_file = write_schedule(tmp_path, spline, profile, spacing=1.5)
    rows, sp = _read(sp_file)
    assert list(rows[0]) == SPEED_COLUMNS and len(rows) == 37
    assert np.array_equal(sp["segment"], np.arange(37))
    assert sp["theta_start_m"][0] == 0 and sp["theta_end_m"][-1] == spline.length
    assert np.array_equal(sp["theta_start_m"][1:], sp["theta_end_m"][:-1])
    assert np.array_equal(sp["alpha_spm"], profile.alpha)
    assert np.allclose(sp["speed_mps"] * sp["alpha_spm"], 1)

    rows, wp = _read(wp_file)
    assert list(rows[0]) == WAYPOINT_COLUMNS
    t, th = wp["t_s"], wp["theta_m"]
    assert t[0] == 0 and th[0] == 0 and th[-1] == spline.length
    assert t[-1] == pytest.approx(profile.cycle_time, rel=1e-15)
    assert np.all(np.diff(t) > 0) and np.all(np.diff(th) > 0) and np.all(np.diff(th) <= 1.5 + 1e-9)
    # every segment boundary is a waypoint, and the straight legs are flown at the listed speed
    seg = spline.length / 37
    assert all(np.isclose(th, j * seg, rtol=0, atol=1e-9).any() for j in range(38))
    assert np.allclose(np.diff(th) / np.diff(t), wp["speed_mps"][:-1], rtol=1e-9)
    assert wp["speed_mps"][-1] == sp["speed_mps"][0]
    # the positions lie on the path, and the clock matches the profile everywhere between waypoints
    xy = np.stack([wp["x_m"], wp["y_m"]], -1)
    assert np.allclose(xy, spline.position(np.mod(th, spline.length)), atol=1e-9)
    assert np.allclose(xy[-1], xy[0], atol=1e-9)
    q = rng.uniform(0, profile.cycle_time, 500)
    assert np.allclose(np.interp(q, t, th), profile.theta_at(q), atol=1e-8)
    hd = spline.heading(np.mod(th, spline.length))
    assert np.allclose(wp["heading_rad"], hd)


def test_default_spacing_is_the_path_resolution(registry, tmp_path):
    circle = registry.get("path", "circle")(perimeter=500.0)
    profile = VelocityProfile(np.full(10, 1 / 20.0), 500.0)
    _, wp_file = write_schedule(tmp_path, circle, profile)
    _, wp = _read(wp_file)
    assert np.diff(wp["theta_m"]).max() <= circle.resolution + 1e-9
    # a fine polyline through the waypoints stays within a millimetre of the circle
    mid = (np.stack([wp["x_m"], wp["y_m"]], -1)[1:] + np.stack([wp["x_m"], wp["y_m"]], -1)[:-1]) / 2
    assert np.abs(np.linalg.norm(mid, axis=1) - circle.radius).max() < 1e-3


def _spec(tmp_path):
    text = """
name: export-test
seed: 4
trials: 2
scenario:
  path: {type: polygon, waypoints: [[0, 0], [200, 0], [200, 120], [0, 120]]}
  footprint: {type: disk, radius: 12.0}
  points: {count: 3, sampler: sequential}
  vehicle: {v_min: 0.5, v_max: 20.0}
schedulers:
  - {type: constant, segments: 16}
  - {type: constant, segments: 8, label: coarse}
objectives: [trace]
evaluation: {duration: 200.0, window: 80.0}
sweep:
  vehicle.v_max: [10.0, 20.0]
executor: serial
"""
    p = tmp_path / "spec.yaml"
    p.write_text(text)
    return p


def test_cli_exports_every_trial_and_schedule(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(_spec(tmp_path)), "--out", str(out), "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["export", str(out)]) == 0
    assert "exported 8 schedule(s)" in capsys.readouterr().out
    index, _ = _read(out / "export" / "index.csv")
    assert len(index) == 8 and {r["scheduler"] for r in index} == {"constant", "coarse"}
    records = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    for r in index:
        d = out / "export" / r["directory"]
        sp_rows, sp = _read(d / "speed_profile.csv")
        rec = next(x for x in records if x["sweep"] == r["sweep"] and x["trial"] == int(r["trial"]))
        sched = next(s for s in rec["schedules"] if s["scheduler"] == r["scheduler"])
        assert np.array_equal(sp["alpha_spm"], sched["alpha"])
        v_max = float(r["sweep"].split("=")[1])
        assert np.allclose(sp["speed_mps"], v_max)
        _, wp = _read(d / "waypoints.csv")
        assert wp["t_s"][-1] == pytest.approx(sched["cycle_time"]) == pytest.approx(640.0 / v_max)
    assert main(["export", str(out), "--out", str(tmp_path / "elsewhere"), "--spacing", "50"]) == 0
    _, wp = _read(next((tmp_path / "elsewhere").rglob("waypoints.csv")))
    assert np.diff(wp["theta_m"]).max() <= 50.0 and len(wp["theta_m"]) == 16 + 1


def test_export_errors(tmp_path, capsys):
    assert main(["export", str(tmp_path)]) == 2
    assert "no spec.resolved.yaml" in capsys.readouterr().err
    out = tmp_path / "out"
    assert main(["run", str(_spec(tmp_path)), "--out", str(out), "--no-progress", "--trials", "1"]) == 0
    lines = (out / "trials.jsonl").read_text().splitlines()
    rec = json.loads(lines[0])
    rec["path_length"] = 10.0
    (out / "trials.jsonl").write_text(json.dumps(rec) + "\n")
    with pytest.raises(ResultsError, match="planned for 10.0 m"):
        export_results(out)
    assert main(["export", str(out), "--spacing", "-1"]) == 2


def test_parquet_on_request_holds_the_results_table(tmp_path, capsys):
    pq = pytest.importorskip("pyarrow.parquet")
    from sensorsched._internal.results import read_results_csv

    out = tmp_path / "out"
    assert main(["run", str(_spec(tmp_path)), "--out", str(out), "--no-progress", "--trials", "2"]) == 0
    assert not (out / "results.parquet").exists()  # the run writes the contract files only
    assert main(["export", str(out), "--parquet"]) == 0
    assert "results.parquet" in capsys.readouterr().out
    table = pq.read_table(out / "results.parquet").to_pylist()
    rows = read_results_csv(out / "results.csv")
    assert len(table) == len(rows) == 2 * 2 * 2
    for t, r in zip(table, rows, strict=True):
        assert (t["sweep"], t["trial"], t["scheduler"]) == (r["sweep"], r["trial"], r["scheduler"])
        assert t["value"] == r["value"] and t["cycle_time"] == r["cycle_time"]
