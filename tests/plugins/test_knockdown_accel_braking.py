"""The accelerator with an acceleration limit: knockdown's cycle model with the braking of every dwell
(:class:`sensorsched_knockdown.cycle.BrakingCycle`) gives the readable path's result bit for bit, as Eq. 18
does (tests/plugins/test_knockdown_accel.py): the same greedy paths on random scenarios and limits, and the
same schedules on the trials of specs/examples/acceleration.yaml."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sensorsched_knockdown import Knockdown, accel
from sensorsched_knockdown.accel import covers
from sensorsched_knockdown.cycle import BrakingCycle, CycleModel, MarginCycle, PassCycle
from sensorsched_knockdown.greedy import GreedyResult
from sensorsched_knockdown.greedy import greedy_knockdown as readable_knockdown

ROOT = Path(__file__).resolve().parents[2]


def _same_greedy(a: GreedyResult, b: GreedyResult, where: str) -> None:
    assert a.dwell.dtype == b.dwell.dtype and np.array_equal(a.dwell, b.dwell), where
    assert a.peaks.tobytes() == b.peaks.tobytes(), where
    assert a.values.tobytes() == b.values.tobytes(), where
    assert (a.value, a.cycle_time, a.best_step, a.stopped) == (b.value, b.cycle_time, b.best_step, b.stopped), where


def _scenarios(seed: int, count: int, n_max: int):
    from sensorsched.testing import tiny_scenario

    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        n = int(rng.integers(1, n_max + 1))
        W = rng.uniform(0, 1, n)
        if n > 1 and rng.random() < 0.3:
            W[rng.integers(0, n)] = 0.0
        sc = tiny_scenario(positions=np.sort(rng.uniform(0, 500, n)), W=W, V=float(rng.choice([1.0, 10.0, 50.0])),
                           v_max=float(rng.choice([10.0, 30.0, 50.0])), v_min=0.4,
                           rate=float(rng.choice([0.5, 1.0, 2.0])))
        if sc.single_interval and all(sc.region_lengths > 0):
            out.append((sc, float(rng.choice([0.3, 1.0, 2.0, 5.0, 10.0]))))
    return out


def test_the_accelerator_covers_eq18_and_braking_only():
    from sensorsched.testing import tiny_scenario

    sc = tiny_scenario()
    base = CycleModel.of(sc)
    assert covers(base) and covers(BrakingCycle.braking(sc, 2.0))
    assert not covers(PassCycle.of_team(base, 2)) and not covers(MarginCycle.of_margin(base, 1))


@pytest.mark.parametrize("objective", ["spectral-radius", "trace"])
@pytest.mark.parametrize("gap", ["corrected", "published-2019"])
def test_fast_greedy_with_braking_equals_the_readable_greedy(registry, objective, gap):
    """Random scenarios (up to 12 points, some with W_i = 0) and limits, both rules and gaps, with the safe
    end, the authors' depth and the path run on without an end test: the same GreedyResult."""
    obj = registry.get("objective", objective)()
    rule, reduce = ("max", None) if objective == "spectral-radius" else ("decrease", obj.of_diagonal)
    for sc, a_max in _scenarios(71, 6, 12):
        cap, cyc = Knockdown().capacity(sc), BrakingCycle.braking(sc, a_max)
        for kw in ({}, {"max_depth": 6}, {"end": "exhaust", "max_steps": 150}):
            ref = readable_knockdown(sc.W_diag, sc.V, cyc, cap, rule=rule, reduce=reduce, gap=gap,
                                   **kw)
            got = accel.greedy_knockdown(sc.W_diag, sc.V, cyc, cap, rule=rule, reduce=reduce, gap=gap, **kw)
            assert type(got.oracle).__name__ == "PeakTable" and type(ref.oracle).__name__ == "Peaks"
            _same_greedy(got, ref, f"{sc.N} points, a_max {a_max}, {kw}")


def test_many_points_with_braking(registry):
    from sensorsched.testing import tiny_scenario

    rng = np.random.default_rng(72)
    for a_max in (0.5, 3.0):
        n = int(rng.integers(30, 41))
        sc = tiny_scenario(positions=np.sort(rng.choice(np.arange(0.0, 2000.0, 40.0), n, replace=False)),
                           W=rng.uniform(0.05, 1, n), V=10.0, v_min=0.4, perimeter=2000.0)
        cap, cyc = Knockdown().capacity(sc), BrakingCycle.braking(sc, a_max)
        _same_greedy(accel.greedy_knockdown(sc.W_diag, sc.V, cyc, cap),
                     readable_knockdown(sc.W_diag, sc.V, cyc, cap), f"{n} points")


def test_the_acceleration_spec_plans_the_same_with_the_accelerator(registry):
    """Two trials of every limited sweep point of specs/examples/acceleration.yaml: the same schedule (dwell,
    profile, flown trajectory, bounds, diagnostics) from the accelerated and the readable knockdown."""
    import sensorsched

    spec = sensorsched.load_spec(ROOT / "specs/examples/acceleration.yaml", trials=2)
    obj = registry.get("objective", "spectral-radius")()
    fast, slow = Knockdown(segments=200), Knockdown(segments=200, accelerate=False)
    seen = 0
    for p in sensorsched.resolve(spec, registry, "acceleration").points:
        for t in range(spec.trials):
            problem = p.problem(t)
            if problem.a_max is None:
                continue
            a, b = fast.plan(problem, obj), slow.plan(problem, obj)
            assert np.array_equal(a.dwell, b.dwell)
            assert np.asarray(a.profile.alpha).tobytes() == np.asarray(b.profile.alpha).tobytes()
            assert a.trajectory is not None and b.trajectory is not None
            assert a.trajectory.knots() == b.trajectory.knots()
            assert a.point_bounds.tobytes() == b.point_bounds.tobytes()
            assert a.bounds == b.bounds and a.diagnostics == b.diagnostics
            seen += 1
    assert seen == 8
