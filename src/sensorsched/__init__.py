"""sensorsched: velocity schedules that minimise steady-state uncertainty in persistent monitoring.

The public face of the package; import from here, not from submodules.
"""

from .errors import (
    EvaluationError,
    ParameterError,
    PlanningError,
    PluginError,
    ResultsError,
    ScenarioError,
    SensorschedError,
    SpecError,
)
from .hookspecs import hookimpl
from .interfaces import Component, Footprint, Objective, Path, ProcessModel, Scheduler
from .intervals import SensingInterval
from .problem import Point, PointSet, Problem, Vehicle
from .profile import VelocityProfile, ceil_samples
from .scenario import Scenario
from .schedule import Schedule

__version__ = "0.1.0"

__all__ = [
    "Component", "Footprint", "Objective", "Path", "ProcessModel", "Scheduler",
    "Point", "PointSet", "Problem", "Vehicle", "Scenario", "Schedule", "SensingInterval", "VelocityProfile",
    "ceil_samples",
    "hookimpl", "load_spec", "run", "run_file", "Results", "get_registry",
    "SensorschedError", "SpecError", "PluginError", "ScenarioError", "PlanningError", "EvaluationError",
    "ResultsError", "ParameterError",
]


def __getattr__(name: str):  # lazy: keep `import sensorsched` light for plugins
    if name in ("run", "run_file", "Results"):
        from . import experiment

        return getattr(experiment, name)
    if name == "load_spec":
        from .spec import load_spec

        return load_spec
    if name == "get_registry":
        from .registry import get_registry

        return get_registry
    raise AttributeError(name)
