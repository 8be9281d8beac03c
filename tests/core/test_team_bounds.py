"""A single-vehicle plan flown by a team records the team's bound (the exact team worst case over the common
sampling phase) or none, never the one-vehicle bound (issue 24: periodic-riccati's was 2.14 times its exact
team value on team.yaml); the one-vehicle figure stays in the diagnostics as ``one_vehicle_bounds``."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from sensorsched._internal.resolve import resolve
from sensorsched._internal.spec import apply_override, parse_spec, read_raw
from sensorsched._internal.trial import plan_each
from sensorsched.evaluate import WindowWarning, bound_team, simulate, steady_state, team_bounds
from sensorsched.schedule import Schedule
from sensorsched.team import independent, spread

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "specs" / "examples"


def _plans(spec: str, trial: int = 0, **overrides):
    raw = read_raw(EXAMPLES / spec)
    for k, v in overrides.items():
        apply_override(raw, k, v)
    point = resolve(parse_spec(raw)).points[0]
    problem = point.problem(trial)
    plans, failures = plan_each(point, problem)
    assert not failures
    return point, problem, {p.entry.label: p.schedule for p in plans}


@pytest.mark.parametrize("K", [2, 3])
def test_a_spread_plan_records_the_exact_team_bound(K, registry):
    """periodic-riccati on team.yaml's 12 points flown by K vehicles: the recorded bound is the exact team
    worst case (less than half the one-vehicle bound here), every simulated row from random initial
    positions is within it, and the one-vehicle bound is in the diagnostics under its own name."""
    point, problem, plans = _plans("team.yaml", **{"sweep": {}, "team.count": K,
                                                   "schedulers": [{"type": "periodic-riccati", "segments": 200}]})
    s = plans["periodic-riccati"]
    radius = registry.get("objective", "spectral-radius")()
    exact = float(steady_state(problem, s, [radius]).values[0])
    assert s.bounds["spectral-radius"] == exact
    one = s.diagnostics["one_vehicle_bounds"]["spectral-radius"]
    assert one > 1.6 * exact
    assert s.diagnostics["team_bound"] == "exact"
    np.testing.assert_array_less(s.point_bounds, np.inf)
    assert float(np.max(s.point_bounds)) == pytest.approx(exact, rel=1e-12)  # diagonal W: max of the peaks
    theta0 = np.random.default_rng(3).uniform(0, problem.length, 6)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WindowWarning)
        res = simulate(problem, s, initial_positions=theta0, duration=600, window=150, objectives=[radius],
                       initial_covariance=np.zeros(problem.N))
    assert np.all(res.values[:, 0] <= exact * (1 + 1e-9))


def test_independent_plans_record_the_team_bound_or_none(registry):
    """two-loops.yaml (two paths): periodic-riccati's whole-period plans get the exact team bound; single-
    vehicle knockdown's cycles (19.65 s) are not whole sampling periods, the flown team is not periodic, and
    it records no bound rather than the vehicles' own."""
    point, problem, plans = _plans("two-loops.yaml")
    radius = registry.get("objective", "spectral-radius")()
    pr = plans["periodic-riccati"]
    assert pr.bounds["spectral-radius"] == float(steady_state(problem, pr, [radius]).values[0])
    assert len(pr.diagnostics["one_vehicle_bounds"]) == 2
    kd = plans["knockdown"]
    assert kd.bounds == {} and kd.point_bounds is None and kd.bound_on(radius, True) is None
    assert kd.diagnostics["team_bound"].startswith("none: vehicle 0's cycle")
    assert len(kd.diagnostics["one_vehicle_bounds"]) == 2


def test_spread_leaves_the_one_vehicle_bound_out_and_keep_bounds_keeps(registry):
    """spread and independent alone record no bound (the plans' are one vehicle's), keeping the figure in the
    diagnostics; bound_team gives the team's; a plan made for the team keeps its own (keep_bounds)."""
    point, problem, plans = _plans("team.yaml", **{"sweep": {}, "team.count": 1,
                                                   "schedulers": [{"type": "periodic-riccati", "segments": 200}]})
    one = plans["periodic-riccati"]
    assert one.bounds
    bare = spread(one, 2)
    assert bare.bounds == {} and bare.point_bounds is None and bare.diagnostics["team_bound"].startswith("none")
    assert bare.diagnostics["one_vehicle_bounds"] == one.bounds
    radius = registry.get("objective", "spectral-radius")()
    kept = spread(one, 2, keep_bounds=True)
    assert kept.bounds == one.bounds and kept.point_bounds is one.point_bounds
    plain = spread(Schedule(profile=one.profile), 2)
    assert plain.bounds == {} and "one_vehicle_bounds" not in plain.diagnostics
    _, team2, _ = _plans("team.yaml", **{"sweep": {}, "team.count": 2,
                                         "schedulers": [{"type": "constant", "segments": 200}]})
    bounded = bound_team(team2, bare, [one], [radius])
    assert bounded.bounds["spectral-radius"] == float(steady_state(team2, bare, [radius]).values[0])
    assert bounded.bounds["spectral-radius"] < one.bounds["spectral-radius"]
    assert bound_team(team2, plain, [Schedule(profile=one.profile)], [radius]) is plain  # nothing claimed


def test_team_bounds_refuse_what_the_exact_evaluator_cannot_solve(registry):
    """A cycle that is not whole gives none with a reason, never an exception; a plan's claim is what it
    bounds (here a made-up bound on the spectral radius: the team gets its exact one)."""
    point, problem, plans = _plans("two-loops.yaml")
    radius = registry.get("objective", "spectral-radius")()
    bounds, peaks, why = team_bounds(problem, plans["constant"], [radius])
    assert bounds == {} and peaks is None and "not a whole number" in why
    pr = plans["periodic-riccati"]
    singles = [Schedule(profile=p.profile, bounds={"spectral-radius": 1.0}) for p in pr.plans()]
    again = bound_team(problem, independent(problem, singles, [np.arange(problem.N)] * 2), singles, [radius])
    assert again.bounds["spectral-radius"] == pr.bounds["spectral-radius"] and again.point_bounds is None
