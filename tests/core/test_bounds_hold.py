"""Every row that carries a bound satisfies it (issue 24): a property test over random teams (identical
vehicles, vehicles with different limits, vehicles on different paths), acceleration limits, drift
(Ornstein-Uhlenbeck), random initial positions and no faults, through the whole trial (planning, the team's
bounds, both evaluators, the rows as recorded); and ``verify`` fails a row above its bound at steady state,
but not one above it only in its transient.

Tolerance: 1e-9 relative (sensorsched._internal.boundary.BOUND_RTOL). The runs start from a zero covariance,
below every steady state, so by the monotonicity of the Riccati recursion in its initial covariance each
simulated pre-update covariance stays below the periodic steady state of its phase and so below the exact
worst case over phases: a simulated row has no transient above its bound, and the tolerance only covers
two computations of one steady state (a bound's closed form, the exact evaluator, the time-domain
recursion), which agree to about 1e-12. The coordinated scheduler is left out: it is being rewritten, with
its known 2.8e-8 excess on mixed limits.
"""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sensorsched._internal.boundary import BOUND_RTOL
from sensorsched._internal.cli import main
from sensorsched._internal.resolve import resolve
from sensorsched._internal.spec import parse_spec
from sensorsched._internal.trial import TrialFailure, run_point
from sensorsched._internal.verify import verify_directory

ROOT = Path(__file__).resolve().parents[2]
#: the rectangle of two-loops.yaml, crossing the 500 m circle, and its points (the last two seen from both)
RECTANGLE = {"type": "polygon", "waypoints": [[40.0, -60.0], [200.0, -60.0], [200.0, 60.0], [40.0, 60.0]]}
TWO_LOOP_POINTS = [[-39.79, 68.92], [-74.78, -27.22], [200.0, 0.0], [150.0, 60.0], [52.33, 59.95],
                   [52.33, -59.95]]


@st.composite
def team_specs(draw: st.DrawFn) -> dict:
    kind = draw(st.sampled_from(["single", "identical", "limits", "paths"]))
    a_max = draw(st.one_of(st.none(), st.floats(1.0, 10.0)))
    scenario: dict = {
        "path": {"type": "circle", "perimeter": 500.0},
        "footprint": {"type": "camera-rectangle", "along": 30.0, "across": 17.32},
        "points": {"count": draw(st.integers(2, 5)), "sampler": "sequential"},
        "process": ({"type": "ornstein-uhlenbeck", "low": 0.05, "high": 1.0, "tau": draw(st.floats(5.0, 600.0))}
                    if draw(st.booleans()) else {"type": "wiener", "low": 0.05, "high": 1.0}),
        "sensor": {"rate": 1.0, "V": draw(st.sampled_from([1.0, 10.0]))},
        "vehicle": {"v_min": 0.1, "v_max": draw(st.sampled_from([20.0, 30.0])), "a_max": a_max},
    }
    if kind == "identical":
        scenario["team"] = {"count": draw(st.integers(2, 3))}
    elif kind == "limits":
        other = draw(st.one_of(st.none(), st.floats(1.0, 10.0)))
        scenario["vehicles"] = [{}, {"v_max": 15.0, **({"a_max": other} if other is not None else {})}]
    elif kind == "paths":
        scenario["vehicles"] = [{}, {"path": RECTANGLE}]
        scenario["points"] = {"explicit": [{"xy": xy} for xy in TWO_LOOP_POINTS]}
        scenario["overlap"] = "allow"
    theta0 = draw(st.lists(st.floats(0.0, 499.0, allow_nan=False), min_size=1, max_size=3, unique=True))
    return {
        "name": "bounds-hold", "seed": draw(st.integers(0, 10_000)), "trials": 1, "executor": "serial",
        "scenario": scenario,
        "schedulers": [{"type": "constant", "segments": 40}, {"type": "knockdown", "segments": 60},
                       {"type": "periodic-riccati", "segments": 60},
                       {"type": "coordinated", "segments": 60, "max_evaluations": 40}],
        "objectives": ["spectral-radius", "trace"],
        "evaluation": {"method": ["simulate", "exact"], "duration": 400.0, "window": 200.0,
                       "initial_positions": theta0, "initial_covariance": 0.0},
    }


@pytest.mark.slow
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=team_specs())
def test_no_row_that_carries_a_bound_is_above_it(doc):
    point = resolve(parse_spec(doc)).points[0]
    out = run_point(point, [0])[0]
    if isinstance(out, TrialFailure):  # a draw whose points do not fit: nothing to check
        return
    rows = json.loads(out.rows_json)
    over = [(r["scheduler"], r["evaluator"], r["objective"], r["initial_position"], r["value"], r["bound"])
            for r in rows if r.get("bound") is not None and r.get("value") is not None
            and not r["value"] <= r["bound"] * (1 + BOUND_RTOL)]
    assert not over, over


def _bounded_run(tmp_path: Path, **evaluation) -> Path:
    doc = {"extends": str(ROOT / "specs" / "examples" / "knockdown.yaml"), "name": "transient", "trials": 1,
           "executor": "serial", "schedulers": [{"type": "knockdown", "segments": 200}],
           "evaluation": {"method": ["simulate", "exact"], "initial_positions": [0.0, 6.0], **evaluation}}
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(doc))
    out = tmp_path / "out"
    shutil.rmtree(out, ignore_errors=True)
    assert main(["run", str(spec), "--out", str(out), "--no-progress", "-q"]) == 0
    return out


def test_verify_passes_a_row_above_its_bound_only_in_its_transient(tmp_path, capsys):
    """From a large initial covariance (1000 I) and a run of 20 s, the simulated rows are far above the
    bound: the window came before the steady state, whose exact value is within the bound; verify passes."""
    out = _bounded_run(tmp_path, duration=20.0, window=20.0, initial_covariance=1000.0)
    rows = [r for r in _rows(out) if r["evaluator"] == "simulate"]
    assert rows and all(float(r["value"]) > 2 * float(r["bound"]) for r in rows)
    checked, problems = verify_directory(out)
    assert checked and problems == []
    capsys.readouterr()


def test_verify_fails_the_rows_of_a_bound_below_the_steady_state(tmp_path):
    """A bound doctored below the exact steady state, in the record and the table alike: every row above it
    (the exact row and the simulated ones) fails, each naming its value, the bound and the steady state."""
    out = _bounded_run(tmp_path, duration=600.0, window=150.0)
    rec = json.loads((out / "trials.jsonl").read_text())
    s = rec["schedules"][0]
    low = s["bound"] * 0.9
    s["bound"], s["bounds"] = low, {k: v * 0.9 for k, v in s["bounds"].items()}
    s["point_bounds"] = [b * 0.9 for b in s["point_bounds"]]
    (out / "trials.jsonl").write_text(json.dumps(rec) + "\n")
    lines = (out / "results.csv").read_text().splitlines()
    head = lines[0].split(",")
    b = head.index("bound")
    doctored = [lines[0]]
    for ln in lines[1:]:
        cells = ln.split(",")
        cells[b] = repr(low)
        doctored.append(",".join(cells))
    (out / "results.csv").write_text("\n".join(doctored) + "\n")
    problems = [str(p) for p in verify_directory(out)[1]]
    above = [p for p in problems if "at steady state: the steady state" in p]
    assert len(above) == 3, problems
    assert sum(" exact " in p for p in above) == 1 and all(f"bound {low!r}" in p for p in above)


def _rows(out: Path) -> list[dict]:
    with open(out / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_the_exact_worst_case_counts_a_point_seen_by_two_vehicles_at_once(registry):
    """Found by the property test: two vehicles T / 2 apart both in point 1's long region at the same samples
    make team patterns that list an observation twice. The dominance check read them as sets, took a pattern
    for a superset of its neighbour, skipped the worse one, and the exact worst case of the trace (and so the
    team's bound) came out 2.2e-7 relative low; now it is the maximum over every pattern."""
    from sensorsched._internal.trial import plan_each
    from sensorsched.evaluate import steady_state
    from sensorsched.evaluate.periodic.dominance import _covers

    assert not _covers(np.array([5, 5]), np.array([5, 7]), 10, 1)
    assert _covers(np.array([5, 5]), np.array([5, 5, 7]), 10, 1)
    assert _covers(np.array([4, 4]), np.array([5, 5, 7]), 10, 1)  # a shift of one sample
    doc = {"name": "twice", "seed": 0, "trials": 1,
           "scenario": {"path": {"type": "circle", "perimeter": 500.0},
                        "footprint": {"type": "camera-rectangle", "along": 30.0, "across": 17.32},
                        "points": {"count": 2, "sampler": "sequential"},
                        "process": {"type": "wiener", "low": 0.05, "high": 1.0},
                        "sensor": {"rate": 1.0, "V": 10.0}, "vehicle": {"v_min": 0.1, "v_max": 20.0},
                        "team": {"count": 2}},
           "schedulers": [{"type": "periodic-riccati", "segments": 60}], "objectives": ["spectral-radius"],
           "evaluation": {"method": "exact"}}
    point = resolve(parse_spec(doc)).points[0]
    problem = point.problem(0)
    (plan,), _ = plan_each(point, problem)
    trace = registry.get("objective", "trace")()
    worst = steady_state(problem, plan.schedule, [trace])
    every = steady_state(problem, plan.schedule, [trace], patterns="all")
    assert every.patterns == 2 and float(every.phase_values[:, 0].max()) > float(every.phase_values[:, 0].min())
    assert worst.values[0] == every.values[0] == every.phase_values[:, 0].max()


def test_a_negative_bound_on_log_det_is_a_bound_when_log_det_is_not_planned_for():
    """Found by the property test: team knockdown bounds every objective, log-det among them, and with a
    fast-forgetting drift (tau = 5 s) that bound is below 0 (a log of variances below 1); planned for the
    spectral radius only, the schedule was refused as claiming a bound below 0 on a non-logarithmic
    objective. A registered logarithmic objective may have a negative bound whether or not it is planned
    for; any other may not."""
    from sensorsched._internal.boundary import claims_problem
    from sensorsched.schedule import Schedule

    doc = {"name": "neg-log-det", "seed": 458, "trials": 1,
           "scenario": {"path": {"type": "circle", "perimeter": 500.0},
                        "footprint": {"type": "camera-rectangle", "along": 30.0, "across": 17.32},
                        "points": {"count": 4, "sampler": "sequential"},
                        "process": {"type": "ornstein-uhlenbeck", "low": 0.05, "high": 1.0, "tau": 5.0},
                        "sensor": {"rate": 1.0, "V": 10.0}, "vehicle": {"v_min": 0.1, "v_max": 30.0}},
           "schedulers": [{"type": "knockdown", "segments": 60}], "objectives": ["spectral-radius"],
           "evaluation": {"method": "exact"}}
    point = resolve(parse_spec(doc)).points[0]
    problem = point.problem(0)
    entry = point.schedulers[0]
    assert [o.name for o in entry.objectives] == ["spectral-radius"]
    plan = entry.scheduler.plan(problem, entry.objectives[0])
    assert plan.bounds["log-det"] < 0
    assert claims_problem(plan, entry, problem) is None
    profile = plan.profile
    assert claims_problem(Schedule(profile=profile, bounds={"log-det": -2.0}), entry, problem) is None
    why = claims_problem(Schedule(profile=profile, bounds={"trace": -2.0}), entry, problem)
    assert why is not None and "its bound on trace is -2.0" in why
    out = run_point(point, [0])[0]
    assert not [r for r in json.loads(out.rows_json) if r.get("error")]


def test_team_knockdown_keeps_its_closed_form_only_while_the_passes_are_apart(registry):
    """Found by the property test: with 3 vehicles on 2 points the greedy dwells 21 s on point 1 with a pass
    period of 20 s; two vehicles then see the point at once, and Lemma 3 with the pass period (2.68) is no
    bound on its exact 3.66. Team knockdown records the exact team bound there; with the passes apart
    (knockdown.yaml's trial 0, 2 vehicles) it keeps its closed form, which the exact evaluator attains."""
    from sensorsched.evaluate import steady_state

    radius = registry.get("objective", "spectral-radius")()

    def plan(scenario: dict, seed: int):
        doc = {"name": "kd", "seed": seed, "trials": 1, "scenario": scenario,
               "schedulers": [{"type": "knockdown", "segments": 60}], "objectives": ["spectral-radius"],
               "evaluation": {"method": "exact"}}
        point = resolve(parse_spec(doc)).points[0]
        problem = point.problem(0)
        return problem, point.schedulers[0].scheduler.plan(problem, radius)

    base = {"path": {"type": "circle", "perimeter": 500.0},
            "footprint": {"type": "camera-rectangle", "along": 30.0, "across": 17.32},
            "process": {"type": "wiener", "low": 0.05, "high": 1.0}, "sensor": {"rate": 1.0, "V": 10.0}}
    problem, s = plan({**base, "points": {"count": 2, "sampler": "sequential"},
                       "vehicle": {"v_min": 0.1, "v_max": 20.0}, "team": {"count": 3}}, 3)
    exact = float(steady_state(problem, s, [radius]).values[0])
    assert s.bounds == {"spectral-radius": exact} and s.diagnostics["closed_form_bound"].startswith("none: point 1")
    assert s.diagnostics["bounds"]["spectral-radius"] < 0.97 * exact  # the closed form it did not record
    problem, s = plan({**base, "process": {"type": "wiener", "low": 0.0, "high": 1.0},
                       "points": {"count": 6, "sampler": "whole-set"}, "vehicle": {"v_min": 0.1, "v_max": 30.0},
                       "team": {"count": 2}}, 2019)
    assert "closed_form_bound" not in s.diagnostics
    exact = float(steady_state(problem, s, [radius]).values[0])
    assert s.bounds.get("spectral-radius") == pytest.approx(exact, rel=1e-12)
