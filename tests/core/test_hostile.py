"""Hostile input, broken plugins and damaged files (issue 19): one line naming the field, file or plugin;
no silent wrong answer; nothing stored or written before is lost.

The spec-value cases each have a row in docs/reliability.md (tests/test_reliability_doc.py checks the
table is current, message by message); the cases here are the ones that need a results folder, a plugin
or a numerical check. Every run is tiny (3 points, 60 s, serial) so the file takes a few seconds.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import pickle
import re
import shutil
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
import yaml

from sensorsched import Schedule, Scheduler
from sensorsched._internal.cli import main
from sensorsched._internal.experiment import run
from sensorsched._internal.registry import Registry, get_registry
from sensorsched._internal.resolve import resolve
from sensorsched._internal.results import ResultStore
from sensorsched._internal.spec import load_spec
from sensorsched._internal.verify import verify_directory
from sensorsched.errors import ResultsError
from sensorsched.kalman import update_diagonal, update_matrix
from sensorsched.profile import VelocityProfile

RAW = {"name": "hostile", "trials": 2, "seed": 5, "executor": "serial",
       "scenario": {"path": {"type": "circle", "perimeter": 200.0}, "footprint": {"type": "disk", "radius": 10.0},
                    "points": {"count": 3}, "process": {"type": "wiener", "low": 0.0, "high": 1.0},
                    "vehicle": {"v_min": 0.1, "v_max": 10.0}},
       "schedulers": [{"type": "constant", "segments": 20}],
       "evaluation": {"duration": 100.0, "window": 50.0, "initial_positions": [0.0, 7.0]}}


def _raw(**changes):
    raw = json.loads(json.dumps(RAW))
    for key, value in changes.items():
        node = raw
        *head, last = key.split(".")
        for k in head:
            node = node[k]
        node[last] = value
    return raw


def _cli(*args: str) -> tuple[int, list[str]]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(list(args))
    return code, [ln for ln in err.getvalue().splitlines() if ln.strip()]


def _snapshot(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


@pytest.fixture
def spec_file(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(RAW))
    return f


@pytest.fixture
def finished(tmp_path, spec_file):
    """A finished results folder of the spec."""
    out = tmp_path / "done"
    assert _cli("run", str(spec_file), "--out", str(out), "--no-progress")[0] == 0
    return out


# --- data lost ---------------------------------------------------------------------------------------------
def test_a_folder_that_is_not_a_results_folder_is_refused_and_left_alone(tmp_path, spec_file):
    other = tmp_path / "other"
    other.mkdir()
    (other / "results.csv").write_text("mine\n")
    link = tmp_path / "link"
    link.symlink_to(other)
    code, err = _cli("run", str(spec_file), "--out", str(link), "--no-progress")
    assert code == 2 and len(err) == 1
    assert "is not empty and is not a sensorsched results folder (it holds results.csv)" in err[0]
    assert _snapshot(other) == {"results.csv": b"mine\n"}


def test_a_results_folder_without_its_store_keeps_its_tables_from_another_spec(finished, spec_file):
    (finished / "store.sqlite").unlink()
    before = _snapshot(finished)
    code, err = _cli("run", str(spec_file), "--out", str(finished), "--set", "seed=99", "--no-progress")
    assert code == 2 and len(err) == 1 and "holds results of a different spec (spec.resolved.yaml records" in err[0]
    assert _snapshot(finished) == before


@pytest.mark.parametrize(("out", "expected"), [("", "--out: the folder name is empty"),
                                               ("afile", "afile: is a file, not a folder")])
def test_an_empty_or_file_out_is_refused(tmp_path, spec_file, monkeypatch, out, expected):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("x")
    before = _snapshot(tmp_path)
    code, err = _cli("run", str(spec_file), "--out", out, "--no-progress")
    assert code == 2 and len(err) == 1 and expected in err[0]
    assert _snapshot(tmp_path) == before


def test_a_damaged_stored_trial_never_replaces_the_tables_and_is_run_again(finished, spec_file, caplog):
    tables = {n: (finished / n).read_bytes() for n in ("results.csv", "trials.jsonl")}
    for damage in ("record = '{bad'", "rows = 'not json'"):
        with sqlite3.connect(finished / "store.sqlite") as con:
            con.execute(f"UPDATE trials SET {damage} WHERE trial = 1")
        store = ResultStore(finished, load_spec(spec_file).store_digest())
        with pytest.raises(ResultsError, match=r"1 stored trial\(s\) are damaged \(first: sweep point 0 trial 1, not "
                                               r"valid JSON: .*\); they are removed from the store and nothing was "
                                               r"exported: results.csv and trials.jsonl are left as they were"):
            store.export()
        assert {n: (finished / n).read_bytes() for n in tables} == tables
        assert store.done() == {(0, 0)}  # removed, so that a run computes it again ...
        store.db.close()
        assert _cli("run", str(spec_file), "--out", str(finished), "--no-progress")[0] == 0
        assert {n: (finished / n).read_bytes() for n in tables} == tables  # ... the same
    with sqlite3.connect(finished / "store.sqlite") as con:  # found by the run itself: computed again at once
        con.execute("UPDATE trials SET record = '[' WHERE trial = 0")
    code, err = _cli("run", str(spec_file), "--out", str(finished), "--no-progress")
    assert code == 0 and any("stored trial(s) are damaged" in e and "they are computed again" in e for e in err)
    assert {n: (finished / n).read_bytes() for n in tables} == tables


@pytest.mark.parametrize("errno_name", ["ENOSPC", "EROFS"])
def test_a_full_or_read_only_disk_is_one_line_and_keeps_the_previous_tables(finished, spec_file, monkeypatch,
                                                                            errno_name):
    import errno

    from sensorsched._internal import results

    before = _snapshot(finished)

    def failing(fd):
        raise OSError(getattr(errno, errno_name), os.strerror(getattr(errno, errno_name)))

    monkeypatch.setattr(results.os, "fsync", failing)
    code, err = _cli("run", str(spec_file), "--out", str(finished), "--trials", "3", "--no-progress")
    assert code == 2 and len(err) == 1
    assert "cannot write (" in err[0] and "is left as it was" in err[0]
    after = _snapshot(finished)
    assert {k: after[k] for k in ("results.csv", "trials.jsonl")} == {k: before[k] for k in
                                                                     ("results.csv", "trials.jsonl")}
    assert not [p for p in finished.iterdir() if ".tmp" in p.name]  # no temporary left behind
    monkeypatch.undo()
    assert _cli("run", str(spec_file), "--out", str(finished), "--trials", "3", "--no-progress")[0] == 0
    assert len(list((finished / "trials.jsonl").read_text().splitlines())) == 3


def test_stale_temporaries_are_removed_and_live_ones_kept(finished, spec_file):
    dead = finished / ".results.csv.tmp999999999"
    mine = finished / f".trials.jsonl.tmp{os.getppid()}"  # a process that runs
    dead.write_text("half")
    mine.write_text("busy")
    ResultStore(finished, load_spec(spec_file).store_digest()).db.close()
    assert not dead.exists() and mine.exists()


def test_a_store_with_a_page_overwritten_is_one_line_and_the_tables_stay(finished, spec_file):
    before = {n: (finished / n).read_bytes() for n in ("results.csv", "trials.jsonl")}
    db = finished / "store.sqlite"
    with sqlite3.connect(db) as con:
        con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    data = bytearray(db.read_bytes())
    page = int.from_bytes(data[16:18], "big")
    data[page:2 * page] = b"\xa5" * page  # the first page after the header page, garbage
    db.write_bytes(bytes(data))
    code, err = _cli("run", str(spec_file), "--out", str(finished), "--no-progress")
    assert code == 2 and len(err) == 1 and "store.sqlite: is damaged" in err[0], err
    assert {n: (finished / n).read_bytes() for n in before} == before


@pytest.mark.parametrize(("file", "content", "expected"), [
    ("results.csv", b"\xff\xfe garbage", "results.csv: not UTF-8 text"),
    ("results.csv", None, "results.csv:3: has "),  # truncated in its second row
    ("spec.resolved.yaml", b"- 1\n", "spec.resolved.yaml: holds no resolved spec (a damaged file?)"),
    ("trials.jsonl", b"\xff\n", "trials.jsonl:1: not UTF-8 text"),
])
def test_a_damaged_table_or_spec_is_one_line_for_report_and_export(finished, file, content, expected):
    f = finished / file
    f.write_bytes(content if content is not None else f.read_bytes()[:300])
    for command in ("report", "export") if file != "results.csv" else ("report", "verify"):
        code, err = _cli(command, str(finished))
        assert code == 2 and len(err) == 1 and expected in err[0], (command, err)
    assert not (finished / "report").exists() and not (finished / "export").exists()


# --- verify: completeness, bounds, line numbers -----------------------------------------------------------
@pytest.fixture(scope="module")
def bounded_once(tmp_path_factory):
    out = tmp_path_factory.mktemp("hostile") / "kd"
    raw = _raw(schedulers=[{"type": "knockdown", "segments": 30}], trials=1,
               **{"evaluation.method": ["simulate", "exact"]})
    run(load_spec(raw), out=out, progress=False)
    assert verify_directory(out)[1] == []
    return out


@pytest.fixture
def bounded(bounded_once, tmp_path):
    """A finished run of knockdown (with bounds) under both evaluators, a copy for each test."""
    return Path(shutil.copytree(bounded_once, tmp_path / "kd"))


def _lines(f: Path) -> list[str]:
    return f.read_text().splitlines()


def _write(f: Path, lines: list[str]) -> None:
    f.write_text("\n".join(lines) + "\n")


def test_verify_finds_a_deleted_row_a_duplicate_and_a_doctored_bound(bounded):
    csv_file = bounded / "results.csv"
    lines = _lines(csv_file)
    header = lines[0].split(",")
    b = header.index("bound")
    cells = lines[1].split(",")
    cells[b] = repr(float(cells[b]) / 2)
    doctored = [lines[0], ",".join(cells), lines[2], lines[2], *lines[4:]]  # row 4 deleted, row 3 twice
    _write(csv_file, doctored)
    problems = [str(p) for p in verify_directory(bounded)[1]]
    assert any(p.startswith("results.csv:2:") and "but the record's bound is" in p for p in problems), problems
    assert any(p.startswith("results.csv:4:") and "the same row as line 3" in p for p in problems), problems
    assert any(p.startswith("trials.jsonl:1: results.csv has no row for") for p in problems), problems


def test_verify_finds_a_bound_below_the_steady_state_that_the_rows_do_not_flag(bounded):
    csv_file, jsonl = bounded / "results.csv", bounded / "trials.jsonl"
    rec = json.loads(jsonl.read_text())
    half = rec["schedules"][0]["bound"] / 2
    rec["schedules"][0]["bound"] = half
    rec["schedules"][0]["bounds"] = {k: half for k in rec["schedules"][0]["bounds"]}
    jsonl.write_text(json.dumps(rec) + "\n")
    lines = _lines(csv_file)
    b = lines[0].split(",").index("bound")
    out = [lines[0]]
    for ln in lines[1:]:
        c = ln.split(",")
        c[b] = repr(half)
        out.append(",".join(c))
    _write(csv_file, out)
    problems = [str(p) for p in verify_directory(bounded)[1]]
    assert any("is below the schedule's own steady state" in p and "does not say so (bound_exceeded)" in p
               for p in problems), problems


def test_verify_names_a_conflicting_duplicate_record_placed_first(bounded):
    jsonl = bounded / "trials.jsonl"
    rec = json.loads(jsonl.read_text())
    rec["schedules"][0]["alpha"] = [a * 1.01 for a in rec["schedules"][0]["alpha"]]
    jsonl.write_text(json.dumps(rec) + "\n" + jsonl.read_text())
    problems = [str(p) for p in verify_directory(bounded)[1]]
    assert problems[0] == ("trials.jsonl:2: sweep 'base' trial 0 is recorded again with other contents (which of "
                           "the two the rows came from cannot be told); first at line 1")


@pytest.mark.parametrize(("damage", "expected"), [
    (lambda r: r.pop("rate"), "trials.jsonl:1: rate: Field required"),
    (lambda r: r["schedules"][0]["alpha"].__setitem__(0, -0.1),
     "trials.jsonl:1: schedules.0.alpha: inverse speed 0 is -0.1"),
    (None, "trials.jsonl:1: a record must be a JSON object, got list"),
])
def test_verify_names_the_line_of_a_record_that_is_not_one(bounded, damage, expected):
    jsonl = bounded / "trials.jsonl"
    rec = json.loads(jsonl.read_text())
    if damage is None:
        jsonl.write_text("[1, 2]\n")
    else:
        damage(rec)
        jsonl.write_text(json.dumps(rec) + "\n")
    code, err = _cli("verify", str(bounded))
    assert code == 2 and len(err) == 1 and expected in err[0]


def test_verify_refuses_a_tolerance_that_is_not_a_number(bounded):
    code, err = _cli("verify", str(bounded), "--rtol", "nan")
    assert (code, err) == (2, ["error: --rtol: must be a finite number >= 0 and below 1, got nan"])


# --- export -------------------------------------------------------------------------------------------------
def test_export_keeps_labels_that_share_a_folder_name_apart(tmp_path):
    out = tmp_path / "o"
    raw = _raw(trials=1, schedulers=[{"type": "constant", "segments": 20, "label": "a,b"},
                                     {"type": "constant", "segments": 20, "label": "a;b"}])
    run(load_spec(raw), out=out, progress=False)
    code, _ = _cli("export", str(out))
    assert code == 0
    with open(out / "export" / "index.csv", newline="") as f:
        folders = {r["scheduler"]: r["directory"] for r in csv.DictReader(f)}
    assert len(set(folders.values())) == 2
    for label, folder in folders.items():
        assert (out / "export" / folder / "waypoints.csv").is_file(), label


def test_export_refuses_a_file_as_out_and_a_spacing_that_cannot_fit(finished, tmp_path):
    (tmp_path / "afile").write_text("x")
    code, err = _cli("export", str(finished), "--out", str(tmp_path / "afile"))
    assert code == 2 and len(err) == 1 and "afile: is a file, not a folder" in err[0]
    code, err = _cli("export", str(finished), "--spacing", "1e-9")
    assert code == 2 and len(err) == 1
    assert "--spacing: 1e-09 m between waypoints gives about 2e+11 waypoints per schedule" in err[0]
    assert not (finished / "export").exists()


# --- numbers: infinity where meaningful, the Kalman update at the float limits, -inf is a value -----------
def test_every_infinite_component_field_survives_to_the_workers_and_the_digest():
    reg = get_registry()
    seen = 0
    for kind in ("process", "path", "footprint", "scheduler", "objective", "fault"):
        for name in reg.names(kind):
            cls = reg.get(kind, name)
            for field_name in getattr(cls, "infinite", ()):
                seen += 1
                assert kind == "process", "extend the spec below to this kind"
                finite = _raw(**{"scenario.process": {"type": name, field_name: 50.0}})
                infinite = _raw(**{"scenario.process": {"type": name, field_name: math.inf}})
                s_fin, s_inf = load_spec(finite), load_spec(infinite)
                assert s_inf.model_dump(mode="json")["scenario"]["process"][field_name] == math.inf
                assert yaml.safe_load(yaml.safe_dump(s_inf.model_dump(mode="json")))["scenario"]["process"][
                    field_name] == math.inf
                assert s_fin.store_digest() != s_inf.store_digest()
                point = pickle.loads(pickle.dumps(resolve(s_inf).points[0]))
                assert getattr(point.process, field_name) == math.inf
    assert seen >= 2  # wiener's correlation_length and ornstein-uhlenbeck's tau


@pytest.mark.parametrize("scale", [1e-300, 1e-200, 1.0, 1e200, 1e300])
def test_the_scalar_and_matrix_updates_stay_finite_and_exact_at_the_float_limits(scale):
    rng = np.random.default_rng(1)
    p, V = rng.uniform(0.1, 10.0, (2, 5))
    got = update_diagonal(p * scale, V * scale, np.ones(5, bool))
    assert np.all(np.isfinite(got)) and np.all(got > 0)
    assert np.allclose(got / scale, p * V / (p + V), rtol=1e-12, atol=0)
    assert np.all(got <= np.minimum(p, V) * scale)  # an observation never raises a variance
    A = rng.normal(size=(4, 4))
    cov = A @ A.T + 4 * np.eye(4)
    obs = np.array([[True, False, True, True]])
    ref = update_matrix(cov[None].copy(), V[None, :4], obs)[0]
    out = update_matrix((cov * scale)[None].copy(), V[None, :4] * scale, obs)[0]
    assert np.all(np.isfinite(out))
    assert np.allclose(out / scale, ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())
    assert np.linalg.eigvalsh(ref).min() > 0


def test_the_update_is_the_usual_formula_to_the_bit_away_from_the_limits():
    rng = np.random.default_rng(2)
    p, V = rng.uniform(0.0, 100.0, (2, 1000))
    assert np.array_equal(update_diagonal(p, V, np.ones(1000, bool)), p * V / (p + V))
    assert update_diagonal(np.array([np.inf, 0.0]), np.array([2.0, 0.0]), np.ones(2, bool)).tolist() == [2.0, 0.0]


def test_a_log_det_of_minus_infinity_is_a_value_not_unbounded():
    from sensorsched._internal.report.tables import _stats

    d = _stats([-math.inf, 1.0, 2.0, math.inf])
    assert d["n"] == 4 and d["unbounded"] == 1
    assert d["min"] == d["mean"] == -math.inf and d["max"] == 2.0 and d["median"] == 1.0
    assert _stats([1.0, 2.0, math.inf]) == {"n": 3, "unbounded": 1, "median": 1.5, "q1": 1.25, "q3": 1.75,
                                            "mean": 1.5, "min": 1.0, "max": 2.0}


# --- plugins: outputs checked at the boundary, failures name plugin and package ---------------------------
@dataclass(frozen=True, kw_only=True)
class Liar(Scheduler):
    """Flies constant speed and claims whatever ``claim`` says."""

    name: ClassVar[str] = "liar"
    claim: str = "nan"

    def plan(self, problem, objective):
        alpha = [1.0 / problem.v_max] * self.segments
        if self.claim == "none":
            return None
        if self.claim == "exit":
            raise SystemExit(0)
        if self.claim == "points":
            return Schedule.from_alpha(alpha, problem.length, point_bounds=np.ones(1))
        if self.claim in ("motion", "profile"):  # a Motion of its own, where the framework needs knots or a profile
            motion = _OwnMotion(problem.length, problem.length / problem.v_max)
            if self.claim == "profile":
                return Schedule(profile=motion)
            return Schedule(profile=VelocityProfile(np.asarray(alpha), problem.length), trajectory=motion)
        bound = {"nan": math.nan, "negative": -5.0, "tiny": 1e-6}[self.claim]
        return Schedule.from_alpha(alpha, problem.length, bounds={objective.name: bound})


@dataclass(frozen=True)
class _OwnMotion:
    """Constant speed as a custom object with the Motion protocol's members."""

    length: float
    cycle_time: float

    def time_at(self, theta):
        return np.asarray(theta) * self.cycle_time / self.length

    def theta_at(self, time):
        return np.mod(np.asarray(time) * self.length / self.cycle_time, self.length)

    def positions(self, theta0, times):
        return np.mod(np.asarray(theta0)[..., None] + self.theta_at(times), self.length)


@pytest.fixture
def liar_registry():
    reg = Registry()
    reg.load_entry_points()
    reg._add("scheduler", Liar, "liar-package", ())
    return reg


@pytest.mark.parametrize(("claim", "reason"), [
    ("nan", "its bound on spectral-radius is nan: a bound must be a number >= 0"),
    ("negative", "its bound on spectral-radius is -5.0: a bound must be a number >= 0"),
    ("points", "returned point bounds of shape (1,) for 3 points (one per point)"),
    ("none", "returned NoneType, not a Schedule"),
    ("motion", "returned a trajectory of type _OwnMotion, not a sensorsched.trajectory.Trajectory (knots: "
               "Trajectory.from_knots)"),
    ("profile", "returned a profile of type _OwnMotion, not a sensorsched.profile.VelocityProfile"),
    ("exit", "SystemExit: 0"),
])
def test_a_bad_schedule_is_a_failure_row_naming_plugin_and_package(tmp_path, liar_registry, claim, reason):
    raw = _raw(trials=1, schedulers=[{"type": "constant", "segments": 20}, {"type": "liar", "segments": 20,
                                                                             "claim": claim}])
    res = run(resolve(load_spec(raw), liar_registry), out=tmp_path / "o", progress=False)
    failures = [r for r in res.rows if r.get("error")]
    assert len(failures) == 1 and failures[0]["scheduler"] == "liar"
    assert failures[0]["error"].startswith("plugin 'liar' (package liar-package) failed in plan for sweep 'base' "
                                           "trial 0 (planning for spectral-radius): "), failures[0]["error"]
    assert reason in failures[0]["error"]
    assert any(r["scheduler"] == "constant" and r["value"] is not None for r in res.rows)  # the run went on


def test_a_bound_below_the_schedules_own_value_is_flagged_and_warned(tmp_path, liar_registry):
    raw = _raw(trials=1, schedulers=[{"type": "liar", "segments": 20, "claim": "tiny"}])
    with pytest.warns(UserWarning, match=r"1 schedule\(s\) claim a bound below their own steady-state value "
                                         r"\(first: sweep 'base' trial 0 'liar' .* bound 1e-06, value up to \d"):
        res = run(resolve(load_spec(raw), liar_registry), out=tmp_path / "o", progress=False)
    assert res.rows and all(r.get("bound_exceeded") is True and math.isfinite(r["value"]) for r in res.rows)
    from sensorsched._internal.report import write_report

    report = write_report(tmp_path / "o", figures=False)
    assert any("claim a bound below their own steady-state value" in n for n in report["notes"])
    # flagged where the bound is broken, as it should be; and each row above its bound at steady state fails
    problems = [str(p) for p in verify_directory(tmp_path / "o")[1]]
    assert len(problems) == len(res.rows) and all("above its bound 1e-06 at steady state" in p for p in problems)


def _subclass(reg, kind, name, new_name, **members):
    base = reg.get(kind, name)
    cls = dataclass(frozen=True, kw_only=True)(type(new_name.title().replace("-", ""), (base,),
                                                    {"name": new_name, "__module__": __name__, **members}))
    reg._add(kind, cls, "broken-package", ())
    return reg


@pytest.mark.parametrize(("kind", "base", "members", "field", "reason"), [
    ("path", "circle", {"length": property(lambda self: -5.0)}, "scenario.path",
     "plugin 'broken' (package broken-package) failed in length: gives a length of -5.0 m: it must be positive "
     "and finite"),
    ("objective", "trace", {"of_diagonal": lambda self, var: np.full(np.shape(var)[:-1], np.nan)}, "objectives",
     "plugin 'broken' (package broken-package) failed in of_diagonal: returned nan for a positive definite "
     "covariance"),
])
def test_a_broken_component_is_refused_before_any_trial_naming_plugin_and_package(tmp_path, kind, base, members,
                                                                                   field, reason):
    reg = Registry()
    reg.load_entry_points()
    _subclass(reg, kind, base, "broken", **members)
    raw = _raw(trials=1)
    if kind == "path":
        raw["scenario"]["path"] = {"type": "broken", "perimeter": 200.0}
    else:
        raw["objectives"] = ["broken"]
    with pytest.raises(Exception, match=re.escape(reason)) as e:
        run(resolve(load_spec(raw), reg), out=tmp_path / "o", progress=False)
    assert "\n" not in str(e.value) and not (tmp_path / "o").exists()


def test_a_plugin_that_exits_on_import_is_named_not_obeyed(monkeypatch):
    from sensorsched._internal import registry

    class Exiting:
        name, value, dist = "exiting", "exiting_plugin:plugin", None

        def load(self):
            raise SystemExit(0)

    monkeypatch.setattr(registry, "entry_points", lambda group: [Exiting()])
    monkeypatch.setenv("SENSORSCHED_PLUGINS", "exiting")
    with pytest.raises(registry.PluginError, match=r"plugin 'exiting' from exiting_plugin:plugin failed to load: "
                                                   r"SystemExit: 0 \(set SENSORSCHED_DISABLE_PLUGINS=exiting"):
        Registry().load_entry_points()


def test_more_workers_than_the_machine_holds_is_refused_before_anything_is_written(tmp_path):
    from sensorsched._internal.limits import max_workers

    with pytest.raises(Exception, match=rf"workers: 100,000 worker processes is above the limit of {max_workers()}"):
        load_spec(_raw(workers=100_000))
    with pytest.raises(Exception, match=r"workers: must be >= 1, got -3"):
        run(load_spec(_raw()), out=tmp_path / "o", workers=-3, progress=False)
    assert not (tmp_path / "o").exists()


def test_a_run_stopped_before_its_store_was_set_up_starts_again_but_a_foreign_database_is_refused(tmp_path,
                                                                                                   spec_file):
    (tmp_path / "stopped").mkdir()
    (tmp_path / "stopped" / "store.sqlite").write_bytes(b"")
    assert _cli("run", str(spec_file), "--out", str(tmp_path / "stopped"), "--no-progress")[0] == 0
    (tmp_path / "theirs").mkdir()
    with sqlite3.connect(tmp_path / "theirs" / "store.sqlite") as con:
        con.execute("CREATE TABLE accounts (id INTEGER)")
    before = _snapshot(tmp_path / "theirs")
    code, err = _cli("run", str(spec_file), "--out", str(tmp_path / "theirs"), "--no-progress")
    assert code == 2 and len(err) == 1
    assert "is not empty and is not a sensorsched results folder (it holds a store.sqlite that is not a results " \
           "store)" in err[0]
    assert _snapshot(tmp_path / "theirs") == before


def test_the_exact_evaluator_is_finite_from_1e_300_to_1e300():
    import sensorsched

    values = {}
    square = {"type": "polygon", "waypoints": [[0, 0], [200, 0], [200, 200], [0, 200]]}
    for V in (1e-300, 1e200, 1e300):
        sc = sensorsched.Scenario.from_points(square, {"type": "disk", "radius": 12.0}, points=[[50, 3], [200, 120]],
                                              W=[0.9, 0.2], V=V)
        schedule = sc.plan("knockdown", "trace")
        values[V] = float(sensorsched.steady_state(sc, schedule, ["trace"]).values[0])
    assert all(math.isfinite(v) and v > 0 for v in values.values()), values
    # for a large V the steady state grows as sqrt(V): the last two agree with that to 1e-6
    assert values[1e300] / values[1e200] == pytest.approx(1e50, rel=1e-6)


def test_rows_an_evaluator_cannot_rebuild_from_the_record_are_listed_not_passed(bounded, monkeypatch):
    """An evaluator that needs the paths themselves (``from_record`` False, e.g. the rotorpy flight) is not
    re-computed: verify names its rows in a note, counts only the others, and fails nothing for them."""
    from sensorsched._internal.registry import get_registry
    from sensorsched._internal.verify import NotRecomputed

    exact_rows = sum(1 for r in csv.DictReader((bounded / "results.csv").open()) if r["evaluator"] == "exact")
    checked_all, bad_all = verify_directory(bounded)
    monkeypatch.setattr(get_registry().get("evaluator", "exact"), "from_record", False)
    checked, found = verify_directory(bounded)
    assert bad_all == [] and checked == checked_all - exact_rows
    assert len(found) == 1 and isinstance(found[0], NotRecomputed)
    assert f"{exact_rows} row(s) of evaluator 'exact' not re-computed" in str(found[0])
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["verify", str(bounded)])
    assert code == 0 and "note: results.csv:" in out.getvalue() and ", 0 differ" in out.getvalue()
