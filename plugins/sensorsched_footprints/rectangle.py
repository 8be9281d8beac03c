"""A downward camera's rectangular footprint, centred under the vehicle."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from sensorsched import Footprint, ParameterError


@dataclass(frozen=True, kw_only=True)
class CameraRectangle(Footprint):
    """Rectangle ``along`` m (direction of travel) by ``across`` m, centred under the vehicle.

    Give the sizes explicitly, or give ``altitude`` (m) with the *half-angle* fields of view
    ``half_fov_along_deg`` and ``half_fov_across_deg`` (degrees): along = 2 altitude tan(half angle).
    The paper's "45 and 30 degree fields of view" at 15 m give its 30 m x 17.32 m only as half-angles.

    ``orientation``: ``travel`` turns the rectangle with the heading (the default); ``axes`` keeps it
    aligned with the world x/y axes (``along`` on x), as the authors' code does.

    ``yaw_deg`` is the camera's mounting yaw (degrees, counter-clockwise seen from above): the
    rectangle's ``along`` side points ``yaw_deg`` to the left of the direction of travel (of the x axis
    with ``orientation: axes``). At 90 degrees a camera sees ``across`` metres along the track.
    """

    name: ClassVar[str] = "camera-rectangle"
    along: float | None = None
    across: float | None = None
    altitude: float | None = None
    half_fov_along_deg: float | None = None
    half_fov_across_deg: float | None = None
    orientation: Literal["travel", "axes"] = "travel"
    yaw_deg: float = 0.0

    def __post_init__(self) -> None:
        if not math.isfinite(self.yaw_deg):
            raise ParameterError("yaw_deg", f"must be a finite angle in degrees, got {self.yaw_deg}")
        angles = (self.altitude, self.half_fov_along_deg, self.half_fov_across_deg)
        if self.along is not None or self.across is not None:
            if any(a is not None for a in angles):
                raise ParameterError("along", "give either along/across or altitude with half-angle fields of view")
            for f in ("along", "across"):
                v = getattr(self, f)
                if v is None or not (math.isfinite(v) and v > 0):
                    raise ParameterError(f, f"must be a positive size in m, got {v}")
        else:
            h, fa, fc = angles
            if h is None or fa is None or fc is None:
                raise ParameterError("along", "needs along and across, or altitude, half_fov_along_deg "
                                     "and half_fov_across_deg")
            if not (h > 0):
                raise ParameterError("altitude", f"must be positive, got {h}")
            for f, v in (("half_fov_along_deg", fa), ("half_fov_across_deg", fc)):
                if not (0 < v < 90):
                    raise ParameterError(f, f"must be a half-angle strictly between 0 and 90 degrees, got {v}")
            object.__setattr__(self, "along", 2 * h * math.tan(math.radians(fa)))
            object.__setattr__(self, "across", 2 * h * math.tan(math.radians(fc)))

    @property
    def _size(self) -> tuple[float, float]:
        """(along, across) in m; both set once __post_init__ has run."""
        assert self.along is not None and self.across is not None
        return self.along, self.across

    @property
    def heading_relative(self) -> bool:
        return self.orientation == "travel"

    @property
    def reach(self) -> float:
        return 0.5 * math.hypot(*self._size)

    @property
    def resolution(self) -> float:
        return float(min(self._size))

    def contains(self, offset: np.ndarray, heading: np.ndarray) -> np.ndarray:
        offset = np.asarray(offset, dtype=float)
        dx, dy = offset[..., 0], offset[..., 1]
        yaw = math.radians(self.yaw_deg)
        along, across = self._size
        u: np.ndarray
        v: np.ndarray
        if self.orientation == "axes":
            if yaw == 0.0:
                u, v = dx, dy
            else:
                cy, sy = math.cos(yaw), math.sin(yaw)
                u, v = cy * dx + sy * dy, -sy * dx + cy * dy
        else:
            angle = np.asarray(heading, dtype=float) + yaw
            c, s = np.cos(angle), np.sin(angle)
            u, v = c * dx + s * dy, -s * dx + c * dy
        return (np.abs(u) <= 0.5 * along) & (np.abs(v) <= 0.5 * across)
