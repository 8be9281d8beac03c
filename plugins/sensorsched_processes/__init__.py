"""Built-in process model: ``wiener`` (diagonal or full W)."""

from sensorsched import hookimpl

from .wiener import Wiener

__all__ = ["Wiener"]


@hookimpl
def sensorsched_register(registry):
    registry.add_process(Wiener)
