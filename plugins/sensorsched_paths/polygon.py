"""A closed polygon through waypoints, travelled in waypoint order; its corners flown as stop-and-turns
(the default) or rounded by circular fillets of ``turn_radius``."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import ClassVar

import numpy as np

from sensorsched import ParameterError, Path

from .polyline import ClosedPolyline, FilletedPolyline, TurnsOfPolyline, fillet


@dataclass(frozen=True, kw_only=True)
class Polygon(TurnsOfPolyline, Path):
    """Closed polygon through ``waypoints`` ([[x, y], ...] in m; the last joins back to the first).

    theta = 0 at the first waypoint; the heading is the direction of the current edge. ``turn_radius``
    (m) sets the turn model of the corners: absent or null, each corner is a stop-and-turn at the waypoint
    (the heading jumps there; :meth:`corners`); a radius rounds every corner by a circular arc of that
    radius tangent to both edges (:class:`~.polyline.FilletedPolyline`), which changes the path: it is
    shorter, theta = 0 is the middle of the first corner's arc, and the heading (so a heading-relative
    footprint) turns along the arc.
    """

    name: ClassVar[str] = "polygon"
    waypoints: tuple[tuple[float, float], ...] = field(default=())
    turn_radius: float | None = None

    def __post_init__(self) -> None:
        w = np.asarray(self.waypoints, dtype=float)
        if w.ndim != 2 or w.shape[0] < 3 or w.shape[1] != 2 or not np.all(np.isfinite(w)):
            raise ParameterError("waypoints", "needs at least 3 finite [x, y] pairs")
        if np.any(self._edge_lengths <= 0):
            k = int(np.argmin(self._edge_lengths))
            raise ParameterError(f"waypoints[{k}]", "repeats the next waypoint (an edge of zero length)")
        if self.turn_radius is not None:
            self._fillet  # noqa: B018 - built now, so that a radius that does not fit is refused here

    @cached_property
    def _fillet(self) -> FilletedPolyline:
        return fillet(self._vertices, self.turn_radius)

    @cached_property
    def _vertices(self) -> np.ndarray:
        return np.asarray(self.waypoints, dtype=float)

    @cached_property
    def _edge_lengths(self) -> np.ndarray:
        v = self._vertices
        return np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)

    @cached_property
    def _starts(self) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum(self._edge_lengths)[:-1]])

    @property
    def length(self) -> float:
        if self.turn_radius is not None:
            return self._fillet.length
        return float(self._edge_lengths.sum())

    def _edge(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        th = np.mod(np.asarray(theta, dtype=float), self.length)
        k = np.clip(np.searchsorted(self._starts, th, side="right") - 1, 0, len(self._starts) - 1)
        return k, th - self._starts[k]

    def position(self, theta: np.ndarray) -> np.ndarray:
        if self.turn_radius is not None:
            return self._fillet.position(theta)
        k, s = self._edge(theta)
        v = self._vertices
        d = (np.roll(v, -1, axis=0) - v) / self._edge_lengths[:, None]
        return v[k] + s[..., None] * d[k]

    def heading(self, theta: np.ndarray) -> np.ndarray:
        if self.turn_radius is not None:
            return self._fillet.heading(theta)
        k, _ = self._edge(theta)
        v = self._vertices
        d = np.roll(v, -1, axis=0) - v
        return np.mod(np.arctan2(d[k, 1], d[k, 0]), 2 * np.pi)

    @property
    def resolution(self) -> float:
        if self.turn_radius is not None:
            return self._fillet.resolution
        return min(self.length / 2048.0, float(self._edge_lengths.min()) / 4.0)

    @cached_property
    def _line(self) -> ClosedPolyline:
        return ClosedPolyline(self._vertices)
