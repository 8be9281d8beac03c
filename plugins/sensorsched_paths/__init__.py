"""Built-in paths: ``circle``, closed ``polygon``, closed ``spline`` and ``graph-tour``."""

from sensorsched import hookimpl

from .circle import Circle
from .graph_tour import GraphTour
from .polygon import Polygon
from .spline import Spline

__all__ = ["Circle", "GraphTour", "Polygon", "Spline"]


@hookimpl
def sensorsched_register(registry):
    registry.add_path(Circle)
    registry.add_path(Polygon)
    registry.add_path(Spline)
    registry.add_path(GraphTour)
