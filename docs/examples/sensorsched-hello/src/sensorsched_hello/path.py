"""The ``stadium`` path: two straights joined by two half circles, parameterised by arc length."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from sensorsched import ParameterError, Path


@dataclass(frozen=True, kw_only=True)
class Stadium(Path):
    """Straights of ``straight`` m joined by half circles of ``radius`` m, counter-clockwise, centred at 0."""

    name: ClassVar[str] = "stadium"
    straight: float = 150.0
    radius: float = 40.0

    def __post_init__(self) -> None:
        for field in ("straight", "radius"):
            value = getattr(self, field)
            if not (math.isfinite(value) and value > 0):
                raise ParameterError(field, f"must be a positive length in m, got {value}")

    @property
    def length(self) -> float:
        return 2 * self.straight + 2 * math.pi * self.radius

    def _pieces(self, theta: np.ndarray):
        """Which piece theta is on (0 bottom, 1 right arc, 2 top, 3 left arc) and how far along it."""
        s, arc = self.straight, math.pi * self.radius
        t = np.mod(np.asarray(theta, dtype=float), self.length)
        starts = np.array([0.0, s, s + arc, 2 * s + arc])
        k = np.searchsorted(starts, t, side="right") - 1
        return k, t - starts[k]

    def position(self, theta: np.ndarray) -> np.ndarray:
        k, d = self._pieces(theta)
        s, r = self.straight, self.radius
        phi = np.where(k == 1, -np.pi / 2, np.pi / 2) + d / r  # angle on the current arc
        x = np.select([k == 0, k == 1, k == 2], [-s / 2 + d, s / 2 + r * np.cos(phi), s / 2 - d],
                      -s / 2 + r * np.cos(phi))
        y = np.select([k == 0, k == 2], [np.full_like(d, -r), np.full_like(d, r)], r * np.sin(phi))
        return np.stack([x, y], axis=-1)

    def heading(self, theta: np.ndarray) -> np.ndarray:
        k, d = self._pieces(theta)
        phi = np.where(k == 1, -np.pi / 2, np.pi / 2) + d / self.radius
        h = np.select([k == 0, k == 2], [np.zeros_like(d), np.full_like(d, np.pi)], phi + np.pi / 2)
        return np.mod(h, 2 * np.pi)

    @property
    def resolution(self) -> float:
        return min(self.length / 2048.0, self.radius / 16.0)
