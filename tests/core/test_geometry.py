"""Sensing intervals against analytic answers on a circle, and overlap bookkeeping."""

from __future__ import annotations

import numpy as np
import pytest

from sensorsched.geometry import sensing_intervals
from sensorsched.intervals import find_overlaps, segment_overlaps
from sensorsched.problem import SensingInterval


def _circle_and(registry, footprint, **kw):
    path = registry.get("path", "circle")(perimeter=500.0)
    return path, registry.get("footprint", footprint)(**kw)


@pytest.mark.parametrize("phi", [0.0, 0.3, 1.0, 2.5, 3.14159, 4.0, 6.2])
def test_rectangle_on_circle_matches_analytic(registry, phi):
    path, fp = _circle_and(registry, "camera-rectangle", along=30.0, across=17.32)
    R = path.radius
    # vehicle at angle psi, point at phi, delta = phi - psi: along-track R sin(delta), cross-track
    # R (1 - cos(delta)); the rectangle binds along track when asin(15/R) < acos(1 - 8.66/R).
    half = min(np.arcsin(15.0 / R), np.arccos(1 - 8.66 / R))
    (iv,) = sensing_intervals(path, fp, path.position(np.array([phi * R])))[0:1][0]
    start, end = np.mod(R * (phi - half), 500.0), np.mod(R * (phi + half), 500.0)
    assert abs(iv.start - start) < 1e-9 or abs(abs(iv.start - start) - 500) < 1e-9
    assert abs(iv.end - end) < 1e-9 or abs(abs(iv.end - end) - 500) < 1e-9
    assert abs(iv.length(500.0) - 2 * R * half) < 1e-9


def test_cross_track_limit_binds_for_a_narrow_footprint(registry):
    path, fp = _circle_and(registry, "camera-rectangle", along=60.0, across=2.0)
    R = path.radius
    half = min(np.arcsin(30.0 / R), np.arccos(1 - 1.0 / R))
    assert half == np.arccos(1 - 1.0 / R)
    (iv,) = sensing_intervals(path, fp, path.position(np.array([100.0])))[0]
    assert abs(iv.length(500.0) - 2 * R * half) < 1e-9
    assert abs(iv.start - (100.0 - R * half)) < 1e-9


def test_disk_on_circle_matches_chord(registry):
    path, fp = _circle_and(registry, "disk", radius=12.0)
    R = path.radius
    half = 2 * np.arcsin(12.0 / (2 * R))  # chord 2 R sin(delta / 2) <= r
    ivs = sensing_intervals(path, fp, path.position(np.array([5.0, 250.0])))
    for (iv,) in ivs:
        assert abs(iv.length(500.0) - 2 * R * half) < 1e-9
    # the first wraps past theta = 0
    assert ivs[0][0].wraps() and abs(ivs[0][0].start - (500.0 + 5.0 - R * half)) < 1e-9


def test_off_path_point_far_away_has_no_interval(registry):
    path, fp = _circle_and(registry, "disk", radius=5.0)
    assert sensing_intervals(path, fp, np.array([[0.0, 0.0]])) == [()]


def test_point_near_polygon_corner_gets_intervals_on_both_edges(registry):
    sq = registry.get("path", "polygon")(waypoints=[[0, 0], [100, 0], [100, 100], [0, 100]])
    fp = registry.get("footprint", "disk")(radius=10.0)
    (ivs,) = sensing_intervals(sq, fp, np.array([[100.0, 0.0]]))
    # a disk about the corner is reached from the last 10 m of edge 1 and the first 10 m of edge 2
    assert len(ivs) == 1
    assert abs(ivs[0].start - 90.0) < 1e-9 and abs(ivs[0].end - 110.0) < 1e-9


def test_axis_aligned_rectangle_depends_on_position(registry):
    path, fp = _circle_and(registry, "camera-rectangle", along=30.0, across=17.32, orientation="axes")
    R = path.radius
    lens = [sensing_intervals(path, fp, path.position(np.array([a * R])))[0][0].length(500) for a in (0, np.pi / 2)]
    # at angle 0 travel is along +y, so the 17.32 m side limits the region; at pi/2 the 30 m side does
    assert lens[0] < lens[1]


def test_find_overlaps_and_segment_overlaps():
    L = 100.0
    ivs = [(SensingInterval(95.0, 5.0),), (SensingInterval(4.0, 10.0),), (SensingInterval(20.0, 30.0),)]
    assert find_overlaps(ivs, L) == [(0, 1)]
    assert find_overlaps([(SensingInterval(0.0, 4.0),), (SensingInterval(4.0, 8.0),)], L) == []
    m = segment_overlaps(ivs, L, 10).toarray()
    assert np.allclose(m.sum(axis=1), [10.0, 6.0, 10.0])
    assert np.allclose(m[0, [0, 9]], [5.0, 5.0]) and np.allclose(m[2, 2], 10.0)


@pytest.mark.parametrize("footprint,kw", [("camera-rectangle", {"along": 30.0, "across": 17.32}),
                                          ("disk", {"radius": 9.0})])
def test_shifted_reference_equals_general_search_on_a_circle(registry, footprint, kw):
    from sensorsched.geometry import PathGrid

    path, fp = _circle_and(registry, footprint, **kw)
    grid = PathGrid(path, fp)
    assert grid.homogeneous
    arc = np.array([0.0, 3.7, 123.4, 499.99, 250.0])
    fast = grid.on_path_intervals(arc)
    slow = grid.intervals(path.position(arc))
    for a, b in zip(fast, slow, strict=True):
        assert len(a) == len(b) == 1
        assert abs(a[0].start - b[0].start) < 1e-9 and abs(a[0].end - b[0].end) < 1e-9


def test_axis_aligned_footprint_is_not_shift_invariant(registry):
    from sensorsched.geometry import PathGrid

    path, fp = _circle_and(registry, "camera-rectangle", along=30.0, across=17.32, orientation="axes")
    assert not PathGrid(path, fp).homogeneous


def test_segment_overlaps_equal_a_dense_intersection_of_every_segment_and_interval():
    rng = np.random.default_rng(11)
    for _ in range(300):
        L = float(rng.uniform(10.0, 900.0))
        J = int(rng.choice([1, 7, 64, 200]))
        ivs = []
        for _i in range(int(rng.integers(1, 6))):
            row = []
            for _k in range(int(rng.integers(0, 4))):  # several intervals of one point may share a segment
                s = float(rng.choice([rng.uniform(0, L), L / J * rng.integers(0, J)]))
                ln = float(rng.choice([rng.uniform(0, L / 3), 0.0, L / J * rng.integers(1, 4)]))
                row.append(SensingInterval(s, (s + ln) % L))  # may wrap past L
            ivs.append(tuple(row))
        m = segment_overlaps(ivs, L, J)
        assert m.shape == (len(ivs), J) and m.has_canonical_format
        seg = L / J
        lo, hi = np.arange(J) * seg, np.arange(1, J + 1) * seg
        dense = np.zeros((len(ivs), J))
        for i, row in enumerate(ivs):
            for iv in row:
                for a, b in iv.pieces(L):
                    dense[i] += np.clip(np.minimum(b, hi) - np.maximum(a, lo), 0.0, None)
        assert np.allclose(m.toarray(), dense, rtol=1e-12, atol=1e-9 * L)
        assert np.all(m.data > 0)


def test_cells_find_exactly_the_points_within_reach():
    """The cell query behind the interval search returns, for every query, exactly the points a brute-force
    distance computation finds within r: clustered, spread and far-away queries, cells far apart."""
    from sensorsched.geometry import _Cells

    rng = np.random.default_rng(7)
    for _ in range(40):
        G = int(rng.integers(1, 800))
        scale = 10 ** rng.uniform(-2, 5)
        xy = rng.normal(size=(G, 2)) * scale + rng.normal(size=2) * scale * 10
        r = scale * 10 ** rng.uniform(-2, 0.5)
        q = np.concatenate([xy[rng.integers(0, G, size=15)] + rng.normal(size=(15, 2)) * r,
                            rng.normal(size=(15, 2)) * scale * 20])
        got = _Cells(xy, r).within(q, r)
        d2 = ((q[:, None, :] - xy[None, :, :]) ** 2).sum(axis=2)
        for i in range(q.shape[0]):
            want = np.flatnonzero(d2[i] <= r * r)
            # a point at distance r up to rounding may fall either side: only those may differ
            diff = np.setxor1d(got[i], want)
            assert np.allclose(np.sqrt(d2[i][diff]), r, rtol=1e-12), (i, diff)
    with pytest.raises(ValueError, match="exceeds the cell size"):
        _Cells(xy, 1.0).within(q, 2.0)
