"""sensorsched: velocity schedules that minimise steady-state uncertainty in persistent monitoring.

The public face of the package; import from here, not from submodules.
"""

from typing import Any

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
from .evaluation import Case, Evaluation, Value
from .geo import GeoOrigin
from .hookspecs import hookimpl
from .interfaces import Component, Evaluator, Footprint, Objective, Path, PointOfInterest, ProcessModel, Scheduler
from .intervals import SensingInterval
from .problem import Point, PointSet, Problem, Vehicle
from .profile import VelocityProfile, ceil_samples
from .scenario import Scenario
from .schedule import Schedule, VehiclePlan
from .trajectory import Trajectory

__version__ = "0.1.0"

__all__ = [
    "Component", "Footprint", "Objective", "Path", "ProcessModel", "Scheduler", "Evaluator", "Case", "Evaluation",
    "Value",
    "Point", "PointSet", "Problem", "Vehicle", "Scenario", "Schedule", "SensingInterval", "VelocityProfile",
    "Trajectory", "VehiclePlan", "GeoOrigin", "PointOfInterest",
    "ceil_samples",
    "hookimpl", "load_spec", "run", "run_file", "Results", "get_registry", "resolve", "Experiment",
    "SensorschedError", "SpecError", "PluginError", "ScenarioError", "PlanningError", "EvaluationError",
    "ResultsError", "ParameterError",
]


_LAZY = {  # keep `import sensorsched` light for plugins: orchestration loads on first use
    "run": "experiment", "run_file": "experiment", "Results": "experiment", "load_spec": "spec",
    "get_registry": "registry", "resolve": "resolve", "Experiment": "resolve",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"._internal.{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'sensorsched' has no attribute {name!r}")
