"""Value objects: sensing intervals, points, scenarios and schedules (frozen, validated once)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from scipy import sparse

from .interfaces import Footprint, Path
from .profile import VelocityProfile

__all__ = ["SensingInterval", "Point", "PointSet", "Scenario", "Schedule"]


@dataclass(frozen=True)
class SensingInterval:
    """Arc-length interval [start, end) in m along the direction of travel; wraps past L when end < start."""

    start: float
    end: float

    def wraps(self) -> bool:
        return self.end < self.start

    def length(self, path_length: float) -> float:
        """Length in m."""
        d = self.end - self.start
        return d + path_length if d < 0 else d

    def pieces(self, path_length: float) -> list[tuple[float, float]]:
        """The interval as one or two non-wrapping pieces [a, b) within [0, L]."""
        if self.wraps():
            out = [(self.start, path_length)]
            if self.end > 0:
                out.append((0.0, self.end))
            return out
        return [(self.start, self.end)]

    def contains(self, theta: np.ndarray, path_length: float) -> np.ndarray:
        """Whether arc positions ``theta`` (in [0, L)) lie in [start, end)."""
        th = np.asarray(theta)
        if self.wraps():
            return (th >= self.start) | (th < self.end)
        return (th >= self.start) & (th < self.end)


@dataclass(frozen=True)
class Point:
    """A point of interest: planar position ``xy`` (m), arc ``position`` (m, NaN when not on the path),
    its sensing intervals along the path, and its observation noise variance ``V`` (> 0)."""

    xy: tuple[float, float]
    position: float
    intervals: tuple[SensingInterval, ...]
    V: float


@dataclass(frozen=True, eq=False)
class PointSet:
    """What a process model may use to build W: point coordinates and arc positions."""

    xy: np.ndarray  # (N, 2), m
    position: np.ndarray  # (N,), m; NaN for points off the path
    path_length: float

    def __len__(self) -> int:
        return int(self.xy.shape[0])

    def arc_distance(self) -> np.ndarray:
        """Shortest distance along the closed path between every pair of points, (N, N) in m."""
        d = np.abs(self.position[:, None] - self.position[None, :])
        return np.minimum(d, self.path_length - d)


@dataclass(frozen=True, eq=False)
class Scenario:
    """Everything a scheduler and an evaluator need about one trial's world.

    ``W`` is the per-second process covariance, shape (N,) when diagonal or (N, N); ``rate`` the sampling
    rate in Hz; ``v_min`` < ``v_max`` in m/s.
    """

    path: Path
    footprint: Footprint
    points: tuple[Point, ...]
    W: np.ndarray
    rate: float
    v_min: float
    v_max: float

    def __post_init__(self) -> None:
        w = np.array(self.W, dtype=float)
        w.setflags(write=False)
        object.__setattr__(self, "W", w)
        n = len(self.points)
        if w.shape not in ((n,), (n, n)):
            raise ValueError(f"W has shape {w.shape} for {n} points")

    # --- sizes and noise ------------------------------------------------------------------------
    @property
    def N(self) -> int:
        return len(self.points)

    @property
    def length(self) -> float:
        """Path length L in m."""
        return float(self.path.length)

    @cached_property
    def V(self) -> np.ndarray:
        """Observation noise variances, (N,)."""
        return np.array([p.V for p in self.points], dtype=float)

    @property
    def diagonal(self) -> bool:
        """True when W is diagonal (given as a vector, or a matrix with zero off-diagonal entries)."""
        return self.W.ndim == 1 or not np.any(self.W - np.diag(np.diag(self.W)))

    @cached_property
    def W_diag(self) -> np.ndarray:
        """The variances W_i, (N,)."""
        return self.W.copy() if self.W.ndim == 1 else np.diag(self.W).copy()

    @cached_property
    def W_matrix(self) -> np.ndarray:
        """W as an (N, N) matrix."""
        return np.diag(self.W) if self.W.ndim == 1 else self.W.copy()

    @cached_property
    def positions(self) -> np.ndarray:
        """Arc positions of the points (m), (N,)."""
        return np.array([p.position for p in self.points], dtype=float)

    # --- sensing regions --------------------------------------------------------------------------
    @property
    def intervals(self) -> tuple[tuple[SensingInterval, ...], ...]:
        return tuple(p.intervals for p in self.points)

    @cached_property
    def region_lengths(self) -> np.ndarray:
        """|F_i|: total arc length (m) from which each point is sensed, (N,)."""
        return np.array([sum(iv.length(self.length) for iv in p.intervals) for p in self.points])

    @cached_property
    def union_length(self) -> float:
        """Length (m) of the union of all sensing regions along the path (overlaps counted once)."""
        L = self.length
        pieces = sorted(p for ivs in self.intervals for iv in ivs for p in iv.pieces(L) if p[1] > p[0])
        total, start, end = 0.0, -np.inf, -np.inf
        for a, b in pieces:
            if a > end:
                if end > start:
                    total += end - start
                start, end = a, b
            else:
                end = max(end, b)
        if end > start:
            total += end - start
        return float(min(total, L))

    @property
    def single_interval(self) -> bool:
        """True when every point has exactly one sensing interval."""
        return all(len(p.intervals) == 1 for p in self.points)

    def require_disjoint_single_intervals(self, who: str) -> None:
        """Refuse geometry outside the paper's assumption: one sensing interval per point, none overlapping.

        Schedulers whose method or bound needs that assumption call this first in ``plan``.

        Parameters
        ----------
        who : str
            The caller's name (e.g. the scheduler's registered name), put at the head of the message.

        Raises
        ------
        PlanningError
            Naming the first point with other than one interval, or the first pair of points whose
            sensing regions share a stretch of positive length.
        """
        from .errors import PlanningError
        from .geometry import find_overlaps

        for i, p in enumerate(self.points):
            if len(p.intervals) != 1:
                raise PlanningError(
                    f"{who}: needs exactly one sensing interval per point, but point {i} has {len(p.intervals)} "
                    "(its region is entered more than once per cycle); use a scheduler that handles "
                    "multi-interval regions"
                )
        clash = find_overlaps(self.intervals, self.length)
        if clash:
            i, j = clash[0]
            raise PlanningError(
                f"{who}: needs sensing regions that do not overlap, but the regions of points {i} and {j} "
                f"overlap ({len(clash)} overlapping pair(s)); use a scheduler that handles overlapping regions"
            )

    def segment_overlaps(self, segments: int) -> sparse.csr_array:
        """|segment_j ∩ F_i| in m for J = ``segments`` equal segments: sparse (N, J), cached per J.

        Treat the result as read-only: it is shared by every caller for this scenario.
        """
        cache = self.__dict__.setdefault("_overlap_cache", {})
        if segments not in cache:
            from .geometry import segment_overlaps

            cache[segments] = segment_overlaps(self.intervals, self.length, segments)
        return cache[segments]

    def point_set(self) -> PointSet:
        return PointSet(np.array([p.xy for p in self.points], dtype=float), self.positions, self.length)


@dataclass(frozen=True, eq=False)
class Schedule:
    """A scheduler's plan: the inverse-speed profile and what the scheduler knows about it.

    Attributes
    ----------
    profile : VelocityProfile
        The J inverse speeds (s/m).
    dwell : (N,) int array or None
        Observations per cycle d_i the scheduler planned for, where it has them.
    bound : float or None
        A guaranteed bound on the steady-state spectral radius, for any sampling phase.
    point_bounds : (N,) array or None
        Guaranteed bounds on each point's steady-state variance (valid for diagonal W). The framework
        bounds any monotone objective of a diagonal covariance by the objective of these.
    diagnostics : mapping
        Free-form JSON-serialisable facts (LP path, solver, iterations, ...).
    """

    profile: VelocityProfile
    dwell: np.ndarray | None = None
    bound: float | None = None
    point_bounds: np.ndarray | None = None
    diagnostics: Mapping[str, Any] = field(default_factory=dict)

    @property
    def alpha(self) -> np.ndarray:
        return self.profile.alpha

    @property
    def cycle_time(self) -> float:
        return self.profile.cycle_time

    @classmethod
    def from_alpha(cls, alpha: Sequence[float] | np.ndarray, length: float, **kw: Any) -> Schedule:
        return cls(profile=VelocityProfile(np.asarray(alpha, dtype=float), length), **kw)
