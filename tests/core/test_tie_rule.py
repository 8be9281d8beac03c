"""One tie rule for samples on a region boundary (sensorsched.intervals, TIE_TOL): a sample within 1e-9
sampling periods before a boundary crossing counts as at the crossing, where [start, end) applies. Issue 24
found, on two-loops.yaml at 30 m/s, 43 of 1,201 instants of the rectangle's vehicle on region boundaries and
trial 0's constant rows moving by 5 % (13 % under dropout) when the start moved by 1e-9 m; here every
position moving by 1e-9 m changes nothing."""

from __future__ import annotations

import copy
import warnings
from pathlib import Path

import numpy as np
import pytest

from sensorsched._internal.resolve import resolve
from sensorsched._internal.spec import parse_spec, read_raw
from sensorsched._internal.trial import plan_each
from sensorsched.evaluate import WindowWarning, sample_instants, simulate, steady_state
from sensorsched.evaluate.periodic import phases
from sensorsched.evaluate.simulate import observations
from sensorsched.evaluation import Case
from sensorsched.intervals import TIE_TOL, observation_mask, pieces, tie_shift
from sensorsched.profile import VelocityProfile
from sensorsched.testing import tiny_problem
from sensorsched_evaluators import Simulate
from sensorsched_faults import Dropout

ROOT = Path(__file__).resolve().parents[2]
TWO_LOOPS = ROOT / "specs" / "examples" / "two-loops.yaml"
#: the spec's initial positions (their samples sit on the rectangle's corners) and 5 m (its samples sit on the
#: boundaries of the regions of the points on the rectangle's sides, at 65, 95, 205, ... m)
THETA0 = np.array([0.0, 5.0, 10.0, 20.0])
#: those moved by +1e-9 m and by -1e-9 m (0 only upwards: a position is in [0, L))
MOVED = (THETA0 + 1e-9, np.array([1e-9, 5.0 - 1e-9, 10.0 - 1e-9, 20.0 - 1e-9]))


def _trial(raw: dict, trial: int = 0):
    point = resolve(parse_spec(raw)).points[0]
    problem = point.problem(trial)
    plans, failures = plan_each(point, problem)
    assert not failures
    return point, problem, plans


@pytest.fixture(scope="module")
def two_loops():
    return _trial(read_raw(TWO_LOOPS))


def test_the_finding_samples_do_fall_on_the_boundaries(two_loops):
    """The premise: constant speed on the rectangle puts 43 of the 1,201 instants within 1e-9 m of a region
    boundary (a few 1e-11 m off it, on either side, by rounding)."""
    point, problem, plans = two_loops
    constant = next(p.schedule for p in plans if p.entry.label == "constant")
    times = sample_instants(1200.0, problem.rate)
    L = problem.vehicles[1].length
    a, b, _ = pieces(problem.intervals_of(1), L)
    theta = constant.plans()[1].flown.positions(np.array([0.0]), times)[0]
    d = np.abs(np.mod(theta[:, None] - np.concatenate([a, b])[None, :] + L / 2, L) - L / 2).min(axis=1)
    assert int((d < 1e-9).sum()) == 43 and 0 < d[d < 1e-9].max() < 1e-9


def test_every_schedule_sees_the_same_samples_when_the_start_moves_by_a_nanometre(two_loops):
    """The observations of every schedule of trial 0 (constant, knockdown, periodic-riccati, coordinated),
    sample by sample, and so every simulated value, are unchanged when every initial position moves by
    +-1e-9 m; the values differ across the three spec positions only as phases do (no value is a rounding
    accident)."""
    point, problem, plans = two_loops
    times = sample_instants(1200.0, problem.rate)
    for plan in plans:
        base = observations(problem, plan.schedule, THETA0, times)
        for moved in MOVED:
            np.testing.assert_array_equal(observations(problem, plan.schedule, moved, times), base,
                                          err_msg=plan.entry.label)


def test_faulty_runs_are_unchanged_too(two_loops):
    """Under dropout (p = 0.05, the same draws: they are seeded by the position's index) the faulty rows of
    trial 0 are the same values when the initial positions move by +-1e-9 m (issue 24: 13 % apart)."""
    point, problem, plans = two_loops
    radius = point.objectives[0]
    values = []
    for theta0 in (THETA0, *MOVED):
        ev = Simulate(duration=1200.0, window=300.0, initial_positions=tuple(theta0.tolist()),
                      faults=(Dropout(p=0.05),), repeats=2)
        cases = [Case(problem, p.schedule, problem.V, (7, 0)) for p in plans]
        values.append([[v.value for v in e.values] for e in ev.evaluate_many(cases, [radius])])
    assert values[1] == values[0] and values[2] == values[0]


def test_points_moved_by_a_nanometre_change_nothing():
    """Every point of two-loops.yaml moved by 1e-9 m (both ways, along x and y) moves the region boundaries
    of the points on the rectangle's sides by as much: every schedule sees the same samples from 0 and from 5
    m (where constant speed's samples sit on those boundaries; without the rule 24 and 40 of them change)."""
    raw = read_raw(TWO_LOOPS)
    times = sample_instants(600.0, 1.0)
    got = []
    for dxy in (0.0, 1e-9, -1e-9):
        moved = copy.deepcopy(raw)
        for p in moved["scenario"]["points"]["explicit"]:
            p["xy"] = [p["xy"][0] + dxy, p["xy"][1] + dxy]
        point, problem, plans = _trial(moved)
        got.append({p.entry.label: observations(problem, p.schedule, THETA0[:2], times) for p in plans})
    for label, obs in got[0].items():
        for other in got[1:]:
            np.testing.assert_array_equal(other[label], obs, err_msg=label)


def test_the_rule_itself_and_the_exact_evaluator_share_it():
    """A sample a rounding before a region's start counts as inside, one a rounding before its end as
    outside, one a clear 1e-6 s before either as it is; the exact evaluator merges phase events by the same
    tolerance, and a run whose samples sit on events has one of the patterns it solves."""
    assert phases._EVENT_TOL == TIE_TOL and tie_shift(2.0) == TIE_TOL / 2.0
    problem = tiny_problem()
    iv = problem.intervals[0][0]
    v = 10.0
    prof = VelocityProfile(np.full(50, 1.0 / v), problem.length)  # 10 m/s everywhere
    times = sample_instants(40.0, problem.rate)
    for edge, inside in ((iv.start, True), (iv.end, False)):
        for off, want in ((1e-11, inside), (-1e-11, inside), (1e-6 * v, not inside)):
            theta0 = np.array([np.mod(edge - off, problem.length)])
            got = observations(problem, prof, theta0, times)[0, 0, 0]
            raw = observation_mask(problem.intervals, problem.length, theta0)[0, 0]
            assert got == want, (edge, off)
            if abs(off) > 1e-9:
                assert got == raw
    radius_sim = []
    from sensorsched import api

    radius = api.objective("spectral-radius")
    on_events = np.mod(np.array([iv.start, iv.end]) - 1e-11, problem.length)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WindowWarning)
        res = simulate(problem, prof, initial_positions=on_events, duration=600.0, window=300.0,
                       objectives=[radius], initial_covariance=np.zeros(problem.N))
    radius_sim = res.values[:, 0]
    exact = steady_state(problem, prof, [radius], patterns="all")
    assert np.all(radius_sim <= exact.values[0] * (1 + 1e-9))
    assert any(np.isclose(radius_sim, x, rtol=1e-9).any() for x in exact.phase_values[:, 0])
