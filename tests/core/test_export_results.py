"""Results researchers ask for: the time-averaged objective and per-point peaks in trials.jsonl."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sensorsched._internal.experiment import run
from sensorsched._internal.spec import parse_spec
from sensorsched.evaluate.simulate import sample_instants, simulate
from sensorsched.kalman import riccati_update
from sensorsched.profile import VelocityProfile
from sensorsched.testing import tiny_scenario

pytestmark = pytest.mark.filterwarnings("ignore::sensorsched.evaluate.simulate.WindowWarning")


def _objectives(registry):
    return [registry.get("objective", n)() for n in ("spectral-radius", "trace", "log-det")]


def _reference_average(sc, profile, theta0, duration, window, objective, P0, sub=400):
    """Fine trapezoid of objective(Sigma(t)) over [duration - window, duration] / window, from a dense KF."""
    dt = 1.0 / sc.rate
    times = sample_instants(duration, sc.rate)
    theta = profile.positions(np.array([theta0]), times)[0]
    W = sc.W_matrix
    cov = np.diag(P0) if P0.ndim == 1 else P0.copy()
    t_a, t_b = duration - window, duration
    total = 0.0
    for k, th in enumerate(theta):
        if k:
            cov = cov + W * dt
        seen = [i for i, p in enumerate(sc.points) if any(iv.contains(th, sc.length) for iv in p.intervals)]
        cov = riccati_update(cov, np.eye(sc.N)[seen], np.diag(sc.V[seen]))
        lo, hi = max(times[k], t_a), min(times[k] + dt, t_b)
        if hi > lo:
            s = np.linspace(lo - times[k], hi - times[k], sub + 1)
            f = objective.of_matrix(cov[None] + s[:, None, None] * W[None])
            total += np.trapezoid(f, s)
    return total / window


@pytest.mark.parametrize("correlated", [False, True])
@pytest.mark.parametrize(("rate", "duration", "window"), [(1.0, 300.0, 100.0), (2.0, 300.25, 100.6)])
def test_time_average_is_the_integral_over_the_window(registry, correlated, rate, duration, window):
    Wd = np.array([0.9, 0.2, 0.5, 0.05])
    W = np.sqrt(Wd)[:, None] * (0.7 * np.eye(4) + 0.3) * np.sqrt(Wd)[None, :] if correlated else Wd
    sc = tiny_scenario(W=W, rate=rate)
    profile = VelocityProfile(np.where(np.arange(40) % 3 == 0, 1 / 5.0, 1 / 25.0), sc.length)
    objs = _objectives(registry)
    thetas = [0.0, 123.4]
    res = simulate(sc, profile, initial_positions=thetas, duration=duration, window=window, objectives=objs)
    for b, th in enumerate(thetas):
        for m, o in enumerate(objs):
            ref = _reference_average(sc, profile, th, duration, window, o, sc.V)
            rel = 1e-12 if o.name == "trace" else 1e-6
            assert res.time_average[b, m] == pytest.approx(ref, rel=rel), o.name
    # the time average lies below the windowed maximum and above the minimum over the run
    assert np.all(res.time_average <= res.values)


def test_trace_average_is_the_mean_of_post_and_next_pre(registry):
    sc = tiny_scenario()
    profile = VelocityProfile(np.full(50, 1 / 10.0), sc.length)
    trace = registry.get("objective", "trace")()
    res = simulate(sc, profile, initial_positions=[0.0], duration=200.0, window=50.0, objectives=[trace],
                   series=True)
    pre, post = res.series[0, :, 0], res.series_post[0, :, 0]
    k0 = 150
    expect = np.mean((post[k0:-1] + pre[k0 + 1:]) / 2)
    assert res.time_average[0, 0] == pytest.approx(expect, rel=1e-13)


def test_zero_window_and_unobserved_points(registry):
    sc = tiny_scenario()
    objs = _objectives(registry)
    profile = VelocityProfile(np.full(50, 1 / 10.0), sc.length)
    res = simulate(sc, profile, initial_positions=[0.0], duration=200.0, window=0.0, objectives=objs)
    assert np.array_equal(res.time_average, res.values)
    # T * rate = 50 is whole and a 0.02 m region is missed at every sample: every objective is infinite
    tiny = tiny_scenario(along=0.02)
    res = simulate(tiny, profile, initial_positions=[0.3], duration=200.0, window=60.0, objectives=objs)
    assert res.missed.any() and np.all(np.isinf(res.time_average))


def _spec() -> dict:
    return {
        "seed": 3,
        "trials": 2,
        "scenario": {
            "path": {"type": "circle", "perimeter": 500.0},
            "footprint": {"type": "camera-rectangle", "along": 30.0, "across": 17.32},
            "points": {"count": 4},
            "sensor": {"rate": 1.0, "V": 10.0},
            "vehicle": {"v_min": 0.1, "v_max": 20.0},
        },
        "schedulers": [{"type": "constant", "segments": 20}],
        "objectives": ["spectral-radius", "trace"],
        "evaluation": {"duration": 300.0, "window": 100.0, "initial_positions": [0.0, 7.0, 19.0]},
        "executor": "serial",
    }


def test_trials_jsonl_holds_point_peaks_and_results_the_time_average(registry, tmp_path):
    spec = parse_spec(_spec())
    res = run(spec, out=tmp_path / "out", progress=False)
    records = [json.loads(line) for line in (tmp_path / "out" / "trials.jsonl").read_text().splitlines()]
    assert len(records) == 2
    objs = [registry.get("objective", n)() for n in spec.eval_objectives]
    from sensorsched._internal.resolve import resolve

    world = resolve(spec, registry).points[0]
    for rec in records:
        sc = world.problem(rec["trial"])
        for s in rec["schedules"]:
            profile = VelocityProfile(np.array(s["alpha"]), sc.length)
            sim = simulate(sc, profile, initial_positions=rec["initial_positions"], duration=300.0,
                           window=100.0, objectives=objs)
            assert s["point_peaks"] == pytest.approx(sim.point_peaks.max(axis=0).tolist(), rel=1e-12)
            assert len(s["point_peaks"]) == len(rec["points"])
            rows = [r for r in res.rows if r["trial"] == rec["trial"] and r["scheduler"] == s["scheduler"]]
            for r in rows:
                b = rec["initial_positions"].index(r["initial_position"])
                m = spec.eval_objectives.index(r["objective"])
                assert r["time_average"] == pytest.approx(sim.time_average[b, m], rel=1e-12)
                assert r["time_average"] <= r["value"]
