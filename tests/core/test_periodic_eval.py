"""The exact periodic evaluator: DARE vs brute-force Riccati, vs the time domain, phases, padding."""

from __future__ import annotations

import numpy as np
import pytest

from sensorsched import EvaluationError
from sensorsched.evaluate.periodic import (
    cycle_covariances,
    pad_profile,
    phase_patterns,
    steady_state,
)
from sensorsched.evaluate.simulate import simulate
from sensorsched.kalman import riccati_update
from sensorsched.profile import VelocityProfile, is_whole, pad_to_whole
from sensorsched.testing import seeded_rng, tiny_scenario


@pytest.fixture(scope="module")
def objectives():
    from sensorsched._internal.registry import get_registry

    reg = get_registry()
    return [reg.get("objective", n)() for n in ("spectral-radius", "trace", "log-det")]


def brute_force_cycle(observed: np.ndarray, W: np.ndarray, V: np.ndarray, dt: float) -> np.ndarray:
    """Iterate the textbook Riccati recursion cycle after cycle until it stops changing; (K, N, N)."""
    K, N = observed.shape
    P = np.diag(V).astype(float)
    prev = None
    for _ in range(20000):
        out = np.empty((K, N, N))
        for k in range(K):
            out[k] = P
            idx = np.flatnonzero(observed[k])
            H = np.eye(N)[idx]
            P = riccati_update(P, H, np.diag(V[idx])) + dt * W
        if prev is not None and np.abs(out - prev).max() <= 1e-15 * np.abs(out).max():
            return out
        prev = out
    raise AssertionError("brute force did not converge")


def brute_force_diagonal(observed: np.ndarray, W: np.ndarray, V: np.ndarray, dt: float) -> np.ndarray:
    """Pre-update variances (P, K, N) of patterns (P, K, N) of the periodic steady state, by iteration."""
    P, K, N = observed.shape
    lost = (W > 0) & ~observed.any(axis=1)  # (P, N): grows without bound
    var = np.broadcast_to(V, (P, N)).astype(float)
    prev = None
    for _ in range(20000):
        out = np.empty((P, K, N))
        for k in range(K):
            out[:, k] = var
            var = np.where(observed[:, k], var * V / (var + V), var) + dt * W
        out[np.broadcast_to(lost[:, None, :], out.shape)] = np.inf
        fin = np.isfinite(out)
        if prev is not None and np.abs(out[fin] - prev[fin]).max() <= 1e-15 * np.abs(out[fin]).max():
            return out
        prev = out
    raise AssertionError("brute force did not converge")


def correlated_W(n: int, rng, length: float = 80.0, nugget: float = 0.01) -> np.ndarray:
    pos = np.sort(rng.uniform(0, 500, n))
    d = np.abs(pos[:, None] - pos[None, :])
    d = np.minimum(d, 500 - d)
    w = rng.uniform(0, 1, n)
    s = np.sqrt(w)
    W = s[:, None] * s[None, :] * np.exp(-(d**2) / (2 * length**2))
    return W + nugget * w.mean() * np.eye(n)


def random_pattern(rng, K: int, N: int, once: bool = False) -> np.ndarray:
    obs = np.zeros((K, N), dtype=bool)
    for i in range(N):
        if once:
            obs[rng.integers(K), i] = True
        else:
            start, d = rng.integers(K), rng.integers(1, 5)
            obs[(start + np.arange(d)) % K, i] = True
    return obs


@pytest.mark.parametrize("full,once", [(False, False), (True, False), (True, True), (False, True)])
def test_dare_equals_brute_force(full, once):
    rng = seeded_rng(11 + 2 * full + once)
    for _ in range(3):
        N, K = int(rng.integers(2, 6)), int(rng.integers(5, 25))
        W = correlated_W(N, rng) if full else np.diag(rng.uniform(0.05, 1, N))
        V = rng.uniform(1, 20, N)
        obs = random_pattern(rng, K, N, once)
        exact = cycle_covariances(obs, W, V, 1.0)
        brute = brute_force_cycle(obs, W, V, 1.0)
        assert np.abs(exact - brute).max() <= 1e-8 * np.abs(brute).max()


def test_mobius_path_equals_dare_path(objectives):
    rng = seeded_rng(5)
    for _ in range(3):
        n = int(rng.integers(2, 7))
        pos = np.sort(rng.choice(np.arange(20, 480, 40), n, replace=False)).astype(float)
        sc = tiny_scenario(positions=pos, W=rng.uniform(0, 1, n), v_max=float(rng.uniform(10, 50)))
        alpha = np.where(rng.random(200) < 0.2, rng.uniform(0.03, 0.3, 200), 1 / sc.v_max)
        prof = VelocityProfile(alpha, sc.length)
        a = steady_state(sc, prof, objectives, method="mobius", patterns="all")
        b = steady_state(sc, prof, objectives, method="dare", patterns="all")
        assert a.method == "mobius" and b.method == "dare"
        np.testing.assert_allclose(a.phase_values, b.phase_values, rtol=1e-9)
        np.testing.assert_allclose(a.phase_peaks, b.phase_peaks, rtol=1e-9)  # inf where unobserved, alike
        np.testing.assert_allclose(a.point_peaks, b.point_peaks, rtol=1e-9)
        np.testing.assert_allclose(a.values, b.values, rtol=1e-9)


def _with_W(sc, W: np.ndarray):
    return sc.replace(points=sc.points, W=W)


@pytest.mark.parametrize("full", [False, True])
def test_matches_time_domain_at_the_end_of_a_long_run(objectives, full):
    rng = seeded_rng(21)
    sc = tiny_scenario(positions=(40.0, 150.0, 260.0, 330.0, 420.0), W=rng.uniform(0, 1, 5), v_max=30.0)
    if full:
        sc = _with_W(sc, correlated_W(5, rng))
    alpha = np.full(200, 1 / 30)
    alpha[[5, 6, 7, 60, 61]] = 0.2  # dwell a little longer in two regions
    prof, padded = pad_profile(sc, VelocityProfile(alpha, sc.length))
    assert padded and is_whole(prof.cycle_time, sc.rate)
    res = steady_state(sc, prof, objectives, patterns="all")
    starts = np.linspace(0, 1, 23, endpoint=False)  # sampling phases: start positions within 1 s of travel
    theta0 = np.asarray(prof.theta_at(starts))
    sim = simulate(sc, prof, initial_positions=theta0, duration=120 * prof.cycle_time,
                   window=prof.cycle_time * 2.001, objectives=objectives)
    # every simulated run has converged onto one of the exact patterns ...
    for b in range(theta0.size):
        err = np.abs(res.phase_values[None] - sim.values[b][None, None]).max(axis=-1)
        assert err.min() <= 1e-8 * np.abs(res.values).max()
    # ... and the worst run is the exact worst case whenever a sampled phase hits the worst pattern
    assert np.all(sim.values <= res.values * (1 + 1e-9) + 1e-9)


def test_worst_phase_is_exact_against_dense_phase_sampling(objectives):
    sc = tiny_scenario(positions=(40.0, 130.0, 260.0, 410.0), W=(0.9, 0.2, 0.5, 0.05), v_max=50.0)
    prof, _ = pad_profile(sc, VelocityProfile(np.full(200, 1 / 50), sc.length))
    res = steady_state(sc, prof, objectives, patterns="all")
    worst = steady_state(sc, prof, objectives)
    np.testing.assert_array_equal(worst.values, res.values)
    # dense phase grid, each phase's diagonal steady state by plain iteration of the scalar recursion
    from sensorsched.evaluate.simulate import observation_mask

    dt = 1.0 / sc.rate
    phases = np.linspace(0, dt, 4001, endpoint=False)
    times = phases[:, None] + np.arange(res.samples)[None, :] * dt
    obs = observation_mask(sc.intervals, sc.length, prof.theta_at(times))
    var = brute_force_diagonal(obs, sc.W_diag, sc.V, dt)
    dense = np.stack([np.max(o.of_diagonal(var), axis=1) for o in objectives], -1)
    assert np.all(dense <= res.values * (1 + 1e-12))
    np.testing.assert_allclose(dense.max(axis=0), res.values, rtol=1e-12)
    np.testing.assert_allclose(var.max(axis=(0, 1)), res.point_peaks, rtol=1e-12)
    assert res.phase_values.shape[0] <= 2 * sum(len(p.intervals) for p in sc.points)


def test_patterns_are_distinct_and_cover_every_event():
    sc = tiny_scenario(v_max=30.0)
    prof, _ = pad_profile(sc, VelocityProfile(np.full(200, 1 / 30), sc.length))
    phases, obs = phase_patterns(sc, prof)
    assert obs.shape[1] == round(prof.cycle_time * sc.rate)
    flat = obs.reshape(obs.shape[0], -1)
    assert len({r.tobytes() for r in flat}) == obs.shape[0]
    assert np.all((phases >= 0) & (phases < 1 / sc.rate))


def test_unobserved_and_noiseless_points():
    sc = tiny_scenario(positions=(40.0, 130.0, 260.0), W=(0.9, 0.0, 0.5), v_max=50.0)
    from sensorsched._internal.registry import get_registry

    sr = get_registry().get("objective", "spectral-radius")()
    # a region shorter than one sample's travel, flown at v_max with T whole: some phase misses point 0
    prof, _ = pad_profile(sc, VelocityProfile(np.full(200, 1 / 50), sc.length))
    res = steady_state(sc, prof, [sr])
    if res.unobserved.any():
        assert res.values[0] == np.inf
    # W_i = 0 observed: variance 0; never observed: stays at its initial variance
    obs = np.zeros((6, 3), dtype=bool)
    obs[0, 0] = obs[2, 1] = True
    cov = cycle_covariances(obs, np.diag([1.0, 0.0, 0.0]), np.full(3, 10.0), 1.0, np.array([1.0, 2.0, 3.0]))
    assert np.all(cov[:, 1, 1] == 0) and np.all(cov[:, 2, 2] == 3.0)
    assert np.all(np.isinf(cycle_covariances(obs[:, [0, 2]], np.eye(2), np.ones(2), 1.0)))


def test_singular_W_is_a_clear_error(objectives):
    sc = tiny_scenario(positions=(40.0, 130.0, 260.0), W=(0.9, 0.2, 0.5), v_max=30.0)
    sc = _with_W(sc, np.ones((3, 3)) * 0.5)  # rank one: fully correlated, no nugget
    with pytest.raises(EvaluationError, match="nugget"):
        steady_state(sc, VelocityProfile(np.full(200, 1 / 30), sc.length), objectives)


def test_pad_to_whole_spreads_time_outside_regions():
    sc = tiny_scenario(v_max=30.0)
    prof = VelocityProfile(np.full(200, 1 / 30), sc.length)
    padded, flag = pad_profile(sc, prof)
    assert flag and is_whole(padded.cycle_time, sc.rate)
    assert padded.cycle_time == pytest.approx(np.ceil(prof.cycle_time * sc.rate) / sc.rate, rel=1e-12)
    ov = sc.segment_overlaps(200)
    np.testing.assert_allclose(ov @ padded.alpha, ov @ prof.alpha, rtol=1e-15)  # no region's dwell changes
    same, flag2 = pad_profile(sc, padded)
    assert same is padded and not flag2
    # capped at v_min: the remainder goes to the other free segments
    alpha = np.full(10, 1.0)
    alpha[0] = 1.9
    out, _ = pad_to_whole(VelocityProfile(alpha, 10.0), 1.0, np.ones(10, bool), 2.0)
    assert out.cycle_time == pytest.approx(11.0) and out.alpha.max() <= 2.0
    with pytest.raises(ValueError, match="cannot pad"):
        pad_to_whole(VelocityProfile(np.full(4, 0.99), 10.0), 1.0, np.ones(4, bool), 0.995)


def test_registered_evaluator_rows(tmp_path):
    from sensorsched._internal.experiment import run
    from sensorsched._internal.spec import parse_spec

    raw = {
        "name": "exact-rows", "seed": 3, "trials": 2,
        "scenario": {"path": {"type": "circle", "perimeter": 500.0},
                     "footprint": {"type": "camera-rectangle", "along": 30.0, "across": 17.32},
                     "points": {"count": 4}, "vehicle": {"v_min": 0.1, "v_max": 30.0}},
        "schedulers": [{"type": "constant", "segments": 100}],
        "objectives": ["spectral-radius", "trace"],
        "evaluation": {"method": ["simulate", "exact"], "duration": 300.0, "window": 100.0},
        "executor": "serial",
    }
    res = run(parse_spec(raw), out=tmp_path / "o", progress=False)
    exact = [r for r in res.rows if r["evaluator"] == "exact"]
    assert len(exact) == 2 * 2 * 2  # trials x planning objectives x evaluated objectives
    for r in exact:
        assert r["initial_position"] in (None, "") and r["padded"] in (True, "True", "true")
        assert float(r["cycle_time"]) == pytest.approx(17.0)
    sim = [r for r in res.rows if r["evaluator"] == "simulate"]
    assert all(float(r["cycle_time"]) == pytest.approx(500 / 30) for r in sim)


def _knockdown():
    from sensorsched import PluginError
    from sensorsched._internal.registry import get_registry

    try:
        return get_registry().get("scheduler", "knockdown")
    except PluginError:
        pytest.skip("the knockdown scheduler is not registered (plugin not built yet)")


def test_worst_phase_equals_the_knockdown_bound_on_padded_schedules():
    """Lemma 3's bound is tight: on a schedule padded to whole sampling periods some phase attains it."""
    Knockdown = _knockdown()
    from sensorsched._internal.registry import get_registry

    sr = get_registry().get("objective", "spectral-radius")()
    rng = seeded_rng(17)
    for _ in range(10):
        n = int(rng.integers(2, 8))
        while True:
            pos = np.sort(rng.uniform(0, 500, n))
            if np.diff(np.concatenate([pos, [pos[0] + 500]])).min() > 35:
                break
        sc = tiny_scenario(positions=pos, W=rng.uniform(0, 1, n), V=float(rng.choice([5.0, 10.0, 20.0])),
                           v_max=float(rng.choice([10.0, 30.0, 50.0])))
        s = Knockdown().plan(sc, sr)
        prof, _ = pad_profile(sc, s.profile)
        # the bound uses ceil(T rate) of the realised T, which padding leaves unchanged
        assert round(prof.cycle_time * sc.rate) == np.ceil(s.cycle_time * sc.rate - 1e-9)
        res = steady_state(sc, prof, [sr])
        assert res.values[0] == pytest.approx(s.bounds.get("spectral-radius"), rel=1e-9)
        assert np.all(res.point_peaks <= np.asarray(s.point_bounds) * (1 + 1e-9))


def test_padding_without_free_segments_spreads_over_the_others():
    sc = tiny_scenario(positions=(12.5, 37.5), W=(0.5, 0.5), perimeter=50.0)  # every segment touches a region
    prof = VelocityProfile(np.full(4, 1 / 30), sc.length)
    ov = sc.segment_overlaps(4)
    assert np.all(np.bincount(ov.indices, minlength=4) > 0)
    padded, flag = pad_profile(sc, prof)
    assert flag and is_whole(padded.cycle_time, sc.rate)
    assert np.all(ov @ padded.alpha >= ov @ prof.alpha)  # dwell only grows
