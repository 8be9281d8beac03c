"""sensorsched: velocity schedules that minimise steady-state uncertainty in persistent monitoring.

The public face of the package: everything the README and the docs use is importable from here.
Specs and runs (``load_spec``, ``run``, ``Results``, ``load_results``), components and scenarios from plain
data (``component``, ``Scenario.from_points``, ``get_registry``), evaluation (``simulate``,
``steady_state``), the interfaces and value types for plugin authors, and the errors.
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
from .faults import Realisation
from .geo import GeoOrigin
from .hookspecs import hookimpl
from .interfaces import (
    Component,
    Corner,
    Evaluator,
    FaultModel,
    Footprint,
    Objective,
    Path,
    PointOfInterest,
    ProcessModel,
    Scheduler,
)
from .intervals import SensingInterval
from .policy import Controller, Policy
from .problem import Point, PointSet, Problem, Vehicle
from .profile import VelocityProfile, ceil_samples
from .scenario import Scenario
from .schedule import Schedule, VehiclePlan
from .trajectory import Trajectory

try:
    from importlib.metadata import version as _version

    __version__ = _version("sensorsched")
except Exception:  # pragma: no cover - not installed: a source checkout on sys.path
    __version__ = "0.1.0"

__all__ = [
    "Component", "Footprint", "Objective", "Path", "ProcessModel", "Scheduler", "Evaluator", "Case", "Evaluation",
    "Value", "FaultModel", "Realisation", "Policy", "Controller",
    "Point", "PointSet", "Problem", "Vehicle", "Scenario", "Schedule", "SensingInterval", "VelocityProfile",
    "Trajectory", "VehiclePlan", "GeoOrigin", "PointOfInterest", "Corner",
    "ceil_samples",
    "hookimpl", "load_spec", "run", "run_file", "Results", "load_results", "get_registry", "resolve", "Experiment",
    "component", "objective", "simulate", "steady_state", "read_input", "lower_bound", "__version__",
    "SensorschedError", "SpecError", "PluginError", "ScenarioError", "PlanningError", "EvaluationError",
    "ResultsError", "ParameterError",
]


_LAZY = {  # keep `import sensorsched` light for plugins: orchestration loads on first use
    "run": "._internal.experiment", "run_file": "._internal.experiment", "Results": "._internal.experiment",
    "load_spec": "._internal.spec", "get_registry": "._internal.registry", "resolve": "._internal.resolve",
    "Experiment": "._internal.resolve", "load_results": ".api", "component": ".api", "objective": ".api",
    "simulate": ".api", "steady_state": ".api", "read_input": ".inputs", "lower_bound": ".lowerbound",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module 'sensorsched' has no attribute {name!r}")
