"""The robust LP (Eq. 19) of sensorsched.lp: closed form against PuLP (HiGHS and CBC), exact dwell rows."""

from __future__ import annotations

import numpy as np
import pulp
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from sensorsched import PlanningError
from sensorsched.lp import (
    affine,
    min_time_profile,
    region_capacity,
    region_times,
    shared_segments,
    solve,
    solver,
)
from sensorsched.testing import tiny_scenario


def _scenario(positions, v_max=30.0, v_min=0.1):
    return tiny_scenario(positions=positions, W=np.full(len(positions), 0.5), v_max=v_max, v_min=v_min)


def _random_case(rng, n, J, separable=True):
    for _ in range(200):
        pos = np.sort(rng.uniform(0, 500, n))
        sc = _scenario(pos, v_max=float(rng.choice([10.0, 30.0, 50.0])),
                       v_min=float(rng.choice([0.1, 0.5, 1.0])))
        if not sc.single_interval:
            continue
        if shared_segments(sc.segment_overlaps(J)).any() != (not separable):
            continue
        cap = region_capacity(sc, J)
        req = rng.uniform(0, 1.0, n) * cap * rng.choice([0.05, 0.5, 1.0], n)
        return sc, req
    pytest.skip("no such instance drawn")


def _scipy_optimum(sc, req, J):
    ov = sc.segment_overlaps(J).toarray()
    res = linprog(np.full(J, sc.length / J), A_ub=-ov, b_ub=-req, bounds=[(1 / sc.v_max, 1 / sc.v_min)] * J,
                  method="highs")
    assert res.status == 0
    return res.fun


def test_solver_names():
    assert isinstance(solver("highs"), pulp.HiGHS)
    assert isinstance(solver("cbc"), pulp.PULP_CBC_CMD)
    with pytest.raises(PlanningError, match="unknown LP solver 'gurobi'"):
        solver("gurobi")


def test_solve_reports_infeasible_problems():
    x = pulp.LpVariable("x", lowBound=0, upBound=1)
    prob = pulp.LpProblem("p", pulp.LpMinimize)
    prob += affine([(x, 1.0)])
    prob += affine([(x, 1.0)]) >= 2.0
    for name in ("highs", "cbc"):
        with pytest.raises(PlanningError, match=f"toy LP: solver '{name}' returned status 'Infeasible'"):
            solve(prob, name, what="toy LP")


def test_affine_casts_numpy_scalars_to_floats():
    x = pulp.LpVariable("x")
    e = affine([(x, np.float64(2.5))], np.float32(1.0))
    assert all(type(c) is float for c in e.values()) and type(e.constant) is float


@pytest.mark.parametrize("seed", range(12))
def test_closed_form_equals_pulp_and_is_optimal(seed):
    rng = np.random.default_rng(seed)
    J = int(rng.choice([50, 200, 333]))
    sc, req = _random_case(rng, int(rng.integers(1, 6)), J)
    a_cf, i_cf = min_time_profile(sc, req, J, "closed-form")
    assert i_cf["lp"] == "closed-form" and i_cf["solver"] is None
    opt = _scipy_optimum(sc, req, J)
    # the closed form is an optimum of the LP (up to the few-ulp dwell margin)
    assert i_cf["cycle_time"] == pytest.approx(opt, rel=1e-7)
    for name in ("highs", "cbc"):
        a_lp, i_lp = min_time_profile(sc, req, J, "pulp", name)
        assert i_lp["lp"] == "pulp" and i_lp["solver"] == name
        assert i_lp["solver_cycle_time"] == pytest.approx(i_cf["cycle_time"], rel=1e-7)
        assert np.array_equal(a_lp, a_cf), "the profile must not depend on the path or the solver"
    a_auto, i_auto = min_time_profile(sc, req, J)
    assert i_auto["lp"] == "closed-form" and np.array_equal(a_auto, a_cf)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 5), J=st.sampled_from([20, 64, 200, 401]))
def test_dwell_rows_hold_exactly_and_bounds_are_kept(seed, n, J):
    rng = np.random.default_rng(seed)
    sc, req = _random_case(rng, n, J, separable=bool(rng.integers(0, 2)) or n == 1)
    alpha, info = min_time_profile(sc, req, J)
    ov = sc.segment_overlaps(J)
    assert np.all(region_times(ov, alpha) >= req), "a dwell row is short in floating point"
    assert np.all(alpha >= 1 / sc.v_max) and np.all(alpha <= 1 / sc.v_min)
    # segments outside every region are flown at v_max
    free = np.asarray(ov.sum(axis=0)).ravel() == 0
    assert np.all(alpha[free] == 1 / sc.v_max)
    # the profile's own arithmetic (cumulative boundary times) also sees the required time
    from sensorsched.profile import VelocityProfile

    prof = VelocityProfile(alpha, sc.length)
    for i, p in enumerate(sc.points):
        t = sum(prof.time_between(iv.start, iv.end) for iv in p.intervals)
        assert t >= req[i]
    assert info["cycle_time"] == pytest.approx(prof.cycle_time, rel=1e-12)
    assert info["cycle_time"] == pytest.approx(_scipy_optimum(sc, req, J), rel=1e-7)


def test_full_capacity_is_feasible_and_exact():
    sc = _scenario([40.0, 200.0, 333.0])
    cap = region_capacity(sc, 200)
    alpha, _ = min_time_profile(sc, cap, 200)
    ov = sc.segment_overlaps(200)
    assert np.all(region_times(ov, alpha) >= cap)
    touched = np.asarray(ov.sum(axis=0)).ravel() > 0
    assert np.all(alpha[touched] == 1 / sc.v_min)


def test_extra_dwell_is_spread_over_the_fully_covered_segments():
    sc = _scenario([100.0])
    J = 200
    seg = sc.length / J
    ov = sc.segment_overlaps(J)
    o = ov.toarray()[0]
    full = o >= seg * (1 - 1e-9)
    alpha, _ = min_time_profile(sc, np.array([20.0]), J)
    assert np.ptp(alpha[full]) <= 1e-15 and alpha[full][0] > 1 / sc.v_max
    # partial segments are raised only once the full ones are at v_min
    assert np.all(alpha[(o > 0) & ~full] == 1 / sc.v_max)
    big, _ = min_time_profile(sc, np.array([full.sum() * seg / sc.v_min + 0.5]), J)
    assert np.all(big[full] == 1 / sc.v_min) and np.any(big[(o > 0) & ~full] > 1 / sc.v_max)


def test_infeasible_names_the_point():
    sc = _scenario([40.0, 200.0])
    cap = region_capacity(sc, 200)
    with pytest.raises(PlanningError, match="point 1 needs"):
        min_time_profile(sc, np.array([1.0, cap[1] * 1.01]), 200)
    with pytest.raises(PlanningError, match="point 0 needs"):
        min_time_profile(sc, np.array([cap[0] + 1.0, 0.0]), 200, "pulp")


def test_shared_segments_need_pulp_and_solvers_agree():
    sc = _scenario([100.0, 112.0])  # regions overlap: the closed form does not apply
    J = 200
    ov = sc.segment_overlaps(J)
    assert shared_segments(ov).any()
    req = np.array([8.0, 12.0])
    with pytest.raises(PlanningError, match="closed form needs every segment"):
        min_time_profile(sc, req, J, "closed-form")
    a_h, i_h = min_time_profile(sc, req, J, "auto", "highs")
    a_c, i_c = min_time_profile(sc, req, J, "pulp", "cbc")
    assert i_h["lp"] == "pulp" and i_h["shared_segments"] > 0
    for a in (a_h, a_c):
        assert np.all(region_times(ov, a) >= req)
    assert i_h["cycle_time"] == pytest.approx(i_c["cycle_time"], rel=1e-7)
    assert i_h["cycle_time"] == pytest.approx(_scipy_optimum(sc, req, J), rel=1e-7)


def test_bad_arguments():
    sc = _scenario([40.0, 200.0])
    with pytest.raises(PlanningError, match="shape"):
        min_time_profile(sc, np.ones(3), 200)
    with pytest.raises(PlanningError, match="unknown LP method"):
        min_time_profile(sc, np.ones(2), 200, "simplex")  # type: ignore[arg-type]


@pytest.mark.parametrize("seed", range(6))
def test_highs_without_pulp_gives_the_pulp_solution_bit_for_bit(seed):
    from sensorsched.lp import _solve_pulp

    rng = np.random.default_rng(100 + seed)
    for _ in range(5):
        n, J = int(rng.integers(2, 9)), int(rng.choice([40, 120, 200]))
        sc, req = _random_case(rng, n, J, separable=False)
        ov = sc.segment_overlaps(J)
        lo, hi, seg = 1 / sc.v_max, 1 / sc.v_min, sc.length / J
        direct = _solve_pulp(ov, req, lo, hi, seg, "highs")
        assert np.array_equal(direct, _solve_pulp(ov, req, lo, hi, seg, "highs", direct=False))
