"""Paths on the Earth: a geographic origin and the local east-north plane about it.

A path lives in a plane with coordinates in metres. :class:`GeoOrigin` places that plane on the Earth:
x points east and y north, and the plane is the azimuthal equidistant projection (PROJ's ``aeqd``) of the
WGS 84 ellipsoid about the origin. Distances and bearings from the origin are exact on the ellipsoid;
any other distance within r of the origin is off by about (r / R)^2 / 6 relative (R the Earth's radius):
4e-7 at 10 km, which is why a plane is good enough for a field, a farm or a town. The projection is
PROJ's, through pyproj, which is imported on first use (it costs a tenth of a second).

Latitudes and longitudes are in degrees (WGS 84, EPSG:4326). Arguments always come as ``lat`` before
``lon`` here, while GeoJSON and pyproj's ``always_xy`` order is ``lon, lat``: the functions that take or
give pairs say which.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import ParameterError

if TYPE_CHECKING:
    from pyproj import Transformer

__all__ = ["GeoOrigin"]


@dataclass(frozen=True)
class GeoOrigin:
    """The WGS 84 point (``lat``, ``lon`` in degrees) at the local plane's (0, 0); x east, y north, m.

    Raises :class:`~sensorsched.errors.ParameterError` (field ``lat`` or ``lon``) for a value that is
    not a finite number in [-90, 90] or [-180, 180].
    """

    lat: float
    lon: float

    def __post_init__(self) -> None:
        for name, limit in (("lat", 90.0), ("lon", 180.0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise ParameterError(name, f"must be a number of degrees, got {value!r}")
            value = float(value)
            if not (math.isfinite(value) and -limit <= value <= limit):
                kind = "latitude" if name == "lat" else "longitude"
                raise ParameterError(name, f"must be a {kind} in [-{limit:g}, {limit:g}] degrees, got {value!r}")
            object.__setattr__(self, name, value)

    @classmethod
    def parse(cls, value: Any) -> GeoOrigin:
        """From a mapping ``{lat: ..., lon: ...}`` (a spec's form) or a GeoOrigin; ParameterError otherwise."""
        if isinstance(value, GeoOrigin):
            return value
        if not isinstance(value, Mapping):
            raise ParameterError("", f"must be a mapping {{lat: degrees, lon: degrees}}, got {value!r}")
        extra = sorted(set(value) - {"lat", "lon"})
        if extra:
            raise ParameterError(str(extra[0]), "unknown key (an origin has lat and lon, in degrees)")
        for k in ("lat", "lon"):
            if k not in value:
                raise ParameterError(k, "is required (degrees, WGS 84)")
        return cls(value["lat"], value["lon"])

    def as_dict(self) -> dict[str, float]:
        """``{"lat": ..., "lon": ...}``, the spec's form."""
        return {"lat": self.lat, "lon": self.lon}

    @property
    def proj4(self) -> str:
        """The local plane as a PROJ string (azimuthal equidistant about the origin, metres, WGS 84)."""
        return f"+proj=aeqd +lat_0={self.lat!r} +lon_0={self.lon!r} +x_0=0 +y_0=0 +datum=WGS84 +units=m +no_defs"

    def to_local(self, lat: np.ndarray | float, lon: np.ndarray | float) -> np.ndarray:
        """Local coordinates (m, x east, y north) of WGS 84 points; ``lat``, ``lon`` of shape S give S + (2,)."""
        la = np.asarray(lat, dtype=float)
        lo = np.asarray(lon, dtype=float)
        x, y = _transformers(self.lat, self.lon)[0].transform(lo, la, errcheck=True)
        return np.stack([np.asarray(x, dtype=float), np.asarray(y, dtype=float)], axis=-1)

    def to_wgs84(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Latitudes and longitudes (degrees, each of shape S) of local points ``xy`` (m, shape S + (2,))."""
        a = np.asarray(xy, dtype=float)
        if a.shape[-1:] != (2,):
            raise ValueError(f"local points need shape (..., 2), got {a.shape}")
        lon, lat = _transformers(self.lat, self.lon)[1].transform(a[..., 0], a[..., 1], errcheck=True)
        return np.asarray(lat, dtype=float), np.asarray(lon, dtype=float)


@functools.lru_cache(maxsize=64)
def _transformers(lat: float, lon: float) -> tuple[Transformer, Transformer]:
    """(WGS 84 -> local, local -> WGS 84) for the origin, both in (lon, lat) / (x, y) order."""
    from pyproj import CRS, Transformer

    wgs84 = CRS.from_epsg(4326)
    local = CRS.from_proj4(GeoOrigin(lat, lon).proj4)
    return (Transformer.from_crs(wgs84, local, always_xy=True),
            Transformer.from_crs(local, wgs84, always_xy=True))
