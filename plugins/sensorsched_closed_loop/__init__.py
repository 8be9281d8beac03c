"""The built-in closed-loop scheduler ``threshold-policy``: fly the better of constant speed and knockdown,
tracking it in time, and dwell where a lost sample left a point short, as long as no other point's
predicted peak suffers."""

from sensorsched import hookimpl

from .threshold import ThresholdPolicy

__all__ = ["ThresholdPolicy"]


@hookimpl
def sensorsched_register(registry):
    registry.add_scheduler(ThresholdPolicy)
