"""Built-in footprints: ``camera-rectangle`` and ``disk``."""

from sensorsched import hookimpl

from .disk import Disk
from .rectangle import CameraRectangle

__all__ = ["CameraRectangle", "Disk"]


@hookimpl
def sensorsched_register(registry):
    registry.add_footprint(CameraRectangle, aliases=("rectangle",))
    registry.add_footprint(Disk)
