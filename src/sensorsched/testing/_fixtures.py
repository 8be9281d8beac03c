"""What the checks run on: a tiny problem, a seeded generator, and reference objectives. No plugin needed."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..interfaces import Objective
from ..intervals import SensingInterval
from ..problem import Point, PointSet, Problem

__all__ = ["tiny_problem", "tiny_scenario", "seeded_rng", "default_problems", "default_objectives",
           "point_set"]


def seeded_rng(seed: int = 12345) -> np.random.Generator:
    """A reproducible generator for tests.

    Parameters
    ----------
    seed : int
        Entropy of the ``numpy.random.SeedSequence`` the generator is built from.

    Returns
    -------
    numpy.random.Generator
        A fresh generator; two calls with the same ``seed`` give generators in the same state.
    """
    return np.random.default_rng(np.random.SeedSequence(seed))


def tiny_problem(
    positions: Sequence[float] | np.ndarray = (40.0, 130.0, 260.0, 410.0),
    W: Sequence[float] | np.ndarray = (0.9, 0.2, 0.5, 0.05),
    V: float = 10.0,
    *,
    rate: float = 1.0,
    v_min: float = 0.1,
    v_max: float = 30.0,
    perimeter: float = 500.0,
    along: float = 30.0,
    across: float = 17.32,
) -> Problem:
    """A small paper-like problem: points on a circle seen by a camera rectangle. Needs no plugin.

    The points lie on a circle of ``perimeter`` m; the footprint is an ``along`` x ``across`` m
    rectangle centred under the vehicle and turning with it. The sensing intervals are in closed form:
    a point at arc s is inside while the vehicle is within R phi of it, with
    phi = min(asin(along / 2R), acos(1 - across / 2R)) and R the circle's radius.

    Parameters
    ----------
    positions : sequence of float, shape (N,)
        Arc positions of the points along the circle, m (taken modulo the perimeter).
    W : sequence of float, shape (N,), or array of shape (N, N)
        Process noise per second (variances, or a full symmetric PSD matrix).
    V : float
        Observation noise variance of every point.
    rate : float
        Sampling rate, Hz.
    v_min, v_max : float
        Speed limits of the vehicle, m/s.
    perimeter : float
        Length of the circle, m.
    along, across : float
        Sides of the footprint along and across the direction of travel, m.

    Returns
    -------
    Problem
        One vehicle, one sensing interval per point.
    """
    L = float(perimeter)
    R = L / (2.0 * np.pi)
    phi = min(np.arcsin(min(along / (2.0 * R), 1.0)), np.arccos(max(1.0 - across / (2.0 * R), -1.0)))
    half = R * phi
    pos = np.mod(np.asarray(positions, dtype=float), L)
    xy = np.stack([R * np.cos(pos / R), R * np.sin(pos / R)], -1)
    pts = tuple(Point((float(a), float(b)), float(p), (SensingInterval(float(np.mod(p - half, L)),
                                                                       float(np.mod(p + half, L))),), float(V))
                for (a, b), p in zip(xy, pos, strict=True))
    return Problem.of(pts, np.asarray(W, dtype=float), rate=rate, length=L, v_min=v_min, v_max=v_max)


#: The earlier name of :func:`tiny_problem`.
tiny_scenario = tiny_problem


def default_problems() -> list[Problem]:
    """The problems the scheduler checks plan on unless given others: two tiny problems (4 and 2 points)."""
    return [tiny_problem(), tiny_problem(positions=(10.0, 200.0), W=(1.0, 0.3), V=5.0)]


def point_set(n: int) -> PointSet:
    """``n`` points spread evenly along the circle of :func:`tiny_problem`, as a process model sees them."""
    return tiny_problem(positions=40.0 + np.arange(n) * (500.0 / n), W=np.ones(n)).point_set()


@dataclass(frozen=True, kw_only=True)
class ReferenceSpectralRadius(Objective):
    """Largest eigenvalue of the covariance; used by the checks only when no objective is registered."""

    name: ClassVar[str] = "spectral-radius"

    def of_matrix(self, cov: np.ndarray) -> np.ndarray:
        return np.linalg.eigvalsh(cov)[..., -1]

    def of_diagonal(self, var: np.ndarray) -> np.ndarray:
        return np.max(var, axis=-1)


@dataclass(frozen=True, kw_only=True)
class ReferenceTrace(Objective):
    """Sum of the variances; used by the checks only when no objective is registered."""

    name: ClassVar[str] = "trace"

    def of_matrix(self, cov: np.ndarray) -> np.ndarray:
        return np.trace(cov, axis1=-2, axis2=-1)

    def of_diagonal(self, var: np.ndarray) -> np.ndarray:
        return np.sum(var, axis=-1)


def default_objectives() -> list[Objective]:
    """Every registered objective; the reference spectral radius and trace when none is registered."""
    from .._internal.registry import get_registry

    reg = get_registry()
    found: list[Objective] = [reg.get("objective", n)() for n in reg.names("objective")]  # type: ignore[misc]
    return found or [ReferenceSpectralRadius(), ReferenceTrace()]
