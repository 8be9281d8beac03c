"""sensorsched-hello: registers one component of each kind with sensorsched."""

import sys

from sensorsched import hookimpl

from .footprint import Ellipse
from .objective import MeanVariance
from .path import Stadium
from .process import Hotspot
from .scheduler import SlowInRegions

__all__ = ["Ellipse", "Hotspot", "MeanVariance", "SlowInRegions", "Stadium"]


@hookimpl
def sensorsched_register(registry):
    registry.add_scheduler(SlowInRegions)
    registry.add_path(Stadium)
    registry.add_footprint(Ellipse)
    registry.add_objective(MeanVariance)
    registry.add_process(Hotspot)


@hookimpl
def sensorsched_trial_done(sweep, trial, rows):
    # Fires in the process that runs the experiment, once per finished trial.
    print(f"hello: sweep {sweep} trial {trial} done ({len(rows)} rows)", file=sys.stderr)
