"""Process models with a drift: Phi and Q against a fine quadrature, both evaluators against independent
loops (a dense Van Loan filter, brute-force Riccati iteration), and the unbounded rule."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate
from scipy.linalg import expm

from sensorsched.discretise import exprel, step, unobserved_variance
from sensorsched.evaluate import simulate, steady_state
from sensorsched.evaluate.periodic import pad_profile, phase_patterns
from sensorsched.profile import VelocityProfile
from sensorsched.testing import tiny_problem


def _objectives(registry):
    return [registry.get("objective", n)() for n in ("spectral-radius", "trace", "log-det")]


def _field(problem, tau=120.0, length=80.0, nugget=0.01):
    pos = problem.positions
    d = np.abs(pos[:, None] - pos[None, :])
    d = np.minimum(d, problem.length - d)
    K = np.exp(-(d**2) / (2 * length**2)) + nugget * np.eye(problem.N)
    return problem.replace(W=(2.0 / tau) * K, A=np.full(problem.N, -1.0 / tau))


def _profile(problem):
    alpha = np.full(100, 1 / 30.0)
    alpha[6:10] = 1 / 3.0  # dwell on the first point
    alpha[50:53] = 1 / 5.0
    return VelocityProfile(alpha, problem.length)


# --- discretisation -----------------------------------------------------------------------------------
@pytest.mark.parametrize("diagonal", [True, False])
def test_van_loan_phi_and_q_equal_quadrature(rng, diagonal):
    n = 4
    A = -np.diag(rng.uniform(0.01, 0.5, n)) if diagonal else rng.normal(0, 0.2, (n, n)) - 0.5 * np.eye(n)
    B = rng.normal(size=(n, n))
    W = B @ B.T / n
    tau = 1.7
    st = step(A, W, tau)
    Phi = np.diag(st.phi) if st.phi.ndim == 1 else st.phi
    Q = st.q
    assert np.allclose(Phi, expm(A * tau), rtol=1e-13, atol=1e-15)
    ref = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            ref[i, j] = integrate.quad(
                lambda s, i=i, j=j: (expm(A * s) @ W @ expm(A * s).T)[i, j], 0, tau, epsabs=0, epsrel=1e-12
            )[0]
    assert np.allclose(Q, ref, rtol=1e-10, atol=1e-14)


def test_random_walk_and_small_rates_have_no_cancellation():
    st = step(None, np.array([0.3, 0.0]), 2.0)
    assert np.array_equal(st.phi, [1.0, 1.0]) and np.array_equal(st.q, [0.6, 0.0])
    tiny = step(np.array([-1e-14]), np.array([1.0]), 1.0)
    assert tiny.q[0] == pytest.approx(1.0, rel=1e-13)  # not (1 - e^{-2e-14}) / 2e-14 rounded
    assert exprel(np.array([1e-300]))[0] == 1.0 and exprel(np.array([-30.0]))[0] == pytest.approx(1 / 30, rel=1e-9)


def test_unobserved_variances():
    got = unobserved_variance(
        np.array([-0.5, 0.0, 0.1, -0.5, 0.0, 0.2]),
        np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0]),
        np.array([3.0, 3.0, 3.0, 3.0, 3.0, 3.0]),
    )
    assert np.array_equal(got, [1.0, np.inf, np.inf, 0.0, 3.0, np.inf])


# --- the time domain ----------------------------------------------------------------------------------
def _dense(problem, prof, theta0, duration, window):
    """Textbook loop: Phi and Q by expm of Van Loan's block matrix, stacked H, the matrix inverse."""
    n, rate = problem.N, problem.rate
    A = np.diag(problem.A_diag) if problem.A.ndim == 1 else problem.A
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n], big[:n, n:], big[n:, n:] = -A, problem.W_matrix, A.T
    E = expm(big / rate)
    Phi = E[n:, n:].T
    Q = Phi @ E[:n, n:]
    S = np.diag(problem.V)
    times = np.arange(int(duration * rate + 1e-9) + 1) / rate
    theta = prof.positions(np.array([theta0]), times)[0]
    k0 = int(np.ceil((duration - window) * rate - 1e-9))
    pre = []
    for k, th in enumerate(theta):
        if k:
            S = Phi @ S @ Phi.T + Q
        if k >= k0:
            pre.append(S)
        seen = [i for i, p in enumerate(problem.points) for iv in p.intervals if iv.contains(np.array(th), prof.length)]
        if seen:
            H = np.eye(n)[seen]
            S = S - S @ H.T @ np.linalg.inv(H @ S @ H.T + np.diag(problem.V[seen])) @ H @ S
    pre = np.array(pre)
    return np.array(
        [np.linalg.eigvalsh(pre)[:, -1].max(), np.trace(pre, axis1=1, axis2=2).max(), np.linalg.slogdet(pre)[1].max()]
    )


@pytest.mark.parametrize("kind", ["ou", "field", "full-A"])
def test_time_domain_with_a_drift_equals_a_dense_van_loan_loop(registry, kind, rng):
    p = tiny_problem(W=(0.9, 0.2, 0.5, 0.05))
    if kind == "ou":
        p = p.replace(A=np.array([-1 / 10.0, -1 / 60.0, -1 / 600.0, -1 / 30.0]))
    elif kind == "field":
        p = _field(p)
    else:
        p = p.replace(A=rng.normal(0, 0.01, (4, 4)) - 0.05 * np.eye(4))
    prof = _profile(p)
    objs = _objectives(registry)
    res = simulate(p, prof, initial_positions=[0.0, 123.0], duration=300.0, window=120.0, objectives=objs)
    for b, th in enumerate([0.0, 123.0]):
        assert np.allclose(res.values[b], _dense(p, prof, th, 300.0, 120.0), rtol=1e-9, atol=1e-12)


def test_a_stable_point_never_observed_keeps_a_finite_value_and_an_unstable_one_does_not(registry):
    p = tiny_problem(positions=(40.0, 130.0), W=(0.5, 0.3))
    alpha = np.full(100, 1 / 30.0)
    prof = VelocityProfile(alpha, p.length)
    from sensorsched.problem import Point

    hidden = Point(p.points[1].xy, p.points[1].position, (), p.points[1].V)  # never in view
    objs = _objectives(registry)[:2]
    stable = p.replace(points=(p.points[0], hidden), A=np.array([-0.1, -0.05]))
    res = simulate(stable, prof, initial_positions=[0.0], duration=900, window=100, objectives=objs)
    assert np.all(np.isfinite(res.values))
    assert res.point_peaks[0, 1] == pytest.approx(0.3 / (2 * 0.05), rel=1e-6)  # its stationary variance
    ex = steady_state(stable, prof, objs)
    assert ex.point_peaks[1] == pytest.approx(0.3 / (2 * 0.05), rel=1e-12) and np.all(np.isfinite(ex.values))
    unstable = stable.replace(A=np.array([-0.1, 0.0]))
    assert np.all(
        np.isinf(simulate(unstable, prof, initial_positions=[0.0], duration=900, window=100, objectives=objs).values)
    )
    assert np.all(np.isinf(steady_state(unstable, prof, objs).values))


# --- the exact evaluator --------------------------------------------------------------------------------
def _brute_force(problem, prof, objectives, cycles=4000):
    """Every distinct phase pattern iterated cycle after cycle until the covariance repeats (no DARE)."""
    prof, _ = pad_profile(problem, prof)
    _, patterns = phase_patterns(problem, prof)
    rate = problem.rate
    st = step(problem.A if problem.A is not None else None, problem.W, 1.0 / rate)
    Phi = np.diag(st.phi) if st.phi.ndim == 1 else st.phi
    Q = np.diag(st.q) if st.q.ndim == 1 else st.q
    worst = np.full(len(objectives), -np.inf)
    for obs in patterns:
        S = np.diag(problem.V)
        for c in range(cycles):
            start = S.copy()
            pre = []
            for k in range(obs.shape[0]):
                pre.append(S)
                for i in np.flatnonzero(obs[k]):
                    s = S[:, i].copy()
                    S = S - np.outer(s, s) / (s[i] + problem.V[i])
                S = Phi @ S @ Phi.T + Q
            if c > 10 and np.abs(S - start).max() <= 1e-15 * np.abs(S).max():
                break
        pre = np.array(pre)
        worst = np.maximum(worst, [float(np.max(o.of_matrix(pre))) for o in objectives])
    return worst


def _drifted(p, kind):
    """The problem with a drift of ``kind``: ou (diagonal W, per-point time constants), field (full W, one
    time constant), field-taus (full W, per-point time constants), full-A (a coupled drift)."""
    taus = np.array([10.0, 60.0, 600.0, 30.0])
    if kind == "ou":
        return p.replace(A=-1.0 / taus)
    if kind == "field":
        return _field(p)
    if kind == "field-taus":
        return _field(p).replace(A=-1.0 / taus)
    A = -np.diag(1.0 / taus) + 0.01 * (np.roll(np.eye(4), 1, 0) + np.roll(np.eye(4), -1, 0))
    return _field(p).replace(A=A)


@pytest.mark.parametrize("kind", ["ou", "field", "field-taus", "full-A"])
def test_exact_with_a_drift_equals_brute_force_riccati_iteration(registry, kind):
    p = _drifted(tiny_problem(W=(0.9, 0.2, 0.5, 0.05)), kind)
    prof = _profile(p)
    objs = _objectives(registry)
    ex = steady_state(p, prof, objs)
    assert ex.method == ("mobius" if kind == "ou" else "drift-dare")
    assert np.allclose(ex.values, _brute_force(p, prof, objs), rtol=1e-9, atol=1e-12)
    if kind == "ou":  # the diagonal closed form equals the lifted DARE
        assert np.allclose(steady_state(p, prof, objs, method="dare").values, ex.values, rtol=1e-9)


@pytest.mark.parametrize("kind", ["field", "field-taus", "full-A"])
def test_batched_drift_solvers_equal_control_dare_pattern_by_pattern(registry, kind):
    """Every distinct pattern's values through the block solver (diagonal drift) or the batched general
    path (coupled drift) equal the lifted DARE of control.dare followed by one pass through the cycle."""
    from sensorsched.evaluate.periodic.drift import _cycle, _lifted_start

    p = _drifted(tiny_problem(W=(0.9, 0.2, 0.5, 0.05)), kind)
    prof, _ = pad_profile(p, _profile(p))
    objs = _objectives(registry)
    got = steady_state(p, prof, objs, patterns="all")
    _, patterns = phase_patterns(p, prof)
    K, dt = patterns.shape[1], 1.0 / p.rate
    A = np.diag(p.A) if p.A.ndim == 1 else p.A
    one = step(A, p.W_matrix, dt)
    Qs = [step(A, p.W_matrix, k * dt).q for k in range(K + 1)]
    for q, obs in enumerate(patterns):
        k, i = np.nonzero(obs)
        covs = _cycle(_lifted_start(k, i, K, one.phi, Qs, p.V), k, i, K, one.phi, one.q, p.V)
        ref = [float(np.max(o.of_matrix(covs))) for o in objs]
        np.testing.assert_allclose(got.phase_values[q], ref, rtol=1e-10)
        np.testing.assert_allclose(got.phase_peaks[q], np.diagonal(covs, axis1=1, axis2=2).max(axis=0), rtol=1e-10)


def test_the_block_solver_with_a_drift_equals_the_general_path(registry, monkeypatch):
    """A diagonal drift with a full W, solved block by block (blocks of W, points that forget left
    unobserved, a block never observed at its stationary covariance), equals the general lifted path."""
    import sensorsched.evaluate.periodic.steady as steady
    from sensorsched.problem import Point

    p = tiny_problem(positions=(40.0, 70.0, 260.0, 410.0), W=(0.9, 0.2, 0.5, 0.05))
    hidden = Point(p.points[3].xy, p.points[3].position, (), p.points[3].V)  # never in view
    W = np.diag([0.9, 0.2, 0.5, 0.05])
    W[0, 1] = W[1, 0] = 0.2  # block {0, 1}; {2}; {3}, never observed
    p = p.replace(points=(*p.points[:3], hidden), W=W, A=np.array([-0.1, -0.02, -0.05, -0.01]))
    prof = _profile(p)
    objs = _objectives(registry)
    blocks = steady_state(p, prof, objs, patterns="all")
    monkeypatch.setattr(steady, "_DRIFT_SPAN", 0.0)
    general = steady_state(p, prof, objs, patterns="all")
    assert np.all(np.isfinite(blocks.values))
    np.testing.assert_allclose(blocks.values, general.values, rtol=1e-10)
    np.testing.assert_allclose(blocks.phase_values, general.phase_values, rtol=1e-10)
    np.testing.assert_allclose(blocks.point_peaks, general.point_peaks, rtol=1e-10)
    assert blocks.point_peaks[3] == pytest.approx(0.05 / (2 * 0.01), rel=1e-12)  # its stationary variance


# --- a time constant of infinity is the random walk -------------------------------------------------------
def test_tau_infinity_gives_the_random_walks_results_byte_for_byte(tmp_path):
    """nominal.yaml with its process replaced by ornstein-uhlenbeck, tau = .inf: the same results.csv, and
    records without a drift ``A`` (the random walk's)."""
    import json
    import shutil
    from pathlib import Path

    from sensorsched._internal.cli import main

    root = Path(__file__).resolve().parents[2] / "specs" / "examples"
    for f in ("constant.yaml", "nominal.yaml"):
        shutil.copy(root / f, tmp_path / f)
    (tmp_path / "ou.yaml").write_text(
        "extends: nominal.yaml\nscenario:\n  process: {type: ornstein-uhlenbeck, low: 0.0, high: 1.0, tau: .inf}\n"
    )
    runs = {}
    for name in ("nominal", "ou"):
        out = tmp_path / f"out-{name}"
        args = ["run", str(tmp_path / f"{name}.yaml"), "--out", str(out), "--trials", "3", "--executor", "serial"]
        assert main([*args, "--no-progress", "-q"]) == 0
        runs[name] = out
    assert (runs["ou"] / "results.csv").read_bytes() == (runs["nominal"] / "results.csv").read_bytes()
    for line in (runs["ou"] / "trials.jsonl").read_text().splitlines():
        assert "A" not in json.loads(line)
    assert "ornstein-uhlenbeck" in (runs["ou"] / "spec.resolved.yaml").read_text()  # the process did change


# --- a coupled drift: the ornstein-uhlenbeck process with diffusion ---------------------------------------
def test_diffusion_couples_neighbours_through_a_laplacian(registry):
    from sensorsched.problem import PointSet

    OU = registry.get("process", "ornstein-uhlenbeck")
    pts = PointSet(np.zeros((4, 2)), np.array([0.0, 50.0, 100.0, 400.0]), 500.0)
    w0, a0 = OU(tau=100.0, W=0.5).dynamics(pts, np.random.default_rng(0))
    w1, A = OU(tau=100.0, W=0.5, diffusion=0.02, diffusion_length=60.0).dynamics(pts, np.random.default_rng(0))
    assert np.array_equal(w0, w1) and a0.shape == (4,) and A.shape == (4, 4)
    d = np.abs(pts.position[:, None] - pts.position[None, :])
    c = np.exp(-np.minimum(d, 500 - d) ** 2 / (2 * 60.0**2))
    np.fill_diagonal(c, 0.0)
    np.testing.assert_allclose(A - np.diag(a0), -0.02 * (np.diag(c.sum(axis=1)) - c), rtol=1e-15)  # -kappa L
    assert np.allclose(A, A.T) and np.linalg.eigvalsh(A).max() < 0  # symmetric and stable
    assert OU(tau=100.0, W=0.5, diffusion=0.0).dynamics(pts, np.random.default_rng(0))[1].shape == (4,)


@pytest.mark.parametrize("field, value", [("diffusion", -0.1), ("diffusion", float("inf")), ("diffusion_length", 0.0)])
def test_bad_diffusion_is_one_clear_error(registry, field, value):
    from sensorsched import SpecError
    from sensorsched._internal.resolve import build_component

    with pytest.raises(SpecError, match=field):
        build_component("process", {"type": "ornstein-uhlenbeck", "tau": 60.0, field: value}, registry=registry,
                        source="t", field="scenario.process")


def test_the_forgetting_chain_on_a_large_field_block_keeps_the_worst_case(registry, monkeypatch):
    """A Gaussian field of 40 points in one block (above the size evaluated in one batch): the spectral
    radius found by the chain that skips instants equals the general path's, which evaluates every
    instant of every pattern."""
    import sensorsched.evaluate.periodic.steady as steady

    n = 40
    p = tiny_problem(positions=np.arange(n) * 50.0 + 20.0, W=np.ones(n), perimeter=50.0 * n)
    p = _field(p, tau=120.0, length=80.0)
    alpha = np.full(400, 1 / 30.0)
    alpha[::7] = 1 / 4.0
    prof = VelocityProfile(alpha, p.length)
    objs = _objectives(registry)[:2]
    from sensorsched.evaluate.periodic.blocks import _blocks

    assert max(b.size for b in _blocks(p.W_matrix, p.W_diag > 0)) == n  # one block, above the batch size
    fast = steady_state(p, prof, objs)
    monkeypatch.setattr(steady, "_DRIFT_SPAN", 0.0)
    every = steady_state(p, prof, objs)
    np.testing.assert_allclose(fast.values, every.values, rtol=1e-10)
    np.testing.assert_allclose(fast.point_peaks, every.point_peaks, rtol=1e-10)


def test_evaluating_each_block_as_it_is_solved_gives_the_same_worst_case(registry, monkeypatch):
    """Above a memory budget each solved sub-pattern is evaluated at once and released: the same values and
    point peaks as holding them all."""
    import sensorsched.evaluate.periodic.blocks as blocks

    n = 40
    p = _field(tiny_problem(positions=np.arange(n) * 50.0 + 20.0, W=np.ones(n), perimeter=50.0 * n))
    alpha = np.full(400, 1 / 30.0)
    alpha[::9] = 1 / 3.0
    prof = VelocityProfile(alpha, p.length)
    sr = _objectives(registry)[:1]
    held = steady_state(p, prof, sr)
    monkeypatch.setattr(blocks, "_HELD_BYTES", 0)
    streamed = steady_state(p, prof, sr)
    assert streamed.values[0] == pytest.approx(held.values[0], rel=1e-12)
    np.testing.assert_allclose(streamed.point_peaks, held.point_peaks, rtol=1e-12)
