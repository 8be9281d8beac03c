"""The first-order scheduler: contract, the notes' predictions, closed form == PuLP, and fast paths == plain ones."""

from __future__ import annotations

import numpy as np
import pytest

from sensorsched import PlanningError
from sensorsched.testing import check_scheduler, seeded_rng, tiny_scenario


@pytest.fixture(scope="module")
def FirstOrder(registry_module):
    return registry_module.get("scheduler", "first-order")


@pytest.fixture(scope="module")
def registry_module():
    from sensorsched._internal.registry import get_registry

    return get_registry()


@pytest.fixture(scope="module")
def obj(registry_module):
    return registry_module.get("objective", "spectral-radius")()


def paper_circle(v_max: float, *, orientation: str = "travel",
                 positions=(40.0, 130.0, 210.0, 290.0, 370.0, 450.0), W=(0.9, 0.2, 0.5, 0.05, 0.7, 0.35)):
    """The paper's 500 m circle with the 30 m x 17.32 m footprint (optionally axis-aligned)."""
    from sensorsched.geometry import sensing_intervals
    from sensorsched.problem import Point

    sc = tiny_scenario(positions=positions, W=W, v_max=v_max)
    if orientation == "travel":
        return sc
    from sensorsched._internal.registry import get_registry

    fp = get_registry().get("footprint", "camera-rectangle")(along=30.0, across=17.32, orientation="axes")
    xy = np.array([p.xy for p in sc.points])
    path = get_registry().get("path", "circle")(perimeter=500.0)
    ivs = sensing_intervals(path, fp, xy)
    pts = tuple(Point(p.xy, p.position, tuple(iv), p.V) for p, iv in zip(sc.points, ivs, strict=True))
    return sc.replace(points=pts)


def _rows_hold(sc, sched, rtol=1e-9):
    """Stability rows tau_i >= kappa_i T hold (to ``rtol`` relative)."""
    from sensorsched_first_order.model import accumulation_model

    m = accumulation_model(sc, sched.alpha.size)
    tau = m.overlaps @ sched.alpha
    return np.all(tau >= m.kappa * sched.cycle_time * (1 - rtol) - 1e-12)


def test_contract(FirstOrder):
    check_scheduler(FirstOrder())
    check_scheduler(FirstOrder(method="pulp", segments=60))
    check_scheduler(FirstOrder(form="published"))


@pytest.mark.parametrize("v_max", [10.0, 30.0])
def test_constant_speed_when_every_region_holds_a_sample(FirstOrder, obj, v_max):
    sc = paper_circle(v_max)
    assert np.all(sc.region_lengths >= v_max / sc.rate)
    for method in ("closed-form", "pulp"):
        s = FirstOrder(method=method).plan(sc, obj)
        assert np.allclose(s.alpha, 1.0 / v_max, rtol=1e-12), method
        assert s.diagnostics["slowed_segments"] == 0


@pytest.mark.parametrize("v_max,orientation", [(50.0, "travel"), (30.0, "axes")])
def test_slows_down_only_in_short_regions(FirstOrder, obj, v_max, orientation):
    sc = paper_circle(v_max, orientation=orientation)
    short = sc.region_lengths < v_max / sc.rate
    assert short.any(), "the scenario must have a region shorter than one sample's travel"
    s = FirstOrder().plan(sc, obj)
    m = sc.segment_overlaps(s.alpha.size).toarray()
    slow = s.alpha > (1.0 / v_max) * (1 + 1e-12)
    assert slow.any()
    in_short = (m[short] > 0).any(axis=0)
    assert not np.any(slow & ~in_short), "slowed down outside the short regions"
    assert _rows_hold(sc, s)
    # fully covered segments are filled before partially covered ones
    for i in np.flatnonzero(short):
        full = m[i] >= sc.length / s.alpha.size * (1 - 1e-9)
        part = (m[i] > 0) & ~full
        if np.any(slow[part]):
            assert np.allclose(s.alpha[full], 1.0 / sc.v_min)


@pytest.mark.parametrize("v_max", [10.0, 30.0, 50.0])
def test_printed_V_reading_never_slows_down(FirstOrder, obj, v_max):
    for orientation in ("travel", "axes"):
        s = FirstOrder(noise="V").plan(paper_circle(v_max, orientation=orientation), obj)
        assert np.allclose(s.alpha, 1.0 / v_max, rtol=1e-12)


def _random_scenario(rng):
    n = int(rng.integers(2, 9))
    while True:
        pos = np.sort(rng.uniform(0, 500, n))
        gaps = np.diff(np.concatenate([pos, [pos[0] + 500]]))
        if gaps.min() > 32:
            break
    return tiny_scenario(positions=pos, W=rng.uniform(0, 1, n), V=float(rng.uniform(1, 20)),
                         v_max=float(rng.uniform(10, 80)), v_min=float(rng.uniform(0.1, 2.0)),
                         along=float(rng.uniform(8, 30)), across=17.32)


def test_closed_form_equals_pulp_on_random_instances(FirstOrder, obj):
    from sensorsched_first_order.closed_form import separable
    from sensorsched_first_order.model import accumulation_model

    rng = seeded_rng(7)
    checked = slowed = 0
    for _ in range(40):
        sc = _random_scenario(rng)
        J = int(rng.choice([37, 100, 200]))
        if not separable(accumulation_model(sc, J)):
            continue
        try:
            a = FirstOrder(segments=J, method="closed-form").plan(sc, obj)
        except PlanningError:
            with pytest.raises(PlanningError):
                FirstOrder(segments=J, method="pulp").plan(sc, obj)
            continue
        for solver in ("highs", "cbc"):
            b = FirstOrder(segments=J, method="pulp", solver=solver).plan(sc, obj)
            assert abs(a.cycle_time - b.cycle_time) <= 1e-7 * a.cycle_time
            pa, pb = a.diagnostics["accumulation_peak"], b.diagnostics["accumulation_peak"]
            assert abs(pa - pb) <= 1e-7 * max(pa, 1e-12)
            assert np.allclose(a.alpha, b.alpha, rtol=1e-6, atol=1e-9)
        assert _rows_hold(sc, a)
        checked += 1
        slowed += a.diagnostics["slowed_segments"] > 0
    assert checked >= 20 and slowed >= 5, (checked, slowed)


def test_lexicographic_optimum_beats_perturbations(FirstOrder, obj):
    """No feasible random perturbation has a lower peak, or the same peak and a shorter cycle."""
    from sensorsched_first_order.model import accumulation_model

    sc = paper_circle(50.0)
    s = FirstOrder().plan(sc, obj)
    m = accumulation_model(sc, s.alpha.size)
    rng = seeded_rng(3)
    B0, T0 = s.diagnostics["accumulation_peak"], s.cycle_time
    for _ in range(300):
        a = np.clip(s.alpha + rng.normal(0, 0.02, s.alpha.size) * (rng.random(s.alpha.size) < 0.1),
                    m.a_min, m.a_max)
        T = m.seg * a.sum()
        tau = m.overlaps @ a
        if np.any(tau < m.kappa * T):
            continue
        B = np.max(m.p * (T - tau))
        assert B >= B0 * (1 - 1e-12)
        if B <= B0 * (1 + 1e-12):
            assert T >= T0 * (1 - 1e-12)


def test_shared_segments_use_pulp(FirstOrder, obj):
    sc = tiny_scenario(positions=(100.0, 134.0, 300.0), W=(0.5, 0.8, 0.3), v_max=50.0)
    with pytest.raises(PlanningError, match="closed form"):
        FirstOrder(segments=20, method="closed-form").plan(sc, obj)
    a = FirstOrder(segments=20).plan(sc, obj)
    assert a.diagnostics["lp_path"] == "pulp"
    b = FirstOrder(segments=20, solver="cbc").plan(sc, obj)
    assert abs(a.cycle_time - b.cycle_time) <= 1e-7 * a.cycle_time
    assert _rows_hold(sc, a)


def test_published_form_is_feasible_but_degenerate(FirstOrder, obj):
    sc = paper_circle(50.0)
    s = FirstOrder(form="published").plan(sc, obj)
    assert s.diagnostics["canonical"] is False and s.diagnostics["solver"] == "cbc"
    assert _rows_hold(sc, s, rtol=1e-6)  # a raw solver vertex: rows hold to the solver's tolerance
    from sensorsched_first_order.model import accumulation_model
    from sensorsched_first_order.program import solve_pulp

    _, B = solve_pulp(accumulation_model(sc, 200), form="published", solver_name="highs")
    assert B == pytest.approx(0.0, abs=1e-9)  # every feasible point is optimal


def test_bad_parameters():
    from sensorsched import SpecError
    from sensorsched._internal.registry import get_registry
    from sensorsched._internal.resolve import build_component

    with pytest.raises(SpecError, match="form"):
        build_component("scheduler", {"type": "first-order", "form": "paper"}, registry=get_registry(),
                        source="t", field="schedulers[0]")
    with pytest.raises(SpecError, match="method"):
        build_component("scheduler", {"type": "first-order", "form": "published", "method": "closed-form"},
                        registry=get_registry(), source="t", field="schedulers[0]")


# --- the fast paths give the straightforward computations' results, bit for bit -------------------------

def _reference_closed_form(model):
    """The closed form region by region with a candidate list (the implementation before the one-pass fill)."""
    from sensorsched_first_order.closed_form import TIE_TOL

    m, s = model.overlaps, model.seg
    J = m.shape[1]
    da = model.a_max - model.a_min
    fills = []
    for i in range(m.shape[0]):
        lo, hi = m.indptr[i], m.indptr[i + 1]
        cols, vals = m.indices[lo:hi], m.data[lo:hi]
        keep = vals > TIE_TOL * s
        cols, vals = cols[keep], vals[keep]
        order = np.lexsort((cols, -vals))
        cols, vals = cols[order], vals[order]
        groups, overlap, k = [], [], 0
        while k < vals.size:
            e = k + 1
            while e < vals.size and vals[k] - vals[e] <= TIE_TOL * s:
                e += 1
            groups.append(np.arange(k, e))
            overlap.append(float(vals[k:e].mean()))
            k = e
        ov = np.array(overlap)
        n = np.array([g.size for g in groups], dtype=float)
        tau = np.concatenate([[model.a_min * vals.sum()], model.a_min * vals.sum() + np.cumsum(n * ov * da)])
        base = model.a_min * s * cols.size
        fills.append((cols, groups, ov, tau, np.concatenate([[base], base + np.cumsum(n * s * da)])))
    kappa = model.kappa
    in_region = np.zeros(J, dtype=bool)
    for f in fills:
        in_region[f[0]] = True
    T_out = model.a_min * s * float(np.count_nonzero(~in_region))
    Tc = model.a_min * s * J
    cap = min((f[3][-1] / k for f, k in zip(fills, kappa, strict=True) if k > 0), default=np.inf)
    if cap < Tc * (1 - 1e-12):
        raise PlanningError("cannot meet its stability row")
    cand = np.concatenate([[Tc], *[f[3] / k for f, k in zip(fills, kappa, strict=True) if k > 0],
                           [cap] if np.isfinite(cap) else []])
    cand = np.unique(cand[(cand >= Tc) & (cand <= cap)])
    total = np.full(cand.shape, T_out)
    for f, k in zip(fills, kappa, strict=True):
        need = np.maximum(k * cand, f[3][0])
        total += np.where(need <= f[3][-1] * (1 + 1e-12), np.interp(need, f[3], f[4]), np.inf)
    g = total - cand
    if g[0] <= 1e-12 * Tc:
        T = Tc
    else:
        below = np.flatnonzero(g <= 0)
        if below.size == 0:
            raise PlanningError("cannot all be met")
        k = int(below[0])
        T = float(cand[k - 1] + (cand[k] - cand[k - 1]) * g[k - 1] / (g[k - 1] - g[k]))
    alpha = np.full(J, model.a_min)
    for (cols_f, groups, ov, tau, _), kap in zip(fills, kappa, strict=True):
        extra = max(kap * T - tau[0], 0.0)
        for grp, o in zip(groups, ov, strict=True):
            if extra <= 0:
                break
            cols = cols_f[grp]
            full = cols.size * o * da
            if extra >= full:
                alpha[cols] = model.a_max
                extra -= full
            else:
                alpha[cols] = model.a_min + extra / (cols.size * o)
                extra = 0.0
    return np.clip(alpha, model.a_min, model.a_max), fills


def _wide_random_scenario(rng):
    """Anything from one point to a dozen, regions free to overlap, speeds from hardly any range to a wide one."""
    n = int(rng.integers(1, 13))
    return tiny_scenario(positions=np.sort(rng.uniform(0, 500, n)), W=rng.uniform(0, 1, n) * (rng.random(n) < 0.9),
                         V=float(rng.uniform(1, 20)), v_max=float(rng.uniform(5, 120)),
                         v_min=float(rng.uniform(0.1, 4.0)), along=float(rng.uniform(1, 60)), across=17.32)


def test_closed_form_is_bit_identical_to_the_region_by_region_computation():
    from sensorsched_first_order.closed_form import region_fills, separable, solve_closed_form
    from sensorsched_first_order.model import accumulation_model

    rng = seeded_rng(11)
    checked = slowed = failed = 0
    for _ in range(400):
        sc = _wide_random_scenario(rng)
        for J, noise in ((int(rng.choice([7, 37, 100, 200, 333])), "W"), (200, "V")):
            model = accumulation_model(sc, J, noise)
            if not separable(model):
                continue
            try:
                want, fills = _reference_closed_form(model)
            except PlanningError as e:
                with pytest.raises(PlanningError, match=str(e)):
                    solve_closed_form(model)
                failed += 1
                continue
            got = solve_closed_form(model)
            assert got.tobytes() == want.tobytes()
            for f, (cols, groups, ov, tau, time) in zip(region_fills(model), fills, strict=True):
                assert np.array_equal(f.cols, cols) and f.overlap.tobytes() == ov.tobytes()
                assert f.tau_knots.tobytes() == tau.tobytes() and f.time_knots.tobytes() == time.tobytes()
                assert len(f.groups) == len(groups) and all(map(np.array_equal, f.groups, groups))
            checked += 1
            slowed += bool(np.any(got > model.a_min))
    assert checked >= 150 and slowed >= 40 and failed >= 3, (checked, slowed, failed)


def test_segment_groups_match_column_keys():
    from sensorsched_first_order.model import accumulation_model
    from sensorsched_first_order.program import _group_of

    rng = seeded_rng(12)
    for _ in range(100):
        model = accumulation_model(_wide_random_scenario(rng), int(rng.choice([7, 37, 200])))
        m = model.overlaps.tocsc()
        groups: dict[tuple, list[int]] = {}
        for j in range(m.shape[1]):
            lo, hi = m.indptr[j], m.indptr[j + 1]
            q = np.rint(m.data[lo:hi] / (1e-9 * model.seg)).astype(np.int64)
            groups.setdefault(tuple(zip(m.indices[lo:hi].tolist(), q.tolist(), strict=True)), []).append(j)
        member = _group_of(model)
        for g, cols in enumerate(groups.values()):
            assert np.flatnonzero(member == g).tolist() == cols


def test_direct_highs_is_bit_identical_to_pulp(monkeypatch):
    """The grouped LP handed to highspy directly gives PuLP's HiGHS result to the last bit, failures included."""
    import pulp

    from sensorsched_first_order.closed_form import separable
    from sensorsched_first_order.model import accumulation_model
    from sensorsched_first_order.program import solve_pulp

    rng = seeded_rng(13)
    solved = failed = 0
    for _ in range(150):
        sc = _wide_random_scenario(rng)
        model = accumulation_model(sc, int(rng.choice([7, 20, 37, 200])), str(rng.choice(["W", "V"])))
        if separable(model):
            continue
        results = []
        for direct in (True, False):
            try:
                alpha, B = solve_pulp(model, direct=direct)
                results.append((alpha.tobytes(), B))
            except PlanningError as e:
                results.append(str(e))
        assert results[0] == results[1]
        failed += isinstance(results[0], str)
        solved += not isinstance(results[0], str)
    assert solved >= 40 and failed >= 1, (solved, failed)
    # the direct path does not go through PuLP
    model = accumulation_model(tiny_scenario(positions=(100.0, 134.0, 300.0), W=(0.5, 0.8, 0.3), v_max=50.0), 20)
    calls = []
    original = pulp.LpProblem.solve
    monkeypatch.setattr(pulp.LpProblem, "solve", lambda self, *a, **k: calls.append(1) or original(self, *a, **k))
    solve_pulp(model)
    assert not calls
    solve_pulp(model, direct=False)
    assert len(calls) == 2
