"""Faults in the time domain: the warp of a motion under speed errors, dropout p = 0 as the fault-free run,
verify catching a tampered realisation, one-line errors for bad fault parameters, the exact evaluator
refusing a policy, knockdown's margin bound against adversarial losses, and the report's fault table
against a direct computation from results.csv."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from sensorsched._internal.cli import main
from sensorsched.evaluate.faulty import Run, run_observations, simulate_runs
from sensorsched.evaluate.simulate import sample_instants
from sensorsched.faults import as_trajectory, run_positions, warp
from sensorsched.testing import tiny_problem
from sensorsched_knockdown import Knockdown

BASE = {
    "name": "faults-test",
    "seed": 7,
    "trials": 1,
    "scenario": {
        "path": {"type": "circle", "perimeter": 500.0},
        "footprint": {"type": "camera-rectangle", "along": 30.0, "across": 17.32},
        "points": {"count": 4, "sampler": "whole-set"},
        "process": {"type": "wiener", "low": 0.0, "high": 1.0},
        "sensor": {"rate": 1.0, "V": 10.0},
        "vehicle": {"v_min": 0.1, "v_max": 30.0},
    },
    "schedulers": [{"type": "constant", "segments": 50}, {"type": "knockdown", "segments": 50}],
    "objectives": ["spectral-radius"],
    "evaluation": {"method": "simulate", "duration": 300.0, "window": 100.0, "initial_positions": [0.0, 7.0]},
    "executor": "serial",
}


def _spec(tmp_path: Path, **evaluation) -> Path:
    doc = json.loads(json.dumps(BASE))
    doc["evaluation"].update(evaluation)
    p = tmp_path / "spec.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


def _rows(out: Path) -> list[dict[str, str]]:
    with open(out / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


# --- the warp ---------------------------------------------------------------------------------------------
def test_a_warped_run_is_the_plan_on_the_warped_clock(rng):
    """x(t) = X(tau(t)) - X(0), tau the integral of the speed factor: checked against the plan's own
    position at the commanded time, at random instants, for a plan with jumps and constant-acceleration
    stretches and factors that change every period."""
    problem = tiny_problem()
    sched = Knockdown(segments=40).plan(problem, _objective())
    plan = as_trajectory(sched.flown)
    K, rate, start = 120, 1.0, 37.5
    f = 1.0 + 0.15 * np.tanh(rng.standard_normal(K))
    run = warp(sched.flown, start, f, rate)
    t = np.sort(rng.uniform(0, K / rate * (1 - 1e-9), 400))
    tau = np.concatenate([[0.0], np.cumsum(f / rate)])
    k = np.minimum(np.floor(t * rate).astype(int), K - 1)
    commanded = tau[k] + f[k] * (t - k / rate)
    T, L = plan.cycle_time, plan.length
    t0 = float(plan.time_at(start))
    laps = np.floor((t0 + commanded) / T)
    expect = plan.theta_at(t0 + commanded - laps * T) + laps * L - start
    got = run.theta_at(t)
    np.testing.assert_allclose(got, expect, rtol=0, atol=1e-9 * L)
    # and the positions on the path wrap the unwrapped distance
    np.testing.assert_allclose(run_positions(run, start, L, t), np.mod(start + expect, L), atol=1e-9 * L)


def test_a_run_at_factor_one_flies_the_plan(rng):
    problem = tiny_problem()
    sched = Knockdown(segments=40).plan(problem, _objective())
    plan = as_trajectory(sched.flown)
    run = warp(sched.flown, 0.0, np.ones(200), 1.0)
    t = rng.uniform(0, 199.0, 300)
    np.testing.assert_allclose(run_positions(run, 0.0, plan.length, t), plan.positions(np.array([0.0]), t)[0],
                               atol=1e-9 * plan.length)


def _objective():
    from sensorsched._internal.registry import get_registry

    return get_registry().get("objective", "spectral-radius")()


# --- the spec and the record --------------------------------------------------------------------------------
def test_dropout_zero_is_the_fault_free_run_and_verify_catches_a_tampered_realisation(tmp_path, capsys):
    spec = _spec(tmp_path, faults=[{"type": "dropout", "p": 0.0}, {"type": "dropout", "p": 0.3}], repeats=2)
    out = tmp_path / "out"
    assert main(["run", str(spec), "--out", str(out), "--no-progress", "-q"]) == 0
    rows = _rows(out)
    clean = {(r["scheduler"], r["initial_position"]): r["value"] for r in rows if r["fault"] == ""}
    zero = [r for r in rows if r["fault"] == "dropout p=0"]
    assert len(zero) == 2 * len(clean)
    for r in zero:  # the same text: bit for bit
        assert r["value"] == clean[(r["scheduler"], r["initial_position"])]
    lossy = [r for r in rows if r["fault"] == "dropout p=0.3"]
    assert all(float(r["value"]) > float(clean[(r["scheduler"], r["initial_position"])]) for r in lossy)
    capsys.readouterr()
    assert main(["verify", str(out)]) == 0
    assert capsys.readouterr().out.strip().endswith("0 differ")
    # give a run's lost samples back: verify must notice its row no longer follows from the record
    rec = json.loads((out / "trials.jsonl").read_text())
    run = next(r for r in rec["runs"] if r["fault"] == "dropout p=0.3" and r["dropped"])
    run["dropped"] = []
    (out / "trials.jsonl").write_text(json.dumps(rec) + "\n")
    assert main(["verify", str(out)]) == 1
    assert "0 differ" not in capsys.readouterr().out


@pytest.mark.parametrize(("fault", "field", "words"), [
    ({"type": "dropout", "p": math.nan}, "evaluation.faults[0].p", "must be a number, got nan"),  # the number layer
    ({"type": "dropout", "p": 1.5}, "evaluation.faults[0].p", "probability"),
    ({"type": "speed-error", "bias": -0.5, "gust": 0.5}, "evaluation.faults[0].gust", "below 1"),
    ({"type": "outage", "intervals": [[10.0, 5.0]]}, "evaluation.faults[0].intervals[0]", "start < end"),
    ({"type": "outage", "mean": 0.0}, "evaluation.faults[0].mean", "positive"),
    ({"type": "blizzard"}, "evaluation.faults[0].type", "unknown fault"),
])
def test_bad_fault_parameters_give_one_line_naming_the_field(tmp_path, capsys, fault, field, words):
    spec = _spec(tmp_path, faults=[fault])
    assert main(["run", str(spec), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and field in err and words in err and "spec.yaml" in err
    assert not (tmp_path / "out" / "results.csv").exists()


def test_faults_need_the_time_domain_and_labels_must_differ(tmp_path, capsys):
    spec = _spec(tmp_path, method="exact", faults=[{"type": "dropout", "p": 0.1}])
    assert main(["run", str(spec), "--out", str(tmp_path / "a"), "--no-progress"]) == 2
    assert "evaluation.faults" in capsys.readouterr().err
    spec = _spec(tmp_path, faults=[{"type": "dropout", "p": 0.1, "label": "x"}, {"type": "outage", "label": "x"}])
    assert main(["run", str(spec), "--out", str(tmp_path / "b"), "--no-progress"]) == 2
    assert "evaluation.faults[1].label" in capsys.readouterr().err


def test_more_faulty_runs_than_a_record_can_hold_are_refused_before_anything_runs(tmp_path, capsys):
    # 2 schedules x 1 fault x 2 positions x 2501 repeats = 10,004 runs
    spec = _spec(tmp_path, faults=[{"type": "dropout", "p": 0.1}], repeats=2501)
    assert main(["run", str(spec), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "evaluation.repeats" in err and "10004 faulty runs" in err
    assert not (tmp_path / "out" / "results.csv").exists()


def test_the_exact_evaluator_refuses_a_policy_in_one_line(tmp_path, capsys):
    doc = json.loads(json.dumps(BASE))
    doc["schedulers"] = [{"type": "threshold-policy", "segments": 50}]
    doc["evaluation"].update(method=["simulate", "exact"])
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(doc))
    out = tmp_path / "out"
    assert main(["run", str(spec), "--out", str(out), "--no-progress", "-q"]) == 0
    rows = _rows(out)
    assert {r["evaluator"] for r in rows if r["value"]} == {"simulate"}
    (fail,) = [r for r in rows if r.get("error")]
    assert fail["evaluator"] == "exact" and "policy" in fail["error"] and "\n" not in fail["error"]


# --- margins ------------------------------------------------------------------------------------------------
def _visits(seen: np.ndarray) -> list[tuple[int, int, int]]:
    """(point, first instant, last instant) of every visit: maximal runs of consecutive sightings."""
    out = []
    for i in range(seen.shape[1]):
        ks = np.flatnonzero(seen[:, i])
        if ks.size:
            cuts = np.flatnonzero(np.diff(ks) > 1)
            for a, b in zip(np.r_[0, cuts + 1], np.r_[cuts, ks.size - 1], strict=True):
                out.append((i, int(ks[a]), int(ks[b])))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_knockdown_margin_one_bounds_one_lost_sample_per_pass(seed):
    """Plan with margin 1; then lose, on every pass over every point, the first, the middle or the last
    sample (the adversary's choices): the steady-state value never exceeds the margin's bound, and the
    worst of them comes close to it (the bound is not slack)."""
    r = np.random.default_rng(seed)
    pos = np.sort(r.choice(np.arange(20, 480, 40), 4, replace=False)).astype(float)
    problem = tiny_problem(positions=pos, W=r.uniform(0.1, 1.0, 4), V=float(r.uniform(2, 15)))
    sched = Knockdown(segments=60, margin=1).plan(problem, _objective())
    bound = float(sched.bounds.get("spectral-radius"))
    T = sched.flown.cycle_time
    duration = 40 * T + 50
    times = sample_instants(duration, problem.rate)
    P0 = np.diag(problem.V)
    worst = 0.0
    for theta0 in np.linspace(0, problem.length, 5, endpoint=False):
        clean = Run(float(theta0), np.zeros((1, times.size), dtype=bool))
        _, seen = run_observations(problem, sched, clean, times)
        for pick in (0, 1, 2):
            lost = np.zeros((1, times.size), dtype=bool)
            for _, a, b in _visits(seen[0]):
                lost[0, (a, (a + b) // 2, b)[pick]] = True
            res, _ = simulate_runs(problem, sched, P0, [Run(float(theta0), lost)], duration=duration,
                                   window=3 * T, objectives=[_objective()])
            worst = max(worst, float(res.values.max()))
    assert worst <= bound * (1 + 1e-9)
    assert worst >= 0.9 * bound


def test_a_margin_raises_the_bound_and_the_dwell():
    problem = tiny_problem()
    plain = Knockdown(segments=60).plan(problem, _objective())
    m1 = Knockdown(segments=60, margin=1).plan(problem, _objective())
    assert float(m1.bounds.get("spectral-radius")) > float(plain.bounds.get("spectral-radius"))
    assert np.all(np.asarray(m1.dwell) >= 2)


# --- the report's fault table -------------------------------------------------------------------------------
@pytest.mark.slow
def test_the_fault_table_is_the_direct_statistic_of_the_rows(tmp_path):
    from sensorsched._internal.report import load_run
    from sensorsched._internal.report.faults import fault_table

    spec = _spec(tmp_path, faults=[{"type": "dropout", "p": 0.2}, {"type": "speed-error", "gust": 0.2}],
                 repeats=5)
    out = tmp_path / "out"
    assert main(["run", str(spec), "--out", str(out), "--no-progress", "-q"]) == 0
    rows, _ = load_run(out)
    table = {(t["scheduler"], t["fault"]): t for t in fault_table(rows)}
    raw = _rows(out)
    for (sched, fault), t in table.items():
        mine = [r for r in raw if r["scheduler"] == sched and (r["fault"] or "none") == fault]
        v = sorted(float(r["value"]) for r in mine)
        fin = [x for x in v if math.isfinite(x)]
        assert t["runs"] == len(v) and t["unbounded"] == len(v) - len(fin)
        assert t["mean"] == pytest.approx(np.mean(fin), rel=1e-12)
        assert t["p95"] == v[math.ceil(0.95 * len(v)) - 1]  # the smallest value >= 95 % of the runs
        if sched == "knockdown":
            above = sum(float(r["value"]) > float(r["bound"]) * (1 + 1e-9) for r in mine)
            assert t["above_bound"] == pytest.approx(above / len(v))
        else:
            assert t["above_bound"] is None
    # the report carries the table, as CSV and in the page, and the figure against the fault level
    from sensorsched._internal.report import write_report

    rep = write_report(out)
    d = rep["directory"]
    assert (d / "faults.csv").read_text().count("\n") == len(table) + 1
    assert "## Under faults" in (d / "summary.md").read_text()
    assert (d / "faults-spectral-radius.png").stat().st_size > 10_000
    assert any(r.get("fault") == "dropout p=0.2" for r in rep["summary"])  # summaries keep the fault apart
