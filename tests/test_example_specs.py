"""specs/examples of issue 8 run end to end: compare-objectives (3 x 3 per scheduler), graph-tour, spline."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from sensorsched._internal.cli import main
from sensorsched._internal.results import read_results_csv

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "specs" / "examples"
OBJECTIVES = ["spectral-radius", "trace", "log-det"]


def _run(name: str, out: Path, *extra: str) -> tuple[list[dict], list[dict]]:
    args = ["run", str(SPECS / f"{name}.yaml"), "--out", str(out), "--executor", "serial", "--no-progress"]
    assert main([*args, *extra]) == 0
    rows = read_results_csv(out / "results.csv")
    records = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    return rows, records


def test_compare_objectives_gives_a_3_by_3_table_per_scheduler(tmp_path, capsys):
    rows, records = _run("compare-objectives", tmp_path / "out", "--trials", "1")
    capsys.readouterr()
    schedulers = {r["scheduler"] for r in rows}
    assert schedulers == {"constant", "knockdown"}
    for s in schedulers:
        cells = {(r["plan_objective"], r["objective"]) for r in rows if r["scheduler"] == s}
        assert cells == {(p, e) for p in OBJECTIVES for e in OBJECTIVES}
    assert all(r["evaluator"] == "simulate" and np.isfinite(r["value"]) for r in rows)
    # constant speed ignores the planning objective: its three plans give identical values
    const = {}
    for r in rows:
        if r["scheduler"] == "constant":
            const.setdefault((r["objective"], r["initial_position"]), set()).add(r["value"])
    assert all(len(v) == 1 for v in const.values())
    # knockdown plans differently for different objectives, and each plan keeps its bound
    plans = {s["plan_objective"]: tuple(s["alpha"]) for s in records[0]["schedules"]
             if s["scheduler"] == "knockdown"}
    assert len(set(plans.values())) > 1
    for r in rows:
        if r["scheduler"] == "knockdown" and r["bound"] is not None:
            assert r["value"] <= r["bound"] * (1 + 1e-9)


def test_graph_tour_spec(tmp_path, registry, capsys):
    rows, records = _run("graph-tour", tmp_path / "out", "--trials", "1")
    capsys.readouterr()
    spec = yaml.safe_load((SPECS / "graph-tour.yaml").read_text())
    params = {k: v for k, v in spec["scenario"]["path"].items() if k != "type"}
    path = registry.get("path", "graph-tour")(**params)
    assert path.tour == ["gate", "lab", "depot", "yard", "shed", "tower", "pond"]
    rec = records[0]
    assert rec["path_length"] == pytest.approx(path.length)
    assert path.length == pytest.approx(120 * 3 + 90 * 2 + 2 * np.hypot(60, 60))
    assert all(len(p["intervals"]) == 1 for p in rec["points"])
    assert {r["scheduler"] for r in rows} == {"constant", "knockdown"}
    kd = [r for r in rows if r["scheduler"] == "knockdown"]
    assert kd and all(r["value"] <= r["bound"] * (1 + 1e-9) for r in kd)


def test_spline_spec(tmp_path, registry, capsys):
    rows, records = _run("spline", tmp_path / "out", "--trials", "1")
    capsys.readouterr()
    spec = yaml.safe_load((SPECS / "spline.yaml").read_text())
    path = registry.get("path", "spline")(waypoints=tuple(map(tuple, spec["scenario"]["path"]["waypoints"])))
    assert records[0]["path_length"] == pytest.approx(path.length)
    assert len(records[0]["points"]) == 6 and all(np.isfinite(r["value"]) for r in rows)
    kd = [r for r in rows if r["scheduler"] == "knockdown"]
    assert kd and all(r["value"] <= r["bound"] * (1 + 1e-9) for r in kd)
