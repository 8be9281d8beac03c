"""A refusal or a plugin's exception in one trial is a recorded failure row; the experiment goes on.

Also: a run directory resumes when trials are added (trial t does not depend on the trial count).
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from typing import ClassVar

import pytest

from sensorsched import PlanningError, Schedule, Scheduler
from sensorsched._internal.experiment import ERRORS_LOG, run
from sensorsched._internal.registry import Registry
from sensorsched._internal.resolve import resolve
from sensorsched._internal.results import read_results_csv
from sensorsched._internal.spec import load_spec
from sensorsched._internal.verify import verify_directory
from sensorsched.record import read_records


@dataclass(frozen=True, kw_only=True)
class Picky(Scheduler):
    """Refuses problems whose largest W_i is above ``refuse_above``; raises KeyError (a bug) on ``buggy`` points."""

    name: ClassVar[str] = "picky"
    refuse_above: float = 10.0
    buggy: int = -1

    def plan(self, problem, objective):
        if problem.N == self.buggy:
            raise KeyError("no such key")
        if problem.W_diag.max() > self.refuse_above:
            raise PlanningError(f"picky: W_max = {problem.W_diag.max():.3f} is above {self.refuse_above}")
        return Schedule.from_alpha([1.0 / problem.v_max] * self.segments, problem.length)


@pytest.fixture
def picky_registry():
    reg = Registry()
    reg.load_entry_points()
    reg._add("scheduler", Picky, "tests", ())
    return reg


def _spec(**top):
    raw = {"name": "picky", "trials": 4, "seed": 3, "executor": "serial",
           "scenario": {"path": {"type": "circle", "perimeter": 500.0}, "footprint": {"type": "disk", "radius": 10.0},
                        "points": {"count": 3}, "process": {"type": "wiener", "low": 0.0, "high": 1.0}},
           "schedulers": [{"type": "constant", "segments": 50}, {"type": "picky", "segments": 50, "refuse_above": 0.9}],
           "objectives": ["spectral-radius", "trace"],
           "evaluation": {"initial_positions": [0.0, 10.0]}}
    raw.update(top)
    return load_spec(raw)


def _refusing_trials(spec, reg):
    exp = resolve(spec, reg)
    return [t for t in range(spec.trials) if exp.points[0].problem(t).W_diag.max() > 0.9]


def test_a_refusal_is_a_failure_row_and_the_rest_of_the_results_stay(tmp_path, picky_registry, caplog):
    spec = _spec()
    refused = _refusing_trials(spec, picky_registry)
    assert 0 < len(refused) < spec.trials  # the seed gives both kinds of trial
    with caplog.at_level(logging.WARNING, logger="sensorsched"):
        res = run(resolve(spec, picky_registry), out=tmp_path / "o", progress=False)
    failures = [r for r in res.rows if r.get("error")]
    # one failure row per refused trial and planning objective, with the sweep, trial and scheduler
    assert sorted((r["trial"], r["plan_objective"]) for r in failures) == sorted(
        (t, o) for t in refused for o in ("spectral-radius", "trace"))
    for r in failures:
        assert r["scheduler"] == "picky" and r["evaluator"] == "" and r["value"] is None
        assert r["error"].startswith("picky: W_max = ")
    # every other schedule has its results: constant in every trial, picky in the others
    values = {(r["trial"], r["scheduler"]) for r in res.rows if r["value"] is not None}
    assert values == {(t, "constant") for t in range(4)} | {(t, "picky") for t in range(4) if t not in refused}
    # the record lists the failure, so that verify knows the row is expected
    recs = {r.trial: r for r in read_records(tmp_path / "o" / "trials.jsonl")}
    assert [f.stage for f in recs[refused[0]].failures] == ["plan", "plan"]
    assert recs[refused[0]].failures[0].message == failures[0]["error"]
    assert all(not recs[t].failures for t in range(4) if t not in refused)
    checked, bad = verify_directory(tmp_path / "o")
    assert not bad and checked == len(res.rows)
    # results.csv carries the error column; one console line per failure names sweep, trial and scheduler
    csv_rows = read_results_csv(tmp_path / "o" / "results.csv")
    assert [r["error"] for r in csv_rows if r["error"]] == [r["error"] for r in failures]
    lines = [m.getMessage() for m in caplog.records if m.getMessage().startswith("failed:")]
    assert len(lines) == len(failures)
    assert f"sweep 'base' trial {refused[0]} scheduler 'picky' (planned for spectral-radius)" in lines[0]


def test_a_changed_failure_message_is_reported_by_verify(tmp_path, picky_registry):
    run(resolve(_spec(), picky_registry), out=tmp_path / "o", progress=False)
    csv = tmp_path / "o" / "results.csv"
    csv.write_text(csv.read_text().replace("is above 0.9", "is above 0.8", 1))
    _, bad = verify_directory(tmp_path / "o")
    assert len(bad) == 1 and "failure row" in str(bad[0])


def test_on_error_stop_stops_with_one_line(tmp_path, picky_registry):
    spec = _spec(on_error="stop")
    refused = _refusing_trials(spec, picky_registry)
    with pytest.raises(PlanningError, match=rf"sweep 'base' trial {refused[0]}: picky: W_max"):
        run(resolve(spec, picky_registry), out=tmp_path / "o", progress=False)
    assert not (tmp_path / "o" / "results.csv").exists()


def test_a_plugin_exception_keeps_its_traceback_in_the_log(tmp_path, picky_registry, caplog):
    spec = _spec(schedulers=[{"type": "constant", "segments": 50}, {"type": "picky", "segments": 50, "buggy": 3}],
                 sweep={"points.count": [2, 3]})
    with caplog.at_level(logging.WARNING, logger="sensorsched"):
        res = run(resolve(spec, picky_registry), out=tmp_path / "o", progress=False)
    bugs = [r for r in res.rows if r.get("error")]
    assert {r["sweep"] for r in bugs} == {"points.count=3"} and len(bugs) == 4 * 2
    assert bugs[0]["error"] == ("plugin 'picky' (package tests) failed in plan for sweep 'points.count=3' trial 0 "
                                "(planning for spectral-radius): KeyError: 'no such key'")
    log = (tmp_path / "o" / ERRORS_LOG).read_text()
    assert "Traceback (most recent call last)" in log and "raise KeyError" in log
    line = next(m.getMessage() for m in caplog.records if "KeyError" in m.getMessage())
    assert "\n" not in line and "plugin 'picky' (package tests) failed in plan for sweep 'points.count=3' trial 0" \
        in line and ERRORS_LOG in line
    assert {r["sweep"] for r in res.rows if r["value"] is not None} == {"points.count=2", "points.count=3"}


def test_a_scenario_that_cannot_be_built_is_one_failure_row_without_a_record(tmp_path, picky_registry):
    # 6 regions of 20 m fit on 500 m easily, but with 2 attempts the whole-set sampler gives up on some draws
    spec = _spec(trials=6, scenario={"path": {"type": "circle", "perimeter": 500.0},
                                     "footprint": {"type": "disk", "radius": 10.0},
                                     "points": {"count": 6, "max_attempts": 2}})
    res = run(resolve(spec, picky_registry), out=tmp_path / "o", progress=False)
    failed = sorted({r["trial"] for r in res.rows if r.get("error") and r["scheduler"] == ""})
    assert 0 < len(failed) < 6
    for t in failed:
        mine = [r for r in res.rows if r["trial"] == t]
        assert len(mine) == 1 and "attempts" in mine[0]["error"]
    assert sorted(r.trial for r in res.records) == [t for t in range(6) if t not in failed]
    assert not verify_directory(tmp_path / "o")[1]


def test_every_trial_failing_is_an_error(tmp_path, picky_registry):
    spec = _spec(schedulers=[{"type": "picky", "refuse_above": -1.0}], trials=2)
    with pytest.raises(PlanningError, match="every other of the 2 trials failed"):
        run(resolve(spec, picky_registry), out=tmp_path / "o", progress=False)


def test_adding_trials_resumes_a_finished_run(tmp_path):
    spec4 = load_spec(_spec().model_dump(mode="json") | {"schedulers": [{"type": "constant", "segments": 50}]})
    ran: list[int] = []
    run(spec4.model_copy(update={"trials": 2}), out=tmp_path / "o", progress=False)
    res = run(spec4, out=tmp_path / "o", progress=False, on_trial=lambda s, t, rows: ran.append(t))
    assert ran == [2, 3]  # only the new trials ran
    run(spec4, out=tmp_path / "fresh", progress=False)
    assert (tmp_path / "o" / "results.csv").read_bytes() == (tmp_path / "fresh" / "results.csv").read_bytes()
    assert len(res.records) == 4
    # fewer trials than stored: the export holds the run's own trials only
    one = run(spec4.model_copy(update={"trials": 1}), out=tmp_path / "o", progress=False)
    assert {r["trial"] for r in one.rows} == {0} and len(one.records) == 1
    rows = (tmp_path / "o" / "results.csv").read_text().splitlines()
    assert all(json.dumps(line) and line.split(",")[1] == "0" for line in rows[1:])
