"""periodic-riccati's search keeps what a candidate does not change, flies the time-optimal trajectory
below its plan, is never worse than the baselines it can build, and plans on a coupled drift."""

from __future__ import annotations

import numpy as np
import pytest

from sensorsched import PlanningError
from sensorsched.evaluate.periodic import steady_state
from sensorsched.lp import min_time_profile
from sensorsched.problem import Vehicle
from sensorsched.profile import is_whole
from sensorsched.testing import seeded_rng, tiny_scenario
from sensorsched.trajectory import limit


@pytest.fixture(scope="module")
def reg():
    from sensorsched._internal.registry import get_registry

    return get_registry()


@pytest.fixture(scope="module")
def sr(reg):
    return reg.get("objective", "spectral-radius")()


def _problems(rng, count=4, n=5):
    """Random diagonal problems on the paper's circle (regions apart), half of them with a drift."""
    out = []
    for k in range(count):
        while True:
            pos = np.sort(rng.uniform(0, 500, n))
            if np.diff(np.concatenate([pos, [pos[0] + 500]])).min() > 40:
                break
        p = tiny_scenario(positions=pos, W=rng.uniform(0.05, 1, n), v_max=30.0)
        if k % 2:
            p = p.replace(A=-1.0 / rng.uniform(20, 400, n))
        out.append(p)
    return out


def _limited(p, a_max):
    v = p.vehicle
    return p.replace(vehicles=(Vehicle(length=v.length, v_min=v.v_min, v_max=v.v_max, a_max=a_max),))


def test_the_lp_one_region_at_a_time_is_the_whole_lp_bit_for_bit():
    from sensorsched_periodic.reuse import RegionPlans

    rng = seeded_rng(8)
    for p in _problems(rng):
        plans = RegionPlans(p, 120, "auto", "highs")
        assert plans.separable
        for _ in range(6):
            d = rng.integers(1, 8, p.N)
            a, info = plans(d)
            b, ref = min_time_profile(p, d / p.rate, 120)
            assert np.array_equal(a, b) and info["nudges"] == ref["nudges"] and info["lp"] == ref["lp"]
        assert plans.solved <= 6 * p.N  # each (point, count) once


@pytest.mark.parametrize("a_max", [None, 3.0])
def test_each_point_alone_gives_the_exact_evaluators_value(sr, a_max):
    """The per-point scores the search keeps equal the whole exact evaluation, value and point peaks."""
    from sensorsched_periodic.search import DwellScorer

    rng = seeded_rng(9)
    for p in _problems(rng, count=3):
        p = p if a_max is None else _limited(p, a_max)
        kept = DwellScorer(p, sr, 120, "auto", "highs")
        assert kept.points is not None and kept.points.enabled
        for _ in range(8):
            c = kept(rng.integers(1, 6, p.N))
            ref = steady_state(p, c.profile, [sr])
            assert c.value == pytest.approx(float(ref.values[0]), rel=1e-12)
            np.testing.assert_allclose(c.point_peaks, ref.point_peaks, rtol=1e-12)
        assert kept.points.solved < 8 * p.N  # some points were kept


def test_the_search_takes_the_same_steps_with_and_without_reuse(reg, sr):
    from sensorsched_periodic.search import DwellScorer, MovePredictor, local_search

    PR = reg.get("scheduler", "periodic-riccati")
    for p in _problems(seeded_rng(10), count=3, n=6):
        pr = PR(segments=120)
        cap, low = pr.capacity(p), pr.floor(p)
        low = np.minimum(low, cap)
        start = np.clip(np.asarray(pr.start(p, sr)[0].dwell), low, None)
        runs = [local_search(DwellScorer(p, sr, 120, "auto", "highs", reuse=r), start, low, cap, 50, screen=3,
                             rank=MovePredictor(p, sr, p.length - p.union_length)) for r in (True, False)]
        assert runs[0].history == pytest.approx(runs[1].history, rel=1e-12)
        assert np.array_equal(runs[0].best.dwell, runs[1].best.dwell)


@pytest.mark.parametrize("a_max", [1.0, 4.0])
def test_under_a_max_it_flies_the_time_optimal_trajectory_below_its_plan(reg, sr, a_max):
    PR = reg.get("scheduler", "periodic-riccati")
    for p in _problems(seeded_rng(11), count=2):
        p = _limited(p, a_max)
        s = PR(segments=120).plan(p, sr)
        d = s.diagnostics
        assert s.trajectory is not None and is_whole(s.cycle_time, p.rate)
        assert s.trajectory.within(p.v_min, p.v_max, a_max) is None
        if d["baseline"] is None:
            assert d["flown"] in ("time-optimal", "time-optimal below the padded plan")
            again = limit(s.profile, a_max)  # the recorded plan's own time-optimal motion is what is flown
            th, t = s.trajectory.theta[:-1], s.trajectory.knot_times[:-1]  # time_at(L) is 0 again
            np.testing.assert_allclose(again.time_at(th), t, rtol=1e-12, atol=1e-9)
            assert again.cycle_time == pytest.approx(s.cycle_time, rel=1e-12)
            assert 0 <= d["padding"] < 1.0 / p.rate
            unpadded = limit(min_time_profile_plan(p, s.dwell, 120), a_max)
            assert d["cycle_time_unpadded"] == pytest.approx(unpadded.cycle_time, rel=1e-12)
        assert steady_state(p, s, [sr]).values[0] == pytest.approx(s.bounds[sr.name], rel=1e-12)


def min_time_profile_plan(p, dwell, J):
    from sensorsched import VelocityProfile

    return VelocityProfile(min_time_profile(p, np.asarray(dwell) / p.rate, J)[0], p.length)


@pytest.mark.parametrize("objective", ["spectral-radius", "trace", "log-det"])
def test_never_worse_than_constant_speed_or_knockdown_on_the_exact_value(reg, objective):
    from test_periodic_riccati import correlated

    obj = reg.get("objective", objective)()
    PR = reg.get("scheduler", "periodic-riccati")
    rng = seeded_rng(5)
    kept = set()
    for k in range(5):
        p = correlated(rng, n=5)
        for a_max in (None, 2.0) if k < 2 else (None,):
            q = p if a_max is None else _limited(p, a_max)
            s = PR(max_steps=0 if k % 2 else 1000).plan(q, obj)
            value = float(steady_state(q, s, [obj]).values[0])
            assert value == pytest.approx(s.diagnostics["value"], rel=1e-12) == s.bounds[obj.name]
            for name in ("constant", "knockdown"):
                base = reg.get("scheduler", name)(segments=200).plan(q, obj)
                assert value <= float(steady_state(q, base, [obj]).values[0]) * (1 + 1e-12)
            kept.add(s.diagnostics["baseline"])
            if s.diagnostics["baseline"] is not None:
                cands = s.diagnostics["candidates"]
                assert cands[s.diagnostics["baseline"]] < cands["periodic-riccati"] * (1 - 1e-12)
    assert None in kept


def test_a_kept_baseline_says_so_and_is_flown_whole(reg, sr):
    """Seed 5, draw 4 of the correlated problems: knockdown's start (planned on diag(W)) is worse than
    constant speed, and without search steps periodic-riccati keeps constant speed, padded."""
    from test_periodic_riccati import correlated

    rng = seeded_rng(5)
    for _ in range(4):
        p = correlated(rng, n=5)
    s = reg.get("scheduler", "periodic-riccati")(max_steps=0).plan(p, sr)
    d = s.diagnostics
    assert d["baseline"] == "constant" and "constant schedule" in d["flown"]
    const = reg.get("scheduler", "constant")(segments=200).plan(p, sr)
    assert d["value"] == pytest.approx(float(steady_state(p, const, [sr]).values[0]), rel=1e-12)
    assert is_whole(s.cycle_time, p.rate) and d["candidates"]["constant"] < d["candidates"]["periodic-riccati"]


def _coupled(p, c=0.01):
    n = p.N
    ring = np.roll(np.eye(n), 1, 0) + np.roll(np.eye(n), -1, 0)
    return p.replace(A=-np.diag(1.0 / np.linspace(30, 300, n)) + c * (ring - 2 * np.eye(n)))


def test_a_coupled_drift_plans_from_knockdown_on_its_diagonal_part(reg, sr):
    p = _coupled(tiny_scenario(positions=(40.0, 150.0, 260.0, 410.0), W=(0.9, 0.1, 0.5, 0.3), v_max=50.0))
    with pytest.raises(PlanningError, match="use periodic-riccati, which plans on the coupled drift"):
        reg.get("scheduler", "knockdown")().plan(p, sr)
    s = reg.get("scheduler", "periodic-riccati")().plan(p, sr)
    assert "diagonal part of the drift" in s.diagnostics["start"]
    assert s.diagnostics["knockdown_dwell"] is not None
    value = float(steady_state(p, s, [sr]).values[0])
    const = float(steady_state(p, reg.get("scheduler", "constant")().plan(p, sr), [sr]).values[0])
    assert value == pytest.approx(s.bounds[sr.name], rel=1e-12) and value <= const * (1 + 1e-12)
    assert value < const * (1 - 1e-3)  # the search finds something better than constant speed here


def test_without_knockdown_the_search_starts_from_constant_speed(reg, sr):
    """A point sensed twice a cycle: knockdown refuses, periodic-riccati starts at constant speed's counts."""
    from sensorsched.intervals import SensingInterval
    from sensorsched.problem import Point

    p = tiny_scenario(positions=(40.0, 150.0, 260.0, 410.0), W=(0.9, 0.1, 0.5, 0.3), v_max=50.0)
    a = p.points[0]
    twice = Point(a.xy, a.position, (*a.intervals, SensingInterval(320.0, 345.0)), a.V)
    p = p.replace(points=(twice, *p.points[1:]))
    with pytest.raises(PlanningError, match="sensing intervals"):
        reg.get("scheduler", "knockdown")().plan(p, sr)
    pr = reg.get("scheduler", "periodic-riccati")()
    s = pr.plan(_coupled(p), sr)
    assert s.diagnostics["start"].startswith("constant speed") and s.diagnostics["knockdown_dwell"] is None
    assert s.diagnostics["start_dwell"] == np.minimum(pr.floor(p), pr.capacity(p)).tolist()
    assert np.isfinite(s.diagnostics["value"]) and "knockdown" not in s.diagnostics["candidates"]


@pytest.mark.parametrize("j_max", [None, pytest.param(0.5, marks=pytest.mark.slow)])
def test_never_worse_than_the_baselines_as_flown_under_turn_caps(reg, sr, j_max):
    """On the paper's circle with a_lat = 5 m/s^2 (cap sqrt(a_lat r) = 19.95 m/s, below v_max = 30 m/s),
    constant speed's plan flies the cap, not v_max: periodic-riccati scores its baselines as flown, so its
    exact value is at most constant speed's and knockdown's as a run flies them."""
    from sensorsched.flying import fly_schedule

    rng = seeded_rng(11)
    PR = reg.get("scheduler", "periodic-riccati")
    for p in _problems(rng, count=3):
        v = p.vehicle
        cap = float(np.sqrt(5.0 * v.length / (2 * np.pi)))
        q = p.replace(vehicles=(Vehicle(length=v.length, v_min=v.v_min, v_max=v.v_max, a_max=1.0, a_lat=5.0,
                                        j_max=j_max, speed_caps=((0.0, v.length, cap),)),))
        s = fly_schedule(PR(max_steps=50).plan(q, sr), q)
        assert s.trajectory is not None and float(np.max(s.trajectory.v)) <= cap * (1 + 1e-9)
        value = float(steady_state(q, s, [sr]).values[0])
        for name in ("constant", "knockdown"):
            base = fly_schedule(reg.get("scheduler", name)(segments=200).plan(q, sr), q)
            assert value <= float(steady_state(q, base, [sr]).values[0]) * (1 + 1e-12), name
