"""The built-in closed-loop scheduler ``threshold-policy``: dwell at a point until its variance is back
below the level its plan leaves it at, as long as no other point's predicted peak suffers."""

from sensorsched import hookimpl

from .threshold import ThresholdPolicy

__all__ = ["ThresholdPolicy"]


@hookimpl
def sensorsched_register(registry):
    registry.add_scheduler(ThresholdPolicy)
