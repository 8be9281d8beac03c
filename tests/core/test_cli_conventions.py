"""CLI conventions and spec ergonomics: --version, -q, show, the default output directory, every --set
form for sweeps, extends, and the report's references per objective."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
import yaml

import sensorsched
from sensorsched._internal.cli import main
from sensorsched._internal.report import normalise, references
from sensorsched._internal.spec import load_spec

ROOT = Path(__file__).resolve().parents[2]
CONSTANT = ROOT / "specs/examples/constant.yaml"


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out.strip() == f"sensorsched {sensorsched.__version__}"


def test_quiet_run_prints_nothing_and_the_default_directory_is_runs_name_time(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(CONSTANT), "--trials", "1", "--executor", "serial", "-q"]) == 0
    out, err = capsys.readouterr()
    assert out == "" and err == ""
    (d,) = (tmp_path / "runs" / "constant").iterdir()
    assert re.fullmatch(r"\d{8}-\d{6}", d.name) and (d / "results.csv").exists()
    assert main(["run", str(CONSTANT), "--trials", "1", "--executor", "serial", "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert re.search(r"results go to runs/constant/\d{8}-\d{6}(-2)? \(choose with --out DIR\)", err), err


def test_show_prints_the_resolved_spec(capsys):
    assert main(["show", str(ROOT / "specs/examples/knockdown.yaml"), "--set", "vehicle.v_max=12"]) == 0
    doc = yaml.safe_load(capsys.readouterr().out)
    assert "extends" not in doc and doc["scenario"]["vehicle"]["v_max"] == 12
    assert doc["scenario"]["path"] == {"type": "circle", "perimeter": 500.0}  # from constant.yaml
    assert doc["schedulers"][0]["type"] == "knockdown" and doc["on_error"] == "record"


@pytest.mark.parametrize("form", ["sweep.points.count=[4, 6]", "sweep.scenario.points.count=[4, 6]",
                                  "sweep={points.count: [4, 6]}"])
def test_every_documented_set_form_sets_a_sweep(form):
    spec = load_spec(CONSTANT, overrides=[form])
    assert list(spec.sweep.values()) == [[4, 6]]
    assert [p.label for p in sensorsched.resolve(spec).points] == [f"{k}={v}" for k in spec.sweep for v in (4, 6)]


def test_extends_merges_mappings_and_replaces_lists(tmp_path):
    (tmp_path / "base.yaml").write_text(CONSTANT.read_text())
    (tmp_path / "child.yaml").write_text(
        "extends: base.yaml\nname: child\nscenario:\n  vehicle: {v_max: 12.0}\n"
        "evaluation:\n  initial_positions: [3.0]\n")
    child = load_spec(tmp_path / "child.yaml")
    base = load_spec(CONSTANT)
    assert child.name == "child" and child.scenario.vehicle.v_max == 12.0
    assert child.scenario.vehicle.v_min == base.scenario.vehicle.v_min  # merged, not replaced
    assert child.evaluation.initial_positions == [3.0] and child.evaluation.duration == base.evaluation.duration
    (tmp_path / "loop.yaml").write_text("extends: loop.yaml\n")
    with pytest.raises(sensorsched.SpecError, match="cycle of extends"):
        load_spec(tmp_path / "loop.yaml")


def test_the_examples_state_only_what_differs_and_resolve_as_before():
    text = (ROOT / "specs/examples/knockdown.yaml").read_text()
    assert "extends: constant.yaml" in text and "scenario:" not in text


def _row(sweep, trial, sched, po, obj, value, bound=None, theta=0.0, ev="simulate"):
    return {"sweep": sweep, "trial": trial, "scheduler": sched, "plan_objective": po, "evaluator": ev,
            "objective": obj, "initial_position": theta, "value": value, "bound": bound, "cycle_time": 10.0}


class _Rec:  # what normalise reads of a record: its sweep, trial and points
    def __init__(self, n):
        self.sweep, self.trial, self.points = "base", 0, [None] * n


def test_each_objective_is_normalised_to_a_label_with_a_bound_on_it():
    rows = [_row("base", 0, "a", "trace", "trace", 8.0, bound=10.0),
            _row("base", 0, "a", "trace", "log-det", 2.0),
            _row("base", 0, "b", "log-det", "log-det", 1.0, bound=3.0),
            _row("base", 0, "b", "log-det", "trace", 9.0),
            _row("base", 0, "c", "trace", "trace", 12.0)]
    refs = references(rows)
    assert (refs["trace"].label, refs["trace"].kind) == ("a", "bound")
    assert (refs["log-det"].label, refs["log-det"].kind) == ("b", "bound") and refs["log-det"].logarithmic
    normalise(rows, [_Rec(4)], refs)
    got = {(r["scheduler"], r["objective"]): r["normalised"] for r in rows}
    assert got[("c", "trace")] == pytest.approx(20.0)  # 100 (12 - 10) / 10
    assert got[("b", "trace")] == pytest.approx(-10.0)
    # log-det: the change of the geometric-mean variance, 100 (exp((v - r) / N) - 1), N = 4 points
    assert got[("a", "log-det")] == pytest.approx(100 * math.expm1((2.0 - 3.0) / 4))
    # a named schedule without a bound normalises by its values, row by row
    by_c = normalise([dict(r) for r in rows], [_Rec(4)], "c")
    assert by_c["trace"].kind == "value"
    with pytest.raises(sensorsched.ResultsError, match="did you mean 'c'"):
        references(rows, "cc")


def test_a_bug_is_one_line_and_minus_v_shows_its_traceback(monkeypatch, capsys):
    from sensorsched._internal import cli

    def broken(a):
        raise RuntimeError("something inside broke")

    monkeypatch.setattr(cli, "_cmd_plugins", broken)
    assert main(["plugins"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.splitlines() == ["error: internal error: RuntimeError: something inside broke (run again with -v for "
                                "the traceback, and please report it)"]
    with pytest.raises(RuntimeError):
        main(["plugins", "-v"])


def test_a_reader_that_leaves_early_gets_no_error_and_the_output_is_complete(tmp_path):
    """The command exits through ``entry`` (exit handlers, flushed streams, then os._exit): the whole
    output reaches a reader that reads it all, and one that leaves after a line (``| head -1``) makes the
    command exit 141 (as SIGPIPE would) without an error line."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, SENSORSCHED_PLUGINS="builtin")
    full = subprocess.run([sys.executable, "-m", "sensorsched", "plugins"], capture_output=True, text=True,
                          env=env, check=True)
    lines = full.stdout.splitlines()
    assert len(lines) > 20 and full.stdout.endswith("\n") and not full.stderr
    # a pipe whose reader closes at once: every write after the first buffer fails
    r, w = os.pipe()
    os.close(r)
    p = subprocess.run([sys.executable, "-m", "sensorsched", "plugins"], stdout=w, stderr=subprocess.PIPE,
                       text=True, env=env)
    os.close(w)
    assert p.returncode == 141 and p.stderr == "", (p.returncode, p.stderr)
