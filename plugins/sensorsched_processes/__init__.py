"""Built-in process models: ``wiener`` (the random walk, diagonal or full W), ``ornstein-uhlenbeck``
(points that revert to their mean) and ``gaussian-field`` (a separable spatio-temporal field)."""

from sensorsched import hookimpl

from .dynamics import GaussianField, OrnsteinUhlenbeck
from .wiener import Wiener

__all__ = ["Wiener", "OrnsteinUhlenbeck", "GaussianField"]


@hookimpl
def sensorsched_register(registry):
    registry.add_process(Wiener)
    registry.add_process(OrnsteinUhlenbeck)
    registry.add_process(GaussianField)
