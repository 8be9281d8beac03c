"""Built-in paths: ``circle``, closed ``polygon``, closed ``spline``, ``graph-tour`` and a ``geojson`` route."""

from sensorsched import hookimpl

from .circle import Circle
from .geojson import GeoJsonRoute
from .graph_tour import GraphTour
from .polygon import Polygon
from .spline import Spline

__all__ = ["Circle", "GeoJsonRoute", "GraphTour", "Polygon", "Spline"]


@hookimpl
def sensorsched_register(registry):
    registry.add_path(Circle)
    registry.add_path(Polygon)
    registry.add_path(Spline)
    registry.add_path(GraphTour)
    registry.add_path(GeoJsonRoute)
