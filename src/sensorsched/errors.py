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


class PluginFailure(PluginError):
    """A plugin raised, or returned what its interface does not allow, in one of its hooks (methods):
    ``plugin X (package P) failed in HOOK for sweep S trial T: reason``.

    Built by :meth:`of` (the message alone also makes one, so that it crosses processes as text).
    """

    def __init__(self, message: str, *, plugin: str = "", package: str = "", hook: str = "", reason: str = "",
                 detail: str = ""):
        self.plugin, self.package, self.hook, self.reason, self.detail = plugin, package, hook, reason, detail
        super().__init__(message)

    @classmethod
    def of(cls, plugin: str, package: str, hook: str, reason: str, *, sweep: str | None = None,
           trial: int | None = None, detail: str = "") -> PluginFailure:
        """The failure of ``plugin`` in ``hook``; ``detail`` (e.g. ``planning for trace``) follows the trial."""
        where = f" for sweep {sweep!r} trial {trial}" if sweep is not None and trial is not None else ""
        more = f" ({detail})" if detail else ""
        return cls(f"plugin {plugin!r} (package {package}) failed in {hook}{where}{more}: {reason}", plugin=plugin,
                   package=package, hook=hook, reason=reason, detail=detail)

    def at(self, sweep: str, trial: int, detail: str = "") -> PluginFailure:
        """The same failure, saying the sweep point and trial it happened in (and ``detail``)."""
        if not self.plugin or " for sweep " in str(self):
            return self
        return PluginFailure.of(self.plugin, self.package, self.hook, self.reason, sweep=sweep, trial=trial,
                                detail=detail or self.detail)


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
