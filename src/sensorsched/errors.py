"""Exceptions with one-line messages; the CLI prints ``str(error)`` and exits 2, never a traceback."""

from __future__ import annotations


class SensorschedError(Exception):
    """Base of every error the framework raises on purpose."""


class SpecError(SensorschedError):
    """A spec file (or a value given for it) is invalid.

    ``source`` names the file (or ``--set``), ``field`` the dotted path of the offending value such as
    ``schedulers[2].segments``.
    """

    def __init__(self, message: str, *, source: str | None = None, field: str | None = None):
        self.source, self.field, self.message = source, field, message
        where = ": ".join(x for x in (source, field) if x)
        super().__init__(f"{where}: {message}" if where else message)


class PluginError(SensorschedError):
    """A component name is unknown, registered twice, or a plugin is malformed."""


class ScenarioError(SensorschedError):
    """A scenario cannot be built: overlapping regions, a point never sensed, too many rejections."""


class PlanningError(SensorschedError):
    """A scheduler cannot plan this scenario (infeasible LP, unsupported geometry, size limit)."""


class EvaluationError(SensorschedError):
    """An evaluator cannot evaluate a schedule (e.g. a Riccati equation without a solution)."""


class ResultsError(SensorschedError):
    """A results directory is not usable (holds a different spec, is corrupt)."""


class ParameterError(ValueError):
    """A component's parameter is invalid; raised from ``__post_init__`` with the field's name.

    The spec loader turns it into a :class:`SpecError` whose field path ends in ``field``.
    """

    def __init__(self, field: str, message: str):
        self.field, self.message = field, message
        super().__init__(f"{field}: {message}")
