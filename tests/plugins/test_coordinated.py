"""coordinated: never worse than the plans it could fall back on (constant speed and knockdown as a run
flies them, knockdown's own team plan), each scored by the exact evaluator; its bound is the exact worst
case of what it flies and holds at every phase of the team in formation; it coordinates (strictly below
the independent plans where two paths share points); it says what it searched and why it stopped."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _teams import as_run, one_path, two_paths

from sensorsched.evaluate import simulate_many, steady_state
from sensorsched.schedule import Schedule, VehiclePlan
from sensorsched_constant import Constant
from sensorsched_coordinated import Coordinated
from sensorsched_knockdown import Knockdown

J = 60




def _exact(problem, schedule, obj):
    return float(steady_state(problem, schedule, [obj]).values[0])


CASES = [("one path", 0, (None, None)), ("one path", 1, (None, None, None)), ("one path, limits", 7, (2.0, 2.0)),
         ("mixed limits", 2, (1.0, None)),
         ("two paths", 3, (None, None)), ("two paths, a limit", 4, (None, 2.0))]


@pytest.mark.parametrize(("kind", "seed", "limits"), CASES)
@pytest.mark.parametrize("objective", ["spectral-radius", "trace"])
def test_coordinated_is_never_worse_than_what_it_could_fall_back_on(registry, kind, seed, limits, objective):
    obj = registry.get("objective", objective)()
    p = two_paths(seed, limits) if kind.startswith("two") else one_path(seed, limits)
    s = Coordinated(segments=J, max_evaluations=60).plan(p, obj)
    value = _exact(p, s, obj)
    every = float(steady_state(p, s, [obj], patterns="all").values[0])
    assert value <= every * (1 + 1e-12) and every == pytest.approx(s.bounds[obj.name], rel=1e-12)
    others = [as_run(p, lambda q: Constant(segments=J).plan(q, obj)),
              as_run(p, lambda q: Knockdown(segments=J).plan(q.replace(W=q.W_diag), obj)),
              Knockdown(segments=J).plan(p, obj)]
    for other in others:
        assert value <= _exact(p, other, obj) * (1 + 1e-9)
    d = s.diagnostics
    assert d["stopped"] in ("local optimum", "budget")
    assert d["evaluations"] <= 60 + 12  # the budget, and the warm starts scored before it is checked
    if d["chosen"] != "coordinated":
        assert d["kept"] == d["chosen"] and d["kept"] in d["baselines"]
    # every lap is a whole number of sampling periods to rounding: the team repeats exactly
    for plan in s.plans():
        x = plan.flown.cycle_time * p.rate
        assert abs(x - round(x)) <= 1e-12 * x


def test_coordinated_coordinates_two_paths_that_share_points(registry):
    """Where two vehicles share points, planning them together beats planning each alone, on the exact
    value: strictly below knockdown's independent plans (the two-loops situation, small)."""
    obj = registry.get("objective", "spectral-radius")()
    wins = 0
    for seed in range(3):
        p = two_paths(seed)
        s = Coordinated(segments=J, max_evaluations=150).plan(p, obj)
        kd = Knockdown(segments=J).plan(p, obj)
        wins += _exact(p, s, obj) < _exact(p, kd, obj) * (1 - 1e-9)
    assert wins >= 2


def _formation(schedule, phi):
    """Every vehicle moved phi seconds along its own lap: the team as planned, at another time."""
    plans = []
    for plan in schedule.plans():
        f = plan.flown
        plans.append(VehiclePlan(plan.profile, float(f.theta_at(float(f.time_at(plan.start)) + phi)),
                                 plan.trajectory))
    return Schedule.team(plans)


@pytest.mark.parametrize(("seed", "limits"), [(2, (1.0, None)), (5, (None, 1.0)), (6, (1.0, None, None))])
def test_the_bound_holds_at_every_phase_of_the_team_in_formation(registry, seed, limits):
    """Vehicles with different limits (one unlimited, its lap a padded profile; one a trajectory): the bound
    holds for runs started at many times along the plan, each run long enough to settle, and is attained
    (to 1e-9) at the worst of them or below it by a phase the time grid misses."""
    obj = registry.get("objective", "spectral-radius")()
    p = one_path(seed, limits)
    s = Coordinated(segments=J, max_evaluations=40).plan(p, obj)
    b = s.bounds[obj.name]
    T = max(plan.flown.cycle_time for plan in s.plans())
    cases = [(p, _formation(s, float(phi)), None) for phi in np.linspace(0.0, T, 97)]
    res = simulate_many(cases, initial_positions=[0.0], duration=40 * T, window=5 * T, objectives=[obj])
    peaks = np.array([r.values[0, 0] for r in res])
    assert np.all(peaks <= b * (1 + 1e-9)), (peaks.max(), b)


def test_a_kept_fallback_flies_whole_laps_and_its_bound_is_what_is_flown(registry):
    """A fallback's laps (a run flies single-vehicle plans unpadded) are padded to whole sampling periods
    before they are returned, so that the exact evaluator evaluates what is flown."""
    obj = registry.get("objective", "spectral-radius")()
    p = two_paths(3, (None, 2.0))
    s = Coordinated(segments=J, max_evaluations=1).plan(p, obj)  # no room to search: a fallback is kept
    assert s.diagnostics["chosen"] == s.diagnostics["kept"]
    res = steady_state(p, s, [obj])
    assert not res.padded
    assert float(res.values[0]) == pytest.approx(s.bounds[obj.name], rel=1e-12)
    assert float(res.values[0]) <= min(v for v in s.diagnostics["baselines"].values() if v is not None) * (1 + 1e-9)


def test_a_single_vehicle_is_knockdowns_plan(registry, tiny_problem):
    obj = registry.get("objective", "spectral-radius")()
    a = Coordinated(segments=J).plan(tiny_problem, obj)
    b = Knockdown(segments=J).plan(tiny_problem, obj)
    np.testing.assert_array_equal(a.alpha, b.alpha)
    assert a.bounds == b.bounds


def test_the_search_is_deterministic(registry):
    obj = registry.get("objective", "trace")()
    p = two_paths(1)
    a = Coordinated(segments=J, max_evaluations=50).plan(p, obj)
    b = Coordinated(segments=J, max_evaluations=50).plan(p, obj)
    assert a.diagnostics == b.diagnostics
    for x, y in zip(a.plans(), b.plans(), strict=True):
        assert x.start == y.start and x.flown.cycle_time == y.flown.cycle_time
    assert math.isfinite(a.bounds[obj.name])


def test_a_single_vehicle_keeps_constant_speed_where_it_is_lower(registry):
    """Points that forget within a second: knockdown's plan is above constant speed on the trace, and
    coordinated (a single vehicle: knockdown's plan or constant speed) keeps constant speed, its lap padded
    to whole sampling periods, bounded by its exact worst case."""
    from sensorsched.problem import Point

    obj = registry.get("objective", "trace")()
    p = one_path(1, (2.0,))
    p = p.replace(A=-1.0 / np.random.default_rng(1).uniform(0.2, 1.0, p.N),
                  points=tuple(Point(q.xy, q.position, q.intervals, q.V) for q in p.points))
    s = Coordinated(segments=J).plan(p, obj)
    d = s.diagnostics
    assert d["kept"] == "constant" and d["baselines"]["constant"] < d["baselines"]["knockdown"]
    assert s.vehicles is None
    res = steady_state(p, s, [obj])
    assert not res.padded and float(res.values[0]) == pytest.approx(s.bounds[obj.name], rel=1e-12)
    assert float(res.values[0]) < _exact(p, Knockdown(segments=J).plan(p, obj), obj)
