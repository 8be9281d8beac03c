"""The closed-form, vectorised trajectory arithmetic against the per-knot loops of 9e46ddd, kept in
benchmarks/trajectory_reference.py: the limiter and the speed caps give the same trajectories to 1e-12;
the padding solves the same equation exactly, where the old bisection stopped anywhere within
is_whole's tolerance (1e-9), so the padded cycle times are compared to that tolerance and the new cap
is checked as a root of the reference's own cap_speed. Random plans and limits, and every call the
example specs that fly trajectories make (acceleration.yaml, geo-route.yaml)."""

from __future__ import annotations

import importlib
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sensorsched
from sensorsched.profile import WHOLE_TOL, VelocityProfile
from sensorsched.trajectory import (
    Trajectory,
    cap_speed,
    capped_cycle_time,
    free_stretches,
    limit,
    limit_caps,
    min_caps,
    pad_cap,
    pad_trajectory,
    plan_caps,
    slow_to,
)

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import trajectory_reference as ref  # noqa: E402

TIGHT = 1e-12


def _difference(a: Trajectory, b: Trajectory) -> float:
    """The largest relative difference of two trajectories as functions of theta: speed and time at every
    knot of either and midway between them (v^2 is linear between consecutive points of that union, so
    this bounds the difference everywhere), and the cycle time."""
    assert a.length == b.length
    x = np.unique(np.concatenate([a.theta, b.theta]))
    x = np.unique(np.concatenate([x, 0.5 * (x[1:] + x[:-1])]))[:-1]
    va, vb = a.speed_at(x), b.speed_at(x)
    dv = np.max(np.abs(va - vb) / va)
    dt = np.max(np.abs(a.time_at(x) - b.time_at(x))) / a.cycle_time
    return float(max(dv, dt, abs(a.cycle_time - b.cycle_time) / a.cycle_time))


def _profile(seed: int, J: int | None = None) -> tuple[VelocityProfile, np.random.Generator]:
    rng = np.random.default_rng(seed)
    J = J or int(rng.integers(1, 120))
    L = float(rng.uniform(40.0, 5000.0))
    speed = np.where(rng.random(J) < 0.3, rng.uniform(0.1, 30.0, J), 30.0)
    return VelocityProfile(1.0 / speed, L), rng


def _free(rng: np.random.Generator, L: float) -> list[tuple[float, float]]:
    k = int(rng.integers(1, 7))
    x = np.sort(rng.uniform(0.0, L, 2 * k))
    out = [(float(x[2 * i]), float(x[2 * i + 1])) for i in range(k)]
    if rng.random() < 0.2:
        out[0] = (0.0, out[0][1])  # a stretch from the start of the loop
    if rng.random() < 0.2:
        out[-1] = (out[-1][0], L)  # and one to its end
    return out


# --- the limiter -----------------------------------------------------------------------------------------
@settings(max_examples=80, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.05, 20.0))
def test_limit_equals_the_reference(seed, a_max):
    prof, _ = _profile(seed)
    new, old = limit(prof, a_max), ref.limit(prof, a_max)
    assert new.theta.size == old.theta.size
    assert np.allclose(new.theta, old.theta, rtol=0, atol=TIGHT * prof.length)
    assert np.allclose(new.v, old.v, rtol=TIGHT, atol=0)


def _envelope(x: np.ndarray, breaks: np.ndarray, caps: np.ndarray, a_max: float, L: float) -> np.ndarray:
    """min over stretches of cap^2 + 2 a dist(x, stretch), every stretch against every point (M x P)."""
    a, b = breaks[:-1, None], breaks[1:, None]
    inside = (x[None, :] >= a) & (x[None, :] <= b)
    d = np.minimum(np.mod(a - x[None, :], L), np.mod(x[None, :] - b, L))
    d = np.where(inside, 0.0, d)
    return np.min(caps[:, None] ** 2 + 2.0 * a_max * d, axis=0)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.05, 20.0))
def test_limit_caps_is_the_time_optimal_envelope_below_any_caps(seed, a_max):
    rng = np.random.default_rng(seed)
    M, L = int(rng.integers(1, 60)), float(rng.uniform(40.0, 3000.0))
    breaks = np.concatenate([[0.0], np.sort(rng.uniform(0.0, L, M - 1)), [L]])
    if M > 2 and rng.random() < 0.3:
        breaks[2] = breaks[1]  # a stretch of length 0
    caps = rng.uniform(0.2, 30.0, M)
    caps[rng.random(M) < 0.2] = np.inf  # no cap there
    if not np.any(np.isfinite(caps)):
        caps[0] = 5.0
    traj = limit_caps(breaks, caps, a_max, L)
    assert traj.within(float(np.min(caps)), np.inf, a_max, rtol=1e-9) is None
    x = np.unique(np.concatenate([traj.theta, rng.uniform(0, L, 400)]))[:-1]
    # a stretch of length 0 caps the speed at its one position (a corner), every other at every position
    want = _envelope(x, breaks, caps, a_max, L)
    assert np.allclose(traj.speed_at(x) ** 2, want, rtol=1e-10, atol=0)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.05, 20.0))
def test_limit_caps_of_a_plan_is_limit(seed, a_max):
    prof, _ = _profile(seed)
    # the two build the same knots in a different order of operations: times summed over hundreds of knots
    # differ by a few ulps each (1.1e-12 relative seen at seed 1048575, a_max 7)
    assert _difference(limit_caps(*plan_caps(prof), a_max, prof.length), limit(prof, a_max)) <= 10 * TIGHT


def test_min_caps_is_the_pointwise_minimum(rng):
    L = 100.0
    b1, c1 = np.array([0.0, 30.0, 70.0, L]), np.array([5.0, 2.0, np.inf])
    b2, c2 = np.array([0.0, 50.0, L]), np.array([3.0, 4.0])
    b, c = min_caps((b1, c1), (b2, c2))
    assert b.tolist() == [0.0, 30.0, 50.0, 70.0, L] and c.tolist() == [3.0, 2.0, 2.0, 4.0]
    x = rng.uniform(0, L, 200)
    at = lambda bk, ck: ck[np.searchsorted(bk, x, side="right") - 1]  # noqa: E731
    assert np.array_equal(at(b, c), np.minimum(at(b1, c1), at(b2, c2)))
    with pytest.raises(ValueError, match="breakpoints"):
        limit_caps([0.0, 60.0, 50.0, L], [1.0, 2.0, 3.0], 1.0, L)
    with pytest.raises(ValueError, match="caps"):
        limit_caps([0.0, L], [np.inf], 1.0, L)
    with pytest.raises(ValueError, match="a_max"):
        limit_caps([0.0, L], [1.0], 0.0, L)


# --- speed caps ------------------------------------------------------------------------------------------
@settings(max_examples=80, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.05, 20.0), st.floats(0.1, 30.0), st.booleans())
def test_cap_speed_equals_the_reference(seed, a_max, cap, limited):
    prof, rng = _profile(seed)
    free = _free(rng, prof.length)
    traj = limit(prof, a_max) if limited else Trajectory.from_profile(prof)
    a = a_max if limited else None
    new = cap_speed(traj, free, cap, a)
    assert _difference(new, ref.cap_speed(traj, free, cap, a)) <= TIGHT
    caps = np.array([cap, 0.5 * cap, 2 * cap])
    T = capped_cycle_time(traj, free, caps, a)
    assert T[0] == pytest.approx(new.cycle_time, rel=1e-13)
    assert T.tolist() == pytest.approx([cap_speed(traj, free, c, a).cycle_time for c in caps], rel=1e-13)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_free_stretches_equal_the_reference(seed):
    rng = np.random.default_rng(seed)
    L = 500.0
    ivs = [[(float(a), float(a + w)) for a, w in zip(rng.uniform(0, L, 3), rng.uniform(0, 80, 3), strict=True)
            if a + w <= L] for _ in range(int(rng.integers(0, 6)))]
    assert free_stretches(ivs, L) == ref.free_stretches(ivs, L)


# --- padding ---------------------------------------------------------------------------------------------
def _check_pad(traj: Trajectory, target: float, free, v_min: float, a_max: float | None,
               rate: float | None) -> tuple[float, float]:
    """Pad with both; the new one hits the target to a few ulp, is the reference's own cap_speed at the
    cap it found (the exact root of the same equation) and never faster than ``traj``; the reference lands
    within its tolerance. Returns (|T_new - T_ref| / T, |T_new - target| / target)."""
    try:
        old = ref.slow_to(traj, target, free, v_min, a_max, rate)
    except ValueError as e:
        with pytest.raises(ValueError) as got:
            slow_to(traj, target, free, v_min, a_max, rate)
        assert str(got.value) == str(e)
        return 0.0, 0.0
    new = slow_to(traj, target, free, v_min, a_max, rate)
    miss = abs(new.cycle_time - target) / target
    assert miss <= 1e-13
    assert abs(old.cycle_time - target) / target <= (WHOLE_TOL if rate else 1e-12) * (1 + 1e-6)
    c = pad_cap(traj, target, free, v_min, a_max)
    assert v_min * (1 - 1e-15) <= c <= float(np.max(traj.v)) * (1 + 1e-15)
    exact = ref.cap_speed(traj, free, c, a_max)
    assert _difference(new, exact) <= TIGHT
    assert abs(exact.cycle_time - target) / target <= 1e-13
    x = np.unique(np.concatenate([traj.theta, new.theta]))
    x = np.unique(np.concatenate([x, 0.5 * (x[1:] + x[:-1])]))[:-1]
    assert np.all(new.speed_at(x) <= traj.speed_at(x) * (1 + 1e-12))
    return abs(new.cycle_time - old.cycle_time) / target, miss


@pytest.mark.slow
@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.05, 20.0), st.sampled_from([0.5, 1.0, 2.0, 10.0]), st.booleans())
def test_pad_trajectory_solves_the_reference_equation(seed, a_max, rate, limited):
    prof, rng = _profile(seed)
    free = _free(rng, prof.length)
    traj = limit(prof, a_max) if limited else Trajectory.from_profile(prof)
    a = a_max if limited else None
    try:
        old, did_old = ref.pad_trajectory(traj, rate, free, 0.1, a)
    except ValueError as e:
        with pytest.raises(ValueError) as got:
            pad_trajectory(traj, rate, free, 0.1, a)
        assert str(got.value) == str(e)
        return
    new, did = pad_trajectory(traj, rate, free, 0.1, a)
    assert did == did_old
    if not did:
        assert new is traj
        return
    n = new.cycle_time * rate
    assert abs(n - round(n)) <= 1e-13 * n  # whole to a few ulp, far inside is_whole's 1e-9
    assert round(n) == round(old.cycle_time * rate)
    diff, _ = _check_pad(traj, round(n) / rate, free, 0.1, a, rate)
    assert diff <= 2 * WHOLE_TOL


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.05, 20.0), st.floats(1e-6, 0.5), st.booleans())
def test_slow_to_any_target(seed, a_max, extra, with_rate):
    prof, rng = _profile(seed)
    free = _free(rng, prof.length)
    traj = limit(prof, a_max)
    rate = 1.0 if with_rate else None
    target = traj.cycle_time * (1 + extra)
    if rate:
        target = float(np.ceil(target * rate)) / rate
    _check_pad(traj, target, free, 0.1, a_max, rate)


def test_slow_to_errors_as_the_reference():
    prof = VelocityProfile(np.full(50, 1 / 20.0), 500.0)
    traj = limit(prof, 2.0)
    free = [(100.0, 110.0)]
    target = traj.cycle_time + 200.0  # 10 m at v_min = 0.1 hold 100 s at most
    for fn in (slow_to, ref.slow_to):
        with pytest.raises(ValueError, match="at v_min do not hold the extra time"):
            fn(traj, target, free, 0.1, 2.0, 1.0)
    with pytest.raises(ValueError, match="at v_min do not hold the extra time"):
        slow_to(traj, target, [], 0.1, 2.0, 1.0)
    assert slow_to(traj, traj.cycle_time, free, 0.1, 2.0) is traj
    # just inside: the whole free stretch at v_min
    edge = ref.cap_speed(traj, free, 0.1, 2.0).cycle_time
    assert slow_to(traj, edge, free, 0.1, 2.0).cycle_time == pytest.approx(edge, rel=1e-13)


# --- every call of the example specs that fly trajectories -------------------------------------------------
# every scheduler and the core fly a plan through sensorsched.flying.fly, which calls limit
CALLERS = {"sensorsched.flying": ["limit"], "sensorsched_knockdown.scheduler": ["slow_to"],
           "sensorsched_coordinated.flights": ["slow_to"], "sensorsched_periodic.flight": ["pad_trajectory"],
           "sensorsched.evaluate.periodic.phases": ["pad_trajectory"]}


def _spec_calls(monkeypatch, tmp_path, name: str, trials: int) -> dict[str, list]:
    """Run ``name`` serially with every call of the trajectory functions recorded."""
    calls: dict[str, list] = {"limit": [], "slow_to": [], "pad_trajectory": []}

    def spy(fn_name, fn):
        def wrapped(*a, **k):
            calls[fn_name].append((a, k))
            return fn(*a, **k)
        return wrapped

    for mod_name, names in CALLERS.items():
        mod = importlib.import_module(mod_name)
        for n in names:
            monkeypatch.setattr(mod, n, spy(n, getattr(mod, n)))
    spec = sensorsched.load_spec(ROOT / f"specs/examples/{name}.yaml", trials=trials)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the spec's own notes (short windows), not this test's subject
        sensorsched.run(spec, out=tmp_path / name, executor="serial", progress=False)
    return calls


def _check_calls(calls: dict[str, list], every: int) -> int:
    for (prof, a_max), _ in calls["limit"]:
        new, old = limit(prof, a_max), ref.limit(prof, a_max)
        assert new.theta.size == old.theta.size and _difference(new, old) <= TIGHT
    pads = calls["pad_trajectory"][::every]
    for (traj, rate, free, v_min, a_max), _ in pads:
        old, _ = ref.pad_trajectory(traj, rate, free, v_min, a_max)
        new, did = pad_trajectory(traj, rate, free, v_min, a_max)
        assert did
        assert abs(new.cycle_time - old.cycle_time) <= 2 * WHOLE_TOL * old.cycle_time
        _check_pad(traj, round(new.cycle_time * rate) / rate, free, v_min, a_max, rate)
    for (traj, target, free, v_min, a_max, *rate), k in calls["slow_to"][::every]:
        _check_pad(traj, target, free, v_min, a_max, rate[0] if rate else k.get("rate"))
    return len(calls["limit"]) + len(pads)


@pytest.mark.parametrize("name", [pytest.param("acceleration", marks=pytest.mark.slow), "geo-route"])
def test_every_limit_and_some_pads_of_the_example_specs(monkeypatch, tmp_path, name):
    calls = _spec_calls(monkeypatch, tmp_path, name, trials=1)
    assert calls["limit"]
    assert _check_calls(calls, every=8)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["acceleration", "geo-route"])
def test_every_call_of_the_example_specs(monkeypatch, tmp_path, name):
    calls = _spec_calls(monkeypatch, tmp_path, name, trials=1)
    _check_calls(calls, every=1)


# --- toppra's time-optimal path parameterisation ------------------------------------------------------------
@pytest.mark.parametrize("seed", range(3))
def test_limit_equals_toppra(seed):
    """toppra on the loop unrolled three times (the middle lap is the loop's: a constraint from more than
    half a lap away never binds), 1-D path theta(s) = s, the plan's speed as a varying velocity limit (at a
    boundary the slower side's) and a_max as the acceleration limit; its gridpoints the segment ends."""
    ta = pytest.importorskip("toppra")
    from toppra import algorithm, constraint

    ta.setup_logging("WARNING")
    prof, _ = _profile(seed, J=60)
    a_max = float(np.random.default_rng(seed).uniform(0.3, 5.0))
    J, L, speed = prof.segments, prof.length, 1.0 / prof.alpha
    b = np.arange(3 * J + 1) * prof.segment_length
    b[-1] = 3 * L
    caps = np.tile(speed, 3)

    def vlim(s: float) -> np.ndarray:
        lo = min(max(int(np.searchsorted(b, s, side="right")) - 1, 0), 3 * J - 1)
        hi = min(max(int(np.searchsorted(b, s, side="left")) - 1, 0), 3 * J - 1)
        c = min(caps[lo], caps[hi])
        return np.array([[-c, c]])

    path = ta.SplineInterpolator(np.array([0.0, 3 * L]), np.array([[0.0], [3 * L]]))
    inst = algorithm.TOPPRA([constraint.JointVelocityConstraintVarying(vlim),
                             constraint.JointAccelerationConstraint(np.array([[-a_max, a_max]]))],
                            path, gridpoints=b, solver_wrapper="seidel")
    v0 = float(speed.min())
    sd = inst.compute_parameterization(v0, v0)[1]
    mid = (b >= L) & (b <= 2 * L)
    ours = limit(prof, a_max).speed_at(b[mid] - L)
    assert np.allclose(sd[mid], ours, rtol=1e-6, atol=0)
