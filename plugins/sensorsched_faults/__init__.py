"""Built-in fault models: ``dropout`` (lost samples), ``outage`` (the sensor off for intervals) and
``speed-error`` (the vehicle flies a bias and a gust away from the commanded speed)."""

from sensorsched import hookimpl

from .models import Dropout, Outage, SpeedError

__all__ = ["Dropout", "Outage", "SpeedError"]


@hookimpl
def sensorsched_register(registry):
    registry.add_fault(Dropout)
    registry.add_fault(Outage)
    registry.add_fault(SpeedError)
