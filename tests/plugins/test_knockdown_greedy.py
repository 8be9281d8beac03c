"""Greedy Knockdown: Eq. 18, the v_min capacity, the safe end condition, and exhaustive search for N <= 3."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from sensorsched import ceil_samples
from sensorsched.lp import region_capacity
from sensorsched.testing import tiny_scenario
from sensorsched_knockdown import Knockdown, accel
from sensorsched_knockdown import end as end_module
from sensorsched_knockdown.accel import few as few_module
from sensorsched_knockdown.accel.end import cannot_beat_max, hopeless, least_dwell, no_witness
from sensorsched_knockdown.accel.few import FewPoints
from sensorsched_knockdown.accel.table import PeakTable
from sensorsched_knockdown.bound import Peaks, peak_from_samples
from sensorsched_knockdown.cycle import CycleModel, samples_per_cycle, union_length
from sensorsched_knockdown.gap import gap_convention
from sensorsched_knockdown.greedy import dwell_values, v_min_capacity

OBJECTIVES = ("spectral-radius", "trace", "log-det")


def _rule(registry, name):
    obj = registry.get("objective", name)()
    return ("max", None) if name == "spectral-radius" else ("decrease", obj.of_diagonal)


def _scenarios(seed, count, n_max, *, v_min=0.1, zero_w=False):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        n = int(rng.integers(1, n_max + 1))
        pos = np.sort(rng.uniform(0, 500, n))
        W = rng.uniform(0, 1, n)
        if zero_w and n > 1:
            W[rng.integers(0, n)] = 0.0
        sc = tiny_scenario(positions=pos, W=W, V=float(rng.choice([1.0, 10.0, 50.0])),
                           v_max=float(rng.choice([10.0, 30.0, 50.0])), v_min=v_min,
                           rate=float(rng.choice([0.5, 1.0, 2.0])))
        if sc.single_interval and all(sc.region_lengths > 0):
            out.append(sc)
    return out


def test_eq18_cycle_time():
    sc = tiny_scenario(positions=(40.0, 200.0, 333.0), W=(0.5, 0.5, 0.5))
    cyc = CycleModel.of(sc)
    F = sc.region_lengths
    assert cyc.free_length == pytest.approx(sc.length - F.sum())
    d = np.array([[1, 1, 1], [5, 1, 2], [40, 3, 1]])
    expect = (sc.length - F.sum()) / 30 + np.maximum(F[None] / 30, d / 1.0).sum(-1)
    assert cyc(d) == pytest.approx(expect)
    assert cyc(np.ones(3, int)) == pytest.approx(sc.length / 30)  # every region crossed in > 1 s at 30 m/s


def test_union_length_of_overlapping_regions():
    sc = tiny_scenario(positions=(100.0, 110.0), W=(0.5, 0.5))
    a, b = sc.points[0].intervals[0], sc.points[1].intervals[0]
    assert union_length(sc) == pytest.approx(b.end - a.start)


def test_v_min_capacity():
    cap = v_min_capacity(np.array([300.0, 299.9999999, 0.5, 12.25]), 1.0)
    assert cap.tolist() == [300, 299, 0, 12]
    assert v_min_capacity(np.array([1.5]), 2.0).tolist() == [3]
    sc = tiny_scenario()
    k = Knockdown()
    c = k.capacity(sc)
    assert np.all(c / sc.rate <= region_capacity(sc, k.segments))
    assert np.all((c + 1) / sc.rate > region_capacity(sc, k.segments))


@pytest.mark.parametrize("objective", OBJECTIVES)
@pytest.mark.parametrize("gap", ["corrected", "published-2019"])
def test_safe_end_condition_loses_nothing(registry, objective, gap):
    """The safe stop returns the best of the whole path (run to its end: every point at capacity)."""
    rule, reduce = _rule(registry, objective)
    # v_min 0.4 m/s keeps the capacities (and the exhaustive runs) short
    for sc in _scenarios(7 if gap == "corrected" else 8, 8, 5, v_min=0.4, zero_w=True):
        cap = Knockdown().capacity(sc)
        cyc = CycleModel.of(sc)
        safe = accel.greedy_knockdown(sc.W_diag, sc.V, cyc, cap, rule=rule, reduce=reduce, gap=gap)
        full = accel.greedy_knockdown(sc.W_diag, sc.V, cyc, cap, rule=rule, reduce=reduce, gap=gap, end="exhaust")
        assert full.stopped in ("path-end", "trivial")
        assert safe.stopped in ("proved", "path-end", "trivial")
        assert safe.value == full.value and np.array_equal(safe.dwell, full.dwell)
        assert safe.best_step == full.best_step and safe.steps <= full.steps
        assert np.all(safe.dwell <= cap) and np.all(safe.dwell >= 1)


def test_safe_stop_is_early_on_the_paper_configuration(registry):
    steps = []
    for sc in _scenarios(11, 10, 6):
        g = accel.greedy_knockdown(sc.W_diag, sc.V, CycleModel.of(sc), Knockdown().capacity(sc))
        steps.append(g.steps - g.best_step)
    assert max(steps) <= 60, steps


def test_the_value_is_computed_from_the_returned_dwell(registry):
    for name in OBJECTIVES:
        rule, reduce = _rule(registry, name)
        red = reduce or (lambda x: np.max(x, axis=-1))
        for sc in _scenarios(3, 4, 4):
            g = accel.greedy_knockdown(sc.W_diag, sc.V, CycleModel.of(sc), Knockdown().capacity(sc), rule=rule,
                                 reduce=reduce)
            assert dwell_values(sc.W_diag, sc.V, CycleModel.of(sc), g.dwell[None], red)[0] == g.value
            assert g.value == g.values.min() and g.values[g.best_step] == g.value


def test_max_depth_stops_like_the_published_code():
    sc = tiny_scenario(positions=(60.0, 250.0), W=(1.0, 0.05), V=50.0)
    cyc, cap = CycleModel.of(sc), Knockdown().capacity(sc)
    free = accel.greedy_knockdown(sc.W_diag, sc.V, cyc, cap)
    assert free.dwell.max() > 6  # the safe stop goes further here
    g = accel.greedy_knockdown(sc.W_diag, sc.V, cyc, cap, max_depth=6)
    assert g.stopped == "max-depth" and g.dwell.max() <= 5  # the state reaching the depth is not evaluated
    assert g.value >= free.value
    # the path up to the stop is the safe run's path
    assert np.array_equal(g.values, free.values[:g.steps])


def test_capacity_caps_the_dwell():
    sc = tiny_scenario(positions=(60.0,), W=(1.0,), V=1000.0, v_min=5.0)
    cap = Knockdown().capacity(sc)
    g = accel.greedy_knockdown(sc.W_diag, sc.V, CycleModel.of(sc), cap)
    assert g.dwell[0] == cap[0] and g.stopped in ("path-end", "proved")


def _exhaustive(sc, cap, reduce, gap="corrected"):
    cyc = CycleModel.of(sc)
    grid = np.array(list(itertools.product(*[range(1, c + 1) for c in cap])), dtype=np.int64)
    vals = dwell_values(sc.W_diag, sc.V, cyc, grid, reduce, gap)
    return float(vals.min()), grid[int(np.argmin(vals))]


def test_greedy_against_exhaustive_search(registry, capsys):
    """Greedy vs the best dwell vector over the whole capacity box, for N <= 3 (v_min 1.5 m/s keeps the
    box small). Records how often the greedy is optimal; asserts only what always holds."""
    report = {}
    for name in OBJECTIVES:
        rule, reduce = _rule(registry, name)
        red = reduce or (lambda x: np.max(x, axis=-1))
        hits, gaps = 0, []
        scs = _scenarios(2024, 30, 3, v_min=1.5)
        for sc in scs:
            cap = Knockdown().capacity(sc)
            g = accel.greedy_knockdown(sc.W_diag, sc.V, CycleModel.of(sc), cap, rule=rule, reduce=reduce)
            best, _ = _exhaustive(sc, cap, red)
            assert g.value >= best - 1e-12 * abs(best)
            if sc.N == 1:
                assert g.value == best  # one point: the path visits every dwell
            gap = (g.value - best) / abs(best) if best else 0.0
            hits += gap <= 1e-12
            gaps.append(gap)
        report[name] = (hits, len(scs), max(gaps))
    with capsys.disabled():
        for name, (h, n, worst) in report.items():
            print(f"\ngreedy optimal for {name}: {h}/{n} instances (worst relative excess {worst:.3g})",
                  end="")


# --- the end condition is the original algorithm, only faster ---------------------------------------------

def _reference_least_dwell(W, V, lo, hi, c, level, rate, gap):
    """The original implementation: bisection on peak_from_samples (clamped)."""
    none = ~(peak_from_samples(W, V, hi, c, rate, gap, clamp=True) < level)
    lo, hi = lo.copy(), hi.copy()
    while np.any(lo < hi):
        mid = (lo + hi) // 2
        ok = peak_from_samples(W, V, mid, c, rate, gap, clamp=True) < level
        hi = np.where(ok, mid, hi)
        lo = np.where(ok, lo, mid + 1)
    return np.where(none, -1, lo)


def _reference_cannot_beat_max(W, V, d, cap, act, cycle, best, gap):
    """The original implementation of the spectral-radius end condition."""
    rate = cycle.rate
    Wa, Va, da, capa = W[act], V[act], d[act], cap[act]
    c = int(ceil_samples(cycle(d), rate))
    for _ in range(3):
        n = _reference_least_dwell(Wa, Va, da, capa, np.full(act.size, c), best, rate, gap)
        if np.any(n < 0):
            return True
        dk = d.copy()
        dk[act] = np.maximum(da, n)
        c_next = int(ceil_samples(cycle(dk), rate))
        if c_next <= c:
            return False
        c = c_next
    dcap = d.copy()
    dcap[act] = capa
    c_max = int(ceil_samples(cycle(dcap), rate))
    chunk = max(16, 4096 // max(act.size, 1))
    while c <= c_max:
        cs = np.arange(c, min(c + chunk, c_max + 1))
        cc = np.broadcast_to(cs[:, None], (cs.size, act.size))
        n = _reference_least_dwell(Wa[None, :], Va[None, :], np.broadcast_to(da, cc.shape),
                                   np.broadcast_to(capa, cc.shape), cc, best, rate, gap)
        finite = np.all(n >= 0, axis=1)
        dk = np.broadcast_to(d, (cs.size, d.size)).copy()
        dk[:, act] = np.maximum(da[None, :], n)
        phi = ceil_samples(cycle(dk), rate)
        if np.any(finite & (phi <= cs)):
            return False
        if not finite.all():
            return True
        c = int(cs[-1]) + 1
    return True


def _random_state(rng, gap):
    n = int(rng.integers(1, 9))
    W = rng.uniform(0, 1, n) * 10.0 ** rng.choice([-6.0, 0.0, 0.0, 3.0])
    if n > 1 and rng.random() < 0.3:
        W[rng.integers(0, n)] = 0.0
    V = np.full(n, float(rng.choice([0.5, 10.0, 50.0])))
    rate = float(rng.choice([0.5, 1.0, 2.0]))
    cyc = CycleModel(rng.uniform(5, 40, n), float(rng.uniform(0, 400)), rate, float(rng.choice([10.0, 30.0])))
    cap = rng.integers(1, 120, n)
    d = np.minimum(rng.integers(1, 8, n), cap)
    return W, V, cyc, cap, d


@pytest.mark.parametrize("gap", ["corrected", "published-2019"])
def test_least_dwell_is_the_bisection(gap):
    rng = np.random.default_rng(41)
    for _ in range(60):
        W, V, cyc, cap, d = _random_state(rng, gap)
        table = PeakTable(W, V, cyc.rate, gap, cap)
        idx = rng.integers(0, W.size, 200)
        lo = np.minimum(rng.integers(1, 30, 200), cap[idx])
        hi = np.minimum(lo + rng.integers(0, 120, 200), cap[idx])
        c = lo + rng.integers(-5, 150, 200)
        c = np.maximum(c, int(np.ceil(cyc.rate)))
        lam = table(lo, c, idx, clamp=True)
        for level in (float(np.median(lam)), float(lam[3]), float(lam.max()) * 1.01, float(lam.min())):
            ref = _reference_least_dwell(W[idx], V[idx], lo, hi, c, level, cyc.rate, gap)
            assert np.array_equal(least_dwell(table, idx, lo, hi, c, level), ref)
            readable = Peaks(W, V, cyc.rate, gap_convention(gap))
            assert np.array_equal(end_module.least_dwell(readable, idx, lo, hi, c, level), ref)


@pytest.mark.slow
@pytest.mark.parametrize("gap", ["corrected", "published-2019"])
def test_end_condition_is_the_original_algorithm(gap):
    """The spectral-radius end test gives the answer of the original implementation, also when the level
    is a peak of the current state itself (ties) or of the states around it."""
    rng = np.random.default_rng(43 if gap == "corrected" else 44)
    counts: dict = {True: 0, False: 0, "hopeless": 0, "no-witness": 0}
    for _ in range(120):
        W, V, cyc, cap, d = _random_state(rng, gap)
        act = np.flatnonzero(W > 0)
        if act.size == 0:
            continue
        table = PeakTable(W, V, cyc.rate, gap, cap)
        readable = Peaks(W, V, cyc.rate, gap_convention(gap))
        c = int(ceil_samples(cyc(d), cyc.rate))
        lam = table(d, c)[act]
        levels = [float(lam.max()), float(lam.max()) * (1 + 1e-3), float(np.sort(lam)[-2] if lam.size > 1 else lam[0]),
                  float(lam.max()) * 0.97]
        for best in levels:
            ref = _reference_cannot_beat_max(W, V, d, cap, act, cyc, best, gap)
            assert cannot_beat_max(table, d, cap, act, cyc, best) == ref
            assert end_module.cannot_beat_max(readable, d, cap, act, cyc, best) == ref
            counts[ref] += 1
            for name, quick in (("hopeless", hopeless), ("no-witness", no_witness)):
                if quick(table, d, cap, act, cyc, best):  # the quick proofs only ever confirm a True
                    assert ref
                    counts[name] += 1
    assert counts[True] > 20 and counts[False] > 20, counts
    if gap == "corrected":
        assert counts["hopeless"] > 0 and counts["no-witness"] > 10, counts


# --- few points: the same path and the same end test in Python floats -------------------------------------

def _same_result(a, b):
    assert a.dwell.dtype == b.dwell.dtype and np.array_equal(a.dwell, b.dwell)
    assert a.peaks.tobytes() == b.peaks.tobytes() and a.values.tobytes() == b.values.tobytes()
    assert (a.value, a.cycle_time, a.best_step, a.stopped) == (b.value, b.cycle_time, b.best_step, b.stopped)


@pytest.mark.parametrize("gap", ["corrected", "published-2019"])
def test_few_points_take_the_same_path_as_the_arrays(monkeypatch, gap):
    """Up to SCALAR_POINTS points the max rule runs in Python floats: every result is that of the array
    implementation, bit for bit, for the safe stop, the whole path and the authors' depth."""
    scs = _scenarios(5 if gap == "corrected" else 6, 16, 16, zero_w=True)
    runs = [dict(), dict(end="exhaust"), dict(max_depth=6)]
    few = [[accel.greedy_knockdown(sc.W_diag, sc.V, CycleModel.of(sc), Knockdown().capacity(sc), gap=gap, **kw)
            for kw in runs] for sc in scs]
    monkeypatch.setattr(few_module, "SCALAR_POINTS", 0)
    for sc, results in zip(scs, few, strict=True):
        for kw, got in zip(runs, results, strict=True):
            ref = accel.greedy_knockdown(sc.W_diag, sc.V, CycleModel.of(sc), Knockdown().capacity(sc), gap=gap, **kw)
            _same_result(got, ref)


@pytest.mark.slow
def test_few_points_end_test_is_the_original_algorithm():
    """FewPoints.cannot_beat and FewPoints.least answer what the original implementation answers, also at ties
    (levels that are peaks of the current state or of states around it) and for extreme W / V."""
    rng = np.random.default_rng(45)
    counts = {True: 0, False: 0}
    for _ in range(80):
        W, V, cyc, cap, d = _random_state(rng, "corrected")
        act = np.flatnonzero(W > 0)
        if act.size == 0:
            continue
        table = PeakTable(W, V, cyc.rate, "corrected", cap)
        few = FewPoints(W, V, cyc, cap, act, table)
        c = int(ceil_samples(cyc(d), cyc.rate))
        assert few.samples(d.tolist()) == samples_per_cycle(float(cyc(d)), cyc.rate)
        lam = table(d, c)[act]
        levels = [float(lam.max()), float(lam.max()) * (1 + 1e-3), float(lam.max()) * (1 + 1e-13),
                  float(np.sort(lam)[-2] if lam.size > 1 else lam[0]), float(lam.max()) * 0.97]
        for _ in range(2):  # peaks of later states: ties with the rows the test looks at
            d2 = np.minimum(d + rng.integers(0, 20, d.size), cap)
            levels.append(float(table(d2, int(ceil_samples(cyc(d2), cyc.rate)))[act].max()))
        for best in levels:
            ref = _reference_cannot_beat_max(W, V, d, cap, act, cyc, best, "corrected")
            assert few.cannot_beat(d.tolist(), best) == ref
            counts[ref] += 1
            for _ in range(3):
                i = int(rng.choice(act))
                lo, hi, cc = int(d[i]), int(cap[i]), int(c + rng.integers(0, 200))
                n = _reference_least_dwell(W[i:i + 1], V[i:i + 1], np.array([lo]), np.array([hi]),
                                           np.array([cc]), best, cyc.rate, "corrected")[0]
                assert few.least(i, lo, hi, cc, best) == n
    assert counts[True] > 40 and counts[False] > 40, counts


def test_few_points_constants_are_the_tables():
    rng = np.random.default_rng(46)
    for _ in range(20):
        W, V, cyc, cap, d = _random_state(rng, "corrected")
        act = np.flatnonzero(W > 0)
        table = PeakTable(W, V, cyc.rate, "corrected", cap)
        few = FewPoints(W, V, cyc, cap, act, table)
        cf, tol = table._constants
        for i in act.tolist():
            got = (few.wr[i], few.D[i], few.pp[i], few.nr2[i], few.tol[i])
            assert got == pytest.approx((cf[0, i], cf[1, i], cf[2, i], cf[3, i], tol[i]), rel=1e-15, abs=0)
