"""trials.jsonl through its one reader/writer: the published JSON Schema, the reader's line numbers,
and the Problem rebuilt from a record equal to the one the trial planned on."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from sensorsched import ResultsError
from sensorsched._internal.experiment import run
from sensorsched._internal.resolve import resolve
from sensorsched._internal.spec import load_spec
from sensorsched.record import SCHEMA_VERSION, json_schema, read_records

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def nominal_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("rec") / "out"
    spec = load_spec(ROOT / "specs/examples/nominal.yaml", trials=2, overrides=["executor=serial",
                                                                                 "evaluation.method=[simulate, exact]"])
    run(spec, out=out, progress=False)
    return spec, out


def test_every_record_of_a_run_follows_the_published_schema(nominal_run):
    _, out = nominal_run
    validator = jsonschema.Draft202012Validator(json_schema())
    lines = (out / "trials.jsonl").read_text().splitlines()
    assert lines
    for line in lines:
        validator.validate(json.loads(line))
    bad = json.loads(lines[0])
    del bad["points"]
    assert not validator.is_valid(bad)


def test_the_schema_command_prints_the_same_schema():
    r = subprocess.run([sys.executable, "-m", "sensorsched", "schema", "record"], capture_output=True, text=True,
                       check=True)
    assert json.loads(r.stdout) == json_schema()


def test_the_problem_rebuilt_from_a_record_is_the_planned_one(nominal_run):
    spec, out = nominal_run
    point = resolve(spec).points[0]
    for rec in read_records(out / "trials.jsonl"):
        assert rec.schema_version == SCHEMA_VERSION
        a, b = point.problem(rec.trial), rec.problem()
        assert a.length == b.length and a.rate == b.rate and (a.v_min, a.v_max) == (b.v_min, b.v_max)
        assert np.array_equal(a.W, b.W) and np.array_equal(a.V, b.V)
        assert a.intervals == b.intervals and np.array_equal(a.positions, b.positions)


def test_a_damaged_record_is_named_by_its_line(tmp_path):
    f = tmp_path / "trials.jsonl"
    good = json.dumps({"sweep": "base", "trial": 0})
    f.write_text(good + "\n[1, 2]\n")
    with pytest.raises(ResultsError, match=r"trials.jsonl:1: path_length: Field required"):
        list(read_records(f))
    f.write_text("\n{not json\n")
    with pytest.raises(ResultsError, match=r"trials.jsonl:2: not valid JSON"):
        list(read_records(f))
