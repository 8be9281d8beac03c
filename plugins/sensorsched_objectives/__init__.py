"""Built-in objectives: ``spectral-radius``, ``trace`` and ``log-det`` of a covariance."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from sensorsched import Objective, hookimpl

__all__ = ["SpectralRadius", "Trace", "LogDet"]


@dataclass(frozen=True, kw_only=True)
class SpectralRadius(Objective):
    """Largest eigenvalue of the covariance (its spectral radius, as it is PSD)."""

    name: ClassVar[str] = "spectral-radius"

    def of_matrix(self, cov: np.ndarray) -> np.ndarray:
        return np.linalg.eigvalsh(cov)[..., -1]

    def of_diagonal(self, var: np.ndarray) -> np.ndarray:
        return np.max(var, axis=-1)


@dataclass(frozen=True, kw_only=True)
class Trace(Objective):
    """Sum of the variances."""

    name: ClassVar[str] = "trace"

    def of_matrix(self, cov: np.ndarray) -> np.ndarray:
        return np.trace(cov, axis1=-2, axis2=-1)

    def of_diagonal(self, var: np.ndarray) -> np.ndarray:
        return np.sum(var, axis=-1)


@dataclass(frozen=True, kw_only=True)
class LogDet(Objective):
    """Natural logarithm of the determinant (log of the volume of uncertainty); -inf when singular."""

    name: ClassVar[str] = "log-det"
    logarithmic: ClassVar[bool] = True
    lowest: ClassVar[float] = -math.inf

    def of_matrix(self, cov: np.ndarray) -> np.ndarray:
        sign, logabs = np.linalg.slogdet(cov)
        return np.where(sign > 0, logabs, -np.inf)

    def of_diagonal(self, var: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore"):
            return np.sum(np.log(var), axis=-1)


@hookimpl
def sensorsched_register(registry):
    registry.add_objective(SpectralRadius, aliases=("spectral_radius", "max-eigenvalue"))
    registry.add_objective(Trace)
    registry.add_objective(LogDet, aliases=("logdet",))
