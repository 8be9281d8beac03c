"""A circle travelled counter-clockwise, theta = 0 at angle 0."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from sensorsched import ParameterError, Path


@dataclass(frozen=True, kw_only=True)
class Circle(Path):
    """Circle of perimeter ``perimeter`` (m) centred at ``center`` (m); counter-clockwise travel."""

    name: ClassVar[str] = "circle"
    homogeneous: ClassVar[bool] = True
    perimeter: float = 500.0
    center: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.perimeter) and self.perimeter > 0):
            raise ParameterError("perimeter", f"must be a positive length in m, got {self.perimeter}")

    @property
    def length(self) -> float:
        return float(self.perimeter)

    @property
    def radius(self) -> float:
        """Radius in m."""
        return self.perimeter / (2.0 * np.pi)

    def position(self, theta: np.ndarray) -> np.ndarray:
        phi = np.asarray(theta, dtype=float) / self.radius
        return np.stack([self.center[0] + self.radius * np.cos(phi), self.center[1] + self.radius * np.sin(phi)], -1)

    def heading(self, theta: np.ndarray) -> np.ndarray:
        return np.mod(np.asarray(theta, dtype=float) / self.radius + np.pi / 2, 2 * np.pi)

    @property
    def resolution(self) -> float:
        return min(self.length / 2048.0, self.radius / 16.0)

    def curvature(self, theta: np.ndarray) -> np.ndarray:
        """1 / radius everywhere (1/m)."""
        return np.full(np.shape(theta), 1.0 / self.radius)

    def max_curvature_over(self, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        return np.full(np.asarray(start).reshape(-1).shape, 1.0 / self.radius)
