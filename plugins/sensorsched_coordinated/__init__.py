"""The ``coordinated`` scheduler: every vehicle's dwell counts, laps and starts, chosen together against the
team's exact objective. One concept a module:

- :mod:`.scheduler`: the scheduler (what it searches, what it flies, what it falls back on);
- :mod:`.search`: candidates, their moves and the local search;
- :mod:`.flights`: every vehicle's plan and exactly whole laps, kept per dwell vector and lap;
- :mod:`.worst_case`: the team's exact worst case from when each vehicle is in each region;
- :mod:`.baselines`: the single-vehicle plans flown as a run flies them.
"""

from sensorsched import hookimpl

from .scheduler import Coordinated

__all__ = ["Coordinated"]


@hookimpl
def sensorsched_register(registry):
    registry.add_scheduler(Coordinated)
