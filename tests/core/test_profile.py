"""Velocity profiles: closed-form arc length <-> time."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sensorsched.profile import VelocityProfile, ceil_samples


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0.02, 5.0), min_size=1, max_size=40), st.floats(10.0, 1000.0))
def test_time_and_position_are_inverse(alpha, L):
    p = VelocityProfile(np.array(alpha), L)
    assert np.isclose(p.cycle_time, L / len(alpha) * sum(alpha))
    th = np.linspace(0, L, 97, endpoint=False)
    assert np.allclose(p.theta_at(p.time_at(th)), th, atol=1e-9 * L)
    t = np.linspace(-2 * p.cycle_time, 3 * p.cycle_time, 101)  # negative times too
    pos = p.theta_at(t)
    assert np.all((pos >= 0) & (pos < L))
    assert p.theta_at(float(t[7])).shape == () and p.theta_at(float(t[7])) == pos[7]
    err = np.abs(p.time_at(p.theta_at(t)) - np.mod(t, p.cycle_time))
    err = np.minimum(err, np.abs(err - p.cycle_time))  # t and t + T are the same instant of the cycle
    assert np.all(err <= 1e-9 * p.cycle_time)


def test_positions_follow_speed():
    p = VelocityProfile(np.array([1 / 10, 1 / 2]), 100.0)  # 50 m at 10 m/s, 50 m at 2 m/s
    assert p.cycle_time == 30.0
    pos = p.positions(np.array([0.0, 60.0]), np.array([0.0, 1.0, 5.0, 6.0, 30.0]))
    assert np.allclose(pos[0], [0, 10, 50, 52, 0])
    assert np.allclose(pos[1], [60, 62, 70, 72, 60])
    assert np.isclose(p.time_between(90.0, 10.0), 5 + 1)


def test_ceil_samples_tolerates_rounding():
    assert ceil_samples(16.000000000001, 1.0) == 16
    assert ceil_samples(16.01, 1.0) == 17
    assert ceil_samples(0.1 * 3, 10.0) == 3
