"""The ``ellipse`` footprint: an ellipse centred under the vehicle, turned with its heading."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from sensorsched import Footprint, ParameterError


@dataclass(frozen=True, kw_only=True)
class Ellipse(Footprint):
    """Ellipse of semi-axes ``along`` m (direction of travel) and ``across`` m, centred under the vehicle."""

    name: ClassVar[str] = "ellipse"
    along: float = 15.0
    across: float = 8.0

    def __post_init__(self) -> None:
        for field in ("along", "across"):
            value = getattr(self, field)
            if not (math.isfinite(value) and value > 0):
                raise ParameterError(field, f"must be a positive length in m, got {value}")

    @property
    def reach(self) -> float:
        return max(self.along, self.across)

    @property
    def resolution(self) -> float:
        return min(self.along, self.across)

    def contains(self, offset: np.ndarray, heading: np.ndarray) -> np.ndarray:
        offset = np.asarray(offset, dtype=float)
        c, s = np.cos(heading), np.sin(heading)
        u = c * offset[..., 0] + s * offset[..., 1]  # along the direction of travel
        v = -s * offset[..., 0] + c * offset[..., 1]  # to the left of it
        return (u / self.along) ** 2 + (v / self.across) ** 2 <= 1.0
