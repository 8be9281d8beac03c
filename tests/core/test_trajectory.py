"""Flown trajectories: kinematics against numerical integration, the limiter's guarantees, and both
evaluators on trajectories against an independent dense loop that flies the knots."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate, optimize

from sensorsched.evaluate import simulate, steady_state
from sensorsched.profile import VelocityProfile
from sensorsched.testing import tiny_problem
from sensorsched.trajectory import Trajectory, cap_speed, limit, pad_trajectory


def _objectives(registry):
    return [registry.get("objective", n)() for n in ("spectral-radius", "trace", "log-det")]


def _random_profile(rng, J=40, L=500.0, v_min=0.5, v_max=30.0):
    speed = np.where(rng.random(J) < 0.3, rng.uniform(v_min, v_max, J), v_max)
    return VelocityProfile(1.0 / speed, L)


# --- kinematics -------------------------------------------------------------------------------------
def _numeric_time(traj: Trajectory, theta: float) -> float:
    """Time to theta by quadrature of 1 / v(theta) over each knot interval (no closed form)."""
    t = 0.0
    for k in range(traj.theta.size - 1):
        a, b = traj.theta[k], min(traj.theta[k + 1], theta)
        if b <= a:
            continue
        va2, vb2, d = traj.v[k] ** 2, traj.v[k + 1] ** 2, traj.theta[k + 1] - traj.theta[k]
        t += integrate.quad(lambda x, va2=va2, vb2=vb2, a=a, d=d: 1.0 / np.sqrt(va2 + (vb2 - va2) * (x - a) / d),
                            a, b, epsabs=0,
                            epsrel=1e-13)[0]
        if traj.theta[k + 1] >= theta:
            break
    return t


def test_closed_form_kinematics_equal_quadrature(rng):
    traj = limit(_random_profile(rng), a_max=1.5)
    for theta in rng.uniform(0, traj.length, 25):
        assert traj.time_at(theta) == pytest.approx(_numeric_time(traj, theta), rel=1e-10)
    t = rng.uniform(0, traj.cycle_time, 200)
    assert np.allclose(traj.time_at(traj.theta_at(t)), t, rtol=0, atol=1e-9 * traj.cycle_time)


def test_a_profile_as_knots_is_the_same_motion(rng):
    prof = _random_profile(rng)
    traj = Trajectory.from_profile(prof)
    assert traj.cycle_time == pytest.approx(prof.cycle_time, rel=1e-14)
    th = rng.uniform(0, prof.length, 500)
    assert np.allclose(traj.time_at(th), prof.time_at(th), rtol=1e-12, atol=1e-12)
    t = rng.uniform(0, prof.cycle_time, 500)
    assert np.allclose(traj.theta_at(t), prof.theta_at(t), rtol=0, atol=1e-9)
    assert traj.within(0.5, 30.0, None) is None
    assert "jump" in traj.within(0.5, 30.0, 2.0)


# --- the limiter --------------------------------------------------------------------------------------
def _grid_envelope(prof: VelocityProfile, a_max: float, n: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """The fastest speed within the caps and a_max on a fine grid, by forward and backward passes run
    three laps round the loop (an independent reference for limit())."""
    x = (np.arange(n) + 0.5) * prof.length / n
    h = prof.length / n
    cap2 = (1.0 / prof.alpha[np.minimum((x / prof.segment_length).astype(int), prof.segments - 1)]) ** 2
    v2 = cap2.copy()
    for _ in range(3):
        for i in range(n):  # accelerate forward
            v2[i] = min(v2[i], v2[i - 1] + 2 * a_max * h)
        for i in range(n - 1, -1, -1):  # brake backward
            v2[i] = min(v2[i], v2[(i + 1) % n] + 2 * a_max * h)
    return x, np.sqrt(v2)


@pytest.mark.parametrize("seed", range(4))
def test_limit_is_the_fastest_trajectory_within_the_plan_and_a_max(seed):
    rng = np.random.default_rng(seed)
    prof = _random_profile(rng)
    a_max = float(rng.uniform(0.3, 5.0))
    traj = limit(prof, a_max)
    assert traj.within(0.5, 30.0, a_max, rtol=1e-9) is None
    assert traj.within(0.5, 30.0, a_max * 0.9, rtol=1e-9) is not None  # it does use the whole limit
    x, ref = _grid_envelope(prof, a_max)
    got = traj.speed_at(x)
    planned = 1.0 / prof.alpha[np.minimum((x / prof.segment_length).astype(int), prof.segments - 1)]
    assert np.all(got <= planned * (1 + 1e-12))
    # on the grid every distance to a slower segment is measured to a cell centre, up to half a cell
    # longer than the true one: the grid's v^2 is above the true envelope by at most a_max h
    h = prof.length / 4000
    assert np.all(got <= ref * (1 + 1e-12))
    assert np.all(ref**2 - got**2 <= a_max * h * (1 + 1e-9))


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.2, 8.0))
def test_limit_never_shortens_the_time_over_any_stretch(seed, a_max):
    rng = np.random.default_rng(seed)
    prof = _random_profile(rng, J=24)
    traj = limit(prof, a_max)
    a, b = np.sort(rng.uniform(0, prof.length, 2))
    # times from theta = 0 are rounded to about 1e-15 T, so a short stretch is compared to that
    assert traj.time_at(b) - traj.time_at(a) >= prof.time_at(b) - prof.time_at(a) - 1e-12 * prof.cycle_time


def test_cap_speed_keeps_the_limits_and_only_slows(rng):
    traj = limit(_random_profile(rng), 1.0)
    capped = cap_speed(traj, [(10.0, 60.0), (300.0, 320.0)], 4.0, 1.0)
    assert capped.within(0.5, 30.0, 1.0) is None
    x = np.linspace(0, traj.length, 3001)[:-1]
    assert np.all(capped.speed_at(x) <= traj.speed_at(x) * (1 + 1e-12))
    assert np.all(capped.speed_at(np.linspace(10, 60, 50)) <= 4.0 * (1 + 1e-12))
    padded, did = pad_trajectory(traj, 1.0, [(10.0, 60.0)], 0.5, 1.0)
    assert did and padded.cycle_time * 1.0 == pytest.approx(np.ceil(traj.cycle_time), rel=1e-9)


# --- evaluators fly the knots -----------------------------------------------------------------------------
def _dense_flight(problem, traj: Trajectory, theta0: float, duration: float, window: float, P0: np.ndarray):
    """An independent loop: the arc position at each sample by root finding on quadrature times, the
    points in view by their intervals, and the textbook Kalman update; returns the steady-state
    spectral radius, trace and log-det (maxima over the pre-update instants of the window)."""
    T = _numeric_time(traj, traj.length)
    t0 = _numeric_time(traj, theta0)
    W, V, N = problem.W_matrix, problem.V, problem.N
    S = np.diag(P0) if P0.ndim == 1 else P0.copy()
    rate = problem.rate
    K = int(np.floor(duration * rate + 1e-9))
    out = []
    for k in range(K + 1):
        if k:
            S = S + W / rate
        if k >= int(np.ceil((duration - window) * rate - 1e-9)):
            out.append(S.copy())
        tau = np.mod(t0 + k / rate, T)
        th = optimize.brentq(lambda x, tau=tau: _numeric_time(traj, x) - tau, 0.0, traj.length, xtol=1e-12) \
            if tau > 0 else 0.0
        seen = [i for i, p in enumerate(problem.points) for iv in p.intervals
                if (iv.start <= th < iv.end) or (iv.end < iv.start and (th >= iv.start or th < iv.end))]
        if seen:
            H = np.eye(N)[seen]
            G = S @ H.T @ np.linalg.inv(H @ S @ H.T + np.diag(V[seen]))
            S = S - G @ H @ S
    pre = np.array(out)
    return np.array([np.linalg.eigvalsh(pre)[:, -1].max(), np.trace(pre, axis1=1, axis2=2).max(),
                     np.linalg.slogdet(pre)[1].max()])


@pytest.mark.slow
@pytest.mark.parametrize("a_max", [0.5, 2.0])
def test_time_domain_on_a_trajectory_equals_a_dense_loop_that_flies_the_knots(registry, a_max):
    problem = tiny_problem(W=(0.9, 0.2, 0.5, 0.05))
    alpha = np.full(100, 1 / 30.0)
    alpha[6:10] = 1 / 3.0  # dwell on the first point
    traj = limit(VelocityProfile(alpha, problem.length), a_max)
    objs = _objectives(registry)
    res = simulate(problem, traj, initial_positions=[0.0, 77.0], duration=300.0, window=130.0, objectives=objs,
                   initial_covariance=problem.V)
    for b, theta0 in enumerate([0.0, 77.0]):
        ref = _dense_flight(problem, traj, theta0, 300.0, 130.0, problem.V)
        assert np.allclose(res.values[b], ref, rtol=1e-9, atol=0)


@pytest.mark.parametrize("a_max", [0.5, 3.0])
def test_exact_evaluator_on_a_trajectory_is_the_long_run_of_the_time_domain(registry, a_max):
    """Steady state on a padded trajectory: the worst over initial positions of a long time-domain run
    never exceeds the exact worst case, and sampling many phases comes within 1e-6 of it."""
    problem = tiny_problem(W=(0.9, 0.2, 0.5, 0.05))
    alpha = np.full(100, 1 / 30.0)
    alpha[6:10] = 1 / 3.0
    traj = limit(VelocityProfile(alpha, problem.length), a_max)
    objs = _objectives(registry)[:2]
    ex = steady_state(problem, traj, objs)
    assert ex.padded and ex.cycle_time * problem.rate == pytest.approx(round(ex.cycle_time * problem.rate))
    # fly the padded trajectory itself from many phases, long enough to converge
    from sensorsched.evaluate.periodic import pad_profile

    padded, _ = pad_profile(problem, traj)
    thetas = padded.theta_at(np.linspace(0, 1.0, 41, endpoint=False))
    res = simulate(problem, padded, initial_positions=thetas, duration=40 * padded.cycle_time,
                   window=2 * padded.cycle_time, objectives=objs)
    worst = res.values.max(axis=0)
    assert np.all(worst <= ex.values * (1 + 1e-9))
    assert np.allclose(worst, ex.values, rtol=1e-6)
