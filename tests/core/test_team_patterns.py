"""The team's observation patterns in closed form (from the windows the vehicles spend in each region) equal
the patterns found by placing every vehicle at every sample of every phase and testing its position against
the regions (``observation_mask``), on teams of one path and of two, with and without acceleration and turn
limits, from formation and from random starts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sensorsched._internal.resolve import resolve
from sensorsched._internal.spec import apply_override, parse_spec, read_raw
from sensorsched._internal.trial import plan_each
from sensorsched.evaluate.periodic.phases import _phase_points, _team_pattern_set, pad_team
from sensorsched.intervals import observation_mask
from sensorsched.schedule import VehiclePlan

EXAMPLES = Path(__file__).resolve().parents[2] / "specs" / "examples"


def _by_position(problem, team, K):
    """Every phase, every vehicle, every sample: the position, then the regions it lies in."""
    dt = 1.0 / problem.rate
    phases = _phase_points(problem, team[0].flown, team)
    steps = np.arange(K) * dt
    ptr, ks, pts = [0], [], []
    for phi in phases:
        kk, pp = [], []
        for v, plan in enumerate(team):
            theta = plan.flown.theta_at(plan.flown.time_at(plan.start) + phi + steps)
            k, i = np.nonzero(observation_mask(problem.intervals_of(v), problem.vehicles[v].length, theta))
            kk.append(k)
            pp.append(i)
        k, i = np.concatenate(kk), np.concatenate(pp)
        order = np.lexsort((i, k))
        ks.append(k[order])
        pts.append(i[order])
        ptr.append(ptr[-1] + k.size)
    return phases, np.array(ptr), np.concatenate(ks), np.concatenate(pts)


def _schedules(spec, **overrides):
    raw = read_raw(EXAMPLES / spec)
    for key, value in overrides.items():
        apply_override(raw, key, value)
    point = resolve(parse_spec(raw, source=str(EXAMPLES / spec))).points[0]
    problem = point.problem(0)
    plans, failures = plan_each(point, problem)
    assert not failures
    return problem, [p.schedule for p in plans]


CASES = [
    ("team.yaml", {"sweep": {}, "team.count": 3}),
    ("team.yaml", {"sweep": {}, "team.count": 2, "scenario.vehicle.a_max": 1.5}),
    ("team.yaml", {"sweep": {}, "team.count": 2, "scenario.vehicle.a_max": 2.0, "scenario.vehicle.j_max": 1.0,
                   "schedulers": [{"type": "knockdown", "segments": 120}]}),
    ("two-loops.yaml", {}),
    ("field-team.yaml", {"sweep": {}, "trials": 1, "scenario.team.count": 3}),
]


@pytest.mark.parametrize(("spec", "overrides"), CASES, ids=[c[0] + str(i) for i, c in enumerate(CASES)])
def test_closed_form_patterns_equal_the_positions(spec, overrides):
    problem, schedules = _schedules(spec, **overrides)
    rng = np.random.default_rng(11)
    checked = 0
    for s in schedules:
        if len(s.plans()) < 2:
            continue
        try:
            plans, K, _ = pad_team(problem, s)
        except Exception:  # a team with no common cycle has no patterns to compare
            continue
        starts = [plans, [VehiclePlan(p.profile, float(rng.uniform(0, p.flown.length)), p.trajectory)
                          for p in plans]]
        for team in starts:
            got = _team_pattern_set(problem, team, K)
            phases, ptr, k, pt = _by_position(problem, team, K)
            np.testing.assert_array_equal(got.phases, phases)
            np.testing.assert_array_equal(got.ptr, ptr)
            np.testing.assert_array_equal(got.k, k)
            np.testing.assert_array_equal(got.pt, pt)
            assert k.size > 0
            checked += 1
    assert checked >= 2
