"""The ``geojson`` path: a closed route from a GeoJSON file, checked against geodesics on the ellipsoid."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from pyproj import Geod

from sensorsched import GeoOrigin, ParameterError
from sensorsched.testing import check_path

ROOT = Path(__file__).resolve().parents[2]
FIELD = ROOT / "specs/examples/data/field.geojson"
GEOD = Geod(ellps="WGS84")

# a quadrilateral near Zurich, ~300 m x 200 m, counter-clockwise from the south-west corner (lon, lat)
QUAD = [[8.5400, 47.3950], [8.5440, 47.3951], [8.5439, 47.3969], [8.5401, 47.3968]]


def _write(tmp_path, doc, name="route.geojson"):
    f = tmp_path / name
    f.write_text(json.dumps(doc))
    return f


def _fc(*features):
    return {"type": "FeatureCollection", "features": list(features)}


def _feature(geometry, **props):
    return {"type": "Feature", "properties": props, "geometry": geometry}


def _route(registry, file, **params):
    return registry.get("path", "geojson")(file=str(file), **params)


def geodesic_perimeter(lonlat):
    ring = np.vstack([lonlat, lonlat[:1]])
    return float(GEOD.line_length(ring[:, 0], ring[:, 1]))


@pytest.mark.parametrize("kind", ["Polygon", "LineString", "closed LineString", "Feature", "geometry"])
def test_route_length_is_the_geodesic_perimeter(registry, tmp_path, kind):
    ring = QUAD + [QUAD[0]]
    geometry = ({"type": "Polygon", "coordinates": [ring]} if kind == "Polygon"
                else {"type": "LineString", "coordinates": ring if kind == "closed LineString" else QUAD})
    doc = (geometry if kind == "geometry" else _feature(geometry) if kind == "Feature"
           else _fc(_feature(geometry, name="loop")))
    path = _route(registry, _write(tmp_path, doc))
    assert path.vertices.shape == (4, 2)  # the closing repeat is dropped
    assert path.length == pytest.approx(geodesic_perimeter(np.array(QUAD)), rel=1e-8)
    # the origin is the first vertex; theta = 0 there, and the first edge points (nearly) east
    assert path.geo_origin == GeoOrigin(QUAD[0][1], QUAD[0][0])
    assert np.allclose(path.position(np.array(0.0)), 0.0, atol=1e-9)
    az = GEOD.inv(*QUAD[0], *QUAD[1])[0]
    assert np.degrees(path.heading(np.array(1.0))) == pytest.approx(90.0 - az, abs=1e-6)
    # every vertex sits where the geodesic from the origin puts it
    for (lon, lat), xy in zip(QUAD, path.vertices, strict=True):
        assert np.hypot(*xy) == pytest.approx(GEOD.inv(*QUAD[0], lon, lat)[2], abs=1e-6)


def test_repeats_altitudes_and_reverse(registry, tmp_path):
    coords = [QUAD[0] + [410.0], QUAD[1] + [412.0], QUAD[1] + [412.0], QUAD[2], QUAD[3], QUAD[0]]
    path = _route(registry, _write(tmp_path, _feature({"type": "LineString", "coordinates": coords})))
    assert path.vertices.shape == (4, 2)
    back = _route(registry, _write(tmp_path, _feature({"type": "LineString", "coordinates": coords})), reverse=True)
    assert back.length == pytest.approx(path.length, rel=1e-12)
    assert np.allclose(back.vertices, path.vertices[[0, 3, 2, 1]])
    assert np.allclose(back.vertices_lonlat, np.array(QUAD)[[0, 3, 2, 1]])
    # reversed, the first edge runs from the first vertex to the last one
    d = path.vertices[3] - path.vertices[0]
    assert back.heading(np.array(0.5)) == pytest.approx(np.mod(np.arctan2(d[1], d[0]), 2 * np.pi))


def test_an_origin_moves_the_plane_not_the_route(registry, tmp_path):
    f = _write(tmp_path, _feature({"type": "Polygon", "coordinates": [QUAD + [QUAD[0]]]}))
    own = _route(registry, f)
    o = GeoOrigin(47.3960, 8.5420)  # the middle of the quadrilateral
    moved = _route(registry, f, origin=o)
    assert moved.geo_origin == o
    assert moved.length == pytest.approx(own.length, rel=1e-9)
    d_own = np.linalg.norm(own.vertices[:, None] - own.vertices[None], axis=-1)
    d_moved = np.linalg.norm(moved.vertices[:, None] - moved.vertices[None], axis=-1)
    assert np.allclose(d_own, d_moved, rtol=1e-9, atol=1e-6)
    lat, lon = o.to_wgs84(moved.vertices)
    assert np.allclose(np.column_stack([lon, lat]), QUAD, atol=1e-10)


def test_points_of_interest_come_from_point_features(registry, tmp_path):
    pts = [[8.5420, 47.39505], [8.54395, 47.3960], [8.5420, 47.39685]]
    doc = _fc(_feature({"type": "Polygon", "coordinates": [QUAD + [QUAD[0]]]}, name="field"),
              _feature({"type": "Point", "coordinates": pts[0]}, name="probe", V=4.5),
              {"type": "Feature", "id": 17, "properties": None, "geometry": {"type": "Point", "coordinates": pts[1]}},
              _feature({"type": "Point", "coordinates": pts[2] + [3.0]}, kind="trap", noise=2.0))
    path = _route(registry, _write(tmp_path, doc))
    pois = path.points_of_interest()
    assert [p.name for p in pois] == ["probe", "17", None]
    assert [p.V for p in pois] == [4.5, None, None]
    for (lon, lat), p in zip(pts, pois, strict=True):
        az, _, dist = GEOD.inv(*QUAD[0], lon, lat)
        assert np.hypot(*p.xy) == pytest.approx(dist, abs=1e-6)
        assert np.degrees(np.arctan2(p.xy[0], p.xy[1])) == pytest.approx(az, abs=1e-6)
    # another property can hold V
    assert [p.V for p in _route(registry, _write(tmp_path, doc), noise_property="noise").points_of_interest()] == \
        [None, None, 2.0]


def test_feature_picks_one_route(registry):
    by_id = _route(registry, FIELD, feature="headland-route")
    by_name = _route(registry, FIELD, feature="headland route")
    by_index = _route(registry, FIELD, feature=0)
    boundary = _route(registry, FIELD, feature="field")
    assert by_id.length == by_name.length == by_index.length
    assert boundary.length > by_id.length  # the boundary runs outside the headland route
    with pytest.raises(ParameterError, match="holds 2 routes .*name one") as e:
        _route(registry, FIELD)
    assert e.value.field == "feature"
    with pytest.raises(ParameterError, match="no route feature has id or name 'nowhere'"):
        _route(registry, FIELD, feature="nowhere")
    with pytest.raises(ParameterError, match="index 2 is out of range"):
        _route(registry, FIELD, feature=2)


def test_the_example_field(registry):
    path = _route(registry, FIELD, feature="headland-route")
    check_path(path)  # the conformance suite: arc length, closure, headings, ...
    doc = json.loads(FIELD.read_text())
    route = np.array(next(f for f in doc["features"] if f["id"] == "headland-route")["geometry"]["coordinates"])
    assert path.length == pytest.approx(geodesic_perimeter(route[:-1]), rel=1e-8)
    lon, lat = route[:, 0], route[:, 1]
    span_ew = GEOD.inv(lon.min(), lat.mean(), lon.max(), lat.mean())[2]
    span_ns = GEOD.inv(lon.mean(), lat.min(), lon.mean(), lat.max())[2]
    assert 300 < span_ns < span_ew < 600  # some hundred metres across
    assert len(path.points_of_interest()) == 8


@pytest.mark.parametrize(("doc", "field", "phrase"), [
    ("not json", "file", "not valid JSON"),
    ({"features": []}, "file", "not a GeoJSON object"),
    (_fc(_feature({"type": "Point", "coordinates": [8.5, 47.4]})), "file", "no LineString or Polygon feature"),
    (_fc(_feature({"type": "LineString", "coordinates": [[47.4, 8.5], [47.5, 98.5]]})), "file",
     "not a WGS 84 [longitude, latitude]"),
    (_fc(_feature({"type": "LineString", "coordinates": [[8.5, 47.4], [8.5, 47.4]]})), "file",
     "fewer than 2 distinct vertices"),
    (_fc(_feature({"type": "LineString", "coordinates": [[8.5, "47.4"], [8.6, 47.4]]})), "file", "position 0"),
    ({**_fc(_feature({"type": "LineString", "coordinates": QUAD})),
      "crs": {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::2056"}}}, "file", "EPSG::2056"),
    (_fc(_feature({"type": "LineString", "coordinates": QUAD}), _feature({"type": "Point", "coordinates": QUAD[0]},
                                                                          V=-1)), "file", "positive variance"),
    (_fc({"type": "Thing"}), "file", "features[0] is not a GeoJSON Feature"),
])
def test_bad_files_name_what_is_wrong(registry, tmp_path, doc, field, phrase):
    f = tmp_path / "bad.geojson"
    f.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    with pytest.raises(ParameterError) as e:
        _route(registry, f)
    assert e.value.field == field and phrase in e.value.message, e.value.message


def test_missing_file_and_no_file(registry, tmp_path):
    with pytest.raises(ParameterError, match="cannot read .*nowhere.geojson"):
        _route(registry, tmp_path / "nowhere.geojson")
    with pytest.raises(ParameterError, match="needs a GeoJSON file"):
        registry.get("path", "geojson")()


def test_a_route_across_the_antimeridian(registry, tmp_path):
    ring = [[179.998, -16.80], [-179.998, -16.80], [-179.998, -16.798], [179.998, -16.798]]
    path = _route(registry, _write(tmp_path, _feature({"type": "LineString", "coordinates": ring})))
    assert path.length == pytest.approx(geodesic_perimeter(np.array(ring)), rel=1e-8)
    assert path.length < 2000  # about 4 x 215 m, not around the world
