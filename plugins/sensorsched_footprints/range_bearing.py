"""A range-and-bearing sensor: sees points within a range and a sector about its boresight."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from sensorsched import Footprint, ParameterError

__all__ = ["RangeBearing"]


@dataclass(frozen=True, kw_only=True)
class RangeBearing(Footprint):
    """Sees points within ``range`` m and within +-``half_bearing_deg`` of the boresight's bearing.

    The boresight points ``bearing_offset_deg`` degrees counter-clockwise from the direction of travel
    (0: straight ahead, 90: to the left, 180: behind). The sector includes its edges and its apex (a
    point right under the vehicle is seen); ``half_bearing_deg: 180`` makes it a disk.
    """

    name: ClassVar[str] = "range-bearing"
    range: float = 30.0
    half_bearing_deg: float = 45.0
    bearing_offset_deg: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.range) and self.range > 0):
            raise ParameterError("range", f"must be a positive distance in m, got {self.range}")
        if not (0 < self.half_bearing_deg <= 180):
            raise ParameterError("half_bearing_deg", f"must be in (0, 180] deg, got {self.half_bearing_deg}")
        if not math.isfinite(self.bearing_offset_deg):
            raise ParameterError("bearing_offset_deg", f"must be finite, got {self.bearing_offset_deg}")

    @property
    def reach(self) -> float:
        return float(self.range)

    @property
    def resolution(self) -> float:
        """The range, or the sector's width at full range (2 r sin h) when that is smaller."""
        h = math.radians(min(self.half_bearing_deg, 90.0))
        return float(min(self.range, 2.0 * self.range * math.sin(h)))

    def contains(self, offset: np.ndarray, heading: np.ndarray) -> np.ndarray:
        offset = np.asarray(offset, dtype=float)
        dx, dy = offset[..., 0], offset[..., 1]
        d2 = dx * dx + dy * dy
        in_range = d2 <= self.range**2
        if self.half_bearing_deg >= 180:
            return in_range
        boresight = np.asarray(heading, dtype=float) + math.radians(self.bearing_offset_deg)
        # angle between the offset and the boresight, in [0, pi], without wrapping trouble
        c, s = np.cos(boresight), np.sin(boresight)
        ang = np.abs(np.arctan2(c * dy - s * dx, c * dx + s * dy))
        return in_range & ((ang <= math.radians(self.half_bearing_deg)) | (d2 == 0.0))
