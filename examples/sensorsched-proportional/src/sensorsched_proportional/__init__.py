"""sensorsched-proportional: the ``proportional`` scheduler."""

from sensorsched import hookimpl

from .scheduler import Proportional, required_times

__all__ = ["Proportional", "required_times"]


@hookimpl
def sensorsched_register(registry):
    registry.add_scheduler(Proportional)
