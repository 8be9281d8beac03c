"""Hostile input of the third wave (issue 27): numbers the layer did not see, plugin selections that name
nothing. Each case here also has a row in docs/reliability.md (tests/test_reliability_doc.py)."""

from __future__ import annotations

import io
import re
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np
import pytest

from sensorsched._internal import registry
from sensorsched._internal.cli import main
from sensorsched._internal.loader import load_yaml
from sensorsched._internal.numbers import number_problem
from sensorsched.errors import PluginError


def test_an_exponent_without_a_decimal_point_is_a_number_as_in_yaml_1_2():
    doc = load_yaml("a: 1e300\nb: 2E-3\nc: -4e+2\nd: '1e3'\ne: 1_000e1\nf: 12\ng: 1.5e3\n", "x.yaml")
    assert doc == {"a": 1e300, "b": 2e-3, "c": -400.0, "d": "1e3", "e": 1e4, "f": 12, "g": 1500.0}
    assert isinstance(doc["f"], int)


@pytest.mark.parametrize("text, message", [("1e300", "1e+300 is out of range"), ("nan", "must be a number, got nan"),
                                           ("-inf", "must be finite, got -inf")])
def test_text_that_reads_as_a_number_is_checked_as_that_number(text, message):
    sub, msg = number_problem(text, float | None, path=".a_max")
    assert sub == ".a_max" and msg.startswith(message) and f"(given as the text {text!r})" in msg


def test_text_is_left_to_its_field_where_text_is_allowed_or_no_number_is_meant():
    assert number_problem("1e300", str | float) is None  # the field takes text
    assert number_problem("auto", float | None) is None  # not a number: pydantic names what it expects
    assert number_problem("12.5", float) is None  # a number within range, given as text


def _validate(*args: str) -> tuple[int, str]:
    err = io.StringIO()
    with redirect_stderr(err), redirect_stdout(io.StringIO()):
        code = main(["validate", *args])
    return code, err.getvalue()


def test_a_limit_of_1e300_is_refused_however_it_is_written(tmp_path):
    spec = tmp_path / "s.yaml"
    base = ("scenario: {path: {type: circle}, footprint: {type: disk, radius: 5.0}, points: {count: 2},\n"
            "  vehicle: {a_max: %s}}\nschedulers: [{type: constant}]\n")
    for written in ("1e300", "'1e300'", "1.0e+300"):
        spec.write_text(base % written)
        code, err = _validate(str(spec))
        assert code == 2 and "scenario.vehicle.a_max: 1e+300 is out of range" in err, (written, err)
    spec.write_text(base % "2e0")
    assert _validate(str(spec))[0] == 0
    code, err = _validate(str(spec), "--set", "vehicle.v_max=1e300")
    assert code == 2 and "scenario.vehicle.v_max: 1e+300 is out of range" in err


@pytest.mark.parametrize("var, value", [("SENSORSCHED_PLUGINS", "builtin,circle"),
                                        ("SENSORSCHED_DISABLE_PLUGINS", "knockdwn")])
def test_a_plugin_selection_naming_no_entry_point_says_so(monkeypatch, var, value):
    monkeypatch.setenv(var, value)
    bad = value.split(",")[-1]
    with pytest.raises(PluginError, match=rf"{var} names '{bad}', which no installed package declares as a "
                                          r"sensorsched entry point \(installed: .*knockdown"):
        registry.Registry().load_entry_points()


def test_a_plugin_selection_of_real_names_loads_them(monkeypatch):
    monkeypatch.setenv("SENSORSCHED_PLUGINS", "paths,footprints")
    monkeypatch.delenv("SENSORSCHED_DISABLE_PLUGINS", raising=False)
    reg = registry.Registry()
    reg.load_entry_points()
    assert "circle" in reg.names("path") and reg.names("scheduler") == []


def test_a_negative_log_det_bound_is_a_bound_whichever_objective_was_planned_for(tmp_path):
    """W = 1e-16: knockdown's log-det bound is about -66; it was refused ("a bound must be a number >= 0")
    when the plan was for the spectral radius, so a valid scenario failed to plan."""
    import csv

    from sensorsched._internal.experiment import run
    from sensorsched._internal.spec import parse_spec

    raw = {"name": "tiny-w", "trials": 1, "seed": 5, "executor": "serial",
           "scenario": {"path": {"type": "circle", "perimeter": 200.0}, "footprint": {"type": "disk", "radius": 10.0},
                        "points": {"count": 3}, "process": {"type": "wiener", "variance": 1e-16},
                        "vehicle": {"v_min": 0.1, "v_max": 10.0}},
           "schedulers": [{"type": "knockdown", "segments": 40}], "objectives": ["spectral-radius"],
           "evaluation": {"method": "exact", "objectives": ["log-det"]}}
    run(parse_spec(raw), out=tmp_path / "o", progress=False)
    rows = list(csv.DictReader(open(tmp_path / "o" / "results.csv")))
    assert rows and all(not r.get("error") for r in rows)
    assert all(float(r["bound"]) < -40 and float(r["value"]) <= float(r["bound"]) * (1 - 1e-9) for r in rows)


def _one_scheduler_registry(cls):
    reg = registry.Registry()
    reg.load_entry_points()
    reg._add("scheduler", cls, "odd-package", ())
    return reg


def test_diagnostics_that_are_not_a_mapping_are_a_failure_row_naming_the_plugin(tmp_path):
    from dataclasses import dataclass
    from typing import ClassVar

    from sensorsched import Schedule, Scheduler
    from sensorsched._internal.experiment import run
    from sensorsched._internal.resolve import resolve
    from sensorsched._internal.spec import parse_spec

    @dataclass(frozen=True, kw_only=True)
    class Listy(Scheduler):
        name: ClassVar[str] = "listy"

        def plan(self, problem, objective):
            return Schedule.from_alpha([1.0 / problem.v_max] * self.segments, problem.length,
                                       diagnostics=["a", "list"])

    raw = {"name": "listy", "trials": 1, "seed": 5, "executor": "serial",
           "scenario": {"path": {"type": "circle", "perimeter": 200.0}, "footprint": {"type": "disk", "radius": 10.0},
                        "points": {"count": 3}, "vehicle": {"v_min": 0.1, "v_max": 10.0}},
           "schedulers": [{"type": "listy", "segments": 20}, {"type": "constant", "segments": 20}],
           "evaluation": {"duration": 100.0, "window": 50.0, "initial_positions": [0.0]}}
    res = run(resolve(parse_spec(raw), _one_scheduler_registry(Listy)), out=tmp_path / "o", progress=False)
    failures = [r for r in res.rows if r.get("error")]
    assert len(failures) == 1 and failures[0]["scheduler"] == "listy", res.rows
    assert "plugin 'listy' (package odd-package) failed in plan" in failures[0]["error"]
    assert "its diagnostics are list, not a mapping of names to JSON data" in failures[0]["error"]
    assert any(r["scheduler"] == "constant" and r["value"] is not None for r in res.rows)


def test_a_team_vehicle_that_sees_no_point_is_refused_with_the_reason(tmp_path):
    """A second vehicle on a square far from every point: knockdown and periodic-riccati ended in
    "ValueError: zero-size array to reduction operation maximum which has no identity"."""
    from sensorsched._internal.experiment import run
    from sensorsched._internal.spec import parse_spec

    far = {"type": "polygon", "waypoints": [[1000.0, 0.0], [1100.0, 0.0], [1100.0, 100.0], [1000.0, 100.0]]}
    raw = {"name": "blind", "trials": 1, "seed": 5, "executor": "serial",
           "scenario": {"path": {"type": "circle", "perimeter": 500.0},
                        "footprint": {"type": "camera-rectangle", "along": 30.0, "across": 17.32},
                        "vehicles": [{}, {"path": far}], "points": {"count": 3}},
           "schedulers": [{"type": "knockdown", "segments": 40}, {"type": "periodic-riccati", "segments": 40},
                          {"type": "constant", "segments": 40}],
           "evaluation": {"method": "exact"}}
    res = run(parse_spec(raw), out=tmp_path / "o", progress=False)
    failures = {r["scheduler"]: r["error"] for r in res.rows if r.get("error")}
    assert set(failures) == {"knockdown", "periodic-riccati"}, failures
    assert all("vehicle 1" in e and "no point is seen from the path" in e for e in failures.values()), failures
    assert any(r["scheduler"] == "constant" and r["value"] is not None for r in res.rows)


def test_a_fault_panel_counts_the_runs_its_mean_leaves_out():
    from sensorsched._internal.report.figures import unbounded_note
    from sensorsched._internal.report.tables import fault_table

    base = {"sweep": "base", "trial": 0, "scheduler": "constant", "plan_objective": "spectral-radius",
            "evaluator": "simulate", "objective": "spectral-radius", "bound": None}
    rows = [{**base, "fault": "dropout p=0.9", "repeat": r, "value": v}
            for r, v in enumerate([float("inf"), 3.0, float("inf"), 5.0])]
    (row,) = fault_table(rows)
    assert row["runs"] == 4 and row["unbounded"] == 2 and row["mean"] == 4.0
    note = unbounded_note([("constant", "0.9", row), ("knockdown", "0.9", {**row, "unbounded": 0})])
    assert note == "unbounded runs, left out:\nconstant, 0.9: 2 of 4"
    many = unbounded_note([(f"s{k}", "outage\n400-600 s", row) for k in range(6)])
    assert many.count("\n") == 5 and "s0, outage 400-600 s: 2 of 4" in many and many.endswith("... and 2 more "
                                                                                                 "(faults.csv)")


# --- files a spec reads ----------------------------------------------------------------------------------
def test_only_regular_files_of_bounded_size_are_read(tmp_path):
    import os

    from sensorsched.inputs import read_input

    good = tmp_path / "a.json"
    good.write_bytes(b'{"type": "FeatureCollection"}')
    assert read_input(good) == good.read_bytes()
    os.mkfifo(tmp_path / "pipe")  # nobody writes it: opening it for reading would wait for ever
    (tmp_path / "zero").symlink_to("/dev/zero")  # reading it would never end
    (tmp_path / "folder").mkdir()
    for name, what in (("pipe", "a FIFO (named pipe)"), ("zero", "a character device"), ("folder", "a folder")):
        with pytest.raises(ValueError, match=rf"'{tmp_path / name}' is {re.escape(what)}, not a regular file"):
            read_input(tmp_path / name)
    with pytest.raises(ValueError, match=r"is 29 bytes, above the limit of 10 for a file a spec reads"):
        read_input(good, limit=10)
    with pytest.raises(ValueError, match=r"cannot read '.*nothere': No such file"):
        read_input(tmp_path / "nothere")


def test_a_resumed_run_refuses_a_route_file_that_changed_by_name(tmp_path):
    import shutil

    import yaml

    from sensorsched._internal.experiment import run
    from sensorsched._internal.spec import load_spec
    from sensorsched.errors import ResultsError

    root = Path(__file__).resolve().parents[2]
    shutil.copy(root / "specs/examples/data/field.geojson", tmp_path / "field.geojson")
    geo = yaml.safe_load((root / "specs/examples/geo-route.yaml").read_text())
    geo.update(trials=1, executor="serial", schedulers=[{"type": "constant", "segments": 272}])
    geo["scenario"]["path"]["file"] = "field.geojson"
    geo["evaluation"].update(duration=300.0, window=100.0, initial_positions=[0.0])
    spec_file = tmp_path / "geo.yaml"
    spec_file.write_text(yaml.safe_dump(geo))
    run(load_spec(spec_file), out=tmp_path / "o", progress=False)
    recorded = yaml.safe_load((tmp_path / "o" / "spec.resolved.yaml").read_text())["inputs"]
    assert list(recorded) == [str(tmp_path / "field.geojson")] and len(recorded[str(tmp_path / "field.geojson")]) == 64
    run(load_spec(spec_file, trials=2), out=tmp_path / "o", progress=False)  # unchanged: it resumes
    route = tmp_path / "field.geojson"
    route.write_text(route.read_text().replace("5.5317739", "5.5337739", 1))
    with pytest.raises(ResultsError, match=r"holds results of a different spec \('.*field.geojson' has changed since "
                                           r"these results were computed\)"):
        run(load_spec(spec_file, trials=4), out=tmp_path / "o", progress=False)
    assert _cli_export(tmp_path / "o")[0] == 2


def _cli_export(d: Path) -> tuple[int, str]:
    err = io.StringIO()
    with redirect_stderr(err), redirect_stdout(io.StringIO()):
        code = main(["export", str(d)])
    assert "has changed since the run read it" in err.getvalue(), err.getvalue()
    return code, err.getvalue()


# --- a budget before work --------------------------------------------------------------------------------
def test_the_soft_budget_refuses_with_the_estimate_and_allow_large_goes_on(tmp_path):
    import yaml

    from sensorsched._internal.resolve import resolve
    from sensorsched._internal.spec import load_spec
    from sensorsched.errors import SpecError

    root = Path(__file__).resolve().parents[2]
    raw = yaml.safe_load((root / "specs/examples/constant.yaml").read_text())
    raw.update(trials=1)
    raw["evaluation"]["faults"] = [{"type": "outage", "rate": 1e5, "mean": 1e-3}]
    spec_file = tmp_path / "s.yaml"
    spec_file.write_text(yaml.safe_dump(raw))
    with pytest.raises(SpecError, match=r"evaluation.faults\[0\]: outage rate=100000 mean=0.001 draws about 6e\+07 "
                                        r"random events in one run of 600 s .*allow_large: true"):
        resolve(load_spec(spec_file))
    resolve(load_spec(spec_file, overrides=["allow_large=true"]))  # the estimate is the only objection
    a, b = load_spec(spec_file), load_spec(spec_file, overrides=["allow_large=true"])
    assert a.store_digest() == b.store_digest()  # how a run is allowed to go does not change its results


def test_outages_are_drawn_as_the_scalar_loop_drew_them():
    """The vectorised outage draw gives the lost instants and leaves the generator where the loop of
    alternating exponential calls (the implementation before) did."""
    from sensorsched_faults.models import Outage

    def loop(model, t, vehicles, rng):
        lost = np.zeros((vehicles, t.size), dtype=bool)
        for v in range(vehicles):
            clock = 0.0
            while True:
                clock += rng.exponential(1.0 / model.rate)
                if clock > t[-1]:
                    break
                length = rng.exponential(model.mean)
                lost[v, (t >= clock) & (t < clock + length)] = True
                clock += length
        return lost

    meta = np.random.default_rng(9)
    for seed in range(60):
        model = Outage(rate=float(10 ** meta.uniform(-3, 0.5)), mean=float(10 ** meta.uniform(-2, 2)))
        t = np.arange(int(meta.integers(1, 700))) / float(meta.choice([0.5, 1.0, 2.0]))
        vehicles = int(meta.integers(1, 4))
        r1, r2 = np.random.default_rng(seed), np.random.default_rng(seed)
        assert np.array_equal(model.realise(t, vehicles, r1).lost, loop(model, t, vehicles, r2)), seed
        assert r1.random() == r2.random()


# --- records checked where they are read ---------------------------------------------------------------
@pytest.mark.parametrize("damage, message", [
    (lambda r: r["schedules"][0]["trajectory"][3].__setitem__(1, -2.0),
     r"schedules\[0\]\.trajectory\[3\]: knot \[.*, -2\.0\] must be finite with a positive speed"),
    (lambda r: r["schedules"][0]["trajectory"][3].__setitem__(0, 1e6),
     r"schedules\[0\]\.trajectory\[4\]: knot positions must not fall"),
    (lambda r: r.__setitem__("A", [[0.1, 0.2]]), r"A: has shape \(1, 2\) for 8 points"),
    (lambda r: r.__setitem__("W", [1.0, 2.0]), r"W: has shape \(2,\) for 8 points"),
    (lambda r: r.__setitem__("runs", [{"scheduler": "knockdown", "plan_objective": "spectral-radius",
                                       "initial_position": 0.0, "dropped": [10**9]}]),
     r"runs\[0\]\.dropped: instant 1000000000 is outside the run's 301 sample instants"),
])
def test_a_damaged_record_is_one_line_naming_file_line_and_key(tmp_path, damage, message):
    import json
    import shutil

    import yaml

    from sensorsched._internal.experiment import run
    from sensorsched._internal.spec import load_spec
    from sensorsched.errors import ResultsError
    from sensorsched.record import parse_record

    root = Path(__file__).resolve().parents[2]
    shutil.copy(root / "specs/examples/data/field.geojson", tmp_path / "field.geojson")
    geo = yaml.safe_load((root / "specs/examples/geo-route.yaml").read_text())
    geo.update(trials=1, executor="serial", schedulers=[{"type": "knockdown", "segments": 272}])
    geo["scenario"]["path"]["file"] = "field.geojson"
    geo["evaluation"].update(duration=300.0, window=100.0, initial_positions=[0.0])
    (tmp_path / "geo.yaml").write_text(yaml.safe_dump(geo))
    run(load_spec(tmp_path / "geo.yaml"), out=tmp_path / "o", progress=False)
    rec = json.loads((tmp_path / "o" / "trials.jsonl").read_text().splitlines()[0])
    parse_record(json.dumps(rec))  # the record as written reads back
    damage(rec)
    with pytest.raises(ResultsError, match=r"^x\.jsonl:1: " + message):
        parse_record(json.dumps(rec), "x.jsonl:1")


# --- random mutations of every example spec ------------------------------------------------------------
def _example_specs():
    root = Path(__file__).resolve().parents[2]
    return sorted((root / "specs" / "examples").glob("*.yaml"))


def _leaf_paths(node, prefix=()):
    if prefix:
        yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaf_paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _leaf_paths(v, (*prefix, i))


@pytest.mark.slow
@pytest.mark.parametrize("spec_file", _example_specs(), ids=lambda p: p.stem)
def test_random_mutations_of_every_example_spec_are_clean_one_line_errors(spec_file):
    """Any value of any key of an example spec (the second and third waves' included) replaced by junk or
    deleted: the spec loads and its first trial's problem is built, or one line names the file."""
    import copy

    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    from sensorsched._internal.resolve import resolve
    from sensorsched._internal.spec import load_spec, parse_spec
    from sensorsched.errors import ScenarioError, SpecError

    base = load_spec(spec_file).model_dump(mode="json")
    base.pop("sweep", None)  # the first sweep point's values are the base's
    paths = list(_leaf_paths(base))
    junk = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**12), st.floats(allow_nan=True),
                     st.sampled_from([1e300, -1e300, float("inf"), "1e300", "nan", "", "x" * 40]),
                     st.text(max_size=6), st.lists(st.floats(-1e3, 1e3), max_size=3),
                     st.dictionaries(st.text(max_size=4), st.integers(), max_size=2))

    tried = []

    @settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(st.sampled_from(paths), junk, st.booleans())
    def mutate(path, value, delete):
        tried.append(path)
        raw = copy.deepcopy(base)
        node = raw
        for k in path[:-1]:
            node = node[k]
        if delete and isinstance(node, dict):
            del node[path[-1]]
        else:
            node[path[-1]] = value
        raw["trials"] = 1
        try:
            resolve(parse_spec(raw, source="mutated.yaml")).points[0].problem(0)
        except SpecError as e:
            assert str(e).startswith("mutated.yaml") and "\n" not in str(e), str(e)
        except ScenarioError as e:
            assert "\n" not in str(e) and str(e).strip(), str(e)

    mutate()
    assert len(set(tried)) > 10  # many keys of the spec were tried
