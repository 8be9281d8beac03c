"""The ``spline`` path: a closed periodic cubic spline through waypoints, at unit speed in theta."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from sensorsched import ParameterError
from sensorsched.testing import check_path
from sensorsched_paths import Spline

PENTAGON = ((0.0, 0.0), (100.0, 0.0), (120.0, 60.0), (50.0, 90.0), (-20.0, 50.0))


def _circle_waypoints(n: int, radius: float) -> tuple[tuple[float, float], ...]:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return tuple((radius * np.cos(t), radius * np.sin(t)) for t in a)


@pytest.mark.parametrize("waypoints", [PENTAGON, _circle_waypoints(7, 80.0),
                                       ((0, 0), (300, 0), (300, 20), (0, 20)), ((0, 0), (50, 10), (10, 40))])
def test_passes_the_path_contract(waypoints):
    check_path(Spline(waypoints=waypoints))


def test_registered(registry):
    assert registry.get("path", "spline") is Spline


def test_passes_through_every_waypoint_in_order():
    s = Spline(waypoints=PENTAGON)
    pos = s.waypoint_positions
    assert pos[0] == 0.0 and np.all(np.diff(pos) > 0) and pos[-1] < s.length
    assert np.allclose(s.position(pos), np.array(PENTAGON), atol=1e-9)
    again = s.position(np.array([s.length, 2 * s.length + pos[2]]))
    assert np.allclose(again, [PENTAGON[0], PENTAGON[2]], atol=1e-9)


def test_length_matches_an_independent_dense_chord_sum():
    s = Spline(waypoints=PENTAGON)
    w = np.array(PENTAGON + PENTAGON[:1])
    u = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(w, axis=0), axis=1))])
    ref = CubicSpline(u, w, bc_type="periodic")
    xy = ref(np.linspace(0, u[-1], 2_000_001))
    dense = np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()
    assert s.length == pytest.approx(dense, rel=1e-9)


def test_moves_at_unit_speed_in_theta():
    s = Spline(waypoints=PENTAGON)
    th = np.linspace(0, s.length, 100_001)
    steps = np.linalg.norm(np.diff(s.position(th), axis=0), axis=1)
    # a chord is shorter than its arc by at most kappa^2 h^3 / 24: far below this tolerance
    assert np.allclose(steps, th[1] - th[0], rtol=1e-8)


def test_heading_is_the_direction_of_motion():
    s = Spline(waypoints=PENTAGON)
    th = np.linspace(0, s.length, 3001)[:-1]
    h = 1e-5
    d = s.position(th + h) - s.position(th - h)
    fd = np.arctan2(d[:, 1], d[:, 0])
    diff = np.angle(np.exp(1j * (s.heading(th) - fd)))
    assert np.abs(diff).max() < 1e-6


def test_many_waypoints_on_a_circle_give_the_circle():
    R = 100.0
    s = Spline(waypoints=_circle_waypoints(64, R))
    assert s.length == pytest.approx(2 * np.pi * R, rel=1e-6)
    th = np.linspace(0, s.length, 500, endpoint=False)
    assert np.allclose(np.linalg.norm(s.position(th), axis=1), R, rtol=1e-6)
    expected = np.mod(th / R + np.pi / 2, 2 * np.pi)
    assert np.abs(np.angle(np.exp(1j * (s.heading(th) - expected)))).max() < 1e-4
    assert s.max_curvature == pytest.approx(1 / R, rel=1e-3)
    assert s.resolution == pytest.approx(min(s.length / 2048, R / 16), rel=1e-3)


def test_a_closing_repeat_of_the_first_waypoint_is_dropped():
    a = Spline(waypoints=PENTAGON)
    b = Spline(waypoints=PENTAGON + PENTAGON[:1])
    assert b.length == a.length and np.array_equal(b.waypoint_positions, a.waypoint_positions)


@pytest.mark.parametrize(("waypoints", "field"), [
    (((0, 0), (1, 1)), "waypoints"),
    (((0, 0), (1, 1), (1, 1), (3, 0)), "waypoints[1]"),
    (((0, 0), (1, float("nan")), (3, 0)), "waypoints"),
    ((), "waypoints"),
])
def test_bad_waypoints_name_the_field(waypoints, field):
    with pytest.raises(ParameterError) as e:
        Spline(waypoints=waypoints)
    assert e.value.field == field
