"""Built-in footprints: ``camera-rectangle`` (with a mounting yaw), ``disk`` and ``range-bearing``."""

from sensorsched import hookimpl

from .disk import Disk
from .range_bearing import RangeBearing
from .rectangle import CameraRectangle

__all__ = ["CameraRectangle", "Disk", "RangeBearing"]


@hookimpl
def sensorsched_register(registry):
    registry.add_footprint(CameraRectangle, aliases=("rectangle",))
    registry.add_footprint(Disk)
    registry.add_footprint(RangeBearing)
