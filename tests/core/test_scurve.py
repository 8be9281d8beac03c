"""S-curves: the jerk limiter keeps every limit and never outruns the a_max envelope, its law re-flies
exactly (against numerical integration and an independent dense loop over the record), padding only slows
the stretches outside every region, and a run with turns, jerk and faults re-computes from trials.jsonl."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

import sensorsched
from sensorsched._internal.spec import parse_spec
from sensorsched._internal.verify import verify_directory
from sensorsched.errors import ResultsError
from sensorsched.faults import warp
from sensorsched.profile import VelocityProfile
from sensorsched.record import encode, parse_record
from sensorsched.scurve import SCurve, as_scurve, jerk_limit, transfer_distance
from sensorsched.trajectory import limit, limit_caps, pad_trajectory

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _dense_loop import check_run  # noqa: E402


def _random_caps(rng):
    M, L = int(rng.integers(1, 50)), float(rng.uniform(40.0, 3000.0))
    breaks = np.concatenate([[0.0], np.sort(rng.uniform(0.0, L, M - 1)), [L]])
    if M > 2 and rng.random() < 0.5:
        breaks[2] = breaks[1]  # a corner
    caps = rng.uniform(0.2, 30.0, M)
    caps[rng.random(M) < 0.2] = np.inf
    if not np.any(np.isfinite(caps)):
        caps[0] = 5.0
    return breaks, caps, L


@settings(max_examples=120, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.05, 10.0), st.floats(0.05, 20.0))
def test_jerk_limit_keeps_every_limit_and_never_outruns_the_a_max_envelope(seed, a_max, j_max):
    """Random caps (corners, stretches without a cap): |a| <= a_max, |jerk| <= j_max, speed and acceleration
    continuous, below every cap, and at no position faster than the a_max envelope of the same caps (so no
    stretch is crossed faster than by the a_max trajectory, and never faster than the plan)."""
    breaks, caps, L = _random_caps(np.random.default_rng(seed))
    env = limit_caps(breaks, caps, a_max, L)
    s = jerk_limit(breaks, caps, a_max, j_max, L)
    assert s.within(float(np.min(caps)), np.inf, a_max, j_max=j_max, caps=(breaks, caps)) is None
    x = np.unique(np.concatenate([np.linspace(0.0, L, 4001)[:-1], s.theta[:-1], env.theta[:-1]]))
    assert np.all(s.speed_at(x) <= env.speed_at(x) * (1 + 1e-9))
    assert s.cycle_time >= env.cycle_time * (1 - 1e-12)
    for lo, hi in np.sort(np.random.default_rng(seed + 1).uniform(0.0, L, (5, 2)), axis=1):
        assert s.time_between(lo, hi) >= env.time_between(lo, hi) * (1 - 1e-9) - 1e-9


def test_one_speed_change_is_the_closed_form_s_curve():
    """A long stretch at 20 m/s and one at 5 m/s: the lap is the two plateaus and the two S-curve transfers
    (both inside the fast stretch), each taking dv / a + a / j seconds over (v1 + v2) / 2 (dv / a + a / j)
    metres (trapezoidal acceleration), or 2 sqrt(dv / j) over (v1 + v2) sqrt(dv / j) (triangular)."""
    L, a, j = 1600.0, 1.0, 0.5
    s = jerk_limit([0.0, 1000.0, L], [20.0, 5.0], a, j, L)
    d = 0.5 * 25.0 * (15.0 / a + a / j)
    t = 15.0 / a + a / j
    assert d == pytest.approx(float(transfer_distance(20.0, 5.0, a, j)), rel=1e-15)
    assert s.cycle_time == pytest.approx((1000.0 - 2 * d) / 20.0 + 2 * t + 600.0 / 5.0, rel=1e-13)
    assert float(np.max(np.abs(s.acc))) == pytest.approx(a, rel=1e-15)
    assert float(np.max(np.abs(s.jerk))) == pytest.approx(j, rel=1e-15)
    s = jerk_limit([0.0, 1000.0, L], [6.0, 5.5], a, j, L)  # a change below a^2 / j never reaches a_max
    d, t = 11.5 * np.sqrt(0.5 / j), 2 * np.sqrt(0.5 / j)
    assert s.cycle_time == pytest.approx((1000.0 - 2 * d) / 6.0 + 2 * t + 600.0 / 5.5, rel=1e-13)
    assert float(np.max(np.abs(s.acc))) == pytest.approx(np.sqrt(0.5 * j), rel=1e-13)


def test_the_law_re_flies_exactly():
    """theta(t) of the knots against integrating the jerk ODE (x''' = jerk_k) from knot 0 with scipy, and
    time_at against theta_at."""
    rng = np.random.default_rng(7)
    prof = VelocityProfile(1.0 / np.where(rng.random(60) < 0.3, rng.uniform(2, 25, 60), 25.0), 600.0)
    s = jerk_limit(*_plan(prof), 1.5, 2.0, 600.0)

    def rhs(t, y):
        k = min(max(int(np.searchsorted(s.times, t, side="right")) - 1, 0), s.times.size - 2)
        return [y[1], y[2], s.jerk[k]]

    t = np.sort(rng.uniform(0, s.cycle_time, 50))
    sol = integrate.solve_ivp(rhs, (0.0, s.cycle_time), [0.0, s.v[0], s.acc[0]], t_eval=t, rtol=1e-12, atol=1e-12,
                              max_step=0.05)
    assert np.allclose(sol.y[0], s.theta_at(t), rtol=0, atol=1e-6)
    assert np.allclose(s.time_at(s.theta_at(t)), t, rtol=0, atol=1e-9 * s.cycle_time)
    # the record's form reads back to the same motion, and as_scurve of knots is the same motion
    back = SCurve.from_record(json.loads(json.dumps(s.describe())), 600.0)
    assert np.array_equal(back.theta_at(t), s.theta_at(t)) and back.source is not None
    traj = limit(prof, 1.5)
    assert np.allclose(as_scurve(traj).theta_at(t), traj.theta_at(t), rtol=0, atol=1e-9)


def _plan(prof: VelocityProfile):
    b = np.arange(prof.segments + 1) * prof.segment_length
    b[-1] = prof.length
    return b, 1.0 / prof.alpha


@pytest.mark.parametrize("seed", range(6))
def test_padding_keeps_the_limits_and_dips_only_outside_every_region(seed):
    rng = np.random.default_rng(seed)
    L = 800.0
    prof = VelocityProfile(1.0 / np.where(rng.random(80) < 0.3, rng.uniform(2, 25, 80), 25.0), L)
    s = jerk_limit(*_plan(prof), 1.0, 1.5, L)
    free = [(50.0, 210.0), (400.0, 520.0)]
    out, did = pad_trajectory(s, 1.0, free, 0.1, 1.0)
    assert did and abs(out.cycle_time - np.ceil(s.cycle_time)) <= 1e-9 * out.cycle_time
    assert out.within(0.1, 25.0, 1.0, j_max=1.5, caps=_plan(prof)) is None
    x = np.linspace(0.0, L, 8001)[:-1]
    # never faster than the a_max trajectory of the plan, so no region is crossed faster than planned
    assert np.all(out.speed_at(x) <= limit_caps(*_plan(prof), 1.0, L).speed_at(x) * (1 + 1e-9))
    if s._dip_to(np.ceil(s.cycle_time) - s.cycle_time, free, 0.1) is not None:
        # the cruises on the free stretches held it: nothing else changed, nothing is faster than before
        inside = ((x > 50) & (x < 210)) | ((x > 400) & (x < 520))
        assert np.allclose(out.speed_at(x[~inside]), s.speed_at(x[~inside]), rtol=1e-9, atol=0)
        assert np.all(out.speed_at(x) <= s.speed_at(x) * (1 + 1e-9))
    # the recorded form (knots and the caps it was made below) pads to the very same S-curve
    again, _ = pad_trajectory(SCurve.from_record(json.loads(json.dumps(s.describe())), L), 1.0, free, 0.1, 1.0)
    assert np.array_equal(again.knots(), out.knots())


def test_a_realised_run_is_the_commanded_law_with_time_scaled():
    prof = VelocityProfile(np.full(40, 1 / 20.0), 400.0)
    prof = VelocityProfile(np.where(np.arange(40) % 10 < 3, 1 / 4.0, 1 / 20.0), 400.0)
    s = jerk_limit(*_plan(prof), 1.0, 2.0, 400.0)
    run = warp(s, 33.0, np.ones(300), 1.0)
    t = np.linspace(0, 299.5, 600)
    start = float(s.time_at(33.0))
    laps, rest = np.divmod(start + t, s.cycle_time)
    want = laps * 400.0 + s.theta_at(rest) - 33.0
    assert np.allclose(run.theta_at(t), want, rtol=0, atol=1e-8)
    f = np.where(np.arange(300) < 100, 1.0, 0.9)  # 10 % slower after 100 s: the commanded clock runs slower
    slow = warp(s, 33.0, f, 1.0)
    tau = np.where(t < 100, t, 100 + 0.9 * (t - 100))
    laps, rest = np.divmod(start + tau, s.cycle_time)
    assert np.allclose(slow.theta_at(t), laps * 400.0 + s.theta_at(rest) - 33.0, rtol=0, atol=1e-8)


@pytest.mark.slow
def test_a_run_with_turns_jerk_and_faults_re_computes_from_the_record(tmp_path):
    """Every time-domain row of a run with turn caps, S-curves and speed faults agrees with an independent
    dense loop over trials.jsonl to 1e-9 (tests/_dense_loop.py, which flies the recorded knots by their
    law); verify re-computes every row, and fails a hand-edited S-curve."""
    raw = {
        "name": "jerk", "seed": 5, "trials": 2,
        "scenario": {"path": {"type": "polygon", "waypoints": [[0, 0], [220, 0], [220, 110], [0, 110]]},
                     "footprint": {"type": "camera-rectangle", "along": 30.0, "across": 17.32},
                     "points": {"count": 3, "sampler": "sequential"}, "sensor": {"rate": 1.0, "V": 10.0},
                     "vehicle": {"v_min": 0.2, "v_max": 20.0, "a_max": 1.0, "a_lat": 2.0, "j_max": 0.8}},
        "schedulers": [{"type": "constant", "segments": 60}, {"type": "knockdown", "segments": 60}],
        "objectives": ["spectral-radius"],
        "evaluation": {"method": ["simulate", "exact"], "duration": 800.0, "window": 250.0,
                       "initial_positions": [0.0, 40.0], "repeats": 2,
                       "faults": [{"type": "dropout", "p": 0.0}, {"type": "speed-error", "gust": 0.1,
                                                                  "correlation_time": 30.0, "hold": 10.0}]},
    }
    out = tmp_path / "run"
    sensorsched.run(parse_spec(raw), out=out, executor="serial", progress=False)
    recs = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    assert all("scurve" in s and "trajectory" not in s for r in recs for s in r["schedules"])
    assert any("scurve" in u for r in recs for u in r.get("runs", []))
    assert check_run(out) > 0
    checked, bad = verify_directory(out)
    assert checked and not bad, bad
    knots = recs[0]["schedules"][1]["scurve"]["knots"]
    knots[3][4] *= 3.0  # triple the jerk of one piece: the knots no longer continue one another
    lines = (out / "trials.jsonl").read_text().splitlines()
    lines[0] = encode(recs[0])
    (out / "trials.jsonl").write_text("\n".join(lines) + "\n")
    # refused where any reader reads it (verify included): one line naming the line and the key
    with pytest.raises(ResultsError, match=r"trials\.jsonl:1: schedules\[1\]\.scurve: S-curve knot 4"):
        verify_directory(out)
    with pytest.raises(ResultsError, match=r"^t\.jsonl:1: schedules\[1\]\.scurve: S-curve knot 4 does not continue"):
        parse_record(encode(recs[0]), "t.jsonl:1")
    recs[0]["schedules"][1]["scurve"]["knots"][3][4] /= 3.0
    recs[0]["schedules"][1]["scurve"]["knots"][2][2] = -1.0
    with pytest.raises(ResultsError, match=r"schedules\[1\]\.scurve: S-curve knots must be finite with positive"):
        parse_record(encode(recs[0]), "t.jsonl:1")
