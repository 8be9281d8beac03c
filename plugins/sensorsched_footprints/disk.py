"""A disk footprint: every point within ``radius`` m of the vehicle is sensed."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from sensorsched import Footprint, ParameterError


@dataclass(frozen=True, kw_only=True)
class Disk(Footprint):
    """Disk of ``radius`` m centred under the vehicle (orientation-free)."""

    name: ClassVar[str] = "disk"
    radius: float = 10.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise ParameterError("radius", f"must be a positive length in m, got {self.radius}")

    @property
    def heading_relative(self) -> bool:
        return True

    @property
    def reach(self) -> float:
        return float(self.radius)

    @property
    def resolution(self) -> float:
        return float(self.radius)

    def contains(self, offset: np.ndarray, heading: np.ndarray) -> np.ndarray:
        offset = np.asarray(offset, dtype=float)
        return offset[..., 0] ** 2 + offset[..., 1] ** 2 <= self.radius**2
