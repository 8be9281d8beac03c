"""Built-in paths: ``circle`` and closed ``polygon``."""

from sensorsched import hookimpl

from .circle import Circle
from .polygon import Polygon

__all__ = ["Circle", "Polygon"]


@hookimpl
def sensorsched_register(registry):
    registry.add_path(Circle)
    registry.add_path(Polygon)
