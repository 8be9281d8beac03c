"""The whole extension API: pluggy hook specifications of the ``sensorsched`` project.

A plugin is a module (or object) with functions marked ``@sensorsched.hookimpl``, registered through the
``sensorsched`` entry-point group in its package metadata. A hook implementation may accept only some of
a hook's arguments, so hooks gain arguments later without breaking plugins.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import pluggy

if TYPE_CHECKING:
    from .registry import Registry

PROJECT = "sensorsched"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def sensorsched_register(registry: Registry) -> None:
    """Register components. Fires once, when the plugin manager loads plugins.

    Parameters
    ----------
    registry
        Call ``registry.add_path(cls)``, ``add_footprint``, ``add_process``, ``add_objective`` or
        ``add_scheduler`` with each component class (a frozen dataclass with a class attribute
        ``name``). A name already registered by another plugin is an error naming both packages.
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
