"""knockdown under turn caps (a_lat) and a jerk limit (j_max): on random paths and limits the flown
trajectory keeps every limit, the bound is the bound of what is flown (the time domain at steady state
never exceeds it), and the cycle model with turns (TurnCycle) is the braking model without them and
gives the same dwell counts accelerated or not."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sensorsched._internal.resolve import resolve
from sensorsched._internal.spec import parse_spec
from sensorsched.evaluate import simulate, steady_state
from sensorsched.evaluate.periodic import pad_profile
from sensorsched.flying import flown_limits_broken, fly, turn_envelope
from sensorsched.problem import Vehicle
from sensorsched.profile import VelocityProfile
from sensorsched.scurve import SCurve
from sensorsched_knockdown import Knockdown
from sensorsched_knockdown.cycle import BrakingCycle, TurnCycle


def _problem(path: dict, positions: list[float], vehicle: dict, seed: int):
    raw = {"name": "k", "seed": seed, "trials": 1,
           "scenario": {"path": path, "footprint": {"type": "camera-rectangle", "along": 30.0, "across": 17.32},
                        "points": {"explicit": [{"position": p} for p in positions]},
                        "process": {"type": "wiener", "low": 0.05, "high": 1.0}, "sensor": {"rate": 1.0, "V": 10.0},
                        "vehicle": {"v_min": 0.2, "v_max": 25.0, **vehicle}, "overlap": "allow"},
           "schedulers": [{"type": "knockdown"}], "objectives": ["spectral-radius"]}
    return resolve(parse_spec(json.loads(json.dumps(raw)))).points[0].problem(0)


def _worst_simulated(problem, schedule, objective, positions: int = 12) -> float:
    flown = schedule.flown
    padded, _ = pad_profile(problem, flown)
    theta = padded.theta_at(np.linspace(0, padded.cycle_time, positions, endpoint=False))
    res = simulate(problem, schedule, initial_positions=theta, duration=40 * flown.cycle_time + 200,
                   window=3 * flown.cycle_time + 10, objectives=[objective])
    return float(res.values.max())


PATHS = [
    lambda rng: {"type": "circle", "perimeter": float(rng.uniform(300.0, 900.0))},
    lambda rng: {"type": "polygon", "waypoints": [[0, 0], [float(rng.uniform(150, 300)), 0],
                                                  [float(rng.uniform(150, 300)), float(rng.uniform(80, 200))],
                                                  [0, float(rng.uniform(80, 200))]]},
    lambda rng: {"type": "polygon", "waypoints": [[0, 0], [250, 0], [250, 150], [0, 150]],
                 "turn_radius": float(rng.uniform(10.0, 40.0))},
]


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.integers(0, 2**31 - 1), st.integers(0, len(PATHS) - 1), st.sampled_from([None, 0.7, 3.0]),
       st.sampled_from([None, 1.0, 3.0]), st.sampled_from([None, 0.5, 4.0]))
def test_the_flown_bound_holds_under_turns_and_jerk(registry, seed, kind, a_lat, a_max, j_max):
    if j_max is not None and a_max is None:
        a_max = 1.0  # a jerk limit needs an acceleration limit
    rng = np.random.default_rng(seed)
    path = PATHS[kind](rng)
    vehicle = {k: v for k, v in (("a_lat", a_lat), ("a_max", a_max), ("j_max", j_max)) if v is not None}
    L = _problem(path, [10.0], vehicle, seed).length
    n = int(rng.integers(2, 5))
    pos = (np.arange(n) + rng.uniform(0.1, 0.6, n)) * L / n  # apart enough that the regions do not overlap
    problem = _problem(path, pos.tolist(), vehicle, seed)
    obj = registry.get("objective", "spectral-radius")()
    s = Knockdown(segments=80).plan(problem, obj)
    flown = s.flown
    if s.trajectory is not None:
        assert flown_limits_broken(s.trajectory, problem.vehicle) is None
        assert isinstance(s.trajectory, SCurve) == (j_max is not None)
    bound = s.bounds.get(obj.name)
    assert bound is not None and np.isfinite(bound)
    exact = float(steady_state(problem, s, [obj]).values[0])
    assert exact <= bound * (1 + 1e-9)
    assert _worst_simulated(problem, s, obj) <= bound * (1 + 1e-9)
    # no region is crossed faster than planned: the flown time over each region is at least the dwell
    for i, p in enumerate(problem.points):
        iv = p.intervals[0]
        assert flown.time_between(iv.start, iv.end) >= s.dwell[i] / problem.rate * (1 - 1e-9)


def test_the_turn_model_without_turns_is_the_braking_model():
    problem = _problem({"type": "circle", "perimeter": 500.0}, [20.0, 150.0, 300.0], {"a_max": 1.5}, 1)
    base = BrakingCycle.braking(problem, 1.5)
    turn = TurnCycle.turns(problem)
    for d in (np.array([1, 1, 1]), np.array([5, 30, 2]), np.array([[1, 2, 3], [40, 1, 9]])):
        assert np.allclose(turn(d), base(d), rtol=1e-12, atol=0)
        assert np.allclose(turn.own(d), base.own(d), rtol=1e-12, atol=1e-12)


def test_the_turn_model_grows_with_every_dwell_and_holds_each_dwell():
    problem = _problem({"type": "polygon", "waypoints": [[0, 0], [200, 0], [200, 120], [0, 120]]},
                       [40.0, 210.0, 420.0], {"a_lat": 2.0, "a_max": 1.0, "j_max": 1.0}, 2)
    model = TurnCycle.turns(problem)
    d = np.array([1, 1, 1])
    T = float(model(d))
    assert T == pytest.approx(fly(VelocityProfile(np.array([1 / 25.0]), problem.length),
                                  problem.vehicle).cycle_time, rel=1e-9)
    for i in range(3):
        for k in range(1, 40):
            up = d.copy()
            up[i] = k + 1
            low = d.copy()
            low[i] = k
            assert model(up) >= model(low)
            assert model.own(up)[i] >= (k + 1) / problem.rate
    moved = model.moved_times(d, np.arange(3), T)
    assert np.array_equal(moved, np.array([model(d + np.eye(3, dtype=int)[i]) for i in range(3)]))


@pytest.mark.parametrize("vehicle", [{"a_lat": 1.0}, {"a_lat": 2.0, "a_max": 0.5}, {"a_max": 1.0, "j_max": 0.5}])
def test_the_accelerator_gives_the_readable_dwell_under_turns(registry, vehicle):
    problem = _problem({"type": "polygon", "waypoints": [[0, 0], [300, 0], [300, 150], [0, 150]]},
                       [30.0, 250.0, 400.0, 600.0, 820.0], vehicle, 3)
    obj = registry.get("objective", "spectral-radius")()
    fast = Knockdown(segments=60).plan(problem, obj)
    slow = Knockdown(segments=60, accelerate=False).plan(problem, obj)
    assert fast.dwell.tolist() == slow.dwell.tolist() and fast.bounds == slow.bounds and fast.bounds


def test_a_vehicle_of_the_paper_circle_flies_turns_below_a_lat():
    """The envelope of the paper's circle at a_lat = 5: every speed's lateral acceleration v^2 / r within it."""
    cap = float(np.sqrt(5 * 500 / 2 / np.pi))
    v = Vehicle(length=500.0, v_min=0.1, v_max=30.0, a_lat=5.0, speed_caps=((0.0, 500.0, cap),))
    env = turn_envelope(v)
    assert np.max(env.v) ** 2 / (500 / 2 / np.pi) == pytest.approx(5.0, rel=1e-14)
