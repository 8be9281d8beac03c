"""Spec keys for paths on the Earth: ``scenario.path.origin``, relative ``file`` names and
``scenario.points: {from_path: true}``."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from sensorsched import GeoOrigin
from sensorsched._internal.cli import main
from sensorsched._internal.resolve import resolve
from sensorsched._internal.spec import load_spec

ROOT = Path(__file__).resolve().parents[2]
FIELD = ROOT / "specs/examples/data/field.geojson"


def _base(path: dict, points: dict | None = None) -> dict:
    return {
        "seed": 5, "trials": 1,
        "scenario": {"path": path, "footprint": {"type": "camera-rectangle", "along": 30.0, "across": 17.32},
                     "points": points or {"count": 3}, "vehicle": {"v_min": 0.5, "v_max": 15.0}},
        "schedulers": [{"type": "constant", "segments": 40}],
        "evaluation": {"duration": 600.0, "window": 200.0},
        "executor": "serial",
    }


def _write(directory: Path, doc: dict, name: str = "spec.yaml") -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    f = directory / name
    f.write_text(yaml.safe_dump(doc))
    return f


def _run(spec: Path, out: Path, capsys) -> tuple[str, str]:
    assert main(["run", str(spec), "--out", str(out), "--no-progress"]) == 0
    return (out / "results.csv").read_text(), (out / "trials.jsonl").read_text()


def test_an_origin_places_any_path_without_changing_its_results(tmp_path, capsys):
    plain = _write(tmp_path / "a", _base({"type": "circle", "perimeter": 500.0}))
    placed = _write(tmp_path / "b", _base({"type": "circle", "perimeter": 500.0,
                                           "origin": {"lat": -33.8688, "lon": 151.2093}}))
    assert _run(plain, tmp_path / "out-a", capsys) == _run(placed, tmp_path / "out-b", capsys)
    point = resolve(load_spec(placed)).points[0]
    assert point.origin == GeoOrigin(-33.8688, 151.2093) and point.path.name == "circle"
    assert resolve(load_spec(plain)).points[0].origin is None
    # the origin is part of the spec: recorded in spec.resolved.yaml, not in trials.jsonl
    doc = yaml.safe_load((tmp_path / "out-b" / "spec.resolved.yaml").read_text())
    assert doc["spec"]["scenario"]["path"]["origin"] == {"lat": -33.8688, "lon": 151.2093}
    assert "origin" not in json.loads((tmp_path / "out-b" / "trials.jsonl").read_text().splitlines()[0])


@pytest.mark.parametrize(("origin", "field", "phrase"), [
    ({"lat": 95.0, "lon": 5.0}, "scenario.path.origin.lat", "latitude in [-90, 90]"),
    ({"lat": 52.0, "lon": -200.0}, "scenario.path.origin.lon", "longitude in [-180, 180]"),
    ({"lat": 52.0}, "scenario.path.origin.lon", "is required"),
    ({"lat": 52.0, "lon": 5.0, "alt": 3.0}, "scenario.path.origin.alt", "unknown key"),
    ([52.0, 5.0], "scenario.path.origin", "must be a mapping {lat: degrees, lon: degrees}"),
    ({"lat": "north", "lon": 5.0}, "scenario.path.origin.lat", "number of degrees"),
])
def test_a_bad_origin_is_one_line_naming_file_and_field(tmp_path, capsys, origin, field, phrase):
    f = _write(tmp_path, _base({"type": "circle", "origin": origin}))
    assert main(["validate", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert f"{f}: {field}: " in err and phrase in err, err


def test_relative_files_are_taken_from_the_spec_directory(tmp_path, capsys, monkeypatch):
    data = tmp_path / "project" / "data"
    data.mkdir(parents=True)
    shutil.copy(FIELD, data / "field.geojson")
    spec = _write(tmp_path / "project", _base({"type": "geojson", "file": "data/field.geojson",
                                                "feature": "headland-route"}, {"from_path": True}))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    out = tmp_path / "out"
    _run(Path(os.path.relpath(spec, elsewhere)), out, capsys)
    doc = yaml.safe_load((out / "spec.resolved.yaml").read_text())
    assert doc["spec"]["scenario"]["path"]["file"] == str(data / "field.geojson")
    # the resolved spec names the file from anywhere: the export rebuilds the path from it
    monkeypatch.chdir(tmp_path)
    assert main(["export", str(out)]) == 0
    capsys.readouterr()
    # a missing file is one line that names the field and the file
    bad = _write(tmp_path / "project", _base({"type": "geojson", "file": "data/nowhere.geojson"}), "bad.yaml")
    assert main(["validate", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{bad}: scenario.path.file: cannot read" in err
    assert str(data / "nowhere.geojson") in err


def test_a_swept_relative_file_is_taken_from_the_spec_directory_too(tmp_path):
    (tmp_path / "data").mkdir()
    shutil.copy(FIELD, tmp_path / "data" / "field.geojson")
    raw = _base({"type": "geojson", "file": "data/field.geojson", "feature": 0}, {"from_path": True})
    raw["sweep"] = {"path.feature": [0, 1]}
    exp = resolve(load_spec(_write(tmp_path, raw)))
    lengths = [p.path.length for p in exp.points]
    assert lengths[1] > lengths[0]
    assert all(p.settings.scenario.path["file"] == str(tmp_path / "data" / "field.geojson") for p in exp.points)


def test_points_from_the_path(tmp_path, registry):
    raw = _base({"type": "geojson", "file": str(FIELD), "feature": "headland-route"}, {"from_path": True})
    raw["scenario"]["sensor"] = {"rate": 1.0, "V": 10.0}
    point = resolve(load_spec(_write(tmp_path, raw))).points[0]
    pois = point.path.points_of_interest()
    problem = point.problem(0)
    assert problem.N == len(pois) == 8
    assert np.array_equal(np.array([p.xy for p in problem.points]), np.array([q.xy for q in pois]))
    # own V from the file's property, else the sensor's
    assert problem.V.tolist() == [q.V if q.V is not None else 10.0 for q in pois]
    assert {q.V for q in pois} == {None, 25.0, 40.0}
    # the origin of a geojson route is its own (its first vertex), or the spec's, which it projects about
    assert point.origin == point.path.geo_origin
    moved = dict(raw["scenario"]["path"], origin={"lat": 52.4875, "lon": 5.5290})
    raw2 = {**raw, "scenario": {**raw["scenario"], "path": moved}}
    p2 = resolve(load_spec(_write(tmp_path, raw2, "moved.yaml"))).points[0]
    assert p2.origin == p2.path.geo_origin == GeoOrigin(52.4875, 5.5290)
    assert p2.path.length == pytest.approx(point.path.length, rel=1e-9)
    # the same points in another plane: equal distances between them
    a = np.array([p.xy for p in point.problem(0).points])
    b = np.array([p.xy for p in p2.problem(0).points])
    assert np.allclose(np.linalg.norm(a[:, None] - a[None], axis=-1), np.linalg.norm(b[:, None] - b[None], axis=-1),
                       atol=1e-6)


@pytest.mark.parametrize(("points", "sensor_V", "field", "phrase"), [
    ({"from_path": True}, 10.0, "scenario.points.from_path", "the circle path offers no points of interest"),
    ({"from_path": True, "count": 3}, 10.0, "scenario.points", "give one of count"),
    ({"from_path": False}, 10.0, "scenario.points", "give either count"),
])
def test_bad_point_sources(tmp_path, capsys, points, sensor_V, field, phrase):
    raw = _base({"type": "circle"}, points)
    f = _write(tmp_path, raw)
    assert main(["validate", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{f}: {field}: " in err and phrase in err, err


def test_a_V_per_point_counts_the_path_points(tmp_path, capsys):
    raw = _base({"type": "geojson", "file": str(FIELD), "feature": "headland-route"}, {"from_path": True})
    raw["scenario"]["sensor"] = {"rate": 1.0, "V": [1.0, 2.0]}
    f = _write(tmp_path, raw)
    assert main(["validate", str(f)]) == 2
    assert "scenario.sensor.V: has 2 variances for 8 points" in capsys.readouterr().err


def test_specs_without_the_new_keys_keep_their_digest():
    """from_path is left out of the digest at its default: results directories written before it existed
    stay resumable. The digests are those the code before the key gave."""
    from sensorsched._internal.spec import parse_spec

    raw = {"seed": 5, "trials": 2,
           "scenario": {"path": {"type": "circle", "perimeter": 500.0},
                        "footprint": {"type": "camera-rectangle", "along": 30.0, "across": 17.32},
                        "points": {"count": 3}},
           "schedulers": [{"type": "constant", "segments": 40}]}
    assert parse_spec(raw).digest() == "22aefda2ccbaa3f4"
    raw["scenario"]["points"] = {"explicit": [{"position": 10.0}], "from_path": False}
    assert parse_spec(raw).digest() == "cfeee3da3313c1cd"
    raw["scenario"]["points"] = {"from_path": True}
    assert parse_spec(raw).digest() != "cfeee3da3313c1cd"
