"""sensorsched.geo: the local east-north plane about a WGS 84 origin, checked against geodesics.

The references are independent of the projection: geodesic distances and azimuths on the WGS 84
ellipsoid (Karney's algorithm, pyproj.Geod) and, as a second opinion, the haversine formula on a sphere.
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from pyproj import Geod

from sensorsched import GeoOrigin, ParameterError

GEOD = Geod(ellps="WGS84")
R_MEAN = 6_371_008.8  # mean Earth radius, m


def haversine(lat1, lon1, lat2, lon2):
    p1, p2 = np.radians(lat1), np.radians(lat2)
    dp, dl = p2 - p1, np.radians(np.asarray(lon2) - np.asarray(lon1))
    a = np.sin(dp / 2) ** 2 + np.cos(p1) * np.cos(p2) * np.sin(dl / 2) ** 2
    return 2 * R_MEAN * np.arcsin(np.sqrt(a))


ORIGINS = [(52.48652, 5.52618), (-33.8688, 151.2093), (0.0, 0.0), (64.1466, -21.9426), (-54.8, -68.3)]


@pytest.mark.parametrize(("lat0", "lon0"), ORIGINS)
def test_distance_and_bearing_from_the_origin_are_geodesic(lat0, lon0):
    o = GeoOrigin(lat0, lon0)
    rng = np.random.default_rng(7)
    xy = rng.uniform(-3000.0, 3000.0, (200, 2))
    lat, lon = o.to_wgs84(xy)
    az, _, dist = GEOD.inv(np.full(200, lon0), np.full(200, lat0), lon, lat)
    # azimuthal equidistant: the plane's distance and direction from the origin are the geodesic's
    assert np.allclose(np.hypot(xy[:, 0], xy[:, 1]), dist, rtol=1e-9, atol=1e-6)
    bearing = np.degrees(np.arctan2(xy[:, 0], xy[:, 1]))  # clockwise from north, as azimuths are
    assert np.allclose(np.mod(bearing - az + 180, 360) - 180, 0, atol=1e-7)
    # a sphere of the mean radius agrees to within the ellipsoid's departure from it (< 0.8 %)
    assert np.allclose(haversine(lat0, lon0, lat, lon), dist, rtol=8e-3)


@pytest.mark.parametrize(("lat0", "lon0"), ORIGINS)
def test_distances_between_points_within_a_few_km_are_true_to_the_bound(lat0, lon0):
    o = GeoOrigin(lat0, lon0)
    rng = np.random.default_rng(11)
    a, b = rng.uniform(-2000.0, 2000.0, (2, 300, 2))
    (la, loa), (lb, lob) = o.to_wgs84(a), o.to_wgs84(b)
    geodesic = GEOD.inv(loa, la, lob, lb)[2]
    planar = np.linalg.norm(a - b, axis=1)
    r = max(np.abs(a).max(), np.abs(b).max()) * math.sqrt(2)
    # the projection's scale error within r of the origin is below (r / R)^2 / 6 (plus a margin of 2)
    assert np.all(np.abs(planar - geodesic) <= 2 * (r / R_MEAN) ** 2 / 6 * geodesic + 1e-6)


def test_round_trip_and_axes():
    o = GeoOrigin(47.3977, 8.5456)
    xy = np.array([[0.0, 0.0], [100.0, 0.0], [0.0, 100.0], [-250.5, 731.25]])
    lat, lon = o.to_wgs84(xy)
    assert lat[0] == pytest.approx(47.3977, abs=1e-12) and lon[0] == pytest.approx(8.5456, abs=1e-12)
    assert lon[1] > o.lon and lat[2] > o.lat  # x points east, y north
    assert np.allclose(o.to_local(lat, lon), xy, atol=1e-8)
    # shapes: S + (2,) <-> S
    grid = np.zeros((3, 4, 2))
    la, lo = o.to_wgs84(grid)
    assert la.shape == lo.shape == (3, 4) and o.to_local(la, lo).shape == (3, 4, 2)
    assert o.to_local(47.3977, 8.5456).shape == (2,)


def test_the_antimeridian_is_no_edge():
    o = GeoOrigin(-16.5, 179.9995)  # Fiji, 55 m west of the antimeridian
    xy = o.to_local(-16.5, -179.9995)  # 55 m east of it
    d = GEOD.inv(179.9995, -16.5, -179.9995, -16.5)[2]
    assert xy[0] == pytest.approx(d, rel=1e-9) and abs(xy[1]) < 1e-3
    lat, lon = o.to_wgs84(np.array([200.0, 0.0]))
    assert -180.0 < lon < -179.99


@pytest.mark.parametrize(("lat", "lon", "field", "phrase"), [
    (90.5, 0.0, "lat", "latitude in [-90, 90]"),
    (-91.0, 0.0, "lat", "latitude"),
    (0.0, 180.01, "lon", "longitude in [-180, 180]"),
    (float("nan"), 0.0, "lat", "latitude"),
    (0.0, float("inf"), "lon", "longitude"),
    ("52", 5.0, "lat", "number of degrees"),
    (True, 5.0, "lat", "number of degrees"),
])
def test_bad_origins_name_the_field(lat, lon, field, phrase):
    with pytest.raises(ParameterError) as e:
        GeoOrigin(lat, lon)
    assert e.value.field == field and phrase in e.value.message


def test_parse_takes_the_spec_form():
    assert GeoOrigin.parse({"lat": 52, "lon": 5.5}) == GeoOrigin(52.0, 5.5)
    assert GeoOrigin.parse({"lat": 52, "lon": 5.5}).as_dict() == {"lat": 52.0, "lon": 5.5}
    for bad, field in (({"lat": 1.0}, "lon"), ({"lat": 1, "lon": 2, "alt": 3}, "alt"), ([52, 5], "")):
        with pytest.raises(ParameterError) as e:
            GeoOrigin.parse(bad)
        assert e.value.field == field


def test_origins_are_values():
    o = GeoOrigin(52.0, 5.0)
    assert pickle.loads(pickle.dumps(o)) == o and hash(o) == hash(GeoOrigin(52, 5))
    assert isinstance(o.lat, float) and "+proj=aeqd" in o.proj4 and "+lat_0=52.0" in o.proj4
