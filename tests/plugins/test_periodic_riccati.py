"""The periodic-riccati scheduler: contract, never worse than knockdown, full W, size limit."""

from __future__ import annotations

import numpy as np
import pytest

from sensorsched import PlanningError, Problem
from sensorsched.evaluate.periodic import steady_state
from sensorsched.profile import is_whole
from sensorsched.testing import check_scheduler, seeded_rng, tiny_scenario


@pytest.fixture(scope="module")
def reg():
    from sensorsched._internal.registry import get_registry

    return get_registry()


@pytest.fixture(scope="module")
def PR(reg):
    return reg.get("scheduler", "periodic-riccati")


@pytest.fixture(scope="module")
def KD(reg):
    return reg.get("scheduler", "knockdown")


def correlated(rng, n: int = 6, length: float = 80.0, nugget: float = 0.01, v_max: float = 30.0) -> Problem:
    """The paper's circle, W_ij = sqrt(W_i W_j) exp(-d_ij^2 / (2 l^2)) over arc distance, plus a nugget."""
    while True:
        pos = np.sort(rng.uniform(0, 500, n))
        if np.diff(np.concatenate([pos, [pos[0] + 500]])).min() > 35:
            break
    w = rng.uniform(0, 1, n)
    d = np.abs(pos[:, None] - pos[None, :])
    d = np.minimum(d, 500 - d)
    s = np.sqrt(w)
    W = s[:, None] * s[None, :] * np.exp(-(d**2) / (2 * length**2)) + nugget * w.mean() * np.eye(n)
    sc = tiny_scenario(positions=pos, W=w, v_max=v_max)
    return sc.replace(points=sc.points, W=W)


def test_contract(PR):
    check_scheduler(PR())


def test_never_worse_than_knockdown_on_the_exact_spectral_radius(PR, KD, reg):
    sr = reg.get("objective", "spectral-radius")()
    rng = seeded_rng(31)
    better = 0
    for k in range(4):
        sc = correlated(rng, n=4 if k % 2 else 5)
        s = PR().plan(sc, sr)
        kd = KD().plan(sc, sr)
        ex_kd = steady_state(sc, kd.profile, [sr]).values[0]
        ex_pr = steady_state(sc, s.profile, [sr]).values[0]
        assert ex_pr <= ex_kd * (1 + 1e-12)
        assert s.diagnostics["start_value"] == pytest.approx(ex_kd, rel=1e-12)  # it starts at knockdown
        assert ex_pr == pytest.approx(s.diagnostics["value"], rel=1e-12)
        assert is_whole(s.cycle_time, sc.rate)
        better += ex_pr < ex_kd * (1 - 1e-9)
    assert better >= 1, "the search never improved on knockdown"
    # on diagonal W too, for every objective
    sc = tiny_scenario(positions=(40.0, 150.0, 260.0, 410.0), W=(0.9, 0.1, 0.5, 0.3), v_max=50.0)
    for name in ("spectral-radius", "trace", "log-det"):
        obj = reg.get("objective", name)()
        a = steady_state(sc, PR().plan(sc, obj).profile, [obj]).values[0]
        b = steady_state(sc, KD().plan(sc, obj).profile, [obj]).values[0]
        assert a <= b + 1e-12 * abs(b)


def test_result_is_a_local_optimum(PR, reg):
    from sensorsched_periodic.search import DwellScorer

    sr = reg.get("objective", "spectral-radius")()
    sc = correlated(seeded_rng(4), n=4)
    s = PR().plan(sc, sr)
    score = DwellScorer(sc, sr, 200, "auto", "highs")
    d = np.asarray(s.dwell)
    cap, low = PR().capacity(sc), PR().floor(sc)
    for i in range(sc.N):
        for step in (1, -1):
            e = d.copy()
            e[i] += step
            if low[i] <= e[i] <= cap[i]:
                assert score(e).value >= s.diagnostics["value"] * (1 - 1e-12)
    tau = sc.segment_overlaps(200) @ s.alpha
    assert np.all(tau * sc.rate >= d * (1 - 1e-12))  # the dwell counts are guaranteed


def test_too_many_points_is_refused(PR, reg):
    sc = tiny_scenario(positions=np.arange(201) * 40.0 + 20.0, W=np.full(201, 0.5), perimeter=201 * 40.0)
    with pytest.raises(PlanningError, match="at most 200 points"):
        PR().plan(sc, reg.get("objective", "spectral-radius")())


def test_bad_parameters(reg):
    from sensorsched import SpecError
    from sensorsched._internal.resolve import build_component

    with pytest.raises(SpecError, match="max_steps"):
        build_component("scheduler", {"type": "periodic-riccati", "max_steps": -1}, registry=reg, source="t",
                        field="schedulers[0]")


def test_screened_search_keeps_the_guarantees(PR, KD, reg):
    """With a small screen the search ranks moves and line-searches; it still never ends above its start."""
    sr = reg.get("objective", "spectral-radius")()
    rng = seeded_rng(77)
    for _ in range(3):
        sc = correlated(rng, n=5)
        full = PR(screen=None).plan(sc, sr)
        s = PR(screen=2).plan(sc, sr)
        kd = steady_state(sc, KD().plan(sc, sr).profile, [sr]).values[0]
        ex = steady_state(sc, s.profile, [sr]).values[0]
        assert ex == pytest.approx(s.diagnostics["value"], rel=1e-12)
        assert ex <= kd * (1 + 1e-12) and s.diagnostics["screen"] == 2
        assert s.diagnostics["evaluations"] <= full.diagnostics["evaluations"] + 2 * s.diagnostics["steps"] + 1
        hist = s.diagnostics["history"]
        assert all(b < a for a, b in zip(hist, hist[1:], strict=False))  # every accepted move improves


def test_the_predictor_uses_lemma_3():
    from sensorsched_knockdown.bound import peak_from_samples
    from sensorsched_periodic.search import diagonal_peaks

    rng = seeded_rng(3)
    W, V = rng.uniform(0, 1, 40), rng.uniform(1, 20, 40)
    d = rng.integers(1, 300, 40)
    c = d + rng.integers(0, 500, 40)
    for rate in (1.0, 2.5):
        np.testing.assert_allclose(diagonal_peaks(W, V, d, c, rate), peak_from_samples(W, V, d, c, rate), rtol=1e-12)


def test_bad_screen(reg):
    from sensorsched import SpecError
    from sensorsched._internal.resolve import build_component

    with pytest.raises(SpecError, match="screen"):
        build_component("scheduler", {"type": "periodic-riccati", "screen": 0}, registry=reg, source="t",
                        field="schedulers[0]")
