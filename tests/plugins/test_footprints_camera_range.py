"""Camera footprint with a mounting yaw and the range-bearing sensor: contracts and analytic intervals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sensorsched import ParameterError
from sensorsched.geometry import sensing_intervals
from sensorsched.testing import check_footprint
from sensorsched_footprints import CameraRectangle, Disk, RangeBearing
from sensorsched_paths import Circle, Polygon

# A 1000 m square: the first side runs along +x from (0, 0); points near (500, .) see only that side.
SQUARE = Polygon(waypoints=((0.0, 0.0), (1000.0, 0.0), (1000.0, 1000.0), (0.0, 1000.0)))
TOL = 1e-7


def _interval(path, fp, xy):
    ivs = sensing_intervals(path, fp, np.array([xy], dtype=float))[0]
    assert len(ivs) == 1, ivs
    return ivs[0].start, ivs[0].end


@pytest.mark.parametrize("fp", [
    CameraRectangle(along=30, across=17.32, yaw_deg=35.0),
    CameraRectangle(altitude=15, half_fov_along_deg=45, half_fov_across_deg=30, yaw_deg=-120.0),
    CameraRectangle(along=30, across=10, orientation="axes", yaw_deg=20.0),
    RangeBearing(range=40.0, half_bearing_deg=30.0),
    RangeBearing(range=40.0, half_bearing_deg=10.0, bearing_offset_deg=90.0),
    RangeBearing(range=25.0, half_bearing_deg=180.0),
])
def test_contracts(fp):
    check_footprint(fp)


def test_registered(registry):
    assert registry.get("footprint", "range-bearing") is RangeBearing
    assert registry.get("footprint", "camera-rectangle") is CameraRectangle


# --- camera with a mounting yaw -------------------------------------------------------------------
@pytest.mark.parametrize("yaw", [0.0, 20.0, 45.0, 70.0, 90.0])
@pytest.mark.parametrize("d", [0.0, 3.0, -4.0])
def test_yawed_rectangle_on_a_straight_edge(yaw, d):
    a, b = 30.0, 12.0
    fp = CameraRectangle(along=a, across=b, yaw_deg=yaw)
    g = math.radians(yaw)
    c, s = math.cos(g), math.sin(g)
    # vehicle at (x, 0), point at (500, d): xi = 500 - x; |c xi + s d| <= a/2 and |-s xi + c d| <= b/2
    lo, hi = -np.inf, np.inf
    if c > 1e-12:
        lo, hi = max(lo, (-a / 2 - s * d) / c), min(hi, (a / 2 - s * d) / c)
    if s > 1e-12:
        lo, hi = max(lo, (c * d - b / 2) / s), min(hi, (c * d + b / 2) / s)
    start, end = _interval(SQUARE, fp, (500.0, d))
    assert start == pytest.approx(500.0 - hi, abs=TOL)
    assert end == pytest.approx(500.0 - lo, abs=TOL)


def test_half_angle_camera_turned_sideways_sees_its_across_size_along_the_track():
    fp = CameraRectangle(altitude=15, half_fov_along_deg=45, half_fov_across_deg=30, yaw_deg=90)
    start, end = _interval(SQUARE, fp, (500.0, 0.0))
    assert end - start == pytest.approx(2 * 15 * math.tan(math.radians(30)), abs=TOL)


@pytest.mark.parametrize("yaw", [0.0, 90.0])
def test_yawed_rectangle_on_a_circle(yaw):
    R = 500 / (2 * np.pi)
    a, b = 30.0, 17.32
    path = Circle(perimeter=500.0)
    fp = CameraRectangle(along=a, across=b, yaw_deg=yaw)
    # a point on the circle, delta radians ahead: offset along track R sin(delta), across R (1 - cos delta)
    along, across = (a, b) if yaw == 0 else (b, a)
    delta = min(math.asin(along / (2 * R)), math.acos(1 - across / (2 * R)))
    start, end = _interval(path, fp, path.position(np.array(100.0)))
    assert end - start == pytest.approx(2 * R * delta, abs=TOL)
    assert (start + end) / 2 == pytest.approx(100.0, abs=TOL)


def test_yaw_half_turn_is_the_same_rectangle():
    xy = np.array([[500.0, 3.0], [510.0, -5.0], [495.0, 6.0]])
    one = sensing_intervals(SQUARE, CameraRectangle(along=30, across=12, yaw_deg=25.0), xy)
    two = sensing_intervals(SQUARE, CameraRectangle(along=30, across=12, yaw_deg=205.0), xy)
    for p, q in zip(one, two, strict=True):
        assert p[0].start == pytest.approx(q[0].start, abs=TOL)
        assert p[0].end == pytest.approx(q[0].end, abs=TOL)


def test_axes_orientation_with_yaw_ignores_the_heading():
    fp = CameraRectangle(along=30, across=10, orientation="axes", yaw_deg=90)
    off = np.array([[0.0, 14.0], [14.0, 0.0]])
    for h in (0.0, 1.0, 4.0):
        assert fp.contains(off, np.full(2, h)).tolist() == [True, False]


def test_zero_yaw_keeps_the_old_footprint():
    rng = np.random.default_rng(1)
    off, hd = rng.uniform(-20, 20, (5000, 2)), rng.uniform(0, 7, 5000)
    fp = CameraRectangle(along=30, across=17.32)
    c, s = np.cos(hd), np.sin(hd)
    u, v = c * off[:, 0] + s * off[:, 1], -s * off[:, 0] + c * off[:, 1]
    assert np.array_equal(fp.contains(off, hd), (np.abs(u) <= 15) & (np.abs(v) <= 8.66))


def test_bad_yaw():
    with pytest.raises(ParameterError) as e:
        CameraRectangle(along=30, across=10, yaw_deg=float("inf"))
    assert e.value.field == "yaw_deg"


# --- range and bearing ----------------------------------------------------------------------------
def test_forward_sensor_sees_a_point_ahead_from_range_until_overhead():
    start, end = _interval(SQUARE, RangeBearing(range=40.0, half_bearing_deg=20.0), (500.0, 0.0))
    assert start == pytest.approx(460.0, abs=TOL) and end == pytest.approx(500.0, abs=TOL)


@pytest.mark.parametrize("h", [15.0, 30.0, 60.0])
def test_forward_sector_and_an_offset_point(h):
    r, d = 40.0, 5.0
    start, end = _interval(SQUARE, RangeBearing(range=r, half_bearing_deg=h), (500.0, d))
    # seen at distance <= r and at most h off the heading: xi in [d / tan h, sqrt(r^2 - d^2)]
    assert start == pytest.approx(500.0 - math.sqrt(r * r - d * d), abs=TOL)
    assert end == pytest.approx(500.0 - d / math.tan(math.radians(h)), abs=TOL)


@pytest.mark.parametrize(("h", "d"), [(20.0, 10.0), (70.0, 10.0), (45.0, 30.0)])
def test_side_looking_sensor(h, d):
    r = 40.0
    fp = RangeBearing(range=r, half_bearing_deg=h, bearing_offset_deg=90.0)
    half = min(d * math.tan(math.radians(h)), math.sqrt(r * r - d * d))
    start, end = _interval(SQUARE, fp, (500.0, d))
    assert start == pytest.approx(500.0 - half, abs=TOL) and end == pytest.approx(500.0 + half, abs=TOL)
    # a point on the right is never seen by a left-looking sensor
    assert sensing_intervals(SQUARE, fp, np.array([[500.0, -d]]))[0] == ()


@pytest.mark.parametrize(("r", "h"), [(40.0, 10.0), (40.0, 60.0), (120.0, 30.0)])
def test_forward_sensor_on_a_circle(r, h):
    R = 500 / (2 * np.pi)
    path = Circle(perimeter=500.0)
    # a point delta radians ahead on the circle is at distance 2 R sin(delta / 2), bearing delta / 2 inward
    delta = min(2 * math.radians(h), 2 * math.asin(min(1.0, r / (2 * R))))
    start, end = _interval(path, RangeBearing(range=r, half_bearing_deg=h), path.position(np.array(250.0)))
    assert end == pytest.approx(250.0, abs=TOL)
    assert end - start == pytest.approx(R * delta, abs=TOL)


def test_full_circle_of_bearing_is_a_disk():
    path = Circle(perimeter=500.0)
    xy = np.array([[70.0, 10.0], [0.0, 85.0], [-60.0, -60.0]])
    a = sensing_intervals(path, RangeBearing(range=25.0, half_bearing_deg=180.0), xy)
    b = sensing_intervals(path, Disk(radius=25.0), xy)
    assert [(iv.start, iv.end) for ivs in a for iv in ivs] == [(iv.start, iv.end) for ivs in b for iv in ivs]


@pytest.mark.parametrize(("kw", "field"), [
    ({"range": 0.0}, "range"), ({"range": float("nan")}, "range"),
    ({"half_bearing_deg": 0.0}, "half_bearing_deg"), ({"half_bearing_deg": 181.0}, "half_bearing_deg"),
    ({"bearing_offset_deg": float("inf")}, "bearing_offset_deg"),
])
def test_bad_range_bearing_parameters(kw, field):
    with pytest.raises(ParameterError) as e:
        RangeBearing(**kw)
    assert e.value.field == field
