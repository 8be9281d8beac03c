"""The fast exact evaluator: doubling vs control.dare, dominance, blocks, objective rules, sparse patterns.

Every check compares against a slow reference (control.dare, brute-force iteration, dense observation
masks, every pattern solved on the whole W), never against timings.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from sensorsched import EvaluationError, Objective, Problem
from sensorsched.evaluate.periodic import (
    cycle_covariances,
    lifted,
    lifted_dare,
    pad_profile,
    phase_patterns,
    steady_state,
)
from sensorsched.evaluate.periodic.blocks import _blocks
from sensorsched.evaluate.periodic.phases import _pattern_set
from sensorsched.evaluate.periodic.rules import _rule
from sensorsched.evaluate.simulate import observation_mask
from sensorsched.profile import VelocityProfile
from sensorsched.testing import seeded_rng, tiny_scenario


@pytest.fixture(scope="module")
def objectives():
    from sensorsched._internal.registry import get_registry

    reg = get_registry()
    return [reg.get("objective", n)() for n in ("spectral-radius", "trace", "log-det")]


@dataclass(frozen=True, kw_only=True)
class Corner(Objective):
    """Neither the max nor the sum over blocks: evaluated on the assembled covariance."""

    name: ClassVar[str] = "corner"

    def of_matrix(self, cov):
        return 2.0 * cov[..., 0, 0] + cov[..., -1, -1] + 0.1 * np.trace(cov, axis1=-2, axis2=-1)

    def of_diagonal(self, var):
        return 2.0 * var[..., 0] + var[..., -1] + 0.1 * var.sum(axis=-1)


@dataclass(frozen=True, kw_only=True)
class NegTrace(Objective):
    """Not monotone: its maximum over the cycle is at a post-growth instant, not at an observation."""

    name: ClassVar[str] = "neg-trace"
    monotone: ClassVar[bool] = False

    def of_matrix(self, cov):
        return -np.trace(cov, axis1=-2, axis2=-1)

    def of_diagonal(self, var):
        return -var.sum(axis=-1)


def with_W(sc: Problem, W: np.ndarray) -> Problem:
    return sc.replace(points=sc.points, W=W)


def se_W(sc: Problem, length: float, nugget: float = 0.01, groups: np.ndarray | None = None,
         leak: float = 0.0) -> np.ndarray:
    """Squared-exponential W over arc distance; points in different ``groups`` uncorrelated (+ ``leak``)."""
    pos = sc.positions
    d = np.abs(pos[:, None] - pos[None, :])
    d = np.minimum(d, sc.length - d)
    w = sc.W_diag
    s = np.sqrt(w)
    W = s[:, None] * s[None, :] * np.exp(-(d**2) / (2 * length**2))
    if groups is not None:
        same = groups[:, None] == groups[None, :]
        W = np.where(same, W, leak * s[:, None] * s[None, :])
    return W + nugget * w.mean() * np.eye(sc.N)


def random_case(rng, n: int, full: bool, length: float = 80.0) -> tuple[Problem, VelocityProfile]:
    pos = np.sort(rng.choice(np.arange(20, 480, 40), n, replace=False)).astype(float)
    sc = tiny_scenario(positions=pos, W=rng.uniform(0.05, 1, n), v_max=float(rng.uniform(10, 50)))
    if full:
        sc = with_W(sc, se_W(sc, length))
    alpha = np.where(rng.random(200) < 0.2, rng.uniform(0.03, 0.3, 200), 1 / sc.v_max)
    return sc, VelocityProfile(alpha, sc.length)


def brute_pattern_values(sc: Problem, prof: VelocityProfile, objectives) -> tuple[np.ndarray, np.ndarray]:
    """Every distinct pattern solved on the whole W (one block), objectives at every instant: (P, M), (P, N)."""
    prof, _ = pad_profile(sc, prof)
    _, obs = phase_patterns(sc, prof)
    vals, peaks = [], []
    for o in obs:
        cov = cycle_covariances(o, sc.W_matrix, sc.V, 1.0 / sc.rate, sc.V)
        if np.isinf(cov).any():
            vals.append(np.full(len(objectives), np.inf))
        else:
            vals.append([float(np.max(ob.of_matrix(cov))) for ob in objectives])
        peaks.append(np.diagonal(cov, axis1=1, axis2=2).max(axis=0))
    return np.array(vals), np.array(peaks)


def test_doubling_equals_control_dare():
    rng = seeded_rng(101)
    for _ in range(6):
        N, K = int(rng.integers(2, 8)), int(rng.integers(5, 40))
        sc = tiny_scenario(positions=np.sort(rng.choice(np.arange(20, 480, 40), N, replace=False)).astype(float),
                           W=rng.uniform(0.05, 1, N))
        W = se_W(sc, float(rng.choice([30.0, 80.0, 300.0])))
        V = rng.uniform(1, 20, N)
        obs = np.zeros((K, N), dtype=bool)
        for i in range(N):
            obs[(rng.integers(K) + np.arange(rng.integers(1, 5))) % K, i] = True
        ref = lifted_dare(obs, W, V, 1.0)
        got = cycle_covariances(obs, W, V, 1.0)[0]
        assert np.abs(got - ref).max() <= 1e-10 * np.abs(ref).max()


@pytest.mark.parametrize("full", [False, True])
def test_dominance_keeps_the_worst_case_and_the_peaks(objectives, full):
    rng = seeded_rng(7 + full)
    for _ in range(6):
        sc, prof = random_case(rng, int(rng.integers(2, 8)), full, float(rng.choice([30.0, 80.0, 300.0])))
        a = steady_state(sc, prof, objectives, patterns="all")
        b = steady_state(sc, prof, objectives)
        assert b.phase_values is None and a.phase_values.shape == (a.patterns, len(objectives))
        np.testing.assert_allclose(b.values, a.values, rtol=1e-12)
        np.testing.assert_allclose(a.values, a.phase_values.max(axis=0), rtol=1e-12)
        np.testing.assert_allclose(b.point_peaks, a.point_peaks, rtol=1e-12)
        np.testing.assert_allclose(a.point_peaks, a.phase_peaks.max(axis=0), rtol=1e-12)
        assert b.solved <= a.solved
        # the reported worst phase attains each worst value
        for m, phase in enumerate(b.worst_phases):
            q = int(np.argmin(np.abs(a.phases - phase)))
            assert a.phase_values[q, m] == pytest.approx(a.values[m], rel=1e-12)


@pytest.mark.parametrize("leak", [0.0, 1e-30])
def test_uncorrelated_blocks_equal_the_whole_solve(objectives, leak):
    rng = seeded_rng(23)
    pos = np.array([30.0, 70.0, 150.0, 190.0, 290.0, 330.0, 420.0])
    sc = tiny_scenario(positions=pos, W=rng.uniform(0.1, 1, pos.size), v_max=30.0)
    groups = np.array([0, 0, 1, 1, 2, 0, 2])
    sc = with_W(sc, se_W(sc, 120.0, groups=groups, leak=leak))
    assert len(_blocks(sc.W_matrix, sc.W_diag > 0)) == 3
    alpha = np.full(200, 1 / 30)
    alpha[[4, 5, 17, 18, 40, 41]] = 0.15
    prof = VelocityProfile(alpha, sc.length)
    res = steady_state(sc, prof, objectives + [Corner()], patterns="all")
    vals, peaks = brute_pattern_values(sc, prof, objectives + [Corner()])
    np.testing.assert_allclose(res.phase_values, vals, rtol=1e-9)
    np.testing.assert_allclose(res.phase_peaks, peaks, rtol=1e-9)
    worst = steady_state(sc, prof, objectives + [Corner()])
    np.testing.assert_allclose(worst.values, vals.max(axis=0), rtol=1e-9)
    assert worst.solved < worst.patterns * 3


def test_generic_and_non_monotone_objectives_against_brute_force(objectives):
    rng = seeded_rng(5)
    for full in (False, True):
        sc, prof = random_case(rng, 5, full)
        objs = [Corner(), NegTrace(), objectives[0]]
        assert _rule(Corner(), False) == "other" and _rule(NegTrace(), False) == "sum"
        res = steady_state(sc, prof, objs)
        vals, _ = brute_pattern_values(sc, prof, objs)
        fin = np.isfinite(vals).all(axis=1)
        np.testing.assert_allclose(res.values, np.where(fin[:, None], vals, np.inf).max(axis=0), rtol=1e-9)


def test_a_point_never_observed_leaves_the_others_finite():
    """Full W: the observed points keep the steady state of their own (marginal) filter."""
    sc = tiny_scenario(positions=(40.0, 130.0, 260.0), W=(0.9, 0.4, 0.5), v_max=50.0)
    sc = with_W(sc, se_W(sc, 150.0))
    prof, _ = pad_profile(sc, VelocityProfile(np.full(200, 1 / 50), sc.length))
    res = steady_state(sc, prof, [], patterns="all")
    _, obs = phase_patterns(sc, prof)
    missing = [q for q in range(obs.shape[0]) if not obs[q].any(axis=0).all()]
    assert missing, "the case needs a phase that misses a point"
    for q in missing:
        seen = obs[q].any(axis=0)
        sub = cycle_covariances(obs[q][:, seen], sc.W_matrix[np.ix_(seen, seen)], sc.V[seen], 1.0)
        np.testing.assert_allclose(res.phase_peaks[q, seen], np.diagonal(sub, axis1=1, axis2=2).max(axis=0),
                                   rtol=1e-9)
        assert np.all(np.isinf(res.phase_peaks[q, ~seen]))
    assert np.isinf(res.point_peaks[res.unobserved]).all() and res.unobserved.any()


def test_sparse_patterns_equal_the_dense_mask():
    rng = seeded_rng(9)
    cases = [tiny_scenario(positions=(100.0, 115.0, 300.0), W=(0.9, 0.6, 0.3))]  # overlapping regions
    for _ in range(3):
        sc, _ = random_case(rng, int(rng.integers(2, 7)), False)
        cases.append(sc)
    for sc in cases:
        alpha = np.where(rng.random(200) < 0.3, rng.uniform(0.03, 0.3, 200), 1 / sc.v_max)
        prof, _ = pad_profile(sc, VelocityProfile(alpha, sc.length))
        pat = _pattern_set(sc, prof)
        times = pat.phases[:, None] + np.arange(pat.K)[None, :] / sc.rate
        dense = observation_mask(sc.intervals, sc.length, prof.theta_at(times))
        for p in range(pat.phases.size):
            k, pt = pat.of(p)
            ref_k, ref_pt = np.nonzero(dense[p])
            np.testing.assert_array_equal(k, ref_k)
            np.testing.assert_array_equal(pt, ref_pt)
        phases, obs = phase_patterns(sc, prof)
        flat = obs.reshape(obs.shape[0], -1)
        assert len({r.tobytes() for r in flat}) == obs.shape[0]
        assert {r.tobytes() for r in flat} == {r.tobytes() for r in dense.reshape(dense.shape[0], -1)}


def test_doubling_reports_divergence_clearly():
    with pytest.raises(EvaluationError, match="did not converge"):
        lifted._sda(np.full((1, 1, 1), 1.0), np.zeros((1, 1, 1)), np.ones((1, 1, 1)))


def test_warm_started_blocks_equal_doubling(objectives, monkeypatch):
    """Large blocks are solved pattern after pattern from the previous solution; same numbers as doubling."""
    rng = seeded_rng(61)
    for _ in range(3):
        sc, prof = random_case(rng, 7, True, float(rng.choice([40.0, 60.0])))
        monkeypatch.setattr(lifted, "_WARM_MIN", 10**6)
        a = steady_state(sc, prof, objectives, patterns="all")
        monkeypatch.setattr(lifted, "_WARM_MIN", 2)
        b = steady_state(sc, prof, objectives, patterns="all")
        np.testing.assert_allclose(b.phase_values, a.phase_values, rtol=1e-11)
        np.testing.assert_allclose(b.phase_peaks, a.phase_peaks, rtol=1e-11)
        vals, _ = brute_pattern_values(sc, prof, objectives)
        np.testing.assert_allclose(b.phase_values, vals, rtol=1e-9)


def test_blocks_of_one_size_each_use_their_own_noise_in_the_eigenvalue_chain(objectives):
    """Two blocks of two points: the first (largest variance, poorly observed) with a small W, the second
    with a W twenty times larger. The chain that skips instants must bound each block by its own
    lambda(W): every pattern's spectral radius equals the dense cycle's."""
    sc = tiny_scenario(positions=(40.0, 75.0, 260.0, 295.0), W=(0.05, 0.05, 1.0, 1.0), v_max=30.0)
    W = np.diag([0.05, 0.05, 1.0, 1.0])
    W[0, 1] = W[1, 0] = 0.04
    W[2, 3] = W[3, 2] = 0.8
    pts = list(sc.points)
    from sensorsched.problem import Point

    pts[0] = Point(pts[0].xy, pts[0].position, pts[0].intervals, 400.0)
    pts[1] = Point(pts[1].xy, pts[1].position, pts[1].intervals, 400.0)
    sc = sc.replace(points=tuple(pts), W=W)
    alpha = np.full(100, 1 / 30.0)
    alpha[50:60] = 1 / 2.0
    prof, _ = pad_profile(sc, VelocityProfile(alpha, sc.length))
    res = steady_state(sc, prof, objectives[:1], patterns="all")
    _, observed = phase_patterns(sc, prof)
    for q, obs in enumerate(observed):
        covs = cycle_covariances(obs, W, sc.V, 1.0 / sc.rate)
        want = np.linalg.eigvalsh(covs[np.flatnonzero(obs.any(axis=1))])[:, -1].max()
        assert res.phase_values[q, 0] == pytest.approx(want, rel=1e-9)
