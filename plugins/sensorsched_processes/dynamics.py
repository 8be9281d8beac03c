"""Process models with dynamics: fields that forget.

``ornstein-uhlenbeck``
    Each point reverts to its mean with time constant tau_i: x_i' = -x_i / tau_i + w_i, so A = -1 / tau
    (diagonal) and, for a diagonal W, the stationary variance is W_i tau_i / 2. ``tau: .inf`` is the
    random walk. With ``diffusion`` the points also exchange with their neighbours (a coupled drift):
    x_i' = -x_i / tau_i + kappa sum_j c_ij (x_j - x_i) + w_i, c_ij = exp(-d_ij^2 / (2 l^2)), so
    A = -diag(1 / tau) - kappa L with L the graph Laplacian of c (A is symmetric and, with a finite tau,
    stable).
``gaussian-field``
    A separable spatio-temporal Gaussian field: covariance sigma^2 exp(-|dt| / tau) exp(-d^2 / (2 l^2))
    between points at distance d (along the path or straight). As a state-space model, x' = -x / tau + w
    with W = (2 sigma^2 / tau) K, K_ij = exp(-d_ij^2 / (2 l^2)): a diagonal A and a full W whose
    stationary covariance is sigma^2 K (plus a nugget on the diagonal, which the exact evaluator needs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from sensorsched import ParameterError, PointSet, ProcessModel

__all__ = ["OrnsteinUhlenbeck", "GaussianField"]


def _per_point(value: float | list[float], n: int, field: str) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.ndim == 0:
        return np.full(n, float(v))
    if v.shape != (n,):
        raise ParameterError(field, f"has {v.size} entries for {n} points")
    return v.copy()


def _distance(points: PointSet, kind: str) -> np.ndarray:
    if kind == "arc":
        return points.arc_distance()
    return np.linalg.norm(points.xy[:, None, :] - points.xy[None, :, :], axis=-1)


@dataclass(frozen=True, kw_only=True)
class OrnsteinUhlenbeck(ProcessModel):
    """Points that revert to their mean: x_i' = -x_i / tau_i + w_i (A = -1 / tau, diagonal).

    Parameters
    ----------
    tau : float or list of float
        Time constant per point, s (> 0; ``.inf`` for no reversion, the random walk): one number for
        all points or N numbers. Ignored when ``tau_low`` and ``tau_high`` are given.
    tau_low, tau_high : float, optional
        Draw each tau_i from U[tau_low, tau_high] (s) with the trial's generator (after W).
    variance : float or list of float, optional
        The stationary variance sigma_i^2 of each point (one or N numbers); then W_i = 2 sigma_i^2 / tau_i
        (needs finite tau). Without it W is given by ``W`` or drawn from U[``low``, ``high``] as for the
        Wiener process, so that tau = inf gives exactly the ``wiener`` model.
    W : float or list of float, optional
        The noise intensity per second (one or N numbers).
    low, high : float
        W_i ~ U[low, high] when neither ``variance`` nor ``W`` is given (default U[0, 1], the paper's).
    diffusion : float
        kappa, per second (>= 0): the rate at which each point moves towards its neighbours' values,
        weighted by c_ij = exp(-d_ij^2 / (2 l^2)). 0 (default) keeps every point's own dynamics (a
        diagonal A); above 0 the drift couples points (a full A), which knockdown's bound does not
        cover and periodic-riccati plans on. ``variance`` still sets W_i = 2 sigma_i^2 / tau_i, so
        with diffusion the stationary variances are lower than sigma_i^2.
    diffusion_length : float
        l, m (> 0): how far the exchange reaches (default 80 m).
    distance : {"arc", "euclidean"}
        d_ij along the path (``arc``) or straight between the points.
    """

    name: ClassVar[str] = "ornstein-uhlenbeck"
    infinite: ClassVar[tuple[str, ...]] = ("tau",)
    tau: float | list[float] = math.inf
    tau_low: float | None = None
    tau_high: float | None = None
    variance: float | list[float] | None = None
    W: float | list[float] | None = None
    low: float = 0.0
    high: float = 1.0
    diffusion: float = 0.0
    diffusion_length: float = 80.0
    distance: Literal["arc", "euclidean"] = "arc"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.diffusion) and self.diffusion >= 0):
            raise ParameterError("diffusion", f"must be a finite rate >= 0 per second, got {self.diffusion}")
        if not (math.isfinite(self.diffusion_length) and self.diffusion_length > 0):
            raise ParameterError("diffusion_length", f"must be positive and finite (m), got {self.diffusion_length}")
        taus = np.atleast_1d(np.asarray(self.tau, dtype=float))
        if taus.size == 0 or np.any(np.isnan(taus)) or np.any(taus <= 0):
            raise ParameterError("tau", f"time constants must be > 0 s (inf for the random walk), got {self.tau}")
        if (self.tau_low is None) != (self.tau_high is None):
            raise ParameterError("tau_low", "give both tau_low and tau_high, or neither")
        if self.tau_low is not None and self.tau_high is not None and not (
                0 < self.tau_low <= self.tau_high < math.inf):
            raise ParameterError("tau_low", f"need 0 < tau_low <= tau_high < inf, got {self.tau_low}, {self.tau_high}")
        if self.variance is not None and self.W is not None:
            raise ParameterError("variance", "give the stationary variance or W, not both")
        for f in ("variance", "W"):
            v = getattr(self, f)
            if v is not None:
                a = np.atleast_1d(np.asarray(v, dtype=float))
                if a.size == 0 or not np.all(np.isfinite(a)) or np.any(a < 0):
                    raise ParameterError(f, f"must be finite and >= 0, got {v}")
        if self.variance is not None and np.any(np.isinf(taus)) and self.tau_low is None:
            raise ParameterError("variance", "a stationary variance needs a finite tau (tau = inf never forgets)")
        for f in ("low", "high"):  # -0.0 is 0: U[0, -0.0] draws zeros, as U[0, 0] does
            object.__setattr__(self, f, getattr(self, f) + 0.0)
        if not (0 <= self.low <= self.high < math.inf):
            raise ParameterError("low", f"need 0 <= low <= high < inf, got low={self.low}, high={self.high}")

    def dynamics(self, points: PointSet, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray | None]:
        n = len(points)
        if self.variance is None:
            w = _per_point(self.W, n, "W") if self.W is not None else rng.uniform(self.low, self.high, size=n)
        if self.tau_low is not None and self.tau_high is not None:
            tau = rng.uniform(self.tau_low, self.tau_high, size=n)
        else:
            tau = _per_point(self.tau, n, "tau")
        if self.variance is not None:
            w = 2.0 * _per_point(self.variance, n, "variance") / tau
        with np.errstate(divide="ignore"):
            a = np.where(np.isinf(tau), 0.0, -1.0 / tau)
        if self.diffusion > 0 and n > 1:
            d = _distance(points, self.distance)
            c = np.exp(-(d**2) / (2.0 * self.diffusion_length**2))
            np.fill_diagonal(c, 0.0)
            c = 0.5 * (c + c.T)
            laplacian = np.diag(c.sum(axis=1)) - c
            return w, np.diag(a) - self.diffusion * laplacian
        return w, (None if not np.any(a) else a)

    def covariance(self, points: PointSet, rng: np.random.Generator) -> np.ndarray:
        return self.dynamics(points, rng)[0]


@dataclass(frozen=True, kw_only=True)
class GaussianField(ProcessModel):
    """A separable spatio-temporal Gaussian field: exponential in time, squared-exponential in space.

    Parameters
    ----------
    variance : float
        sigma^2, the field's stationary variance at every point (units squared).
    time_constant : float
        tau, s (> 0, finite): correlation exp(-|dt| / tau) in time.
    length_scale : float
        l, m (> 0): correlation exp(-d^2 / (2 l^2)) in space.
    distance : {"arc", "euclidean"}
        d along the path (``arc``) or straight between the points.
    nugget : float
        Fraction of sigma^2 added to the stationary variance of each point on its own (independent
        noise; the squared-exponential kernel alone is nearly singular). Default 0.01.
    """

    name: ClassVar[str] = "gaussian-field"
    variance: float = 1.0
    time_constant: float = 120.0
    length_scale: float = 80.0
    distance: Literal["arc", "euclidean"] = "arc"
    nugget: float = 0.01

    def __post_init__(self) -> None:
        for f in ("variance", "time_constant", "length_scale"):
            v = getattr(self, f)
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f, f"must be positive and finite, got {v}")
        if not (math.isfinite(self.nugget) and self.nugget >= 0):
            raise ParameterError("nugget", f"must be >= 0, got {self.nugget}")

    def dynamics(self, points: PointSet, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray | None]:
        n = len(points)
        d = _distance(points, self.distance)
        K = np.exp(-(d**2) / (2.0 * self.length_scale**2)) + self.nugget * np.eye(n)
        W = (2.0 * self.variance / self.time_constant) * 0.5 * (K + K.T)
        return W, np.full(n, -1.0 / self.time_constant)

    def covariance(self, points: PointSet, rng: np.random.Generator) -> np.ndarray:
        return self.dynamics(points, rng)[0]
