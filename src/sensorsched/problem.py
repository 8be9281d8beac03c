"""The problem every scheduler plans on and every evaluator evaluates: plain, frozen value objects.

A :class:`Problem` holds numbers only (no path or footprint objects): the points with their sensing
intervals on each vehicle's path and their observation noise, the process noise W, the sampling rate and
each vehicle's path length and limits. A trial record stores exactly this, so ``verify``, ``report`` and
``export`` rebuild the same Problem from ``trials.jsonl`` alone.

Units: metres, seconds, metres per second; W per second; covariances in the state's units squared.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from . import intervals as _iv
from .intervals import SensingInterval

if TYPE_CHECKING:  # scipy is imported where it is used, not by `sensorsched validate`
    from scipy import sparse

__all__ = ["SensingInterval", "Point", "PointSet", "Vehicle", "Problem"]


@dataclass(frozen=True)
class Point:
    """A point of interest: planar position ``xy`` (m), arc ``position`` on the first vehicle's path (m,
    NaN when not on it), its sensing ``intervals`` along that path, and its observation noise variance
    ``V`` (> 0). In a team, ``by_vehicle`` holds its intervals on every vehicle's path (the first equal
    to ``intervals``); None for a single vehicle."""

    xy: tuple[float, float]
    position: float
    intervals: tuple[SensingInterval, ...]
    V: float
    by_vehicle: tuple[tuple[SensingInterval, ...], ...] | None = None

    def intervals_on(self, vehicle: int) -> tuple[SensingInterval, ...]:
        """The point's sensing intervals on the path of ``vehicle`` (0 is the first)."""
        if self.by_vehicle is None:
            if vehicle != 0:
                raise IndexError(f"point has intervals for one vehicle, not for vehicle {vehicle}")
            return self.intervals
        return self.by_vehicle[vehicle]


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


@dataclass(frozen=True, kw_only=True)
class Vehicle:
    """One vehicle: the ``length`` of its closed path (m), its speed limits ``v_min`` < ``v_max`` (m/s),
    ``a_max``, the largest change of speed per second along the path (m/s^2, braking and accelerating
    alike; None: unlimited, the speed may jump), ``a_lat``, the largest lateral acceleration v^2 kappa on
    the path's curvature kappa (m/s^2; None: unlimited, turns do not cap the speed) and ``j_max``, the
    largest change of acceleration per second (m/s^3; None: unlimited, the acceleration may jump).

    ``speed_caps`` are the speed caps the lateral-acceleration limit puts on the vehicle's path, as data:
    ``((start, end, cap), ...)`` in m, m and m/s, sorted, each the stretch [start, end] of arc where the
    speed may not exceed ``cap`` (sqrt(a_lat / kappa), kappa the path's largest curvature there; a stretch
    of length 0 is a corner, flown as a stop-and-turn at ``v_min``); the speed is not capped elsewhere. Only
    caps below ``v_max`` are listed, so () when the limit never binds, or without ``a_lat``
    (:func:`sensorsched.geometry.speed_caps` makes them; :func:`sensorsched.flying.fly` flies a plan below
    them)."""

    length: float
    v_min: float
    v_max: float
    a_max: float | None = None
    a_lat: float | None = None
    j_max: float | None = None
    speed_caps: tuple[tuple[float, float, float], ...] = ()


@dataclass(frozen=True, eq=False)
class Problem:
    """Everything a scheduler and an evaluator need about one trial.

    Attributes
    ----------
    points : tuple of Point
        The N points, with their sensing intervals on the first vehicle's path.
    W : (N,) or (N, N) array
        Process noise per second: the variances of a diagonal W, or the full symmetric PSD matrix.
    rate : float
        Sampling rate in Hz (samples at t_k = k / rate).
    vehicles : tuple of Vehicle
        The vehicles (one today); the first one's path is the one the points' intervals lie on.
    A : None, (N,) or (N, N) array
        The process's drift per second, x' = A x + w: None (or zeros) for the random walk, N numbers
        for a diagonal A, or the matrix (:mod:`sensorsched.discretise` turns it into steps).

    Derived quantities (``V``, ``region_lengths``, ``segment_overlaps(J)``, ...) are computed from these
    on first use and kept; treat every array as read-only.
    """

    points: tuple[Point, ...]
    W: np.ndarray
    rate: float
    vehicles: tuple[Vehicle, ...]
    A: np.ndarray | None = None
    _memo: dict[Any, Any] = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        w = np.array(self.W, dtype=float)
        w.setflags(write=False)
        object.__setattr__(self, "W", w)
        if self.A is not None:
            a = np.array(self.A, dtype=float)
            if a.shape not in ((len(self.points),), (len(self.points),) * 2):
                raise ValueError(f"A has shape {a.shape} for {len(self.points)} points")
            a.setflags(write=False)
            object.__setattr__(self, "A", None if not np.any(a) else a)
        object.__setattr__(self, "points", tuple(self.points))
        object.__setattr__(self, "vehicles", tuple(self.vehicles))
        n = len(self.points)
        if w.shape not in ((n,), (n, n)):
            raise ValueError(f"W has shape {w.shape} for {n} points")
        if not self.vehicles:
            raise ValueError("a problem needs at least one vehicle")

    @classmethod
    def of(cls, points: Sequence[Point], W: np.ndarray | Sequence[float], *, rate: float, length: float,
           v_min: float, v_max: float, a_max: float | None = None,
           A: np.ndarray | Sequence[float] | None = None, a_lat: float | None = None,
           j_max: float | None = None, speed_caps: Sequence[Sequence[float]] = ()) -> Problem:
        """A problem with one vehicle on a path of ``length`` m (``speed_caps`` as :class:`Vehicle`'s)."""
        vehicle = Vehicle(length=float(length), v_min=float(v_min), v_max=float(v_max),
                          a_max=None if a_max is None else float(a_max),
                          a_lat=None if a_lat is None else float(a_lat),
                          j_max=None if j_max is None else float(j_max),
                          speed_caps=tuple((float(a), float(b), float(c)) for a, b, c in speed_caps))
        return cls(tuple(points), np.asarray(W, dtype=float), float(rate), (vehicle,),
                   None if A is None else np.asarray(A, dtype=float))

    def replace(self, **changes: Any) -> Problem:
        """A copy with some fields replaced (``points``, ``W``, ``rate``, ``vehicles``, ``A``)."""
        kw: dict[str, Any] = {"points": self.points, "W": self.W, "rate": self.rate, "vehicles": self.vehicles,
                              "A": self.A}
        kw.update(changes)
        return Problem(**kw)

    def _cached(self, key: Any, make: Any) -> Any:
        if key not in self._memo:
            self._memo[key] = make()
        return self._memo[key]

    # --- sizes, noise, the first vehicle ------------------------------------------------------------
    @property
    def N(self) -> int:
        return len(self.points)

    @property
    def vehicle(self) -> Vehicle:
        """The first vehicle."""
        return self.vehicles[0]

    @property
    def length(self) -> float:
        """Path length L of the first vehicle, m."""
        return self.vehicles[0].length

    @property
    def v_min(self) -> float:
        return self.vehicles[0].v_min

    @property
    def v_max(self) -> float:
        return self.vehicles[0].v_max

    @property
    def a_max(self) -> float | None:
        """The first vehicle's acceleration limit (m/s^2), None when unlimited."""
        return self.vehicles[0].a_max

    @property
    def a_lat(self) -> float | None:
        """The first vehicle's lateral-acceleration limit (m/s^2), None when unlimited."""
        return self.vehicles[0].a_lat

    @property
    def j_max(self) -> float | None:
        """The first vehicle's jerk limit (m/s^3), None when unlimited."""
        return self.vehicles[0].j_max

    @property
    def V(self) -> np.ndarray:
        """Observation noise variances, (N,)."""
        return self._cached("V", lambda: np.array([p.V for p in self.points], dtype=float))

    @property
    def diagonal(self) -> bool:
        """True when W is diagonal (given as a vector, or a matrix with zero off-diagonal entries)."""
        return self._cached("diagonal", lambda: self.W.ndim == 1 or not np.any(self.W - np.diag(np.diag(self.W))))

    @property
    def W_diag(self) -> np.ndarray:
        """The variances W_i, (N,)."""
        return self._cached("W_diag", lambda: self.W.copy() if self.W.ndim == 1 else np.diag(self.W).copy())

    @property
    def random_walk(self) -> bool:
        """True when the process has no drift (A = 0): the paper's Wiener process."""
        return self.A is None

    @property
    def drift_diagonal(self) -> bool:
        """True when A is diagonal (or zero): every point's own dynamics are independent."""
        return self._cached("drift_diagonal", lambda: self.A is None or self.A.ndim == 1
                            or not np.any(self.A - np.diag(np.diag(self.A))))

    @property
    def A_diag(self) -> np.ndarray:
        """The diagonal of the drift, (N,) per second (zeros for the random walk)."""
        def make() -> np.ndarray:
            if self.A is None:
                return np.zeros(self.N)
            return self.A.copy() if self.A.ndim == 1 else np.diag(self.A).copy()
        return self._cached("A_diag", make)

    @property
    def W_matrix(self) -> np.ndarray:
        """W as an (N, N) matrix."""
        return self._cached("W_matrix", lambda: np.diag(self.W) if self.W.ndim == 1 else self.W.copy())

    @property
    def positions(self) -> np.ndarray:
        """Arc positions of the points (m), (N,)."""
        return self._cached("positions", lambda: np.array([p.position for p in self.points], dtype=float))

    def point_set(self) -> PointSet:
        """The points as a process model sees them."""
        return PointSet(np.array([p.xy for p in self.points], dtype=float), self.positions, self.length)

    # --- sensing regions on the first vehicle's path -----------------------------------------------
    @property
    def intervals(self) -> tuple[tuple[SensingInterval, ...], ...]:
        return tuple(p.intervals for p in self.points)

    # --- teams ------------------------------------------------------------------------------------
    @property
    def team_size(self) -> int:
        """The number of vehicles (1 for a single vehicle)."""
        return len(self.vehicles)

    def intervals_of(self, vehicle: int) -> tuple[tuple[SensingInterval, ...], ...]:
        """Every point's sensing intervals on the path of ``vehicle``."""
        if vehicle == 0:
            return self.intervals
        return self._cached(("intervals_of", vehicle), lambda: tuple(p.intervals_on(vehicle) for p in self.points))

    @property
    def identical_vehicles(self) -> bool:
        """True when every vehicle flies the same path (length and intervals) with the same limits: a
        team that one profile, flown by all at shifted starts, can serve."""
        v0 = self.vehicles[0]
        return all(v == v0 and self.intervals_of(k) == self.intervals for k, v in enumerate(self.vehicles))

    def view(self, vehicle: int) -> Problem:
        """The team seen from ``vehicle`` alone: every point, with its intervals on that vehicle's path
        (none where it is not seen from there)."""
        if self.team_size == 1 and vehicle == 0:
            return self
        pts = tuple(Point(p.xy, p.position if vehicle == 0 else float("nan"), p.intervals_on(vehicle), p.V)
                    for p in self.points)
        return Problem(pts, self.W, self.rate, (self.vehicles[vehicle],), self.A)

    def for_vehicle(self, vehicle: int) -> tuple[Problem, np.ndarray]:
        """The single-vehicle problem of ``vehicle``: the points seen from its path (their indices are
        returned too), with their intervals on that path and their block of W (and A)."""
        seen = np.array([bool(self.points[i].intervals_on(vehicle)) for i in range(self.N)])
        idx = np.flatnonzero(seen)
        pts = tuple(Point(self.points[i].xy, self.points[i].position if vehicle == 0 else float("nan"),
                          self.points[i].intervals_on(vehicle), self.points[i].V) for i in idx)
        W = self.W[idx] if self.W.ndim == 1 else self.W[np.ix_(idx, idx)]
        A = None
        if self.A is not None:
            A = self.A[idx] if self.A.ndim == 1 else self.A[np.ix_(idx, idx)]
        return Problem(pts, W, self.rate, (self.vehicles[vehicle],), A), idx

    @property
    def region_lengths(self) -> np.ndarray:
        """|F_i|: total arc length (m) from which each point is sensed, (N,)."""
        return self._cached("region_lengths", lambda: _iv.region_lengths(self.intervals, self.length))

    @property
    def union_length(self) -> float:
        """Length (m) of the union of all sensing regions along the path (overlaps counted once)."""
        return self._cached("union_length", lambda: _iv.union_length(self.intervals, self.length))

    @property
    def single_interval(self) -> bool:
        """True when every point has exactly one sensing interval."""
        return all(len(p.intervals) == 1 for p in self.points)

    def segment_overlaps(self, segments: int) -> sparse.csr_array:
        """|segment_j ∩ F_i| in m for J = ``segments`` equal segments: sparse (N, J), kept per J.

        Treat the result as read-only: it is shared by every caller for this problem.
        """
        return self._cached(("overlaps", segments),
                            lambda: _iv.segment_overlaps(self.intervals, self.length, segments))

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

        found = _iv.single_interval_problems(self.intervals, self.length)
        if found is None:
            return
        kind, info = found
        if kind == "count":
            i, n = info
            raise PlanningError(
                f"{who}: needs exactly one sensing interval per point, but point {i} has {n} "
                "(its region is entered more than once per cycle); use a scheduler that handles "
                "multi-interval regions"
            )
        i, j, count = info
        raise PlanningError(
            f"{who}: needs sensing regions that do not overlap, but the regions of points {i} and {j} "
            f"overlap ({count} overlapping pair(s)); use a scheduler that handles overlapping regions"
        )
