"""One trial's :class:`~sensorsched.problem.Problem` from its parts: the one place where points, their
sensing intervals on every vehicle's path, the noise and the vehicles become a problem, and where what
only the assembled whole can violate is checked (a point no vehicle senses, overlapping regions, W that
is not a covariance). :meth:`sensorsched.Scenario.from_points` and every trial of a run build their
problems here; what a plugin returns is checked before, where it is called
(:mod:`sensorsched._internal.boundary`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .errors import ScenarioError
from .intervals import SensingInterval, find_overlaps
from .problem import Point, Problem, Vehicle

__all__ = ["build_problem", "check_W"]

#: per point, its sensing intervals on one vehicle's path
Intervals = Sequence[Sequence[SensingInterval]]


def check_W(W: np.ndarray, n: int) -> np.ndarray:
    """W as validated for ``n`` points: (n,) variances >= 0, or a symmetric PSD (n, n) matrix (symmetrised)."""
    W = np.asarray(W, dtype=float)
    if W.shape not in ((n,), (n, n)):
        raise ScenarioError(f"scenario.process: W has shape {W.shape} for {n} points")
    if not np.all(np.isfinite(W)):
        raise ScenarioError("scenario.process: W has a non-finite entry")
    if W.ndim == 1:
        if np.any(W < 0):
            raise ScenarioError("scenario.process: W has a negative variance")
        return W
    scale = max(1.0, float(np.abs(W).max()))
    if np.abs(W - W.T).max() > 1e-12 * scale:
        raise ScenarioError("scenario.process: W is not symmetric")
    if np.linalg.eigvalsh(0.5 * (W + W.T))[0] < -1e-10 * scale:
        raise ScenarioError("scenario.process: W is not positive semi-definite")
    return 0.5 * (W + W.T)


def build_problem(xy: np.ndarray, arc: np.ndarray, by_vehicle: Sequence[Intervals], V: Sequence[float] | np.ndarray,
                  W: np.ndarray, A: np.ndarray | None, rate: float, vehicles: Sequence[Vehicle], *,
                  overlap: str, where: str, allow: str, sensed: bool = True) -> Problem:
    """The problem of N points seen by K vehicles.

    Parameters
    ----------
    xy : (N, 2) float, m
        Planar coordinates of the points.
    arc : (N,) float, m
        Arc positions on the first vehicle's path (NaN where a point was given by its coordinates).
    by_vehicle : K lists of N lists of :class:`SensingInterval` (arc start and end, m)
        Where each vehicle's path puts each point inside that vehicle's footprint.
    V : (N,) observation noise variances; W : (N,) or (N, N), per second; A : (N,) or (N, N), 1/s, or None
    rate : float, Hz
    vehicles : K :class:`Vehicle`
    overlap : ``"error"`` or ``"allow"``
        Whether overlapping sensing regions (on any one vehicle's path) are refused.
    where, allow : str
        How errors name the points (``"scenario.points.explicit"``, ``"points"``) and how they say to allow
        overlaps.
    sensed : bool
        Whether a point must be sensed from every position's vehicle (one vehicle: its path; a team: some
        vehicle's path); False for points already drawn inside a region.

    Raises
    ------
    ScenarioError
        A point no vehicle senses, overlapping regions, or a W that is not a covariance.
    """
    n = len(by_vehicle[0])
    team = len(by_vehicle) > 1
    if sensed or team:
        for i in range(n):
            if not any(ivs[i] for ivs in by_vehicle):
                raise ScenarioError(f"{where}[{i}]: no position on the path puts this point inside the footprint"
                                    if not team else
                                    f"{where}[{i}]: no vehicle's path puts this point inside its footprint")
    if overlap == "error":
        prefix = where.split(".explicit")[0].split(".from_path")[0]  # the points field itself, not how given
        for v, ivs_v in enumerate(by_vehicle):
            clash = find_overlaps(ivs_v, float(vehicles[v].length))
            if clash:
                first, second = clash[0]
                on = f" on the path of vehicle {v}" if team else ""
                raise ScenarioError(f"{prefix}: the sensing regions of points {first} and {second} overlap{on} "
                                    f"({allow} to accept overlapping regions)")
    points = tuple(
        Point((float(xy[i, 0]), float(xy[i, 1])), float(arc[i]), tuple(by_vehicle[0][i]), float(V[i]),
              tuple(tuple(ivs[i]) for ivs in by_vehicle) if team else None)
        for i in range(n))
    return Problem(points, check_W(np.asarray(W, dtype=float), n), float(rate), tuple(vehicles),
                   None if A is None else np.asarray(A, dtype=float))
