"""Wiener process noise W: given, or drawn per trial, optionally spatially correlated."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from sensorsched import ParameterError, PointSet, ProcessModel


@dataclass(frozen=True, kw_only=True)
class Wiener(ProcessModel):
    """Per-second process covariance W of a Wiener process at the points.

    Variances: ``variance`` gives them (one number for all points, a list of N, or a full N x N matrix);
    otherwise each W_i is drawn from U[``low``, ``high``] with the trial's generator.

    Correlation (when ``correlation_length`` is set, m; ``.inf`` for a fully correlated W): W_ij =
    sqrt(W_i W_j) exp(-d_ij^2 / (2 l^2)), with
    d the ``distance`` between points (``arc`` along the path, or ``euclidean``). Such a W is nearly
    singular; ``nugget`` adds that fraction of the mean variance to the diagonal (e.g. 0.01).
    """

    name: ClassVar[str] = "wiener"
    infinite: ClassVar[tuple[str, ...]] = ("correlation_length",)
    variance: float | list[float] | list[list[float]] | None = None
    low: float = 0.0
    high: float = 1.0
    correlation_length: float | None = None
    distance: Literal["arc", "euclidean"] = "arc"
    nugget: float = 0.0

    def __post_init__(self) -> None:
        for f in ("low", "high"):  # -0.0 is 0: U[0, -0.0] draws zeros, as U[0, 0] does
            object.__setattr__(self, f, getattr(self, f) + 0.0)
        if not (0 <= self.low <= self.high and math.isfinite(self.high)):
            raise ParameterError("low", f"need 0 <= low <= high < inf, got low={self.low}, high={self.high}")
        if self.correlation_length is not None and not self.correlation_length > 0:
            raise ParameterError("correlation_length", f"must be positive, got {self.correlation_length}")
        if not self.nugget >= 0:
            raise ParameterError("nugget", f"must be >= 0, got {self.nugget}")
        if self.variance is not None:
            v = np.asarray(self.variance, dtype=float)
            if not np.all(np.isfinite(v)):
                raise ParameterError("variance", "must be finite")
            if v.ndim <= 1 and np.any(v < 0):
                raise ParameterError("variance", "variances must be >= 0")
            if v.ndim == 2:
                if v.shape[0] != v.shape[1] or not np.allclose(v, v.T, rtol=0, atol=1e-12 * max(1, np.abs(v).max())):
                    raise ParameterError("variance", "an N x N W must be square and symmetric")
                if np.linalg.eigvalsh(0.5 * (v + v.T))[0] < -1e-10 * max(1.0, np.abs(v).max()):
                    raise ParameterError("variance", "W must be positive semi-definite")
                if self.correlation_length is not None:
                    raise ParameterError("correlation_length", "cannot be combined with a full variance matrix")

    def covariance(self, points: PointSet, rng: np.random.Generator) -> np.ndarray:
        n = len(points)
        if self.variance is None:
            w = rng.uniform(self.low, self.high, size=n)
        else:
            v = np.asarray(self.variance, dtype=float)
            if v.ndim == 0:
                w = np.full(n, float(v))
            elif v.shape[0] != n:
                raise ParameterError("variance", f"has {v.shape[0]} entries for {n} points")
            elif v.ndim == 2:
                return 0.5 * (v + v.T) + self.nugget * np.trace(v) / n * np.eye(n)
            else:
                w = v.copy()
        if self.correlation_length is None:
            return w + self.nugget * w.mean() if self.nugget else w
        if self.distance == "arc":
            d = points.arc_distance()
        else:
            d = np.linalg.norm(points.xy[:, None, :] - points.xy[None, :, :], axis=-1)
        s = np.sqrt(w)
        cov = s[:, None] * s[None, :] * np.exp(-(d**2) / (2 * self.correlation_length**2))
        cov = 0.5 * (cov + cov.T)
        cov[np.diag_indices(n)] += self.nugget * w.mean()
        return cov
