"""The whole extension API: pluggy hook specifications of the ``sensorsched`` project.

A plugin is a module (or object) with functions marked ``@sensorsched.hookimpl``, registered through the
``sensorsched`` entry-point group in its package metadata. A hook implementation may accept only some of
a hook's arguments, so hooks gain arguments later without breaking plugins.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

import pluggy

if TYPE_CHECKING:
    from .interfaces import Component, Evaluator, FaultModel, Footprint, Objective, Path, ProcessModel, Scheduler

__all__ = ["Registrar", "hookimpl", "hookspec", "sensorsched_register", "sensorsched_trial_done", "PROJECT"]

PROJECT = "sensorsched"


class Registrar(Protocol):
    """What ``sensorsched_register`` receives: the registry as one plugin package sees it. Every class it
    registers is attributed to that package; ``aliases`` are other names the class is found by. A name
    another package registered already is an error naming both packages."""

    def add(self, kind: str, cls: type[Component], *, aliases: tuple[str, ...] = ()) -> None:
        """Register ``cls`` of ``kind`` (``path``, ``footprint``, ``process``, ``objective``, ``scheduler``,
        ``evaluator``, ``fault``) under ``cls.name``."""

    def add_path(self, cls: type[Path], *, aliases: tuple[str, ...] = ()) -> None: ...

    def add_footprint(self, cls: type[Footprint], *, aliases: tuple[str, ...] = ()) -> None: ...

    def add_process(self, cls: type[ProcessModel], *, aliases: tuple[str, ...] = ()) -> None: ...

    def add_objective(self, cls: type[Objective], *, aliases: tuple[str, ...] = ()) -> None: ...

    def add_scheduler(self, cls: type[Scheduler], *, aliases: tuple[str, ...] = ()) -> None: ...

    def add_evaluator(self, cls: type[Evaluator], *, aliases: tuple[str, ...] = ()) -> None: ...

    def add_fault(self, cls: type[FaultModel], *, aliases: tuple[str, ...] = ()) -> None: ...
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def sensorsched_register(registry: Registrar) -> None:
    """Register components. Fires once, when the plugin manager loads plugins.

    Parameters
    ----------
    registry
        A :class:`Registrar`: call ``registry.add_path(cls)``, ``add_footprint``, ``add_process``,
        ``add_objective``, ``add_scheduler``, ``add_evaluator`` or ``add_fault`` with each component class
        (a frozen dataclass with a class attribute ``name``). A name already registered by another plugin
        is an error naming both packages. Annotate it with ``sensorsched.hookspecs.Registrar``.
    """


@hookspec
def sensorsched_trial_done(sweep: str, trial: int, rows: list[dict[str, Any]]) -> None:
    """Observe a finished trial in the process that runs the experiment (loggers, dashboards).

    Parameters
    ----------
    sweep
        The sweep-point label, e.g. ``points.count=6``.
    trial
        The trial index within the sweep point.
    rows
        The trial's results rows, as written to ``results.csv``.
    """
