"""The plugin manager and the registry of components, keyed by registered name.

Plugins are found through the ``sensorsched`` entry-point group. Environment variables:

``SENSORSCHED_PLUGINS``
    Comma-separated entry-point names to load; when set, every other entry point is skipped.
``SENSORSCHED_DISABLE_PLUGINS``
    Comma-separated entry-point names not to load.
``SENSORSCHED_TRACE_PLUGINS``
    When set, prints every hook call to standard error.
"""

from __future__ import annotations

import difflib
import os
import sys
from dataclasses import dataclass, fields, is_dataclass
from importlib.metadata import entry_points
from typing import Any

import pluggy

from . import hookspecs
from .errors import PluginError
from .interfaces import Component, Footprint, Objective, Path, ProcessModel, Scheduler

__all__ = ["Registry", "Registration", "get_registry", "KINDS"]

GROUP = "sensorsched"
KINDS: dict[str, type[Component]] = {
    "path": Path,
    "footprint": Footprint,
    "process": ProcessModel,
    "objective": Objective,
    "scheduler": Scheduler,
}


@dataclass(frozen=True)
class Registration:
    """One registered component: its class and the package (distribution) that registered it."""

    kind: str
    name: str
    cls: type[Component]
    package: str


class Registry:
    """Components by kind and name. Plugins add to it from their ``sensorsched_register`` hook."""

    def __init__(self) -> None:
        self._items: dict[str, dict[str, Registration]] = {k: {} for k in KINDS}
        self._aliases: dict[str, dict[str, str]] = {k: {} for k in KINDS}
        self._current_package = "unknown"
        self.pm = pluggy.PluginManager(hookspecs.PROJECT)
        self.pm.add_hookspecs(hookspecs)

    # --- registration -------------------------------------------------------------------------
    def add(self, kind: str, cls: type[Component], *, aliases: tuple[str, ...] = ()) -> None:
        """Register component class ``cls`` of ``kind`` under ``cls.name`` (and ``aliases``)."""
        if kind not in KINDS:
            raise PluginError(f"unknown component kind {kind!r}; kinds are {', '.join(KINDS)}")
        base = KINDS[kind]
        name = getattr(cls, "name", "")
        if not (isinstance(cls, type) and issubclass(cls, base)):
            raise PluginError(f"{self._current_package}: {cls!r} is not a subclass of sensorsched.{base.__name__}")
        if not is_dataclass(cls):
            raise PluginError(f"{self._current_package}: {cls.__name__} must be a dataclass")
        if not isinstance(name, str) or not name:
            raise PluginError(f"{self._current_package}: {cls.__name__} has no class attribute 'name'")
        for n in (name, *aliases):
            prior = self._items[kind].get(n) or self._items[kind].get(self._aliases[kind].get(n, ""))
            if prior is not None:
                raise PluginError(
                    f"{kind} name {n!r} is registered twice: by {prior.package} ({prior.cls.__qualname__})"
                    f" and by {self._current_package} ({cls.__qualname__})"
                )
        self._items[kind][name] = Registration(kind, name, cls, self._current_package)
        for a in aliases:
            self._aliases[kind][a] = name

    def add_path(self, cls: type[Path], **kw: Any) -> None:
        self.add("path", cls, **kw)

    def add_footprint(self, cls: type[Footprint], **kw: Any) -> None:
        self.add("footprint", cls, **kw)

    def add_process(self, cls: type[ProcessModel], **kw: Any) -> None:
        self.add("process", cls, **kw)

    def add_objective(self, cls: type[Objective], **kw: Any) -> None:
        self.add("objective", cls, **kw)

    def add_scheduler(self, cls: type[Scheduler], **kw: Any) -> None:
        self.add("scheduler", cls, **kw)

    # --- loading ------------------------------------------------------------------------------
    def register_plugin(self, plugin: object, package: str) -> None:
        """Register a plugin module or object and call its ``sensorsched_register`` hook."""
        self.pm.register(plugin, name=package)
        self.pm.check_pending()
        impls = [i for i in self.pm.hook.sensorsched_register.get_hookimpls() if i.plugin is plugin]
        self._current_package = package
        try:
            for impl in impls:
                impl.function(**{a: self for a in impl.argnames})
        finally:
            self._current_package = "unknown"

    def load_entry_points(self) -> None:
        """Load every plugin of the ``sensorsched`` entry-point group (filtered by the environment)."""
        only = _names(os.environ.get("SENSORSCHED_PLUGINS"))
        skip = _names(os.environ.get("SENSORSCHED_DISABLE_PLUGINS"))
        for ep in sorted(entry_points(group=GROUP), key=lambda e: e.name):
            if (only is not None and ep.name not in only) or (skip and ep.name in skip):
                continue
            dist = ep.dist.name if ep.dist is not None else ep.value
            try:
                module = ep.load()
            except Exception as e:  # a broken third-party plugin must say who it is
                raise PluginError(f"plugin {ep.name!r} from {dist} failed to load: {e}") from e
            self.register_plugin(module, f"{dist}:{ep.name}")
        if os.environ.get("SENSORSCHED_TRACE_PLUGINS"):
            self.pm.trace.root.setwriter(lambda s: sys.stderr.write(s))
            self.pm.enable_tracing()

    # --- lookup -------------------------------------------------------------------------------
    def names(self, kind: str) -> list[str]:
        return sorted(self._items[kind])

    def registration(self, kind: str, name: str) -> Registration:
        items = self._items[kind]
        name = self._aliases[kind].get(name, name)
        if name in items:
            return items[name]
        known = sorted(items) + sorted(self._aliases[kind])
        close = difflib.get_close_matches(name, known, n=3, cutoff=0.5)
        hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
        raise PluginError(f"unknown {kind} {name!r}{hint} (available: {', '.join(sorted(items)) or 'none'})")

    def get(self, kind: str, name: str) -> type[Component]:
        """The class registered as ``name`` of ``kind``; a helpful error when there is none."""
        return self.registration(kind, name).cls

    def all(self) -> list[Registration]:
        return [r for k in KINDS for r in sorted(self._items[k].values(), key=lambda r: r.name)]

    def parameters(self, kind: str, name: str) -> list[str]:
        """The parameter names (dataclass fields) of a component."""
        return [f.name for f in fields(self.get(kind, name)) if f.init]


def _names(value: str | None) -> set[str] | None:
    if value is None:
        return None
    return {v.strip() for v in value.split(",") if v.strip()}


_DEFAULT: Registry | None = None


def get_registry() -> Registry:
    """The process-wide registry, loaded from entry points on first use."""
    global _DEFAULT
    if _DEFAULT is None:
        reg = Registry()
        reg.load_entry_points()
        _DEFAULT = reg
    return _DEFAULT


def reset_registry() -> None:
    """Forget the process-wide registry (tests use this after changing the environment)."""
    global _DEFAULT
    _DEFAULT = None
