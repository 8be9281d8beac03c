"""A closed route read from a GeoJSON file (RFC 7946: WGS 84 longitude, latitude), flown as a polyline.

The route is a LineString or a Polygon feature (a Polygon's exterior ring; holes are ignored) of the
file; a bare geometry or a single Feature works too. Its vertices are projected onto the local
east-north plane about an origin (:class:`sensorsched.geo.GeoOrigin`: azimuthal equidistant, metres) and
flown as a closed polyline in coordinate order: theta = 0 at the first vertex, the last vertex joined back
to the first (a closing repeat of the first vertex, as a Polygon ring has, is dropped, and so are
consecutive repeats). Altitudes in the coordinates are ignored.

The file's Point features are the path's points of interest (``scenario.points: {from_path: true}``), in
file order, each with the name of its ``name`` property (else its ``id``) and, when its properties hold
a number under ``noise_property`` (default ``V``), that observation noise variance.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path as FsPath
from typing import Any, ClassVar

import numpy as np

from sensorsched import ParameterError, Path, PointOfInterest
from sensorsched.geo import GeoOrigin
from sensorsched.inputs import read_input

from .polyline import ClosedPolyline, FilletedPolyline, TurnsOfPolyline, fillet

__all__ = ["GeoJsonRoute"]

_ROUTES = ("LineString", "Polygon")
_WGS84_NAMES = ("urn:ogc:def:crs:OGC:1.3:CRS84", "urn:ogc:def:crs:OGC::CRS84", "EPSG:4326",
                "urn:ogc:def:crs:EPSG::4326", "urn:ogc:def:crs:EPSG:6.6:4326")


@dataclass(frozen=True)
class _Parsed:
    origin: GeoOrigin
    lonlat: np.ndarray  # (n, 2) route vertices, degrees, no repeats
    vertices: np.ndarray  # (n, 2) the same in the local plane, m
    points: tuple[PointOfInterest, ...]
    points_lonlat: np.ndarray  # (P, 2)


@dataclass(frozen=True, kw_only=True)
class GeoJsonRoute(TurnsOfPolyline, Path):
    """Closed route from the GeoJSON ``file`` (WGS 84), projected to metres about ``origin``.

    ``file``: the GeoJSON file; in a spec a relative name is taken from the spec file's directory.
    ``feature``: which route when the file holds several LineString/Polygon features: a feature's ``id``
    or ``name`` property, or its index (0, 1, ...) among the route features. ``origin``: the plane's
    origin ``{lat, lon}``; in a spec it is ``scenario.path.origin``; default the route's first vertex.
    ``reverse``: fly the route the other way round (theta = 0 stays at the first vertex).
    ``noise_property``: the Point feature property that holds a point's own observation noise V.
    ``turn_radius`` (m): the turn model of the route's corners, as for ``polygon``: absent or null, a
    stop-and-turn at each vertex (the route's geometry as drawn); a radius rounds every corner by a
    circular fillet of it, and the path is then the rounded route (theta = 0 in the middle of the first
    vertex's arc).
    """

    name: ClassVar[str] = "geojson"
    file: str = ""
    feature: str | int | None = None
    origin: GeoOrigin | None = None
    reverse: bool = False
    noise_property: str = "V"
    turn_radius: float | None = None

    def __post_init__(self) -> None:
        if not self.file:
            raise ParameterError("file", "needs a GeoJSON file with a LineString or Polygon route")
        if self._line.edge_lengths.min() <= 0:  # pragma: no cover - repeats are dropped when parsing
            raise ParameterError("file", "the route has an edge of zero length")
        if self.turn_radius is not None:
            self._fillet  # noqa: B018 - built now, so that a radius that does not fit is refused here

    # --- reading the file ---------------------------------------------------------------------------
    @cached_property
    def _parsed(self) -> _Parsed:
        doc = _read(FsPath(self.file))
        features = _features(doc)
        routes = [(k, f) for k, f in enumerate(features) if _geometry_type(f) in _ROUTES]
        route = self._choose(routes, features)
        ring = _route_ring(route, self._describe(route))
        origin = self.origin if self.origin is not None else GeoOrigin(float(ring[0, 1]), float(ring[0, 0]))
        xy = origin.to_local(ring[:, 1], ring[:, 0])
        keep = np.linalg.norm(xy - np.roll(xy, 1, axis=0), axis=1) > 1e-6  # consecutive repeats (and wrap)
        keep[0] = True
        ring, xy = ring[keep], xy[keep]
        if xy.shape[0] >= 2 and np.linalg.norm(xy[-1] - xy[0]) <= 1e-6:
            ring, xy = ring[:-1], xy[:-1]
        if xy.shape[0] < 2:
            raise ParameterError("file", f"{self._describe(route)} has fewer than 2 distinct vertices")
        if self.reverse:
            ring = np.vstack([ring[:1], ring[1:][::-1]])
            xy = np.vstack([xy[:1], xy[1:][::-1]])
        pts, pll = [], []
        for k, f in enumerate(features):
            if _geometry_type(f) != "Point":
                continue
            c = _position(f["geometry"].get("coordinates"), f"Point feature {k}")
            props = f.get("properties") or {}
            V = props.get(self.noise_property)
            if V is not None and (isinstance(V, bool) or not isinstance(V, (int, float)) or not math.isfinite(V)
                                  or V <= 0):
                raise ParameterError("file", f"Point feature {k}: property {self.noise_property!r} must be a "
                                     f"positive variance, got {V!r}")
            label = props.get("name", f.get("id"))
            p = origin.to_local(c[1], c[0])
            pts.append(PointOfInterest((float(p[0]), float(p[1])), None if V is None else float(V),
                                       None if label is None else str(label)))
            pll.append(c)
        return _Parsed(origin, ring, xy, tuple(pts), np.array(pll, dtype=float).reshape(-1, 2))

    def _choose(self, routes: list[tuple[int, dict[str, Any]]], features: list[dict[str, Any]]) -> dict[str, Any]:
        if not routes:
            kinds = sorted({_geometry_type(f) or "none" for f in features})
            raise ParameterError("file", "holds no LineString or Polygon feature "
                                 f"(found: {', '.join(kinds) or 'none'})")
        if self.feature is None:
            if len(routes) > 1:
                names = ", ".join(self._describe(f) for _, f in routes)
                raise ParameterError("feature", f"the file holds {len(routes)} routes ({names}); name one")
            return routes[0][1]
        if isinstance(self.feature, int) and not isinstance(self.feature, bool):
            if not 0 <= self.feature < len(routes):
                raise ParameterError("feature", f"index {self.feature} is out of range: the file holds "
                                     f"{len(routes)} route feature(s)")
            return routes[self.feature][1]
        hits = [f for _, f in routes if str(self.feature) in (_text(f.get("id")), _text(_props(f).get("name")))]
        if len(hits) != 1:
            names = ", ".join(self._describe(f) for _, f in routes)
            what = "no" if not hits else f"{len(hits)}"
            raise ParameterError("feature", f"{what} route feature has id or name {self.feature!r} (routes: {names})")
        return hits[0]

    @staticmethod
    def _describe(f: dict[str, Any]) -> str:
        label = _props(f).get("name", f.get("id"))
        return f"{_geometry_type(f)}" + (f" {label!r}" if label is not None else "")

    # --- what the route offers ----------------------------------------------------------------------
    @property
    def vertices(self) -> np.ndarray:
        """The route's vertices in the local plane (m), shape (n, 2), in flying order."""
        return self._parsed.vertices.copy()

    @property
    def vertices_lonlat(self) -> np.ndarray:
        """The route's vertices as (lon, lat) degrees, shape (n, 2), in flying order."""
        return self._parsed.lonlat.copy()

    @property
    def geo_origin(self) -> GeoOrigin:
        return self._parsed.origin

    def points_of_interest(self) -> tuple[PointOfInterest, ...]:
        return self._parsed.points

    @cached_property
    def _line(self) -> ClosedPolyline:
        return ClosedPolyline(self._parsed.vertices)

    # --- the Path interface -------------------------------------------------------------------------
    @property
    def length(self) -> float:
        if self.turn_radius is not None:
            return self._fillet.length
        return self._line.length

    def position(self, theta: np.ndarray) -> np.ndarray:
        if self.turn_radius is not None:
            return self._fillet.position(theta)
        return self._line.position(theta)

    def heading(self, theta: np.ndarray) -> np.ndarray:
        if self.turn_radius is not None:
            return self._fillet.heading(theta)
        return self._line.heading(theta)

    @property
    def resolution(self) -> float:
        if self.turn_radius is not None:
            return self._fillet.resolution
        return min(self.length / 2048.0, float(self._line.edge_lengths.min()) / 4.0)

    @cached_property
    def _fillet(self) -> FilletedPolyline:
        return fillet(self._line.vertices, self.turn_radius)


# --- GeoJSON helpers ---------------------------------------------------------------------------------------
def _read(path: FsPath) -> Any:
    try:  # a regular file of bounded size only: a FIFO or /dev/zero is refused, not waited on or read forever
        text = read_input(path).decode("utf-8")
    except ValueError as e:  # UnicodeDecodeError is one
        reason = f"{path.name} is not UTF-8 text ({e.reason})" if isinstance(e, UnicodeDecodeError) else str(e)
        raise ParameterError("file", reason) from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise ParameterError("file", f"{path.name} is not valid JSON (line {e.lineno}: {e.msg})") from None
    if not isinstance(doc, dict) or "type" not in doc:
        raise ParameterError("file", f"{path.name} is not a GeoJSON object (no 'type')")
    crs = doc.get("crs")
    if crs is not None:
        name = _text((crs.get("properties") or {}).get("name")) if isinstance(crs, dict) else None
        if name not in _WGS84_NAMES:
            raise ParameterError("file", f"{path.name} declares the crs {name or crs!r}; GeoJSON coordinates must "
                                 "be WGS 84 longitude, latitude (RFC 7946)")
    return doc


def _features(doc: dict[str, Any]) -> list[dict[str, Any]]:
    kind = doc.get("type")
    if kind == "FeatureCollection":
        feats = doc.get("features")
        if not isinstance(feats, list):
            raise ParameterError("file", "a FeatureCollection needs a list of 'features'")
    elif kind == "Feature":
        feats = [doc]
    else:
        feats = [{"type": "Feature", "geometry": doc, "properties": {}}]
    for k, f in enumerate(feats):
        if not isinstance(f, dict) or f.get("type") != "Feature":
            raise ParameterError("file", f"features[{k}] is not a GeoJSON Feature")
        g = f.get("geometry")
        if g is not None and not (isinstance(g, dict) and isinstance(g.get("type"), str)):
            raise ParameterError("file", f"features[{k}] has a malformed geometry")
    return feats


def _geometry_type(f: dict[str, Any]) -> str | None:
    g = f.get("geometry")
    return g.get("type") if isinstance(g, dict) else None


def _props(f: dict[str, Any]) -> dict[str, Any]:
    p = f.get("properties")
    return p if isinstance(p, dict) else {}


def _text(x: Any) -> str | None:
    return None if x is None else str(x)


def _position(c: Any, where: str) -> np.ndarray:
    """One GeoJSON position [lon, lat(, alt)] as (lon, lat), checked."""
    if (not isinstance(c, (list, tuple)) or len(c) not in (2, 3)
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in c)):
        raise ParameterError("file", f"{where}: a position must be [longitude, latitude] in degrees, got {c!r}")
    lon, lat = float(c[0]), float(c[1])
    if not (-180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0):
        raise ParameterError("file", f"{where}: [{lon}, {lat}] is not a WGS 84 [longitude, latitude] in degrees")
    return np.array([lon, lat])


def _route_ring(f: dict[str, Any], where: str) -> np.ndarray:
    g = f["geometry"]
    coords = g.get("coordinates")
    if g["type"] == "Polygon":
        if not isinstance(coords, list) or not coords:
            raise ParameterError("file", f"{where}: a Polygon needs at least its exterior ring")
        coords = coords[0]
    if not isinstance(coords, list) or len(coords) < 2:
        raise ParameterError("file", f"{where}: needs at least 2 positions")
    return np.array([_position(c, f"{where}, position {k}") for k, c in enumerate(coords)])
