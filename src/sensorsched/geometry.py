"""Sensing intervals {theta | q in B(theta)} of points along a path, from the footprint's geometry, and
the speed caps a lateral-acceleration limit puts on a vehicle flying the path (:func:`speed_caps`).

The search samples the path on a uniform grid no coarser than the path's and the footprint's
resolutions, keeps the grid positions within reach of each point (a query of square cells as wide as
the reach, so the command line starts without scipy), and refines every change of inside/outside by
bisection to well below 1e-9 m. An interval shorter than the grid step that falls entirely between two
grid positions can be missed; the step is at most 1/8 of the footprint's smallest feature, so this only
happens at a footprint's extreme corner.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .interfaces import Footprint, Path
from .intervals import SensingInterval

__all__ = ["sensing_intervals", "PathGrid", "SpeedCaps", "speed_caps"]

MAX_GRID = 5e6  # samples of the path grid; beyond this the search is refused, not attempted
_BISECTIONS = 60  # halves a grid step of up to ~1e5 m to below 1e-12 m


class _Cells:
    """Planar points bucketed in square cells of side ``size`` (m): every point within ``size`` of a query
    lies in the query's cell or one of its eight neighbours.

    ``xy``: shape (G, 2), m. Cells are keyed by their integer coordinates in one sorted int64 array, so
    memory grows with the points, not with the area they span (a long route, a small footprint).
    """

    def __init__(self, xy: np.ndarray, size: float) -> None:
        self.xy, self.size = xy, float(size)
        cell = np.floor(xy / self.size).astype(np.int64)
        self.lo = cell.min(axis=0)
        self.span = cell.max(axis=0) - self.lo + 1
        key = self._key(cell - self.lo)
        self.order = np.argsort(key, kind="stable")
        self.keys, self.starts, counts = np.unique(key[self.order], return_index=True, return_counts=True)
        self.ends = self.starts + counts

    def _key(self, c: np.ndarray) -> np.ndarray:
        return c[..., 0] * self.span[1] + c[..., 1]

    def within(self, q: np.ndarray, r: float) -> list[np.ndarray]:
        """For each query point of ``q`` (shape (N, 2), m), the sorted indices of the points at most
        ``r`` <= ``size`` away."""
        if not r <= self.size:
            raise ValueError(f"query radius {r} exceeds the cell size {self.size}")
        around = np.array([(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1)], dtype=np.int64)
        c = np.floor(q / self.size).astype(np.int64)[:, None, :] + around[None, :, :] - self.lo  # (N, 9, 2)
        valid = np.all((c >= 0) & (c < self.span), axis=2)
        key = self._key(np.where(valid[..., None], c, 0))
        at = np.minimum(np.searchsorted(self.keys, key), self.keys.size - 1)
        hit = valid & (self.keys[at] == key)
        out = []
        for i in range(q.shape[0]):
            cells = at[i][hit[i]]
            if not cells.size:
                out.append(np.zeros(0, dtype=np.int64))
                continue
            runs = zip(self.starts[cells], self.ends[cells], strict=True)
            idx = self.order[np.concatenate([np.arange(a, b) for a, b in runs])]
            d = self.xy[idx] - q[i]
            out.append(np.sort(idx[np.einsum("ij,ij->i", d, d) <= r * r]))
        return out


class PathGrid:
    """A path sampled at a uniform arc step, its samples bucketed by position; reused across point sets."""

    def __init__(self, path: Path, footprint: Footprint):
        self.path, self.footprint = path, footprint
        L = float(path.length)
        step = min(path.resolution, footprint.resolution / 8.0)
        if not (np.isfinite(L) and np.isfinite(step) and step > 0 and L / step <= MAX_GRID):
            from .errors import ScenarioError

            raise ScenarioError(f"scenario: a path of {L:g} m searched at {step:g} m steps needs more than "
                                f"{MAX_GRID:.0e} samples; the path is too long for the footprint's size")
        self.G = max(int(np.ceil(L / step)), 16)
        self.h = L / self.G
        self.theta = np.arange(self.G) * self.h
        self.xy = path.position(self.theta)
        self.heading = path.heading(self.theta)
        self._cells: _Cells | None = None  # built at the first query: its cells are as wide as the reach

    @property
    def homogeneous(self) -> bool:
        """Whether on-path sensing intervals are shifts of one reference (homogeneous path, heading-
        relative footprint)."""
        return bool(getattr(self.path, "homogeneous", False) and self.footprint.heading_relative)

    def reference(self) -> tuple[SensingInterval, ...]:
        """Sensing intervals of the on-path point at theta = 0 (cached)."""
        ref = self.__dict__.get("_reference")
        if ref is None:
            ref = self.intervals(self.path.position(np.zeros(1)))[0]
            self.__dict__["_reference"] = ref
        return ref

    def on_path_intervals(self, arc: np.ndarray) -> list[tuple[SensingInterval, ...]]:
        """Sensing intervals of points on the path at arc positions ``arc`` (m), shape (N,).

        On a homogeneous path with a heading-relative footprint these are the reference intervals
        shifted by each position (exact up to rounding); otherwise the general search.
        """
        arc = np.asarray(arc, dtype=float)
        if not self.homogeneous:
            return self.intervals(self.path.position(arc))
        L = float(self.path.length)
        ref = self.reference()
        if len(ref) == 1 and ref[0].length(L) >= L:
            return [ref] * arc.size
        out = []
        for s in arc:
            ivs = tuple(SensingInterval(float(np.mod(iv.start + s, L)), float(np.mod(iv.end + s, L))) for iv in ref)
            out.append(tuple(sorted(ivs, key=lambda iv: iv.start)))
        return out

    def _inside(self, theta: np.ndarray, q: np.ndarray) -> np.ndarray:
        return self.footprint.contains(q - self.path.position(theta), self.path.heading(theta))

    def intervals(self, xy: np.ndarray) -> list[tuple[SensingInterval, ...]]:
        """Sensing intervals of each point of ``xy`` (shape (N, 2), m); a tuple per point, sorted."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        L, G, h = float(self.path.length), self.G, self.h
        r = self.footprint.reach + 1.5 * h
        if self._cells is None:
            self._cells = _Cells(self.xy, r)
        near = self._cells.within(xy, r)
        # Per point: candidate grid indices, inside flags, and transitions g -> g + 1.
        lo_t, q_of, rising, owner, always = [], [], [], [], []
        for i, cand in enumerate(near):
            if not cand.size:
                continue
            g = cand
            inside_g = self.footprint.contains(xy[i] - self.xy[g], self.heading[g])
            if not inside_g.any():
                continue
            inside = np.zeros(G, dtype=bool)
            inside[g[inside_g]] = True
            if inside_g.all() and g.size == G:
                always.append(i)
                continue
            nxt = np.roll(inside, -1)
            cg = np.union1d(g, (g - 1) % G)
            change = cg[inside[cg] != nxt[cg]]
            lo_t.append(self.theta[change])
            q_of.append(np.repeat(xy[i][None, :], change.size, axis=0))
            rising.append(~inside[change])
            owner.append(np.full(change.size, i))
        out: list[tuple[SensingInterval, ...]] = [() for _ in range(xy.shape[0])]
        for i in always:
            out[i] = (SensingInterval(0.0, L),)
        if not lo_t:
            return out
        lo = np.concatenate(lo_t)
        q = np.concatenate(q_of)
        up = np.concatenate(rising)
        who = np.concatenate(owner)
        # Bisect every transition at once: invariant inside(lo) != inside(hi), hi = lo + width.
        width = np.full(lo.size, h)
        lo_state = ~up
        for _ in range(_BISECTIONS):
            width = width * 0.5
            mid = lo + width
            s = self._inside(np.mod(mid, L), q)
            move = s == lo_state
            lo = np.where(move, mid, lo)
        edge = np.mod(lo + width, L)
        edge = np.where(np.abs(edge - L) < 1e-12 * L, 0.0, edge)
        for i in np.unique(who):
            sel = who == i
            th, st = edge[sel], up[sel]
            order = np.argsort(th)
            th, st = th[order], st[order]
            # rotate so that the list starts at a rising edge; edges then alternate start, end
            first = int(np.argmax(st))
            th, st = np.roll(th, -first), np.roll(st, -first)
            ivs = [SensingInterval(float(th[k]), float(th[k + 1])) for k in range(0, th.size - 1, 2)]
            out[i] = tuple(sorted(ivs, key=lambda iv: iv.start))
        return out


def sensing_intervals(path: Path, footprint: Footprint, xy: np.ndarray) -> list[tuple[SensingInterval, ...]]:
    """Sensing intervals of the points ``xy`` (shape (N, 2), m) for a footprint carried along ``path``."""
    return PathGrid(path, footprint).intervals(xy)


class SpeedCaps(NamedTuple):
    """A piecewise-constant speed cap along one lap of a path: on stretch m, from ``breaks[m]`` to
    ``breaks[m + 1]`` (m), the speed may not exceed ``caps[m]`` (m/s; inf: no cap). ``breaks`` (M + 1,)
    rises from 0 to L, never decreasing; a stretch of zero length (two equal breaks) caps the speed at one
    arc position only: a corner."""

    breaks: np.ndarray
    caps: np.ndarray


def speed_caps(path: Path, a_lat: float, *, corner_speed: float, step: float | None = None) -> SpeedCaps:
    """The speed caps sqrt(a_lat / kappa) of a lateral-acceleration limit along ``path``, safe on every
    stretch: the cap of a stretch is the least over it (kappa the path's largest curvature there,
    :meth:`~sensorsched.interfaces.Path.max_curvature_over`).

    Parameters
    ----------
    path : Path
        The path; it must give its curvature (:meth:`~sensorsched.interfaces.Path.curvature`).
    a_lat : float
        The largest lateral (centripetal) acceleration v^2 kappa the vehicle may have, m/s^2, > 0.
    corner_speed : float
        The speed cap (m/s) at each of the path's corners (:meth:`~sensorsched.interfaces.Path.corners`),
        where the heading jumps: the stop of the stop-and-turn model. A flown speed stays positive, so a
        vehicle limited to ``v_min`` < v passes there at its ``v_min``; give that.
    step : float, optional
        The longest stretch (m); default 4 times the path's resolution. The path's curvature breaks and
        corners are always stretch ends; neighbouring stretches of equal caps are merged (a circle has one).

    Returns
    -------
    SpeedCaps
        ``breaks`` (M + 1,) m and ``caps`` (M,) m/s.
    """
    if not (np.isfinite(a_lat) and a_lat > 0):
        raise ValueError(f"a_lat must be a positive acceleration in m/s^2, got {a_lat!r}")
    if not (np.isfinite(corner_speed) and corner_speed >= 0):
        raise ValueError(f"corner_speed must be a speed >= 0 in m/s, got {corner_speed!r}")
    L = float(path.length)
    h = float(step) if step is not None else 4.0 * float(path.resolution)
    if not (np.isfinite(h) and h > 0):
        raise ValueError(f"step must be a positive length in m, got {step!r}")
    corners = np.array([c.theta for c in path.corners()], dtype=float)
    ends = np.unique(np.concatenate([[0.0, L], np.asarray(path.curvature_breaks(), dtype=float), corners]))
    ends = ends[(ends >= 0) & (ends <= L)]
    pieces = [np.linspace(a, b, max(int(np.ceil((b - a) / h)), 1) + 1)[:-1] for a, b in zip(ends[:-1], ends[1:],
                                                                                             strict=True)]
    lo = np.concatenate(pieces)
    hi = np.append(lo[1:], L)
    kappa = np.asarray(path.max_curvature_over(lo, hi), dtype=float)
    with np.errstate(divide="ignore"):
        cap = np.where(kappa > 0, np.sqrt(a_lat / np.where(kappa > 0, kappa, 1.0)), np.inf)
    keep = np.concatenate([[True], cap[1:] != cap[:-1]]) | np.isin(lo, corners)  # merge equal neighbours
    breaks, caps = np.append(lo[keep], L), cap[keep]
    if corners.size:  # a zero-length stretch at each corner, just before the stretch it starts
        at = np.searchsorted(breaks, corners)
        breaks = np.insert(breaks, at, corners)
        caps = np.insert(caps, at, corner_speed)
    return SpeedCaps(breaks, caps)
