"""The plugin manager and the registry of components, keyed by registered name.

Plugins are found through the ``sensorsched`` entry-point group and registered with pluggy; their
``sensorsched_register`` hook is called through pluggy's own hook calling, one plugin at a time, with a
:class:`Registrar` that knows which package is registering. Environment variables:

``SENSORSCHED_PLUGINS``
    Comma-separated entry-point names to load; when set, every other entry point is skipped. The name
    ``builtin`` stands for every entry point of the sensorsched distribution itself.
``SENSORSCHED_DISABLE_PLUGINS``
    Comma-separated entry-point names not to load.
``SENSORSCHED_TRACE_PLUGINS``
    When set, prints every hook call (registration included) to standard error.
"""

from __future__ import annotations

import difflib
import os
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields, is_dataclass
from importlib.metadata import entry_points
from typing import Any

import pluggy

from .. import hookspecs
from ..errors import PluginError
from ..interfaces import Component, Evaluator, FaultModel, Footprint, Objective, Path, ProcessModel, Scheduler

__all__ = ["Registry", "Registrar", "Registration", "get_registry", "reset_registry", "KINDS", "DISABLE_ENV"]

GROUP = "sensorsched"
DISABLE_ENV = "SENSORSCHED_DISABLE_PLUGINS"
KINDS: dict[str, type[Component]] = {
    "path": Path,
    "footprint": Footprint,
    "process": ProcessModel,
    "objective": Objective,
    "scheduler": Scheduler,
    "evaluator": Evaluator,
    "fault": FaultModel,
}


@dataclass(frozen=True)
class Registration:
    """One registered component: its class and the package (distribution) that registered it."""

    kind: str
    name: str
    cls: type[Component]
    package: str


class Registrar:
    """What a plugin's ``sensorsched_register`` hook receives: ``add_*`` methods and nothing else.

    Every class registered through it is attributed to the plugin's package.
    """

    def __init__(self, registry: Registry, package: str) -> None:
        self._registry, self._package = registry, package

    def add(self, kind: str, cls: type[Component], *, aliases: tuple[str, ...] = ()) -> None:
        """Register component class ``cls`` of ``kind`` under ``cls.name`` (and ``aliases``)."""
        self._registry._add(kind, cls, self._package, aliases)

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

    def add_evaluator(self, cls: type[Evaluator], **kw: Any) -> None:
        self.add("evaluator", cls, **kw)

    def add_fault(self, cls: type[FaultModel], **kw: Any) -> None:
        self.add("fault", cls, **kw)


def _is_the_public_registrar(r: Registrar) -> hookspecs.Registrar:
    """Never called: mypy checks here that this class is what ``hookspecs.Registrar`` promises plugins."""
    return r


class Registry:
    """Components by kind and name, filled by the plugins' ``sensorsched_register`` hooks."""

    def __init__(self) -> None:
        self._items: dict[str, dict[str, Registration]] = {k: {} for k in KINDS}
        self._aliases: dict[str, dict[str, str]] = {k: {} for k in KINDS}
        self.pm = pluggy.PluginManager(hookspecs.PROJECT)
        self.pm.add_hookspecs(hookspecs)
        if os.environ.get("SENSORSCHED_TRACE_PLUGINS"):
            self.pm.trace.root.setwriter(lambda s: sys.stderr.write(s))
            self.pm.enable_tracing()

    # --- registration -------------------------------------------------------------------------
    def _add(self, kind: str, cls: type[Component], package: str, aliases: tuple[str, ...]) -> None:
        if kind not in KINDS:
            raise PluginError(f"{package}: unknown component kind {kind!r}; kinds are {', '.join(KINDS)}")
        base = KINDS[kind]
        name = getattr(cls, "name", "")
        if not (isinstance(cls, type) and issubclass(cls, base)):
            raise PluginError(f"{package}: {cls!r} is not a subclass of sensorsched.{base.__name__}")
        if not is_dataclass(cls):
            raise PluginError(f"{package}: {cls.__name__} must be a dataclass")
        if not isinstance(name, str) or not name:
            raise PluginError(f"{package}: {cls.__name__} has no class attribute 'name'")
        for n in (name, *aliases):
            prior = self._items[kind].get(n) or self._items[kind].get(self._aliases[kind].get(n, ""))
            if prior is not None:
                raise PluginError(
                    f"{kind} name {n!r} is registered twice: by {prior.package} ({prior.cls.__qualname__})"
                    f" and by {package} ({cls.__qualname__})"
                )
        self._items[kind][name] = Registration(kind, name, cls, package)
        for a in aliases:
            self._aliases[kind][a] = name

    def register_plugin(self, plugin: object, package: str) -> None:
        """Register a plugin module or object with pluggy and call its ``sensorsched_register`` hook
        (through pluggy, for this plugin alone) with a :class:`Registrar` for ``package``."""
        self.pm.register(plugin, name=package)
        self.pm.check_pending()
        others = [p for p in self.pm.get_plugins() if p is not plugin]
        call = self.pm.subset_hook_caller("sensorsched_register", remove_plugins=others)
        call(registry=Registrar(self, package))

    def load_entry_points(self) -> None:
        """Load every plugin of the ``sensorsched`` entry-point group (filtered by the environment).

        A plugin that fails to import (whatever it raises, SystemExit and KeyboardInterrupt included)
        or to register is reported naming its entry point, its package and the variable that disables it.
        """
        only = _names(os.environ.get("SENSORSCHED_PLUGINS"))
        skip = _names(os.environ.get(DISABLE_ENV))
        found = sorted(entry_points(group=GROUP), key=lambda e: e.name)
        for var, names in (("SENSORSCHED_PLUGINS", only), (DISABLE_ENV, skip)):
            missing = sorted((names or set()) - {ep.name for ep in found} - {"builtin"})
            if missing:  # a misspelt name would otherwise load nothing and every lookup would say "none"
                raise PluginError(f"{var} names {', '.join(map(repr, missing))}, which no installed package declares "
                                  f"as a sensorsched entry point (installed: {', '.join(ep.name for ep in found)}; "
                                  "builtin stands for all of sensorsched's own)")
        for ep in found:
            dist = ep.dist.name if ep.dist is not None else ep.value
            admitted = only is None or ep.name in only or ("builtin" in only and dist == "sensorsched")
            if not admitted or (skip and ep.name in skip):
                continue
            hint = f"(set {DISABLE_ENV}={ep.name} to run without it)"
            try:
                module = ep.load()
            except BaseException as e:  # a broken third-party plugin must say who it is
                raise PluginError(f"plugin {ep.name!r} from {dist} failed to load: "
                                  f"{type(e).__name__}: {_first_line(e)} {hint}") from None
            try:
                self.register_plugin(module, f"{dist}:{ep.name}")
            except PluginError as e:
                raise PluginError(f"{e} {hint}") from None
            except BaseException as e:
                raise PluginError(f"plugin {ep.name!r} from {dist} failed in sensorsched_register: "
                                  f"{type(e).__name__}: {_first_line(e)} {hint}") from None

    def trial_observer(self, warn: Callable[[str], None]) -> Callable[..., None]:
        """A caller of the ``sensorsched_trial_done`` hook that calls each plugin's implementation on its
        own: one that raises (SystemExit too) is reported once through ``warn`` as ``plugin X (package P)
        failed in sensorsched_trial_done for sweep S trial T: reason`` and not called again in this run;
        the trial's results are stored before observers hear of it, so nothing is lost."""
        broken: set[str] = set()

        def notify(*, sweep: str, trial: int, rows: list[dict[str, Any]]) -> None:
            given = {"sweep": sweep, "trial": trial, "rows": rows}
            for impl in reversed(self.pm.hook.sensorsched_trial_done.get_hookimpls()):
                if impl.plugin_name in broken:
                    continue
                try:
                    impl.function(**{k: given[k] for k in impl.argnames if k in given})
                except KeyboardInterrupt:
                    raise
                except BaseException as e:
                    broken.add(impl.plugin_name)
                    name = impl.plugin_name.rsplit(":", 1)[-1]
                    warn(f"plugin {name!r} (package {impl.plugin_name}) failed in sensorsched_trial_done for "
                         f"sweep {sweep!r} trial {trial}: {type(e).__name__}: {_first_line(e)} (the trial's "
                         "results are stored; this observer is not called again in this run)")

        return notify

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

    def canonical(self, kind: str, name: str) -> str:
        """The registered name behind ``name`` (itself or an alias); raises like :meth:`get`."""
        return self.registration(kind, name).name

    def get(self, kind: str, name: str) -> type[Component]:
        """The class registered as ``name`` of ``kind``; a helpful error when there is none."""
        return self.registration(kind, name).cls

    def all(self) -> list[Registration]:
        return [r for k in KINDS for r in sorted(self._items[k].values(), key=lambda r: r.name)]


def _first_line(e: BaseException) -> str:
    text = str(e).strip()
    return text.splitlines()[0] if text else "no message"


def _names(value: str | None) -> set[str] | None:
    if value is None:
        return None
    return {v.strip() for v in value.split(",") if v.strip()}


_DEFAULT: Registry | None = None


def evaluator_for(name: str, settings: Mapping[str, Any]) -> Evaluator:
    """The registered evaluator ``name`` built with those of ``settings`` that it takes (its init fields), e.g.
    a record's :attr:`~sensorsched.record.TrialRecord.evaluation_settings`; PluginError for an unknown name."""
    cls = get_registry().get("evaluator", name)
    return cls(**{f.name: settings[f.name] for f in fields(cls) if f.init and f.name in settings})  # type: ignore[return-value]


def time_domain(evaluator: str | None) -> bool:
    """Whether the registered evaluator named ``evaluator`` gives time-domain rows
    (:attr:`~sensorsched.interfaces.Evaluator.time_domain`); False for a name none registered."""
    try:
        return bool(getattr(get_registry().get("evaluator", str(evaluator)), "time_domain", False))
    except PluginError:
        return False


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
