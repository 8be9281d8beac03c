"""The accelerator equals the readable algorithm: same dwell counts, profiles, bounds and greedy paths.

The readable path (``accelerate=False``: :func:`sensorsched_knockdown.greedy.knockdown` on
:class:`sensorsched_knockdown.bound.Peaks` and the end tests of :mod:`sensorsched_knockdown.end`) is the
definition; the accelerator (:mod:`sensorsched_knockdown.accel`) must give the same result, bit for bit:
the arithmetic of every peak is the same (the table stores the same products), and the end tests give
the same answers, so every greedy step, every stop and every number is the same.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sensorsched_knockdown import Knockdown, accel
from sensorsched_knockdown.accel import few as few_module
from sensorsched_knockdown.cycle import CycleModel
from sensorsched_knockdown.greedy import GreedyResult
from sensorsched_knockdown.greedy import greedy_knockdown as readable_knockdown

ROOT = Path(__file__).resolve().parents[2]
PAPER_SPECS = ("fig4c-points", "fig4c-noise", "fig4c-speed", "robustness", "fig4b-timeseries", "table1")
OBJECTIVES = ("spectral-radius", "trace", "log-det")


def _paper_problems(registry):
    """Every trial scenario of the six specs in specs/paper/ (not published/), at their full trial counts."""
    import sensorsched

    out = []
    for name in PAPER_SPECS:
        spec = sensorsched.load_spec(ROOT / f"specs/paper/{name}.yaml")
        for p in sensorsched.resolve(spec, registry, name).points:
            out += [(f"{name}[{p.label}]#{t}", p.problem(t)) for t in range(spec.trials)]
    return out


def _same_greedy(a: GreedyResult, b: GreedyResult, where: str) -> None:
    assert a.dwell.dtype == b.dwell.dtype and np.array_equal(a.dwell, b.dwell), where
    assert a.peaks.tobytes() == b.peaks.tobytes(), where
    assert a.values.tobytes() == b.values.tobytes(), where
    assert (a.value, a.cycle_time, a.best_step, a.stopped) == (b.value, b.cycle_time, b.best_step, b.stopped), where


def _same_schedule(a, b, where: str) -> None:
    assert np.array_equal(a.dwell, b.dwell), where
    assert np.asarray(a.profile.alpha).tobytes() == np.asarray(b.profile.alpha).tobytes(), where
    assert a.point_bounds.tobytes() == b.point_bounds.tobytes(), where
    assert a.bounds == b.bounds and a.diagnostics == b.diagnostics, where


def _recording(monkeypatch) -> list[GreedyResult]:
    """Keep every GreedyResult that Knockdown.plan computes."""
    seen: list[GreedyResult] = []
    dwell = Knockdown.dwell

    def record(self, problem, objective, vehicles=1):
        seen.append(dwell(self, problem, objective, vehicles))
        return seen[-1]

    monkeypatch.setattr(Knockdown, "dwell", record)
    return seen


@pytest.mark.slow
def test_fast_path_equals_the_readable_path_on_every_paper_scenario(registry, monkeypatch):
    """All 1502 scenarios of specs/paper/*.yaml (the 1500 trials of the Fig. 4 sweeps and the robustness set,
    and the one trial each of fig4b-timeseries and table1), with the paper specs' scheduler (corrected gap,
    safe end) and the published specs' one (published-2019 gap, max_depth 6): identical dwell vectors,
    profiles (alpha), point bounds, bounds and diagnostics, and identical greedy paths, for the default
    fast path (Python floats, N <= 8) and for the array path of the accelerator alike. Bit for bit: the
    arithmetic is the same."""
    problems = _paper_problems(registry)
    assert len(problems) == 1502
    obj = registry.get("objective", "spectral-radius")()
    seen = _recording(monkeypatch)
    stops: dict[str, int] = {}
    for kw in ({}, {"gap": "published-2019", "max_depth": 6}):
        fast, arrays, slow = Knockdown(**kw), Knockdown(**kw), Knockdown(**kw, accelerate=False)
        for where, problem in problems:
            seen.clear()
            ref = slow.plan(problem, obj)
            got = fast.plan(problem, obj)
            with monkeypatch.context() as m:
                m.setattr(few_module, "SCALAR_POINTS", 0)
                got_arrays = arrays.plan(problem, obj)
            g_ref, g_fast, g_arrays = seen
            assert g_ref.oracle is not None and type(g_ref.oracle).__name__ == "Peaks"
            assert type(g_fast.oracle).__name__ == type(g_arrays.oracle).__name__ == "PeakTable"
            for g, s in ((g_fast, got), (g_arrays, got_arrays)):
                _same_greedy(g, g_ref, where)
                _same_schedule(s, ref, where)
            stops[g_ref.stopped] = stops.get(g_ref.stopped, 0) + 1
    assert stops.get("proved", 0) > 1000 and stops.get("max-depth", 0) > 100, stops


def _scenarios(seed, count, n_max, *, v_min=0.4):
    from sensorsched.testing import tiny_scenario

    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        n = int(rng.integers(1, n_max + 1))
        W = rng.uniform(0, 1, n)
        if n > 1 and rng.random() < 0.3:
            W[rng.integers(0, n)] = 0.0
        sc = tiny_scenario(positions=np.sort(rng.uniform(0, 500, n)), W=W, V=float(rng.choice([1.0, 10.0, 50.0])),
                           v_max=float(rng.choice([10.0, 30.0, 50.0])), v_min=v_min,
                           rate=float(rng.choice([0.5, 1.0, 2.0])))
        if sc.single_interval and all(sc.region_lengths > 0):
            out.append(sc)
    return out


@pytest.mark.parametrize("objective", OBJECTIVES)
@pytest.mark.parametrize("gap", ["corrected", "published-2019"])
def test_fast_greedy_equals_the_readable_greedy(registry, objective, gap):
    """Random scenarios (up to 12 points, some with W_i = 0, rates 0.5 to 2 Hz), every objective and both
    gaps, with the safe end, the authors' depth and the path run on without an end test (its first
    150 steps): the same GreedyResult."""
    obj = registry.get("objective", objective)()
    rule, reduce = ("max", None) if objective == "spectral-radius" else ("decrease", obj.of_diagonal)
    for sc in _scenarios(61, 10, 12):
        cap, cyc = Knockdown().capacity(sc), CycleModel.of(sc)
        for kw in ({}, {"max_depth": 6}, {"end": "exhaust", "max_steps": 150}):
            ref = readable_knockdown(sc.W_diag, sc.V, cyc, cap, rule=rule, reduce=reduce, gap=gap,
                                   **kw)
            got = accel.greedy_knockdown(sc.W_diag, sc.V, cyc, cap, rule=rule, reduce=reduce, gap=gap, **kw)
            _same_greedy(got, ref, f"{sc.N} points, {kw}")


def test_many_points_take_the_array_path(registry):
    """Beyond SCALAR_POINTS the accelerator runs the readable loop on its table and end test: 30 to 40
    points on a 2 km circle, against the readable path."""
    from sensorsched.testing import tiny_scenario

    rng = np.random.default_rng(62)
    for _ in range(3):
        n = int(rng.integers(30, 41))
        sc = tiny_scenario(positions=np.sort(rng.choice(np.arange(0.0, 2000.0, 40.0), n, replace=False)),
                           W=rng.uniform(0.05, 1, n), V=10.0, v_min=0.4, perimeter=2000.0)
        assert n > few_module.SCALAR_POINTS
        cap, cyc = Knockdown().capacity(sc), CycleModel.of(sc)
        ref = readable_knockdown(sc.W_diag, sc.V, cyc, cap)
        got = accel.greedy_knockdown(sc.W_diag, sc.V, cyc, cap)
        assert type(got.oracle).__name__ == "PeakTable"
        _same_greedy(got, ref, f"{n} points")


def test_the_readable_path_is_a_scheduler_parameter(registry):
    from sensorsched._internal.resolve import build_component
    from sensorsched.testing import check_scheduler

    check_scheduler(Knockdown(accelerate=False))
    k = build_component("scheduler", {"type": "knockdown", "accelerate": False}, registry=registry,
                        source="spec", field="schedulers[0]")
    assert k == Knockdown(accelerate=False)
