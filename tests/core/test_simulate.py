"""The time-domain evaluator against an independent dense textbook Kalman filter loop."""

from __future__ import annotations

import numpy as np
import pytest

from sensorsched.evaluate.simulate import observation_mask, run_kernel, simulate
from sensorsched.problem import SensingInterval
from sensorsched.profile import VelocityProfile


def _objs(registry):
    return [registry.get("objective", n)() for n in ("spectral-radius", "trace", "log-det")]


def textbook(W, V, P0, observed, rate, k0):
    """Dense loop: Sigma- at every instant; update with the stacked H of the points observed."""
    K, N = observed.shape
    S = P0.copy()
    pre = []
    for k in range(K):
        if k:
            S = S + W / rate
        pre.append(S.copy())
        idx = np.flatnonzero(observed[k])
        if idx.size:
            H = np.eye(N)[idx]
            G = S @ H.T @ np.linalg.inv(H @ S @ H.T + np.diag(V[idx]))
            S = S - G @ H @ S
    pre = np.array(pre[k0:])
    return (np.linalg.eigvalsh(pre)[:, -1].max(), np.trace(pre, axis1=1, axis2=2).max(),
            np.linalg.slogdet(pre)[1].max(), np.diagonal(pre, axis1=1, axis2=2).max(axis=0))


@pytest.mark.parametrize("seed", range(6))
def test_matches_textbook_filter_full_W(registry, seed):
    rng = np.random.default_rng(seed)
    N, K, k0 = 5, 120, 60
    A = rng.normal(size=(N, N))
    W = A @ A.T / N + np.diag(rng.uniform(0, 0.5, N))
    V = rng.uniform(0.5, 20, N)
    B = rng.normal(size=(N, N))
    P0 = B @ B.T + np.eye(N)
    observed = rng.random((K, N)) < 0.3
    observed[k0:, :] |= (np.arange(K - k0)[:, None] % 17 == np.arange(N)[None, :])  # every point seen
    rate = 2.0
    res = run_kernel(W[None], V[None], P0[None], observed[None], rate, k0, _objs(registry))
    rho, tr, ld, peaks = textbook(W, V, P0, observed, rate, k0)
    assert np.allclose(res.values[0], [rho, tr, ld], rtol=1e-9, atol=0)
    assert np.allclose(res.point_peaks[0], peaks, rtol=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_diagonal_path_equals_matrix_path(registry, seed):
    rng = np.random.default_rng(100 + seed)
    N, K, k0 = 7, 200, 120
    W = rng.uniform(0, 1, N)
    W[0] = 0.0
    V = rng.uniform(1, 10, N)
    observed = rng.random((K, N)) < 0.2
    observed[k0] = True
    d = run_kernel(W[None], V[None], V[None], observed[None], 1.0, k0, _objs(registry))
    m = run_kernel(np.diag(W)[None], V[None], np.diag(V)[None], observed[None], 1.0, k0, _objs(registry))
    rho, tr, ld, _ = textbook(np.diag(W), V, np.diag(V), observed, 1.0, k0)
    assert np.allclose(d.values, m.values, rtol=1e-10) and np.allclose(d.values[0], [rho, tr, ld], rtol=1e-9)


def test_unobserved_point_makes_every_objective_infinite(registry):
    K, N = 50, 3
    observed = np.zeros((1, K, N), dtype=bool)
    observed[0, :, :2] = True
    res = run_kernel(np.array([[1.0, 1.0, 0.5]]), np.ones((1, N)), np.ones((1, N)), observed, 1.0, 10, _objs(registry))
    assert np.all(np.isinf(res.values)) and res.missed[0].tolist() == [False, False, True]
    # a point with W_i = 0 needs no observation
    res = run_kernel(np.array([[1.0, 1.0, 0.0]]), np.ones((1, N)), np.ones((1, N)), observed, 1.0, 10, _objs(registry))
    assert np.all(np.isfinite(res.values))


def test_observation_rule_start_inside_end_outside():
    ivs = [(SensingInterval(10.0, 20.0),), (SensingInterval(95.0, 3.0),)]
    th = np.array([9.999999, 10.0, 19.999999, 20.0, 95.0, 99.9, 0.0, 2.9999, 3.0])
    m = observation_mask(ivs, 100.0, th)
    assert m[:, 0].tolist() == [False, True, True, False, False, False, False, False, False]
    assert m[:, 1].tolist() == [False, False, False, False, True, True, True, True, False]


def test_simulate_scenario_against_textbook(registry, tiny):
    prof = VelocityProfile(np.full(200, 1 / 30.0), tiny.length)
    th0 = [0.0, 7.0, 13.5]
    res = simulate(tiny, prof, initial_positions=th0, duration=300, window=100, objectives=_objs(registry))
    times = np.arange(301) / 1.0
    for b, t0 in enumerate(th0):
        theta = prof.positions(np.array([t0]), times)[0]
        obs = np.array([[iv.contains(np.array(x), 500.0) for (iv,) in tiny.intervals] for x in theta])
        rho, tr, ld, _ = textbook(np.diag(tiny.W), tiny.V, np.diag(tiny.V), obs, 1.0, 200)
        assert np.allclose(res.values[b], [rho, tr, ld], rtol=1e-9)


def test_short_window_warns(tiny):
    from sensorsched.evaluate.simulate import WindowWarning

    prof = VelocityProfile(np.full(200, 1 / 30.0), tiny.length)
    with pytest.warns(WindowWarning):
        simulate(tiny, prof, initial_positions=[0.0], duration=100, window=20, objectives=[])
