"""How sharply the built-in paths turn: curvature, corners, the fillet turn model and the speed caps of
a lateral-acceleration limit, each against an independent computation from the path's positions."""

from __future__ import annotations

from pathlib import Path as FsPath

import numpy as np
import pytest

from sensorsched import Corner, ParameterError, Path
from sensorsched.geometry import speed_caps
from sensorsched_paths import Circle, GeoJsonRoute, GraphTour, Polygon, Spline
from sensorsched_paths.polyline import ClosedPolyline

FIELD = str(FsPath(__file__).resolve().parents[2] / "specs/examples/data/field.geojson")
RECT = ((0.0, 0.0), (100.0, 0.0), (100.0, 50.0), (0.0, 50.0))
PENTAGON = ((0.0, 0.0), (100.0, 0.0), (120.0, 60.0), (50.0, 90.0), (-20.0, 50.0))
NODES = {"A": (0.0, 0.0), "B": (100.0, 0.0), "C": (100.0, 80.0), "D": (0.0, 80.0), "E": (150.0, 0.0)}
EDGES = (("A", "B"), ("B", "C"), ("C", "D"), ("D", "A"), ("B", "E"))


def numeric_curvature(path: Path, theta: np.ndarray, d: float) -> np.ndarray:
    """Curvature of the circle through the positions at theta - d, theta, theta + d (1/m)."""
    a, b, c = path.position(np.stack([theta - d, theta, theta + d]))
    u, w = b - a, c - a
    cross = np.abs(u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0])
    return 2 * cross / (np.linalg.norm(u, axis=1) * np.linalg.norm(c - b, axis=1) * np.linalg.norm(w, axis=1))


def turn_angles(vertices) -> np.ndarray:
    """Unsigned exterior angle at each vertex of a closed polygon, from the edge vectors (radians)."""
    v = np.asarray(vertices, dtype=float)
    e_in, e_out = v - np.roll(v, 1, axis=0), np.roll(v, -1, axis=0) - v
    cos = np.einsum("ij,ij->i", e_in, e_out) / (np.linalg.norm(e_in, axis=1) * np.linalg.norm(e_out, axis=1))
    return np.arccos(np.clip(cos, -1.0, 1.0))


PATHS = {
    "circle": Circle(perimeter=500.0),
    "spline": Spline(waypoints=PENTAGON),
    "polygon": Polygon(waypoints=PENTAGON),
    "polygon-fillet": Polygon(waypoints=PENTAGON, turn_radius=12.0),
    "graph-tour-fillet": GraphTour(nodes=NODES, edges=EDGES, visit=("A", "B", "C", "D"), turn_radius=5.0),
    "geojson": GeoJsonRoute(file=FIELD, feature="headland-route"),
    "geojson-fillet": GeoJsonRoute(file=FIELD, feature="headland-route", turn_radius=8.0),
}


@pytest.mark.parametrize("name", sorted(PATHS))
def test_curvature_matches_the_positions(name):
    """Away from breaks and corners, curvature(theta) is the curvature of the circle through three nearby
    positions, over a dense sample of the lap."""
    path = PATHS[name]
    L, d = path.length, 1e-3
    theta = np.linspace(0.0, L, 4001)[:-1] + 0.37
    avoid = np.concatenate([path.curvature_breaks(), [c.theta for c in path.corners()], [0.0, L]])
    gap = np.abs(theta[:, None] - avoid[None, :])
    theta = theta[np.all(np.minimum(gap, L - gap) > 3 * d, axis=1)]
    got, want = path.curvature(theta), numeric_curvature(path, theta, d)
    assert got.shape == theta.shape
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-6)


def test_circle_curvature_is_one_over_the_radius():
    c = Circle(perimeter=500.0)
    np.testing.assert_allclose(c.curvature(np.array([0.0, 123.0, 499.9])), 2 * np.pi / 500.0, rtol=1e-15)
    assert c.corners() == ()


def test_spline_through_a_circle_has_its_curvature():
    R = 60.0
    phi = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    s = Spline(waypoints=tuple((R * np.cos(p), R * np.sin(p)) for p in phi))
    # a cubic through 24 points of the circle wiggles about it by ~0.6 % in curvature
    np.testing.assert_allclose(s.curvature(np.linspace(0, s.length, 50)), 1 / R, rtol=1e-2)


@pytest.mark.parametrize("waypoints", [RECT, PENTAGON])
def test_sharp_corners_are_the_vertices_with_their_exterior_angles(waypoints):
    p = Polygon(waypoints=waypoints)
    corners = p.corners()
    edges = np.linalg.norm(np.diff(np.vstack([waypoints, waypoints[:1]]), axis=0), axis=1)
    assert [c.theta for c in corners] == pytest.approx(np.concatenate([[0.0], np.cumsum(edges)[:-1]]))
    assert [c.turn for c in corners] == pytest.approx(turn_angles(waypoints), abs=1e-12)
    assert np.all(p.curvature(np.linspace(0, p.length, 100)) == 0)
    assert all(isinstance(c, Corner) for c in corners)


def test_a_straight_through_vertex_is_no_corner():
    p = Polygon(waypoints=((0.0, 0.0), (50.0, 0.0), (100.0, 0.0), (100.0, 50.0)))
    assert [c.theta for c in p.corners()] == pytest.approx([0.0, 100.0, 150.0])


def test_without_a_turn_radius_the_polygon_is_the_sharp_polyline():
    """Absent turn_radius is today's geometry: position and heading equal the sharp polyline's exactly."""
    p = Polygon(waypoints=PENTAGON)
    line = ClosedPolyline(np.array(PENTAGON))
    theta = np.linspace(-10.0, 2 * p.length, 997)
    assert p.length == line.length
    np.testing.assert_array_equal(p.position(theta), line.position(theta))
    np.testing.assert_array_equal(p.heading(theta), line.heading(theta))


@pytest.mark.parametrize("radius", [0.5, 5.0, 20.0])
def test_the_fillet_geometry(radius):
    """Length L - sum(2 r tan(phi/2) - r phi); the first arc's middle (theta = 0) r (1 / cos(phi / 2) - 1)
    from its vertex; the arcs r phi long in all, every point of each at r from the centre of the circle
    through three of its points."""
    p = Polygon(waypoints=PENTAGON, turn_radius=radius)
    sharp = Polygon(waypoints=PENTAGON)
    phi = turn_angles(PENTAGON)
    assert p.length == pytest.approx(sharp.length - np.sum(2 * radius * np.tan(phi / 2) - radius * phi), rel=1e-13)
    v = np.array(PENTAGON)
    # theta = 0 is the middle of the first vertex's arc
    mid = p.position(np.array([0.0]))[0]
    assert np.linalg.norm(mid - v[0]) == pytest.approx(radius * (1 / np.cos(phi[0] / 2) - 1), rel=1e-12)
    ends = np.unique(np.concatenate([[0.0], p.curvature_breaks(), [p.length]]))
    k = p.curvature(0.5 * (ends[:-1] + ends[1:]))
    arcs = [(a, e) for a, e, kk in zip(ends[:-1], ends[1:], k, strict=True) if kk > 0]
    assert len(arcs) == 4 + 2  # four whole arcs and the two halves of the first, split by theta = 0
    assert sum(e - a for a, e in arcs) == pytest.approx(radius * phi.sum(), rel=1e-12)
    for a, e in arcs:
        pts = p.position(np.linspace(a, e, 9))
        # the centre of curvature from three of the points
        A, B, C = pts[0], pts[4], pts[8]
        M = np.array([B - A, C - B])
        rhs = 0.5 * np.array([B @ B - A @ A, C @ C - B @ B])
        centre = np.linalg.solve(M, rhs)
        np.testing.assert_allclose(np.linalg.norm(pts - centre, axis=1), radius, rtol=1e-9)
    assert p.corners() == ()


def test_a_fillet_tends_to_the_sharp_corner():
    sharp = Polygon(waypoints=RECT)
    tiny = Polygon(waypoints=RECT, turn_radius=1e-6)
    theta = np.linspace(1.0, 299.0, 50)
    np.testing.assert_allclose(tiny.position(theta), sharp.position(theta), atol=1e-5)


def test_fillet_refusals_name_turn_radius():
    with pytest.raises(ParameterError, match="turn_radius") as e:
        Polygon(waypoints=RECT, turn_radius=30.0)  # 2 x 30 m of the 50 m edge
    assert "\n" not in str(e.value) and "vertices 1 and 2" in str(e.value)
    with pytest.raises(ParameterError, match="turn_radius.*positive"):
        Polygon(waypoints=RECT, turn_radius=-1.0)
    with pytest.raises(ParameterError, match="turn_radius.*180 degrees"):
        GraphTour(nodes=NODES, edges=EDGES, turn_radius=5.0)  # the spur to E is flown out and back
    # a polygon whose 25 m and 25 m fillets use its 50 m edge exactly still fits
    assert Polygon(waypoints=RECT, turn_radius=25.0).length == pytest.approx(300 - 8 * 25 + 2 * np.pi * 25)


def test_speed_caps_of_the_paper_circle():
    """30 m/s on the paper's 500 m circle (r = 79.6 m) needs v^2 / r = 11.3 m/s^2 of lateral acceleration."""
    c = Circle(perimeter=500.0)
    breaks, caps = speed_caps(c, 11.3, corner_speed=0.1)
    assert breaks.tolist() == [0.0, 500.0]
    assert caps[0] == pytest.approx(np.sqrt(11.3 * 500 / (2 * np.pi)), rel=1e-14)
    assert 29.9 < caps[0] < 30.0


def test_corners_are_zero_length_stretches_at_the_corner_speed():
    p = Polygon(waypoints=RECT)
    breaks, caps = speed_caps(p, 2.0, corner_speed=0.25)
    assert breaks.tolist() == [0.0, 0.0, 100.0, 100.0, 150.0, 150.0, 250.0, 250.0, 300.0]
    assert caps.tolist() == [0.25, np.inf, 0.25, np.inf, 0.25, np.inf, 0.25, np.inf]


@pytest.mark.parametrize("name", sorted(PATHS))
@pytest.mark.parametrize("a_lat", [0.5, 3.0])
def test_speed_caps_are_safe_and_tight(name, a_lat):
    """On every stretch, v_cap^2 times the curvature found from the positions never exceeds a_lat; a stretch
    with a finite cap reaches it somewhere (the cap is no lower than it needs to be)."""
    path = PATHS[name]
    breaks, caps = speed_caps(path, a_lat, corner_speed=0.1)
    L = path.length
    assert breaks[0] == 0 and breaks[-1] == pytest.approx(L) and np.all(np.diff(breaks) >= 0)
    corners = {c.theta for c in path.corners()}
    d = 1e-3
    worst_excess, loose = 0.0, []
    for a, b, cap in zip(breaks[:-1], breaks[1:], caps, strict=True):
        if b == a:
            assert a in corners and cap == 0.1
            continue
        inner = np.linspace(a + 3 * d, b - 3 * d, 64) if b - a > 6 * d else np.array([0.5 * (a + b)])
        if not np.isfinite(cap):  # no cap: straight inside (an end may be where an arc starts)
            assert np.all(path.curvature(np.linspace(a, b, 103)[1:-1]) == 0)
            assert np.all(numeric_curvature(path, inner, d) < 1e-5)
            continue
        k = numeric_curvature(path, inner, d)
        worst_excess = max(worst_excess, float(np.max(cap ** 2 * k)) / a_lat - 1)
        top = float(np.max(path.curvature(np.linspace(a, b, 2001))))
        if not cap ** 2 * top >= a_lat * (1 - 1e-3):
            loose.append((a, b, cap, top))
    assert worst_excess <= 2e-4  # the numerical curvature's own error
    assert not loose


def test_spline_caps_cover_the_tightest_turn():
    s = Spline(waypoints=((0.0, 0.0), (300.0, 0.0), (300.0, 20.0), (0.0, 20.0)))
    _, caps = speed_caps(s, 2.0, corner_speed=0.1)
    u_dense = np.linspace(0, s.length, 400_001)
    kmax = float(np.max(s.curvature(u_dense)))
    assert caps.min() <= np.sqrt(2.0 / kmax) * (1 + 1e-12)
    assert caps.min() == pytest.approx(np.sqrt(2.0 / kmax), rel=1e-5)


def test_a_path_without_curvature_is_refused():
    from dataclasses import dataclass
    from typing import ClassVar

    @dataclass(frozen=True, kw_only=True)
    class Plain(Path):
        name: ClassVar[str] = "plain"

        @property
        def length(self) -> float:
            return 10.0

        def position(self, theta):
            t = np.asarray(theta, dtype=float)
            return np.stack([np.cos(t), np.sin(t)], -1)

        def heading(self, theta):
            return np.asarray(theta, dtype=float)

    with pytest.raises(NotImplementedError, match="'plain' does not give its curvature"):
        speed_caps(Plain(), 1.0, corner_speed=0.1)


def test_speed_caps_refuse_bad_limits():
    c = Circle()
    for bad in (0.0, -1.0, np.inf, np.nan):
        with pytest.raises(ValueError, match="a_lat"):
            speed_caps(c, bad, corner_speed=0.1)
    with pytest.raises(ValueError, match="corner_speed"):
        speed_caps(c, 1.0, corner_speed=-0.1)
