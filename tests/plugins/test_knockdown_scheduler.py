"""The knockdown scheduler end to end: contract, guarantees (dwell, bound, tightness, Eq. 18), refusals."""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from sensorsched import PlanningError, Point, SensingInterval
from sensorsched.evaluate.simulate import WindowWarning, observation_mask, sample_instants, simulate
from sensorsched.intervals import find_overlaps
from sensorsched.lp import shared_segments
from sensorsched.profile import pad_to_whole
from sensorsched.testing import check_scheduler, tiny_scenario
from sensorsched_knockdown import Knockdown
from sensorsched_knockdown.cycle import CycleModel

ROOT = Path(__file__).resolve().parents[2]
#: hypothesis examples per property (raise KNOCKDOWN_EXAMPLES for a deeper run; 150 passed)
SETTINGS = settings(max_examples=int(os.environ.get("KNOCKDOWN_EXAMPLES", 15)), deadline=None,
                    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])


@st.composite
def scenarios(draw, n_max: int = 4, zero_w: bool = True):
    n = draw(st.integers(1, n_max))
    pos = sorted(draw(st.lists(st.floats(0.0, 499.9), min_size=n, max_size=n)))
    w = st.one_of(st.just(0.0), st.floats(0.02, 1.0)) if zero_w else st.floats(0.02, 1.0)
    W = draw(st.lists(w, min_size=n, max_size=n))
    sc = tiny_scenario(positions=pos, W=W, V=draw(st.sampled_from([1.0, 10.0, 30.0])),
                       v_max=draw(st.sampled_from([10.0, 30.0, 50.0])),
                       rate=draw(st.sampled_from([0.5, 1.0, 2.0])))
    assume(sc.single_interval)
    return sc


def _objective(name="spectral-radius"):
    from sensorsched._internal.registry import get_registry

    return get_registry().get("objective", name)()


def _runs(x: np.ndarray) -> np.ndarray:
    """Lengths of the complete runs of True in a 1-D bool array (runs touching either end dropped)."""
    p = np.diff(np.concatenate([[0], x.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(p == 1), np.flatnonzero(p == -1)
    keep = (starts > 0) & (ends < x.size)
    return (ends - starts)[keep]


def test_contract():
    check_scheduler(Knockdown())
    check_scheduler(Knockdown(lp="pulp", solver="cbc", segments=120))
    check_scheduler(Knockdown(gap="published-2019", max_depth=6))


def test_registered(registry):
    assert registry.get("scheduler", "knockdown") is Knockdown


@SETTINGS
@given(sc=scenarios(), objective=st.sampled_from(["spectral-radius", "trace", "log-det"]))
def test_every_point_gets_its_dwell_in_every_pass_for_any_phase(sc, objective):
    s = Knockdown().plan(sc, _objective(objective))
    prof, d = s.profile, s.dwell
    # time in region from the profile's own arithmetic: a half-open window of D s holds >= floor(D rate)
    for i, p in enumerate(sc.points):
        iv = p.intervals[0]
        assert prof.time_between(iv.start, iv.end) * sc.rate >= d[i]
    # and in the sampled motion: phases at, just before and just after every region start, and random
    starts = np.array([p.intervals[0].start for p in sc.points])
    theta0 = np.concatenate([starts, starts - 1e-9, starts + 1e-9, np.linspace(0, sc.length, 13)[:-1]])
    theta0 = np.mod(theta0, sc.length)
    times = sample_instants(12 * prof.cycle_time, sc.rate)
    obs = observation_mask(sc.intervals, sc.length, prof.positions(theta0, times))
    for i in range(sc.N):
        for b in range(theta0.size):
            runs = _runs(obs[b, :, i])
            assert runs.size >= 10 and runs.min() >= d[i], (i, b, runs, d[i])


@SETTINGS
@given(sc=scenarios())
def test_simulated_peaks_never_exceed_the_bound(sc):
    """From a zero initial covariance the variance stays below the stationary one, which the bound caps."""
    for name in ("spectral-radius", "trace"):
        s = Knockdown().plan(sc, _objective(name))
        T = s.cycle_time
        theta0 = np.concatenate([np.linspace(0, sc.length, 17)[:-1],
                                 [p.intervals[0].start - 1e-9 for p in sc.points]]) % sc.length
        dur = 20 * T + 10
        res = simulate(sc, s.profile, initial_positions=theta0, duration=dur, window=dur,
                       objectives=[_objective()], initial_covariance=np.zeros(sc.N))
        pb = s.point_bounds
        assert np.all(res.point_peaks <= pb * (1 + 1e-9) + 1e-12), (res.point_peaks.max(0), pb)
        bound = s.bounds.get("spectral-radius")
        assert bound == pb.max() and s.diagnostics["bounds"]["spectral-radius"] == bound
        assert s.diagnostics["bounds"]["trace"] == pytest.approx(pb.sum())


def _exact_phase(prof, iv, d, rate):
    """A start position whose first sample in [start, end) leaves exactly d samples there, or None."""
    D = prof.time_between(iv.start, iv.end)
    lo, hi = max(0.0, D - d / rate), min(1.0 / rate, D - (d - 1) / rate)
    if not hi - lo > 1e-6 / rate:
        return None
    return float(prof.theta_at(prof.time_at(iv.start) + 0.5 * (lo + hi)))


@SETTINGS
@given(sc=scenarios(zero_w=False))
def test_bound_is_tight_on_whole_cycles(sc):
    """The paper's setting (regions that do not overlap): some phase attains the bound exactly.

    (Where regions overlap, slowing for one point can give its neighbour more than its d_i samples in
    every phase, and the neighbour's own bound is then not attained.)"""
    assume(not find_overlaps(sc.intervals, sc.length))
    s = Knockdown().plan(sc, _objective())
    free = np.asarray(sc.segment_overlaps(s.profile.segments).sum(axis=0)).ravel() == 0
    assume(free.any())
    padded, _ = pad_to_whole(s.profile, sc.rate, free, 1.0 / sc.v_min)
    T = padded.cycle_time
    pb = Knockdown().point_bounds(sc, s.dwell, T)
    assert np.array_equal(pb, s.point_bounds)  # ceil(T rate) is unchanged by the padding
    top = np.flatnonzero(pb >= pb.max() * (1 - 1e-12))
    phases = {int(i): _exact_phase(padded, sc.points[i].intervals[0], int(s.dwell[i]), sc.rate) for i in top}
    reach = {i: th for i, th in phases.items() if th is not None}
    assert reach, "no phase gives the worst point exactly d_i samples"
    i, th = next(iter(reach.items()))
    # start at the bound itself, just before the first sample of a series: with the worst-case pattern the
    # variance repeats it every cycle; any better pattern would fall below it after the first cycle
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WindowWarning)
        res = simulate(sc, padded, initial_positions=[th], duration=6 * T, window=5 * T - 1.0 / sc.rate,
                       objectives=[_objective()], initial_covariance=pb.copy())
    assert res.point_peaks[0, i] == pytest.approx(pb[i], rel=1e-9)  # (other points start off their phase)


@SETTINGS
@given(sc=scenarios(), objective=st.sampled_from(["spectral-radius", "log-det"]))
def test_lp_cycle_time_is_eq18_when_regions_have_room(sc, objective):
    k = Knockdown()
    s = k.plan(sc, _objective(objective))
    ov = sc.segment_overlaps(k.segments)
    assume(not shared_segments(ov).any())
    seg = sc.length / k.segments
    full = np.asarray((ov >= seg * (1 - 1e-9)).sum(axis=1)).ravel()
    extra = np.maximum(s.dwell / sc.rate - sc.region_lengths / sc.v_max, 0)
    room = full * seg * (1 / sc.v_min - 1 / sc.v_max)
    assume(np.all(extra <= room))
    eq18 = float(CycleModel.of(sc)(s.dwell))
    assert s.cycle_time == pytest.approx(eq18, rel=1e-9)
    assert s.diagnostics["cycle_time_eq18"] == pytest.approx(eq18, rel=1e-12)


def test_coarse_segments_give_a_longer_cycle_and_the_bound_follows(registry):
    sc = tiny_scenario(positions=(60.0, 250.0), W=(1.0, 0.05), V=50.0)
    k = Knockdown(segments=10)  # 50 m segments: no region has a fully covered segment
    s = k.plan(sc, _objective())
    eq18 = s.diagnostics["cycle_time_eq18"]
    assert s.cycle_time > eq18 + 1.0
    assert s.point_bounds == pytest.approx(k.point_bounds(sc, s.dwell, s.cycle_time))
    assert s.diagnostics["samples_per_cycle"] == int(np.ceil(s.cycle_time * sc.rate))
    assert s.bounds.get("spectral-radius") > k.point_bounds(sc, s.dwell, eq18).max()


def test_diagnostics(registry):
    s = Knockdown().plan(tiny_scenario(), _objective("trace"))
    d = s.diagnostics
    assert d["dwell"] == s.dwell.tolist() and d["cycle_time"] == s.cycle_time
    assert d["lp"] == "closed-form" and d["solver"] is None
    assert set(d["bounds"]) == {"spectral-radius", "trace", "log-det"}
    assert d["bounds"]["log-det"] == pytest.approx(np.log(s.point_bounds).sum())
    assert d["greedy"]["rule"] == "decrease" and d["greedy"]["stopped"] in ("proved", "path-end")
    json.dumps(d)
    d2 = Knockdown(lp="pulp", solver="cbc").plan(tiny_scenario(), _objective("trace")).diagnostics
    assert d2["lp"] == "pulp" and d2["solver"] == "cbc"


def test_overlapping_regions_use_pulp_and_keep_the_guarantees(registry):
    sc = tiny_scenario(positions=(100.0, 115.0, 300.0), W=(0.9, 0.6, 0.3))
    s = Knockdown().plan(sc, _objective())
    assert s.diagnostics["lp"] == "pulp" and s.diagnostics["solver"] == "highs"
    res = simulate(sc, s.profile, initial_positions=np.linspace(0, 500, 9)[:-1], duration=30 * s.cycle_time,
                   window=30 * s.cycle_time, objectives=[_objective()], initial_covariance=np.zeros(3))
    assert np.all(res.point_peaks <= s.point_bounds * (1 + 1e-9))


def test_full_W_reports_diagonal_bounds_only(registry):
    sc0 = tiny_scenario(positions=(40.0, 200.0), W=(0.5, 0.5))
    W = np.array([[0.5, 0.2], [0.2, 0.5]])
    sc = sc0.replace(points=sc0.points, W=W)
    s = Knockdown().plan(sc, _objective())
    assert s.bounds.get("spectral-radius") is None and s.diagnostics["bounds"] == {} and s.point_bounds.shape == (2,)
    res = simulate(sc, s.profile, initial_positions=[0.0, 7.0], duration=40 * s.cycle_time,
                   window=40 * s.cycle_time, objectives=[_objective()], initial_covariance=np.zeros(2))
    assert np.all(res.point_peaks <= s.point_bounds * (1 + 1e-9))  # diagonal entries stay bounded


def test_refuses_points_with_several_or_no_intervals(registry):
    sc0 = tiny_scenario(positions=(40.0, 200.0), W=(0.5, 0.5))
    p = sc0.points[1]
    two = Point(p.xy, p.position, (SensingInterval(190.0, 195.0), SensingInterval(205.0, 210.0)), p.V)
    sc = sc0.replace(points=(sc0.points[0], two))
    with pytest.raises(PlanningError, match="point 1 has 2 sensing intervals"):
        Knockdown().plan(sc, _objective())
    none = Point(p.xy, p.position, (), p.V)
    sc = sc0.replace(points=(sc0.points[0], none))
    with pytest.raises(PlanningError, match="point 1 is never inside the footprint"):
        Knockdown().plan(sc, _objective())


def test_refuses_regions_shorter_than_a_sample_at_v_min(registry):
    sc = tiny_scenario(positions=(40.0, 200.0), W=(0.5, 0.5), v_min=29.0, v_max=30.0, rate=0.5)
    with pytest.raises(PlanningError, match="point 0 cannot get one observation per cycle"):
        Knockdown().plan(sc, _objective())


def test_parameters_are_validated(registry):
    from sensorsched import ParameterError, SpecError
    from sensorsched._internal.resolve import build_component

    with pytest.raises(ParameterError, match="max_depth"):
        Knockdown(max_depth=0)
    with pytest.raises(SpecError, match="schedulers\\[0\\].gap"):
        build_component("scheduler", {"type": "knockdown", "gap": "published-2020"}, registry=registry,
                        source="spec", field="schedulers[0]")
    k = build_component("scheduler", {"type": "knockdown", "max_depth": 6, "lp": "pulp", "solver": "cbc"},
                        registry=registry, source="spec", field="schedulers[0]")
    assert k == Knockdown(max_depth=6, lp="pulp", solver="cbc")


def test_example_spec_runs_next_to_constant(tmp_path, capsys):
    from sensorsched._internal.cli import main

    assert main(["run", str(ROOT / "specs/examples/knockdown.yaml"), "--out", str(tmp_path / "out"),
                 "--executor", "serial", "--trials", "2", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "knockdown" in out and "constant" in out
    rec = json.loads((tmp_path / "out" / "trials.jsonl").read_text().splitlines()[0])
    kd = next(s for s in rec["schedules"] if s["scheduler"] == "knockdown")
    assert kd["bound"] is not None and len(kd["dwell"]) == 6


def test_nominal_bound_script_runs():
    """docs/scripts/nominal_bound.py (the investigation in docs/knockdown.md) keeps working."""
    import subprocess
    import sys

    r = subprocess.run([sys.executable, str(ROOT / "docs/scripts/nominal_bound.py"), "--quick", "--trials", "3"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "nominal, corrected bound" in r.stdout and "24.06" in r.stdout
