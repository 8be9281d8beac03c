"""knockdown under an acceleration limit, with a drift, and for teams: the flown bound holds in the time
domain, equals the exact worst case on diagonal W, and the trajectories keep the vehicle's limits."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sensorsched import Problem, Vehicle
from sensorsched.evaluate import simulate, steady_state
from sensorsched.evaluate.periodic import pad_profile
from sensorsched.testing import tiny_problem
from sensorsched_knockdown import Knockdown

ROOT = Path(__file__).resolve().parents[2]
SR = "spectral-radius"


def _sr(registry):
    return registry.get("objective", "spectral-radius")()


def _worst_simulated(problem: Problem, schedule, objective, positions: int = 24) -> float:
    """The worst steady-state value over many initial positions, long enough to converge (time domain)."""
    flown = schedule.flown
    padded, _ = pad_profile(problem, flown)
    theta = padded.theta_at(np.linspace(0, padded.cycle_time, positions, endpoint=False))
    res = simulate(
        problem,
        schedule,
        initial_positions=theta,
        duration=60 * flown.cycle_time + 200,
        window=3 * flown.cycle_time + 10,
        objectives=[objective],
    )
    return float(res.values.max())


def _random_problem(seed: int, *, n: int, a_max: float | None = None, drift: bool = False) -> Problem:
    rng = np.random.default_rng(seed)
    pos = np.sort(rng.choice(np.arange(15, 485, 35), n, replace=False)).astype(float)
    p = tiny_problem(
        positions=pos, W=rng.uniform(0.05, 1.0, n), V=float(rng.uniform(1, 20)), v_max=float(rng.uniform(10, 40))
    )
    if a_max is not None:
        v = p.vehicle
        p = p.replace(vehicles=(Vehicle(length=v.length, v_min=v.v_min, v_max=v.v_max, a_max=a_max),))
    if drift:
        p = p.replace(A=-1.0 / rng.uniform(5.0, 600.0, n))
    return p


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.integers(0, 2**31 - 1), st.sampled_from([0.5, 1.0, 2.0, 5.0, 10.0]), st.booleans())
def test_the_flown_bound_holds_and_is_the_exact_worst_case(registry, seed, a_max, plan_limits):
    problem = _random_problem(seed, n=4, a_max=a_max)
    obj = _sr(registry)
    s = Knockdown(segments=100, plan_limits=plan_limits).plan(problem, obj)
    assert s.trajectory is not None and s.trajectory.within(problem.v_min, problem.v_max, a_max) is None
    bound, planned = s.bounds.get(SR), s.bounds_planned.get(SR)
    assert bound is not None and planned is not None and bound >= planned * (1 - 1e-12)
    exact = float(steady_state(problem, s, [obj]).values[0])
    assert exact == pytest.approx(s.bounds.get(SR), rel=1e-9)
    assert _worst_simulated(problem, s, obj) <= s.bounds.get(SR) * (1 + 1e-9)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.integers(0, 2**31 - 1))
def test_a_drift_keeps_the_bound_tight_and_valid(registry, seed):
    """Random time constants and noises: knockdown's generalised bound is the exact worst case (1e-9) and
    the time domain never exceeds it."""
    problem = _random_problem(seed, n=4, drift=True)
    obj = _sr(registry)
    s = Knockdown(segments=100).plan(problem, obj)
    exact = steady_state(problem, s, [obj])
    assert float(exact.values[0]) == pytest.approx(s.bounds.get(SR), rel=1e-9)
    assert np.all(exact.point_peaks <= s.point_bounds * (1 + 1e-9))
    assert _worst_simulated(problem, s, obj) <= s.bounds.get(SR) * (1 + 1e-9)


def test_a_stable_drift_never_raises_the_covariance_and_a_vanishing_one_is_the_random_walk(registry):
    """On one schedule a stable drift (a < 0) only lowers every peak (dP/dt = 2aP + W <= W), and a time
    constant of 1e12 s plans exactly the random walk's dwell with its bound to 1e-9."""
    obj = _sr(registry)
    base = tiny_problem(W=(0.9, 0.2, 0.5, 0.05))
    walk = Knockdown().plan(base, obj)
    drifting = base.replace(A=np.full(4, -1 / 10.0))
    on_walk = steady_state(base, walk, [obj])
    with_drift = steady_state(drifting, walk, [obj])
    assert np.all(with_drift.point_peaks <= on_walk.point_peaks * (1 + 1e-12))
    assert float(with_drift.values[0]) < float(on_walk.values[0])
    fast = Knockdown().plan(drifting, obj)
    # planned for the drift beats the walk's plan
    assert fast.bounds.get(SR) <= float(with_drift.values[0]) * (1 + 1e-12)
    almost = Knockdown().plan(base.replace(A=np.full(4, -1e-12)), obj)
    assert np.array_equal(almost.dwell, walk.dwell)
    assert almost.bounds.get(SR) == pytest.approx(walk.bounds.get(SR), rel=1e-9)


@pytest.mark.parametrize("K", [2, 3, 4])
def test_team_knockdown_bound_is_the_exact_worst_case_and_holds_at_the_planned_spacing(registry, K):
    obj = _sr(registry)
    p = tiny_problem(positions=(20.0, 95.0, 170.0, 250.0, 330.0, 410.0), W=(0.9, 0.2, 0.5, 0.05, 0.7, 0.35))
    team = p.replace(
        vehicles=p.vehicles * K,
        points=tuple(type(q)(q.xy, q.position, q.intervals, q.V, (q.intervals,) * K) for q in p.points),
    )
    s = Knockdown().plan(team, obj)
    assert s.vehicles is not None and len(s.vehicles) == K
    T = s.cycle_time
    assert T * p.rate / K == pytest.approx(round(T * p.rate / K), abs=1e-9)  # passes whole periods apart
    exact = float(steady_state(team, s, [obj]).values[0])
    assert exact == pytest.approx(s.bounds.get(SR), rel=1e-9)
    res = simulate(team, s, initial_positions=[0.0], duration=60 * T + 200, window=3 * T, objectives=[obj])
    assert float(res.values.max()) <= s.bounds.get(SR) * (1 + 1e-9)
    single = Knockdown().plan(p, obj)
    assert s.bounds.get(SR) < single.bounds.get(SR)  # K vehicles see each point K times a cycle


@pytest.mark.slow
def test_every_trajectory_of_the_acceleration_spec_keeps_the_limits_and_verify_checks_the_knots(tmp_path):
    out = tmp_path / "acc"
    cmd = [
        sys.executable,
        "-m",
        "sensorsched",
        "run",
        str(ROOT / "specs/examples/acceleration.yaml"),
        "--out",
        str(out),
        "--trials",
        "2",
        "--executor",
        "serial",
        "--no-progress",
        "-q",
    ]
    subprocess.run(cmd, check=True, capture_output=True)
    lines = (out / "trials.jsonl").read_text().splitlines()
    flown = 0
    for line in lines:
        rec = json.loads(line)
        for s in rec["schedules"]:
            if rec["a_max"] is None:
                assert "trajectory" not in s
                continue
            k = np.array(s["trajectory"])
            flown += 1
            assert k[0, 0] == 0.0 and k[-1, 0] == pytest.approx(rec["path_length"]) and np.all(np.diff(k[:, 0]) >= 0)
            assert np.all(k[:, 1] >= rec["v_min"] * (1 - 1e-9)) and np.all(k[:, 1] <= rec["v_max"] * (1 + 1e-9))
            d = np.diff(k[:, 0])
            live = d > 0
            acc = np.abs(np.diff(k[:, 1] ** 2)[live] / (2 * d[live]))
            assert np.all(acc <= rec["a_max"] * (1 + 1e-9)), s["scheduler"]
            jumps = (~live) & (np.abs(np.diff(k[:, 1])) > 1e-12 * k[1:, 1])
            assert not jumps.any()
            if s["plugin"] == "knockdown":
                assert s["bound"] is not None and s["bound_planned"] is not None
    assert flown == 4 * 4 * 2  # four limited sweep points x four schedulers x two trials
    rows = [r.split(",") for r in (out / "results.csv").read_text().splitlines()]
    head = rows[0]
    for r in rows[1:]:  # the knockdown rows never exceed the flown bound
        row = dict(zip(head, r, strict=False))
        if row["scheduler"] == "knockdown" and row["bound"] not in ("", None):
            assert float(row["value"]) <= float(row["bound"]) * (1 + 1e-9)
    ok = subprocess.run([sys.executable, "-m", "sensorsched", "verify", str(out)], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stdout
    # a hand-edited knot: faster than v_max
    rec = json.loads(lines[0])
    target = next(s for s in rec["schedules"] if "trajectory" in s)
    target["trajectory"][3][1] = rec["v_max"] * 1.5
    (out / "trials.jsonl").write_text("\n".join([json.dumps(rec)] + lines[1:]) + "\n")
    bad = subprocess.run([sys.executable, "-m", "sensorsched", "verify", str(out)], capture_output=True, text=True)
    assert bad.returncode == 1 and "outside the vehicle's limits" in bad.stdout and "trials.jsonl:1" in bad.stdout
