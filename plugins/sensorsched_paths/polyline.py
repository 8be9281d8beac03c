"""Arc-length parameterisation of a closed polyline (a helper, not a component)."""

from __future__ import annotations

import numpy as np

__all__ = ["ClosedPolyline"]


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
