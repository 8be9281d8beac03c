"""The geometry of a scenario drawing (:func:`~.figures.draw_scenario`), in metres and before any axes:
each vehicle's path sampled and simplified, the lanes of vehicles that share a path, the sensing regions,
the path cut into runs of equal speed, and each vehicle with its footprint where a schedule starts it.

Only the public :class:`~sensorsched.interfaces.Path` and ``Footprint`` interfaces are asked; points and
sensing intervals come from the trial record.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...record import TrialRecord

__all__ = ["Scene", "simplify"]


def runs(alpha: np.ndarray) -> list[tuple[int, int]]:
    """Runs of equal inverse speed: (first segment, one past the last)."""
    edges = np.flatnonzero(np.diff(alpha) != 0) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges, [alpha.size]])
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def simplify(xy: np.ndarray, tol: float) -> np.ndarray:
    """Indices of the vertices of the polyline ``xy`` (M, 2) that Ramer-Douglas-Peucker keeps at tolerance
    ``tol`` (the first and last always): a straight stretch becomes one segment, a curve keeps what shows."""
    keep = np.zeros(len(xy), dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, len(xy) - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        a, b = xy[i], xy[j]
        d = b - a
        seg = xy[i + 1 : j] - a
        norm = math.hypot(*d)
        dist = np.abs(d[0] * seg[:, 1] - d[1] * seg[:, 0]) / norm if norm > 0 else np.hypot(seg[:, 0], seg[:, 1])
        k = int(np.argmax(dist))
        if dist[k] > tol:
            m = i + 1 + k
            keep[m] = True
            stack += [(i, m), (m, j)]
    return np.flatnonzero(keep)


def footprint_outline(footprint: Any, pose: np.ndarray, heading: float, tol: float) -> list[np.ndarray]:
    """The footprint's outline about ``pose`` at ``heading``, found on a grid (a list of closed polylines)."""
    import contourpy

    r = float(footprint.reach)
    g = np.linspace(-1.05 * r, 1.05 * r, 161)
    gx, gy = np.meshgrid(g, g)
    inside = np.asarray(footprint.contains(np.stack([gx, gy], -1), np.full(gx.shape, heading)), dtype=float)
    lines: Any = contourpy.contour_generator(gx, gy, inside).lines(0.5)
    return [np.asarray(c, dtype=float)[simplify(np.asarray(c, dtype=float), tol)] + pose for c in lines]


def _samples(vehicles: Sequence[tuple[Any, Any]], lengths: Sequence[float]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per vehicle: arc positions (m) along its path, fine enough to draw, and the positions there (M, 2)."""
    samples = []
    for (pth, _), L in zip(vehicles, lengths, strict=True):
        step = min(float(getattr(pth, "resolution", L / 2048)), L / 400)
        th = np.linspace(0.0, L, int(math.ceil(L / step)) + 1)
        samples.append((th, np.asarray(pth.position(th), dtype=float)))
    return samples


@dataclass
class Scene:
    """One trial's vehicles and points as a drawing sees them.

    ``vehicles``: each vehicle's (path, footprint); ``lengths`` their path lengths (m); ``lane``: 0 for a
    vehicle with a path of its own, k for the k-th later vehicle on an earlier one's path (drawn beside
    it); ``samples``: per vehicle, arcs (m) and positions (M, 2), and ``kept`` which of them simplification
    keeps; ``points``: the points' positions (N, 2),
    NaN where a point has none; ``every``: every position drawn (for the extent and the limits).
    """

    vehicles: list[tuple[Any, Any]]
    lengths: list[float]
    lane: list[int]
    samples: list[tuple[np.ndarray, np.ndarray]]
    points: np.ndarray
    every: np.ndarray
    extent: float
    kept: list[np.ndarray] = field(default_factory=list)  # per vehicle, (M,) bool
    _outlines: dict[tuple[int, float], tuple[np.ndarray, list[np.ndarray]]] = field(default_factory=dict)

    @classmethod
    def of(cls, rec: TrialRecord, vehicles: Sequence[tuple[Any, Any]]) -> Scene:
        """The scene of ``rec`` flown by ``vehicles`` (only the first when the record has another count)."""
        vehicles = list(vehicles)
        lengths = [float(x) for x in (rec.path_lengths or [rec.path_length])]
        if len(lengths) != len(vehicles):
            vehicles, lengths = vehicles[:1], lengths[:1]
        # vehicles that share a path: the second and later are drawn beside it, to its right, one lane each
        lane = [sum(vehicles[u][0] is vehicles[v][0] for u in range(v)) for v in range(len(vehicles))]
        samples = _samples(vehicles, lengths)
        pxy = np.array([p.xy if p.xy is not None else (math.nan, math.nan) for p in rec.points], dtype=float)
        every = np.vstack([xy for _, xy in samples] + ([pxy[np.all(np.isfinite(pxy), axis=1)]] if len(pxy) else []))
        extent = float(np.ptp(every, axis=0).max()) or 1.0
        scene = cls(vehicles, lengths, lane, samples, pxy, every, extent)
        scene.kept = [np.isin(np.arange(th.size), simplify(xy, scene.tol)) for th, xy in samples]
        return scene

    @property
    def count(self) -> int:
        """The number of vehicles drawn."""
        return len(self.vehicles)

    @property
    def tol(self) -> float:
        """The simplification tolerance (m): well under a pixel of a panel at 300 dpi, so what it drops
        never shows."""
        return self.extent / 1500

    def beside(self, v: int, theta: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Positions ``q`` at arcs ``theta`` of vehicle v's path moved into the vehicle's lane."""
        if not self.lane[v]:
            return q
        hd = np.asarray(self.vehicles[v][0].heading(np.mod(theta, self.lengths[v])), dtype=float)
        d = 0.03 * self.extent * self.lane[v]
        return np.column_stack([q[:, 0] + d * np.sin(hd), q[:, 1] - d * np.cos(hd)])

    def alphas(self, s: Any) -> list[np.ndarray]:
        """Each vehicle's inverse speeds (s/m) per segment under schedule ``s``."""
        if s.vehicles is not None and len(s.vehicles) == self.count:
            return [np.asarray(v.alpha, dtype=float) for v in s.vehicles]
        return [np.asarray(s.alpha, dtype=float)] * self.count

    def starts(self, s: Any) -> list[float]:
        """Each vehicle's arc (m) at t = 0 under schedule ``s``."""
        if s.vehicles is not None and len(s.vehicles) == self.count:
            return [float(v.start) for v in s.vehicles]
        return [0.0] * self.count

    def region_lines(self, rec: TrialRecord) -> list[np.ndarray]:
        """The sensing regions as polylines just left of each path (once per path, not per lane)."""
        off = 0.035 * self.extent
        lines = []
        for v, ((pth, _), L) in enumerate(zip(self.vehicles, self.lengths, strict=True)):
            if self.lane[v]:
                continue  # the same path and regions as an earlier vehicle's
            for p in rec.points:
                ivs = p.intervals if v == 0 or p.intervals_by_vehicle is None else p.intervals_by_vehicle[v]
                for a, b in ivs:
                    seg = np.linspace(a, b if b > a else b + L, 60)
                    q = np.asarray(pth.position(np.mod(seg, L)), dtype=float)
                    hd = np.asarray(pth.heading(np.mod(seg, L)), dtype=float)
                    line = np.column_stack([q[:, 0] - off * np.sin(hd), q[:, 1] + off * np.cos(hd)])
                    lines.append(line[simplify(line, self.tol)])
        return lines

    def speed_runs(self, s: Any) -> tuple[list[np.ndarray], list[float]]:
        """Schedule ``s``'s paths cut into runs of equal speed: the polylines (in their lanes) and the speed
        (m/s) of each."""
        pieces, speeds = [], []
        for v, alpha in enumerate(self.alphas(s)):
            (pth, _), L = self.vehicles[v], self.lengths[v]
            th, xy = self.samples[v]
            J = alpha.size
            for j0, j1 in runs(alpha):
                keep = (th > j0 * L / J) & (th < j1 * L / J) & self.kept[v]
                arc = np.concatenate([[j0 * L / J], th[keep], [j1 * L / J]])
                ends = np.asarray(pth.position(arc[[0, -1]]), dtype=float)
                pieces.append(self.beside(v, arc, np.vstack([ends[:1], xy[keep], ends[1:]])))
                speeds.append(1.0 / alpha[j0])
        return pieces, speeds

    def at_start(self, v: int, start: float) -> tuple[np.ndarray, list[np.ndarray]]:
        """Vehicle v's position at arc ``start`` and its footprint's outline there (cached)."""
        if (v, start) not in self._outlines:
            pth, fp = self.vehicles[v]
            theta = np.array(float(np.mod(start, self.lengths[v])))
            pose = np.asarray(pth.position(theta), dtype=float)
            self._outlines[(v, start)] = (pose, footprint_outline(fp, pose, float(pth.heading(theta)), self.tol))
        return self._outlines[(v, start)]

    def limits(self) -> tuple[float, float, float, float]:
        """The axes' limits (x0, x1, y0, y1), m: everything drawn with a margin."""
        pad = 0.12 * self.extent
        x0, y0 = np.nanmin(self.every, axis=0) - pad
        x1, y1 = np.nanmax(self.every, axis=0) + pad
        return x0, x1, y0, y1

    def path_text(self) -> str:
        """The paths in words, for the figure's title: ``a 300 m path``, ``the paths of 2 vehicles (...)``."""
        K, lengths = self.count, self.lengths
        own = [L for v, L in enumerate(lengths) if not self.lane[v]]
        on = (f"a {lengths[0]:.4g} m path" if K == 1 else f"the {own[0]:.4g} m path of {K} vehicles" if len(own) == 1
              else f"the paths of {K} vehicles ({', '.join(f'{L:.4g}' for L in own)} m)")
        if K > len(own):
            on += "; a vehicle sharing a path drawn beside it"
        return on
