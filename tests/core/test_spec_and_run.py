"""Specs: sweeps, overrides, TOML, reproducibility; random points; the results store."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from sensorsched import ScenarioError, SpecError
from sensorsched._internal.experiment import run
from sensorsched._internal.resolve import resolve
from sensorsched._internal.spec import load_spec, parse_spec
from sensorsched.intervals import find_overlaps

ROOT = Path(__file__).resolve().parents[2]
CONST = ROOT / "specs/examples/constant.yaml"


def test_sweep_grid_labels_and_values():
    spec = load_spec(CONST, overrides=["sweep={points.count: [2, 4], vehicle.v_max: [10, 30]}"])
    pts = resolve(spec).points
    assert [p.label for p in pts] == ["points.count=2,vehicle.v_max=10", "points.count=2,vehicle.v_max=30",
                                      "points.count=4,vehicle.v_max=10", "points.count=4,vehicle.v_max=30"]
    assert [p.settings.scenario.points.count for p in pts] == [2, 2, 4, 4]
    assert [p.settings.scenario.vehicle.v_max for p in pts] == [10, 30, 10, 30]


def test_sweep_value_errors_name_the_sweep_point():
    spec = load_spec(CONST, overrides=["sweep={vehicle.v_max: [30, 0.05]}"])
    with pytest.raises(SpecError, match=r"sweep vehicle.v_max=0.05.*scenario.vehicle"):
        resolve(spec, source="x.yaml")


def test_toml_and_yaml_give_the_same_spec(tmp_path):
    import tomli_w

    raw = yaml.safe_load(CONST.read_text())
    (tmp_path / "c.toml").write_bytes(tomli_w.dumps(raw).encode())
    assert load_spec(tmp_path / "c.toml").digest() == load_spec(CONST).digest()


def test_resolved_spec_round_trips(tmp_path):
    spec = load_spec(CONST)
    again = parse_spec(json.loads(json.dumps(spec.model_dump(mode="json"))))
    assert again == spec and again.digest() == spec.digest()


def test_same_spec_and_seed_give_identical_results(tmp_path):
    spec = load_spec(CONST, trials=9)  # enough trials that "processes" really starts workers
    a = run(spec, out=tmp_path / "a", executor="serial", progress=False)
    b = run(spec, out=tmp_path / "b", executor="processes", workers=2, progress=False)
    assert (tmp_path / "a/results.csv").read_text() == (tmp_path / "b/results.csv").read_text()
    assert (tmp_path / "a/trials.jsonl").read_text() == (tmp_path / "b/trials.jsonl").read_text()
    other = run(load_spec(CONST, trials=9, overrides=["seed=7"]), out=tmp_path / "c", executor="serial", progress=False)
    assert [r["value"] for r in a.rows] != [r["value"] for r in other.rows]
    assert len(a.rows) == len(b.rows) == 45


def test_trial_seed_does_not_depend_on_trial_count():
    s3, s9 = load_spec(CONST, trials=3), load_spec(CONST, trials=9)
    w3, w9 = resolve(s3).points[0], resolve(s9).points[0]
    for t in range(3):
        a, b = w3.problem(t), w9.problem(t)
        assert np.array_equal(a.positions, b.positions) and np.array_equal(a.W, b.W)


def test_floats_read_back_exactly(tmp_path):
    res = run(load_spec(CONST, trials=2), out=tmp_path, executor="serial", progress=False)
    with open(tmp_path / "results.csv") as f:
        back = list(csv.DictReader(f))
    assert [float(r["value"]) for r in back] == [r["value"] for r in res.rows]
    assert all(r["bound"] == "" for r in back)


def test_rerun_resumes_and_other_spec_is_refused(tmp_path):
    from sensorsched import ResultsError

    spec = load_spec(CONST, trials=2)
    run(spec, out=tmp_path, executor="serial", progress=False)
    first = (tmp_path / "results.csv").read_text()
    run(spec, out=tmp_path, executor="serial", progress=False)
    assert (tmp_path / "results.csv").read_text() == first
    with pytest.raises(ResultsError, match="different spec"):
        run(load_spec(CONST, trials=2, overrides=["seed=1"]), out=tmp_path, executor="serial", progress=False)


@pytest.mark.parametrize("sampler", ["whole-set", "sequential"])
def test_random_points_never_overlap(sampler):
    spec = load_spec(CONST, overrides=[f"points.sampler={sampler}", "points.count=9"])
    world = resolve(spec).points[0]
    for t in range(5):
        sc = world.problem(t)
        assert sc.N == 9 and not find_overlaps(sc.intervals, sc.length)
        assert np.all(np.diff(sc.positions) > 0) and np.all((sc.W >= 0) & (sc.W <= 1))


def test_whole_set_rejection_is_bounded():
    spec = load_spec(CONST, overrides=["points.count=16", "points.max_attempts=20"])
    with pytest.raises(ScenarioError, match="in 20 attempts.*sequential"):
        resolve(spec).points[0].problem(0)


def test_records_keep_every_float_and_write_non_finite_numbers_as_null():
    import json
    import math

    import numpy as np

    from sensorsched.record import encode

    rec = {"trial": 3, "W": [0.1 + 0.2, 1e-300, 5e-324, 1.7976931348623157e308], "bound": math.inf, "x": math.nan}
    back = json.loads(encode(rec))
    assert back["W"] == rec["W"]  # every float reads back to the same bits
    assert back["bound"] is None and back["x"] is None
    text = encode({"a": np.float64(0.1) + 0.2, "b": np.int64(7), "c": np.arange(3.0), "d": np.float16(2)})
    assert json.loads(text) == {"a": 0.1 + 0.2, "b": 7, "c": [0.0, 1.0, 2.0], "d": 2.0}
    with pytest.raises(TypeError):
        encode({"where": object()})


def test_a_record_json_cannot_hold_fails_the_trial_with_a_typed_error(monkeypatch):
    from sensorsched._internal import trial
    from sensorsched._internal.spec import load_spec as load

    point = resolve(load(CONST, trials=1, overrides=["executor=serial"])).points[0]
    original = trial.trial_record
    monkeypatch.setattr(trial, "trial_record", lambda **kw: original(**kw).model_copy(update={"where": object()}))
    out = trial.run_point(point, [0])[0]
    assert isinstance(out, trial.TrialFailure) and out.kind == "ResultsError"
    assert out.message.startswith("the trial's results cannot be stored as JSON")


def test_a_record_that_would_not_read_back_fails_the_trial_in_one_line(monkeypatch):
    """The writer validates the record as its readers do: a run an evaluator described without its initial
    position is refused when the trial ends, never stored for verify or report to trip over."""
    from sensorsched._internal import trial
    from sensorsched._internal.spec import load_spec as load

    point = resolve(load(CONST, trials=1, overrides=["executor=serial"])).points[0]
    original = trial.trial_record
    monkeypatch.setattr(trial, "trial_record", lambda **kw: original(**{**kw, "runs": [
        {"scheduler": "constant", "plan_objective": "spectral-radius", "initial_position": None}]}))
    out = trial.run_point(point, [0])[0]
    assert isinstance(out, trial.TrialFailure) and out.kind == "ResultsError"
    assert out.message == ("the trial's record would not read back: runs.0.initial_position: Input should be a "
                           "valid number"), out.message
