"""The report's gap to the lower bound and its "worse than constant" flag (report/gaps.py, tables.py, html.py)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from sensorsched._internal.cli import main
from sensorsched._internal.experiment import Results
from sensorsched._internal.report import load_run, write_report
from sensorsched._internal.report.gaps import add_gaps, constant_note, flag_rows, full_speed, gap
from sensorsched._internal.report.html import page
from sensorsched._internal.report.tables import summarise, summary_text, value_columns
from sensorsched.evaluate.simulate import window_start
from sensorsched.lowerbound import lower_bound

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "specs" / "examples"


def _run(spec: Path, out: Path, *extra: str) -> Path:
    assert main(["run", str(spec), "--out", str(out), "--executor", "serial", "--no-progress", "-q", *extra]) == 0
    return out


def _csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def knockdown_run(tmp_path_factory):
    return _run(EXAMPLES / "knockdown.yaml", tmp_path_factory.mktemp("kd") / "out", "--trials", "3",
                "--set", "evaluation.method=[simulate, exact]")


def test_gap_formula():
    assert gap(12.0, 10.0, False, 3) == pytest.approx(20.0)
    assert gap(math.inf, 10.0, False, 3) == math.inf
    assert gap(5.0, 0.0, False, 3) is None  # no positive bound: no gap
    # log-det: the change of the geometric-mean variance of the N points
    assert gap(4 * math.log(1.1) + 2.0, 2.0, True, 4) == pytest.approx(10.0)
    assert gap(1.0, -math.inf, True, 4) is None


def test_the_gap_column_is_the_gap_to_the_bound_recomputed_from_each_trial(knockdown_run):
    write_report(knockdown_run, figures=False)
    rows, records = load_run(knockdown_run)
    problems = {(r.sweep, r.trial): (r.problem(), r) for r in records}
    gaps = {}
    for row in rows:
        pr, rec = problems[(row["sweep"], row["trial"])]
        after = window_start(rec.duration, rec.window, pr.rate) if row["evaluator"] == "simulate" else None
        lb = lower_bound(pr, row["objective"], after=after)
        g = 100 * (row["value"] - lb) / lb
        assert g > 0  # nothing is below the certified bound
        gaps.setdefault((row["scheduler"], row["evaluator"]), []).append(g)
    summary = _csv(knockdown_run / "report" / "summary.csv")
    assert {"lower_bound", "gap", "worse_than_constant"} <= set(summary[0])
    for s in summary:
        assert float(s["gap"]) == pytest.approx(np.median(gaps[(s["scheduler"], s["evaluator"])]), rel=1e-9)
    # the flag counts the rows that constant speed beats on the same trial, evaluator and initial position
    by = {(r["trial"], r["evaluator"], r["initial_position"]): r["value"] for r in rows if r["scheduler"] == "constant"}
    for s in summary:
        if s["scheduler"] == "constant":
            assert s["worse_than_constant"] == ""
            continue
        worse = sum(1 for r in rows if r["scheduler"] == s["scheduler"] and r["evaluator"] == s["evaluator"]
                    and r["value"] > by[(r["trial"], r["evaluator"], r["initial_position"])] * (1 + 1e-9))
        assert int(s["worse_than_constant"]) == worse
    text = (knockdown_run / "report" / "summary.md").read_text()
    assert "lower_bound" in text and "worse_than_constant:" in text


def test_without_a_constant_scheduler_constant_speed_is_flown_from_the_records(knockdown_run, tmp_path):
    spec = yaml.safe_load((EXAMPLES / "knockdown.yaml").read_text())
    spec["schedulers"] = [s for s in spec["schedulers"] if s["type"] != "constant"]
    spec["extends"] = str(EXAMPLES / "constant.yaml")
    path = tmp_path / "alone.yaml"
    path.write_text(yaml.safe_dump(spec))
    out = _run(path, tmp_path / "out", "--trials", "3", "--set", "evaluation.method=[simulate, exact]")
    rep = write_report(out, figures=False)
    assert any("flown from the trial records in 3 trial(s)" in n for n in rep["notes"])
    with_constant, _ = load_run(knockdown_run)
    const = {(r["trial"], r["evaluator"], r["initial_position"]): r["value"] for r in with_constant
             if r["scheduler"] == "constant"}
    compared = [r for r in rep["rows"] if r.get("constant_value") is not None]
    assert len(compared) == len(rep["rows"])
    for r in compared:
        assert r["constant_value"] == const[(r["trial"], r["evaluator"], r["initial_position"])]
    # the terminal summary names what it compared with (here: nothing, the run has no constant scheduler)
    assert "none in 3 trial(s)" in Results.load(out).summary()


def _row(**kw):
    base = {"sweep": "base", "trial": 0, "scheduler": "s", "plugin": "s", "plan_objective": "trace",
            "evaluator": "exact", "objective": "trace", "initial_position": None, "value": 1.0}
    base.update(kw)
    return base


def test_the_flag_compares_the_objective_a_schedule_planned_for():
    key = ("base", 0, "exact")
    const = {(*key, "trace", None, "", None): 10.0, (*key, "log-det", None, "", None): -2.0}
    rows = [_row(scheduler="c", value=10.0),  # constant speed itself (under any label): never flagged
            _row(scheduler="c", objective="log-det", value=-2.0),
            _row(value=10.0 + 1e-7),  # worse by more than 1e-9 relative
            _row(scheduler="t", value=10.0 + 1e-9),  # within the tolerance
            _row(scheduler="u", plan_objective="log-det", objective="log-det", value=-2.0 + 1e-8),
            _row(scheduler="w", objective="log-det", value=-1.0),  # planned for the trace: not compared
            _row(scheduler="i", value=math.inf)]
    flag_rows(rows, const, {("base", 0): {("c", "trace")}})
    flags = {r["scheduler"] + "/" + r["objective"]: r.get("worse_than_constant") for r in rows}
    assert flags == {"c/trace": None, "c/log-det": None, "s/trace": True, "t/trace": False,
                     "u/log-det": True, "w/log-det": None, "i/trace": True}
    note = constant_note(rows, {"run": 1, "records": 0, "none": 0})
    assert "3 of 4 row(s)" in note
    table = summarise(rows)
    assert "worse_than_constant" in value_columns(rows)
    assert {t["scheduler"]: t.get("worse_than_constant") for t in table}["s"] == 1
    html = page(title="t", meta=[], notes=[], tables=[("summary", "Values", "", table, value_columns(rows))],
                figures=[])
    assert html.count('class="warn"') == 3 and '<tr class="worse">' in html
    assert "worse_than_constant: 3 of 4" in summary_text(rows, None, notes=[note])


def test_a_schedule_that_flies_v_max_everywhere_is_constant_speed_whatever_its_label(tmp_path):
    # first-order on the paper's circle flies v_max everywhere (docs/baselines.md): it is constant speed too
    out = _run(EXAMPLES / "nominal.yaml", tmp_path / "out", "--trials", "1")
    rep = write_report(out, figures=False)
    rec = rep["records"][0]
    assert full_speed(rec) == [("constant", "spectral-radius"), ("first-order", "spectral-radius")]
    flagged = {r["scheduler"] for r in rep["rows"] if r.get("worse_than_constant") is not None}
    assert flagged == {"knockdown"}


# --- no row of an example spec is below the bound ------------------------------------------------------------

QUICK = ["knockdown", "two-loops", "correlated"]
SLOW = sorted(p.stem for p in EXAMPLES.glob("*.yaml") if p.stem not in QUICK)


def _speed_error_labels(out: Path) -> set[str] | None:
    doc = yaml.safe_load((out / "spec.resolved.yaml").read_text())
    faults = ((doc.get("spec") or {}).get("evaluation") or {}).get("faults") or []
    labels = set()
    for f in faults:
        if f.get("type") == "speed-error":
            if not f.get("label"):
                return None  # cannot tell its rows apart: skip every faulty row
            labels.add(f["label"])
    return labels


def _check_spec(name: str, tmp_path: Path) -> None:
    out = _run(EXAMPLES / f"{name}.yaml", tmp_path / "out", "--trials", "1")
    rows, records = load_run(out)
    add_gaps(rows, records)
    fast = _speed_error_labels(out)
    checked = 0
    for r in rows:
        if r.get("value") is None or r.get("lower_bound") is None:
            continue
        if r.get("fault") and (fast is None or r["fault"] in fast):
            continue  # a speed error may carry a vehicle above v_max: not covered by the bound
        lb = r["lower_bound"]
        assert r["value"] >= lb - 1e-9 * abs(lb), (name, r)
        checked += 1
    assert checked


@pytest.mark.parametrize("name", QUICK)
def test_no_row_of_an_example_spec_is_below_the_bound(name, tmp_path):
    _check_spec(name, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("name", SLOW)
def test_no_row_of_any_example_spec_is_below_the_bound(name, tmp_path):
    _check_spec(name, tmp_path)
