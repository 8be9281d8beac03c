"""RunDirectory: the one reader of a results folder, for Results.load, verify, report and export."""

from __future__ import annotations

import json
import pathlib
import shutil
from pathlib import Path

import pytest

from sensorsched._internal import spec as spec_module
from sensorsched._internal.experiment import Results, run
from sensorsched._internal.export import export_results
from sensorsched._internal.report import write_report
from sensorsched._internal.results import read_results_csv
from sensorsched._internal.rundir import RECORDS, RESOLVED, TABLE, RunDirectory
from sensorsched._internal.spec import load_spec
from sensorsched._internal.verify import verify_directory
from sensorsched.errors import ResultsError

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished two-point sweep of the nominal example, two trials each."""
    out = tmp_path_factory.mktemp("rundir") / "out"
    spec = load_spec(ROOT / "specs/examples/nominal.yaml", trials=2,
                     overrides=["sweep={vehicle.v_max: [20, 30]}", "evaluation.duration=300",
                                "evaluation.window=100"])
    res = run(spec, out=out, executor="serial", progress=False)
    return out, res


def test_it_holds_what_the_run_wrote(finished):
    out, res = finished
    d = RunDirectory.open(out)
    assert d.rows == res.rows == read_results_csv(out / "results.csv")
    assert [t for _, t in d.record_texts()] == res.record_texts
    assert d.records == res.records and [r.sweep for r in d.iter_records()] == [r.sweep for r in res.records]
    assert d.spec == res.spec and d.document["digest"] == res.spec.store_digest()
    assert list(d.points()) == ["vehicle.v_max=20", "vehicle.v_max=30"]
    assert d.sweep_values() == {"vehicle.v_max=20": {"vehicle.v_max": 20}, "vehicle.v_max=30": {"vehicle.v_max": 30}}
    streamed = list(d.iter_rows())
    assert [r["value"] for r in streamed] == [r["value"] for r in d.rows] and streamed[0]["trial"] == 0
    assert d.changed_inputs() == []


def test_each_property_is_read_once(finished, monkeypatch):
    out, _ = finished
    parses = []
    parse = spec_module.parse_spec
    monkeypatch.setattr(spec_module, "parse_spec", lambda *a, **kw: parses.append(1) or parse(*a, **kw))
    d = RunDirectory.open(out)
    assert d.spec is d.spec and d.experiment is d.experiment and d.records is d.records
    assert d.experiment.spec == d.spec
    assert len(parses) == 1  # the resolved spec, validated once: resolving it parses nothing again


@pytest.mark.parametrize(("keep", "needs", "expected"), [
    (["store.sqlite", RESOLVED], (TABLE, RECORDS), "has no results.csv: the run did not finish"),
    (["results.csv"], (TABLE, RECORDS), "has no trials.jsonl (not a results directory of sensorsched run)"),
    (["store.sqlite", "results.csv", "trials.jsonl"], (RESOLVED, RECORDS), "has no spec.resolved.yaml: the run did "
                                                                            "not finish"),
    (["results.csv", "trials.jsonl"], (TABLE, RECORDS), None),
])
def test_open_names_the_first_missing_file(finished, tmp_path, keep, needs, expected):
    out, _ = finished
    d = tmp_path / "d"
    d.mkdir()
    for name in keep:
        shutil.copy(out / name, d / name)
    if expected is None:
        assert RunDirectory.open(d, needs).rows
        return
    with pytest.raises(ResultsError) as e:
        RunDirectory.open(d, needs)
    assert str(e.value) == f"{d}: {expected}" + str(e.value).split(expected, 1)[1]
    with pytest.raises(ResultsError, match="no such results directory"):
        RunDirectory.open(tmp_path / "nowhere")


def test_a_folder_without_a_resolved_spec_has_none(finished, tmp_path):
    out, _ = finished
    d = Path(shutil.copytree(out, tmp_path / "d"))
    (d / RESOLVED).unlink()
    run_dir = RunDirectory.open(d)
    assert run_dir.document == {} and run_dir.spec is None and run_dir.sweep_values() == {}
    with pytest.raises(ResultsError, match="holds no resolved spec"):
        Results.load(d)
    assert verify_directory(run_dir)[1] == []  # verify goes by the table alone


def _reads_of_the_resolved_spec(monkeypatch) -> list[str]:
    """Every read of a spec.resolved.yaml from now on, by whatever route (bytes, text or open)."""
    seen: list[str] = []
    for name in ("read_bytes", "read_text"):
        original = getattr(pathlib.Path, name)

        def counted(self, *a, _original=original, _name=name, **kw):
            if self.name == RESOLVED:
                seen.append(_name)
            return _original(self, *a, **kw)

        monkeypatch.setattr(pathlib.Path, name, counted)
    import builtins

    real_open = builtins.open

    def counted_open(file, *a, **kw):
        if Path(str(file)).name == RESOLVED:
            seen.append("open")
        return real_open(file, *a, **kw)

    monkeypatch.setattr(builtins, "open", counted_open)
    return seen


@pytest.mark.parametrize("command", ["load", "verify", pytest.param("report", marks=pytest.mark.slow), "export"])
def test_every_reader_reads_the_resolved_spec_once(finished, tmp_path, monkeypatch, command):
    out, _ = finished
    d = Path(shutil.copytree(out, tmp_path / "d"))
    seen = _reads_of_the_resolved_spec(monkeypatch)
    if command == "load":
        assert Results.load(d).rows
    elif command == "verify":
        assert verify_directory(RunDirectory.open(d))[1] == []
    elif command == "report":
        rep = write_report(d)
        assert any(f.stem == "scenario" for f in rep["figures"])  # drawn with the experiment's components
    else:
        assert export_results(d)
    assert seen == ["read_bytes"], seen


def test_export_and_report_refuse_a_changed_input_by_name(tmp_path):
    route = tmp_path / "route.geojson"
    shutil.copy(ROOT / "specs/examples/data/field.geojson", route)
    raw = {"name": "geo", "seed": 1, "trials": 1,
           "scenario": {"path": {"type": "geojson", "file": str(route), "feature": "headland-route"},
                        "footprint": {"type": "disk", "radius": 10.0}, "points": {"from_path": True}},
           "schedulers": [{"type": "constant", "segments": 50}],
           "evaluation": {"duration": 300.0, "window": 100.0}, "executor": "serial"}
    out = tmp_path / "out"
    run(load_spec(raw), out=out, progress=False)
    doc = json.loads(route.read_text())
    doc["features"][0]["properties"]["changed"] = True
    route.write_text(json.dumps(doc))
    assert RunDirectory.open(out).changed_inputs()[0].startswith(f"{str(route)!r} has changed since the run read it")
    with pytest.raises(ResultsError, match="route.geojson' has changed since the run read it"):
        export_results(out)
    rep = write_report(out)
    assert any(n.startswith("scenario drawing skipped: ") and "route.geojson' has changed" in n for n in rep["notes"])
