"""The certified lower bound (sensorsched.lowerbound): closed forms, the matrix path against the scalar one,
and no schedule of any built-in scheduler, nor any random profile, below it (exact and simulated)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import sensorsched
from sensorsched import PlanningError, Point, Problem, SensingInterval, Vehicle, VelocityProfile
from sensorsched.evaluate import WindowWarning, simulate
from sensorsched.evaluate.simulate import window_start
from sensorsched.lowerbound import _matrix_covariances, _scalar_variances, lower_bound, lower_bound_events
from sensorsched.schedule import Schedule, VehiclePlan
from sensorsched.testing import tiny_problem

OBJECTIVES = ("spectral-radius", "trace", "log-det")


def _one_point_floor(W: float, V: float, rate: float) -> float:
    """The post-update variance of a point observed at every sample, by plain iteration."""
    p = V
    for _ in range(20000):
        q = p + W / rate
        p = q * V / (q + V)
    return p


def _problem(starts, lengths, W, *, L=200.0, V=10.0, rate=1.0, v_max=20.0, v_min=0.5, A=None) -> Problem:
    pts = []
    for s, ln in zip(starts, lengths, strict=True):
        ivs = s if isinstance(s, tuple) else ((float(s) % L, ln),)
        pts.append(Point((0.0, 0.0), float(ivs[0][0]), tuple(SensingInterval(a % L, (a + b) % L) for a, b in ivs), V))
    return Problem.of(pts, W, rate=rate, length=L, v_min=v_min, v_max=v_max, A=A)


# --- closed forms -----------------------------------------------------------------------------------------

def test_one_point_is_the_floor_grown_over_the_forced_gap():
    # L = 200 m, region 25 m, v_max 20 m/s: away for 175 / 20 = 8.75 s at least, so 9 sampling periods
    pr = _problem([30.0], [25.0], [0.7])
    p = _one_point_floor(0.7, 10.0, 1.0)
    assert lower_bound(pr, "spectral-radius") == pytest.approx(p + 0.7 * 9, rel=1e-12)
    # the same gap at a whole number of periods (180 / 20 = 9 s): a sample exactly at the exit does not shorten it
    pr = _problem([30.0], [20.0], [0.7])
    assert lower_bound(pr, "spectral-radius") == pytest.approx(p + 0.7 * 9, rel=1e-12)


def test_trace_adds_every_point_at_its_own_age():
    # two points; at the first sample after reaching point 0's region, point 1 was left 60 m earlier
    pr = _problem([10.0, 100.0], [20.0, 30.0], [0.5, 0.2], L=200.0, v_max=20.0)
    p0, p1 = _one_point_floor(0.5, 10.0, 1.0), _one_point_floor(0.2, 10.0, 1.0)
    at0 = (p0 + 0.5 * math.ceil(180 / 20)) + (p1 + 0.2 * math.ceil((200 - 130 + 10) / 20))
    at1 = (p0 + 0.5 * math.ceil((100 - 30) / 20)) + (p1 + 0.2 * math.ceil(170 / 20))
    assert lower_bound(pr, "trace") == pytest.approx(max(at0, at1), rel=1e-12)
    ld0 = math.log(p0 + 0.5 * 9) + math.log(p1 + 0.2 * 4)
    ld1 = math.log(p0 + 0.5 * 4) + math.log(p1 + 0.2 * 9)
    assert lower_bound(pr, "log-det") == pytest.approx(max(ld0, ld1), rel=1e-12)


def test_a_point_no_vehicle_sees_makes_the_random_walk_bound_infinite():
    pr = _problem([10.0], [20.0], [0.5])
    lost = Point((0.0, 0.0), float("nan"), (), 10.0)
    pr = pr.replace(points=pr.points + (lost,), W=np.array([0.5, 0.1]))
    assert lower_bound(pr, "trace") == math.inf
    # a stable point forgets: its variance tends to its stationary W / (-2 a) = 1, which the trace counts
    pr = pr.replace(A=np.array([0.0, -0.05]))
    assert np.isfinite(lower_bound(pr, "trace"))
    assert lower_bound(pr, "trace") > 0.1 / 0.1


def test_a_non_monotone_objective_has_no_bound():
    class Odd(sensorsched.Objective):
        name = "odd"
        monotone = False

        def of_matrix(self, cov):
            return -np.trace(cov, axis1=-2, axis2=-1)

        def of_diagonal(self, var):
            return -np.sum(var, axis=-1)

    assert lower_bound(tiny_problem(), Odd()) == 0.0


def test_the_matrix_recursion_equals_the_scalar_one_on_a_diagonal_problem():
    pr = tiny_problem(W=(0.9, 0.2, 0.5, 0.05))
    pr = pr.replace(A=np.array([0.0, -0.01, -0.2, 0.001]))
    ev = lower_bound_events(pr)
    m = np.ones(pr.N)
    for after in (None, 7, 40, 500):
        scalar = _scalar_variances(pr, ev.ages, m, after)[:, 0, :]
        cov = _matrix_covariances(pr, ev.ages[:, 0, :], m, after)
        if after is None or after > 200:  # the matrix path uses one floor for every event: compare at convergence
            np.testing.assert_allclose(np.diagonal(cov, axis1=1, axis2=2), scalar, rtol=1e-9)
        else:
            assert np.all(np.diagonal(cov, axis1=1, axis2=2) <= scalar * (1 + 1e-9))
        np.testing.assert_array_equal(cov, np.transpose(cov, (0, 2, 1)))


def test_a_full_w_bounds_the_spectral_radius_above_the_largest_variance():
    pr = tiny_problem(W=(0.9, 0.2, 0.5, 0.05))
    W = np.diag(pr.W_diag)
    W[0, 1] = W[1, 0] = 0.3
    full = pr.replace(W=W)
    assert not full.diagonal
    assert lower_bound(full, "spectral-radius") > 0
    # correlation lets one observation inform another point: the bound may fall below the diagonal one,
    # but never below the all-observed floor
    assert lower_bound(full, "trace") <= lower_bound(pr.replace(W=np.diag(W).copy()), "trace") * 1.5


# --- no schedule below it ---------------------------------------------------------------------------------

def _check(pr: Problem, schedule, *, objectives=OBJECTIVES, duration=None, window=None, P0=None, exact=True):
    objs = [sensorsched.objective(o) for o in objectives]
    lb = {o.name: lower_bound(pr, o) for o in objs}
    if exact:
        res = sensorsched.steady_state(pr, schedule, objs)
        for o, v in zip(objs, res.values, strict=True):
            assert v >= lb[o.name] - 1e-9 * abs(lb[o.name]), (o.name, v, lb[o.name])
    T = schedule.flown.cycle_time if isinstance(schedule, Schedule) else schedule.cycle_time
    window = window or (T + 2.0 / pr.rate)
    duration = duration or (window + 200.0)
    k0 = window_start(duration, window, pr.rate)
    lba = {o.name: lower_bound(pr, o, after=k0) for o in objs}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WindowWarning)
        res = simulate(pr, schedule, objectives=objs, initial_positions=[0.0, 3.3], duration=duration,
                       window=window, initial_covariance=P0)
    for j, o in enumerate(objs):
        assert np.all(res.values[:, j] >= lba[o.name] - 1e-9 * abs(lba[o.name])), (o.name, res.values[:, j],
                                                                                   lba[o.name])
    return lb


@st.composite
def problems(draw, full_w=False):
    L = draw(st.floats(60.0, 300.0))
    n = draw(st.integers(1, 4))
    pts = []
    for _ in range(n):
        k = draw(st.integers(1, 2))
        ivs = []
        for _ in range(k):
            a = draw(st.floats(0.0, L))
            b = draw(st.floats(1.0, L / 3))
            ivs.append(SensingInterval(a % L, (a + b) % L))
        pts.append(Point((0.0, 0.0), ivs[0].start, tuple(ivs), draw(st.floats(0.1, 20.0))))
    W = np.array([draw(st.sampled_from([0.0, 0.01, 0.3, 1.0, 5.0])) for _ in range(n)])
    A = None
    if draw(st.booleans()):
        A = np.array([draw(st.sampled_from([0.0, -0.002, -0.05, -0.5])) for _ in range(n)])
    if full_w and n > 1:
        g = np.array([[draw(st.floats(-1.0, 1.0)) for _ in range(n)] for _ in range(n)])
        W = g @ g.T + np.diag(W + 0.05)
    v_max = draw(st.floats(5.0, 40.0))
    return Problem.of(pts, W, rate=draw(st.sampled_from([1.0, 2.0, 0.5])), length=L, v_min=v_max / 4, v_max=v_max,
                      A=A)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problems(), st.data())
def test_no_random_profile_is_below_the_bound(pr, data):
    J = data.draw(st.integers(1, 12))
    alpha = np.array([data.draw(st.floats(1.0, 3.0)) for _ in range(J)]) / pr.v_max
    prof = VelocityProfile(alpha, pr.length)
    assume(prof.cycle_time * pr.rate < 400)
    _check(pr, prof)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problems(full_w=True), st.data())
def test_no_random_profile_is_below_the_bound_with_a_full_w(pr, data):
    J = data.draw(st.integers(1, 6))
    alpha = np.array([data.draw(st.floats(1.0, 2.0)) for _ in range(J)]) / pr.v_max
    prof = VelocityProfile(alpha, pr.length)
    assume(prof.cycle_time * pr.rate < 200)
    _check(pr, prof, exact=pr.diagonal or pr.A is None)


SCHEDULERS = ("constant", "first-order", "knockdown", "periodic-riccati")


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.floats(0.0, 500.0), min_size=1, max_size=4, unique=True),
       st.lists(st.floats(0.0, 1.0), min_size=4, max_size=4), st.sampled_from(OBJECTIVES),
       st.sampled_from([10.0, 30.0, 50.0]))
def test_no_built_in_schedule_is_below_the_bound(positions, W, objective, v_max):
    pos = np.sort(np.array(positions))
    assume(len(pos) == 1 or np.min(np.diff(np.concatenate([pos, [pos[0] + 500.0]]))) > 40.0)
    pr = tiny_problem(positions=pos, W=W[: len(pos)], v_max=v_max)
    for name in SCHEDULERS:
        try:
            planner = sensorsched.component("scheduler", name, segments=100)
            sched = planner.plan(pr, sensorsched.objective(objective))
        except PlanningError:
            continue
        _check(pr, sched, objectives=(objective,))


def test_a_run_from_zero_needs_the_floor_of_its_window():
    # from a zero initial covariance the run climbs to its steady state from below: a short run can sit
    # below the steady-state bound, never below the bound certified for its window
    pr = tiny_problem(W=(0.9, 0.2, 0.5, 0.05), v_max=30.0)
    prof = sensorsched.component("scheduler", "constant", segments=50).plan(pr, sensorsched.objective("trace"))
    T = prof.flown.cycle_time
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WindowWarning)
        res = sensorsched.simulate(pr, prof, objectives=["trace"], initial_positions=[0.0], duration=T + 3,
                                   window=T + 2, initial_covariance=np.zeros(pr.N))
    k0 = window_start(T + 3, T + 2, pr.rate)
    assert res.values[0, 0] >= lower_bound(pr, "trace", after=k0)
    assert res.values[0, 0] < lower_bound(pr, "trace")


def test_teams_are_never_below_the_bound():
    pr = tiny_problem(positions=(40.0, 130.0, 260.0, 410.0), W=(0.9, 0.2, 0.5, 0.05))
    for k in (2, 3):
        pts = tuple(Point(p.xy, p.position, p.intervals, p.V, (p.intervals,) * k) for p in pr.points)
        team = pr.replace(vehicles=pr.vehicles * k, points=pts)
        for name in ("constant", "knockdown"):
            planner = sensorsched.component("scheduler", name, segments=100)
            sched = planner.plan(team, sensorsched.objective("spectral-radius"))
            _check(team, sched, objectives=OBJECTIVES)
        # relative starts the plan did not choose: still above
        constant = sensorsched.component("scheduler", "constant", segments=100)
        prof = constant.plan(pr, sensorsched.objective("trace")).profile
        plans = [VehiclePlan(prof, s) for s in np.linspace(0, 37.0, k)]
        _check(team, Schedule.team(plans), objectives=OBJECTIVES)
    # two paths that share a point: the other vehicle may be anywhere
    v2 = Vehicle(length=300.0, v_min=0.1, v_max=20.0)
    pts = tuple(Point(p.xy, p.position, p.intervals, p.V,
                      (p.intervals, (SensingInterval(50.0, 80.0),) if i == 1 else ()))
                for i, p in enumerate(pr.points))
    two = Problem(pts, pr.W, pr.rate, (pr.vehicle, v2))
    plans = [VehiclePlan(VelocityProfile(np.full(50, 1 / 30.0), 500.0), 0.0),
             VehiclePlan(VelocityProfile(np.full(30, 1 / 20.0), 300.0), 0.0)]
    _check(two, Schedule.team(plans), objectives=OBJECTIVES)
    assert lower_bound(two, "spectral-radius") < lower_bound(pr, "spectral-radius") + 1e-12


def test_the_bound_is_not_vacuous_on_the_paper_scenario():
    # knockdown's exact worst case on the paper-like problem is within 30 % of the bound
    pr = tiny_problem()
    knockdown = sensorsched.component("scheduler", "knockdown", segments=200)
    sched = knockdown.plan(pr, sensorsched.objective("spectral-radius"))
    v = sensorsched.steady_state(pr, sched, ["spectral-radius"]).values[0]
    lb = lower_bound(pr, "spectral-radius")
    assert lb <= v <= 1.3 * lb
