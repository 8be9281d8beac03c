"""The ``periodic-riccati`` scheduler: local search on dwell counts against the exact periodic steady state.

See :mod:`sensorsched_periodic.scheduler` and ``docs/baselines.md``.
"""

from sensorsched import hookimpl

from .scheduler import MAX_POINTS, PeriodicRiccati

__all__ = ["PeriodicRiccati", "MAX_POINTS"]


@hookimpl
def sensorsched_register(registry):
    registry.add_scheduler(PeriodicRiccati)
