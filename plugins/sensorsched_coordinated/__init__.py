"""The ``coordinated`` scheduler: every vehicle's dwell counts and the vehicles' relative starts, chosen
together against the team's exact objective. See :mod:`sensorsched_coordinated.scheduler`."""

from sensorsched import hookimpl

from .scheduler import Coordinated

__all__ = ["Coordinated"]


@hookimpl
def sensorsched_register(registry):
    registry.add_scheduler(Coordinated)
