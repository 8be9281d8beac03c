"""A closed periodic cubic spline through waypoints, parameterised by arc length.

The curve r(u) = (x(u), y(u)) is a periodic cubic spline (``scipy.interpolate.CubicSpline`` with
``bc_type="periodic"``) through the waypoints at chord-length parameters u_k (the cumulative
distances between consecutive waypoints). Arc length S(u) = int_0^u |r'(v)| dv is tabulated with
8-point Gauss-Legendre quadrature on 16 sub-intervals of every knot interval; ``position(theta)``
inverts S by Newton's method started from the table (|r'| is the derivative of S), so the vehicle
moves at unit speed along the curve to rounding error (about 1e-12 m).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from sensorsched import ParameterError, Path

if TYPE_CHECKING:  # scipy.interpolate is imported on first use: it costs 0.3 s at start-up
    from scipy.interpolate import CubicSpline

__all__ = ["Spline"]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
_GL_X = 0.5 * (_GL_X + 1.0)  # nodes on [0, 1]
_GL_W = 0.5 * _GL_W  # weights on [0, 1]
_SUB = 16  # table sub-intervals per knot interval
_NEWTON = 5  # Newton steps from the tabulated guess (quadratic convergence; 2 already reach ~1e-10 m)


@dataclass(frozen=True, kw_only=True)
class Spline(Path):
    """Closed periodic cubic spline through ``waypoints`` ([[x, y], ...] in m), travelled in their order.

    theta = 0 at the first waypoint; the heading is the direction of the curve's tangent. A last
    waypoint equal to the first is dropped (the curve closes by itself). Consecutive waypoints must
    differ, and the spline must not have a cusp (a point where it stops and turns back).
    """

    name: ClassVar[str] = "spline"
    waypoints: tuple[tuple[float, float], ...] = field(default=())

    def __post_init__(self) -> None:
        raw = np.asarray(self.waypoints, dtype=float)
        if raw.ndim != 2 or raw.shape[1:] != (2,) or not np.all(np.isfinite(raw)):
            raise ParameterError("waypoints", "needs a list of finite [x, y] pairs (m)")
        w = self._w
        if w.shape[0] < 3:
            raise ParameterError("waypoints", f"needs at least 3 distinct waypoints, got {w.shape[0]}")
        gaps = np.linalg.norm(np.roll(w, -1, axis=0) - w, axis=1)
        if np.any(gaps <= 1e-12 * max(1.0, float(np.abs(w).max()))):
            k = int(np.argmin(gaps))
            raise ParameterError(f"waypoints[{k}]", "repeats the next waypoint")
        u = np.linspace(0.0, self._U, 64 * w.shape[0], endpoint=False)
        speed = np.linalg.norm(self._derivative(u), axis=-1)
        if speed.min() <= 1e-6 * self._U / w.shape[0]:
            raise ParameterError("waypoints", "the spline through them has a cusp; move or add waypoints")

    # --- the spline in its chord-length parameter u ---------------------------------------------
    @cached_property
    def _w(self) -> np.ndarray:
        """The waypoints as an (n, 2) array, without a closing repeat of the first."""
        w = np.asarray(self.waypoints, dtype=float)
        return w[:-1] if w.shape[0] > 1 and np.array_equal(w[0], w[-1]) else w

    @cached_property
    def _knots(self) -> np.ndarray:
        w = self._w
        ext = np.vstack([w, w[:1]])
        return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ext, axis=0), axis=1))])

    @property
    def _U(self) -> float:
        return float(self._knots[-1])

    @cached_property
    def _spline(self) -> CubicSpline:
        from scipy.interpolate import CubicSpline

        w = self._w
        return CubicSpline(self._knots, np.vstack([w, w[:1]]), bc_type="periodic")

    @cached_property
    def _derivative(self) -> CubicSpline:
        return self._spline.derivative()

    def _speed(self, u: np.ndarray) -> np.ndarray:
        return np.linalg.norm(self._derivative(u), axis=-1)

    @cached_property
    def _table(self) -> tuple[np.ndarray, np.ndarray]:
        """Table nodes u (sub-divided knots) and the arc length S at each, both shape (n * _SUB + 1,)."""
        k = self._knots
        sub = [np.linspace(k[i], k[i + 1], _SUB, endpoint=False) for i in range(k.size - 1)]
        u = np.concatenate(sub + [k[-1:]])
        h = np.diff(u)
        q = u[:-1, None] + h[:, None] * _GL_X[None, :]
        pieces = (self._speed(q) * _GL_W[None, :]).sum(axis=1) * h
        return u, np.concatenate([[0.0], np.cumsum(pieces)])

    def _u_of(self, theta: np.ndarray) -> np.ndarray:
        """Spline parameter u at arc length theta (taken modulo L), same shape."""
        th = np.mod(np.asarray(theta, dtype=float), self.length)
        u_tab, s_tab = self._table
        j = np.clip(np.searchsorted(s_tab, th, side="right") - 1, 0, u_tab.size - 2)
        u0, s0 = u_tab[j], s_tab[j]
        frac = (th - s0) / (s_tab[j + 1] - s0)
        u = u0 + frac * (u_tab[j + 1] - u0)
        for _ in range(_NEWTON):
            h = u - u0
            q = u0[..., None] + h[..., None] * _GL_X
            s = s0 + h * (self._speed(q) * _GL_W).sum(axis=-1)
            u = u - (s - th) / self._speed(u)
            u = np.clip(u, u_tab[j], u_tab[j + 1])
        return u

    # --- the Path interface -----------------------------------------------------------------------
    @property
    def length(self) -> float:
        return float(self._table[1][-1])

    def position(self, theta: np.ndarray) -> np.ndarray:
        return self._spline(self._u_of(theta))

    def heading(self, theta: np.ndarray) -> np.ndarray:
        d = self._derivative(self._u_of(theta))
        return np.mod(np.arctan2(d[..., 1], d[..., 0]), 2 * np.pi)

    @property
    def waypoint_positions(self) -> np.ndarray:
        """Arc length (m) at which the curve passes each waypoint, shape (n,); the first is 0."""
        return self._table[1][: -1 : _SUB].copy()

    def curvature(self, theta: np.ndarray) -> np.ndarray:
        """|x'y'' - y'x''| / |r'|^3 (1/m) of the spline at the parameter u(theta), from its derivatives."""
        u = self._u_of(theta)
        return self._curvature_u(u)

    def _curvature_u(self, u: np.ndarray) -> np.ndarray:
        d1, d2 = self._derivative(u), self._second(u)
        cross = np.abs(d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0])
        return cross / np.linalg.norm(d1, axis=-1) ** 3  # type: ignore[no-any-return]

    @cached_property
    def _second(self) -> CubicSpline:
        return self._spline.derivative(2)

    @cached_property
    def max_curvature(self) -> float:
        """Largest curvature |x'y'' - y'x''| / |r'|^3 of the curve (1/m), from a dense sample."""
        u = np.linspace(0.0, self._U, 256 * self._w.shape[0], endpoint=False)
        return float(np.max(self._curvature_u(u)))

    @property
    def resolution(self) -> float:
        """L / 2048, or a 16th of the tightest radius of curvature when that is smaller."""
        kappa = self.max_curvature
        return min(self.length / 2048.0, 1.0 / (16.0 * kappa) if kappa > 0 else np.inf)
