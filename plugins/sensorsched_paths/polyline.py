"""Arc-length parameterisation of a closed polyline, sharp or with filleted corners (helpers, not
components)."""

from __future__ import annotations

import numpy as np

from sensorsched import Corner, ParameterError

__all__ = ["ClosedPolyline", "FilletedPolyline", "fillet", "TurnsOfPolyline"]


class ClosedPolyline:
    """Closed polyline through ``vertices`` (shape (n, 2), m, n >= 2); the last vertex joins the first.

    Edges must have positive length. theta = 0 at the first vertex; the heading is the direction of
    the edge that theta lies on (the edge it starts, at a vertex).
    """

    def __init__(self, vertices: np.ndarray):
        v = np.asarray(vertices, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 2:
            raise ValueError("a closed polyline needs at least 2 vertices of shape (2,)")
        self.vertices = v
        d = np.roll(v, -1, axis=0) - v
        self.edge_lengths = np.linalg.norm(d, axis=1)
        if np.any(self.edge_lengths <= 0):
            raise ValueError("a closed polyline cannot have an edge of zero length")
        self.directions = d / self.edge_lengths[:, None]
        self.headings = np.mod(np.arctan2(d[:, 1], d[:, 0]), 2 * np.pi)
        self.starts = np.concatenate([[0.0], np.cumsum(self.edge_lengths)[:-1]])
        self.length = float(self.edge_lengths.sum())

    def _edge(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        th = np.mod(np.asarray(theta, dtype=float), self.length)
        k = np.clip(np.searchsorted(self.starts, th, side="right") - 1, 0, self.starts.size - 1)
        return k, th - self.starts[k]

    def position(self, theta: np.ndarray) -> np.ndarray:
        """Position at arc length theta (m, shape S); returns S + (2,)."""
        k, s = self._edge(theta)
        return self.vertices[k] + s[..., None] * self.directions[k]

    def heading(self, theta: np.ndarray) -> np.ndarray:
        """Edge direction (radians, in [0, 2 pi)) at arc length theta; shape S."""
        k, _ = self._edge(theta)
        return self.headings[k]

    def turns(self) -> np.ndarray:
        """Signed change of heading at each vertex k (radians, in (-pi, pi], counter-clockwise positive):
        from the direction of edge k - 1 to that of edge k; shape (n,)."""
        d_in = np.roll(self.directions, 1, axis=0)
        d_out = self.directions
        cross = d_in[:, 0] * d_out[:, 1] - d_in[:, 1] * d_out[:, 0]
        dot = np.einsum("ij,ij->i", d_in, d_out)
        turn = np.arctan2(cross, dot)
        return np.where(turn <= -np.pi, np.pi, turn)

    def corners(self) -> tuple[Corner, ...]:
        """The vertices where the heading changes, as stop-and-turn corners (arc position, |turn|)."""
        turn = np.abs(self.turns())
        return tuple(Corner(float(self.starts[k]), float(turn[k])) for k in range(turn.size) if turn[k] > 0)


class FilletedPolyline:
    """Closed polyline through ``vertices`` (shape (n, 2), m) with every corner rounded by a circular arc of
    radius ``radius`` (m) tangent to both edges: the turn model *fillet*.

    At a vertex turning by phi (radians, unsigned) the arc leaves the incoming edge ``radius * tan(phi / 2)``
    m before the vertex and joins the outgoing edge as far after it, and is ``radius * phi`` m long; the
    straight part of every edge is what the two arcs at its ends leave of it. theta = 0 is the middle of
    the arc at the first vertex (the point of the path nearest that vertex), so the path tends to the
    sharp polyline as the radius tends to 0. A fillet that does not fit (the arcs at the two ends of an
    edge need more than the edge, or a turn of pi: the vehicle would reverse) raises ValueError naming the
    vertex.

    The path is a chain of pieces, each a straight line (curvature 0) or an arc (signed curvature
    +-1 / radius): piece p starts at arc ``starts[p]`` (m, from the start of the first arc), at ``points[p]``
    heading ``headings[p]`` and has length ``lengths[p]``.
    """

    def __init__(self, vertices: np.ndarray, radius: float):
        line = ClosedPolyline(vertices)
        r = float(radius)
        if not (np.isfinite(r) and r > 0):
            raise ValueError(f"a fillet radius must be a positive length in m, got {radius!r}")
        turn = line.turns()
        if np.any(np.abs(turn) >= np.pi * (1 - 1e-12)):
            k = int(np.argmax(np.abs(turn)))
            raise ValueError(f"vertex {k} turns the path back on itself (180 degrees): no fillet fits there")
        tangent = r * np.tan(np.abs(turn) / 2.0)  # from each vertex to where its arc meets the edges
        straight = line.edge_lengths - tangent - np.roll(tangent, -1)
        tol = 1e-9 * line.length
        if np.any(straight < -tol):
            k = int(np.argmin(straight))
            raise ValueError(f"the fillets of radius {r:g} m at vertices {k} and {(k + 1) % turn.size} need "
                             f"{tangent[k] + tangent[(k + 1) % turn.size]:.6g} m of the {line.edge_lengths[k]:.6g} m "
                             "edge between them")
        straight = np.maximum(straight, 0.0)
        n = turn.size
        kinds, lengths, kappas, points, headings = [], [], [], [], []
        for k in range(n):  # the arc at vertex k, then the straight part of edge k
            h_in = line.headings[k - 1]
            if turn[k] != 0:
                kinds.append(1)
                lengths.append(r * abs(turn[k]))
                kappas.append(np.sign(turn[k]) / r)
                points.append(line.vertices[k] - tangent[k] * line.directions[k - 1])
                headings.append(h_in)
            if straight[k] > 0:
                kinds.append(0)
                lengths.append(straight[k])
                kappas.append(0.0)
                points.append(line.vertices[k] + tangent[k] * line.directions[k])
                headings.append(line.headings[k])
        self.radius = r
        self.vertices = line.vertices
        self.lengths = np.array(lengths, dtype=float)
        self.kappa = np.array(kappas, dtype=float)
        self.points = np.array(points, dtype=float).reshape(-1, 2)
        self.headings = np.array(headings, dtype=float)
        self.starts = np.concatenate([[0.0], np.cumsum(self.lengths)[:-1]])
        self.length = float(self.lengths.sum())
        self.edge_lengths = line.edge_lengths
        #: arc from the start of the first piece to theta = 0 (the middle of the first vertex's arc)
        self.offset = 0.5 * r * abs(float(turn[0]))

    def _piece(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = np.mod(np.asarray(theta, dtype=float) + self.offset, self.length)
        p = np.clip(np.searchsorted(self.starts, s, side="right") - 1, 0, self.starts.size - 1)
        return p, s - self.starts[p]

    def position(self, theta: np.ndarray) -> np.ndarray:
        """Position at arc length theta (m, shape S); returns S + (2,)."""
        p, u = self._piece(theta)
        k, h = self.kappa[p], self.headings[p]
        half = 0.5 * k * u
        safe = np.where(k == 0, 1.0, k)
        chord = np.where(k == 0, u, 2.0 * np.sin(half) / safe)  # the chord of the arc from the piece's start
        ang = h + half
        return self.points[p] + chord[..., None] * np.stack([np.cos(ang), np.sin(ang)], -1)

    def heading(self, theta: np.ndarray) -> np.ndarray:
        """Direction of travel (radians, in [0, 2 pi)) at arc length theta; shape S."""
        p, u = self._piece(theta)
        return np.mod(self.headings[p] + self.kappa[p] * u, 2 * np.pi)

    def curvature(self, theta: np.ndarray) -> np.ndarray:
        """Unsigned curvature (1/m): 1 / radius on the arcs, 0 on the straights; shape S."""
        p, _ = self._piece(theta)
        return np.abs(self.kappa[p])

    def breaks(self) -> np.ndarray:
        """Arc positions (m, in [0, L), sorted) where an arc meets a straight."""
        b = np.mod(self.starts - self.offset, self.length)
        b = np.where(np.abs(b - self.length) <= 1e-12 * self.length, 0.0, b)
        return np.unique(b)

    def max_curvature_over(self, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        """Exact largest curvature over each stretch [start, end] (m, shapes (M,)): 1 / radius when the
        stretch meets an arc, else 0."""
        a = np.mod(np.asarray(start, dtype=float).reshape(-1) + self.offset, self.length)
        b = a + np.clip(np.asarray(end, dtype=float).reshape(-1) - np.asarray(start, dtype=float).reshape(-1),
                        0.0, self.length)
        arcs = np.flatnonzero(self.kappa != 0)
        lo = np.concatenate([self.starts[arcs], self.starts[arcs] + self.length])
        hi = lo + np.concatenate([self.lengths[arcs], self.lengths[arcs]])
        # open overlap, or a stretch of zero length on the arc (a touching end does not count)
        meets = ((lo[None, :] < b[:, None]) | (lo[None, :] <= a[:, None])) & (hi[None, :] > a[:, None])
        return np.where(meets.any(axis=1), 1.0 / self.radius, 0.0)

    @property
    def resolution(self) -> float:
        """L / 2048, or a quarter of the shortest straight or a sixteenth of the radius when smaller."""
        straights = self.lengths[self.kappa == 0]
        shortest = float(straights.min()) / 4.0 if straights.size else np.inf
        return float(min(self.length / 2048.0, shortest, self.radius / 16.0))


def fillet(vertices: np.ndarray, radius: float | None) -> FilletedPolyline:
    """:class:`FilletedPolyline` of ``vertices`` and ``radius``; a radius that is not a positive length or
    a fillet that does not fit is a :class:`~sensorsched.ParameterError` on ``turn_radius``."""
    if radius is None or isinstance(radius, bool) or not (np.isfinite(radius) and radius > 0):
        raise ParameterError("turn_radius", f"must be a positive radius in m, got {radius!r}")
    try:
        return FilletedPolyline(vertices, float(radius))
    except ValueError as e:
        raise ParameterError("turn_radius", str(e)) from None


class TurnsOfPolyline:
    """The Path methods of a path flown along a closed polyline with ``turn_radius`` (None: sharp corners
    flown as stop-and-turns; a radius: filleted corners), for the route paths to share. The class using
    it provides ``_line`` (the sharp :class:`ClosedPolyline`), ``_fillet`` and ``turn_radius``."""

    turn_radius: float | None

    @property
    def _line(self) -> ClosedPolyline:  # pragma: no cover - every user provides it
        raise NotImplementedError

    @property
    def _fillet(self) -> FilletedPolyline:  # pragma: no cover - every user provides it
        raise NotImplementedError

    def curvature(self, theta: np.ndarray) -> np.ndarray:
        if self.turn_radius is not None:
            return self._fillet.curvature(theta)
        return np.zeros(np.shape(theta))

    def corners(self) -> tuple[Corner, ...]:
        return () if self.turn_radius is not None else self._line.corners()

    def curvature_breaks(self) -> np.ndarray:
        return self._fillet.breaks() if self.turn_radius is not None else np.zeros(0)

    def max_curvature_over(self, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        if self.turn_radius is not None:
            return self._fillet.max_curvature_over(start, end)
        return np.zeros(np.asarray(start).reshape(-1).shape)
