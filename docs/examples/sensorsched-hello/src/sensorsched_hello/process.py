"""The ``hotspot`` process model: points near a hot spot change faster."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from sensorsched import ParameterError, PointSet, ProcessModel


@dataclass(frozen=True, kw_only=True)
class Hotspot(ProcessModel):
    """Diagonal W_i = ``base`` + ``peak`` exp(-|q_i - ``center``|^2 / (2 ``width``^2)), per second."""

    name: ClassVar[str] = "hotspot"
    base: float = 0.05
    peak: float = 1.0
    center: tuple[float, float] = (0.0, 0.0)
    width: float = 50.0

    def __post_init__(self) -> None:
        for field in ("base", "peak"):
            value = getattr(self, field)
            if not (math.isfinite(value) and value >= 0):
                raise ParameterError(field, f"must be a variance per second >= 0, got {value}")
        if not (math.isfinite(self.width) and self.width > 0):
            raise ParameterError("width", f"must be a positive length in m, got {self.width}")

    def covariance(self, points: PointSet, rng: np.random.Generator) -> np.ndarray:
        # Deterministic: this model draws nothing from ``rng``.
        d2 = np.sum((points.xy - np.asarray(self.center)) ** 2, axis=1)
        return self.base + self.peak * np.exp(-d2 / (2 * self.width**2))
