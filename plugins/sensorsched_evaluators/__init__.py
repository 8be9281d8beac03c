"""Built-in evaluators: ``simulate`` (the time domain, from each initial position) and ``exact`` (the
periodic steady state, worst case over every sampling phase)."""

from sensorsched import hookimpl

from .exact import Exact
from .simulate import Simulate

__all__ = ["Simulate", "Exact"]


@hookimpl
def sensorsched_register(registry):
    registry.add_evaluator(Simulate)
    registry.add_evaluator(Exact)
