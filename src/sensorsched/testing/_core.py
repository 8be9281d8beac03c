"""The machinery of the conformance suite: check registration, ids, running, and failure reports.

A check is a function ``check(component, context)`` registered under a stable id ``kind:rule``. It
raises :class:`Violation` (through :func:`fail`) with a message that says what is wrong and, where
there is a number, by how much and against which tolerance. :func:`checks_for` binds every check of a
component's kind to the component and to one shared context (the options, and work that several checks
share, such as a scheduler's plans), and wraps each failure into a :class:`CheckFailed` naming the id.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from functools import partial
from typing import Any, NamedTuple, NoReturn

from ..interfaces import Component, Footprint, Objective, Path, ProcessModel, Scheduler

__all__ = ["Check", "CheckFailed", "ConformanceError", "Violation", "fail", "register", "register_context",
           "checks_for", "check_component", "describe", "kind_of", "option_names", "KINDS", "INTERFACES",
           "relative_excess", "tol"]

#: The component kinds, in the order the guide lists them.
KINDS = ("scheduler", "path", "footprint", "objective", "process")
#: The interface every component of a kind subclasses.
INTERFACES: dict[str, type[Component]] = {"scheduler": Scheduler, "path": Path, "footprint": Footprint,
                                          "objective": Objective, "process": ProcessModel}


class Violation(AssertionError):
    """A check body found the contract broken; :func:`checks_for` turns it into :class:`CheckFailed`."""


def fail(message: str) -> NoReturn:
    """Stop the running check with ``message`` (what is wrong, by how much, the tolerance)."""
    raise Violation(message)


class CheckFailed(AssertionError):
    """One conformance check failed.

    Parameters
    ----------
    check_id : str
        The check's id, e.g. ``scheduler:bound-holds``.
    component : object
        The component checked.
    detail : str
        What is wrong, by how much and against which tolerance.
    """

    def __init__(self, check_id: str, component: object, detail: str):
        self.check_id, self.component, self.detail = check_id, component, detail
        super().__init__(f"{check_id} failed for {describe(component)}: {detail}")


class ConformanceError(AssertionError):
    """Some conformance checks of a component failed.

    Parameters
    ----------
    component : object
        The component checked.
    failures : mapping of str to str
        The failing check ids, each with what is wrong.
    total : int
        How many checks ran.
    """

    def __init__(self, component: object, failures: Mapping[str, str], total: int):
        self.component, self.failures, self.total = component, dict(failures), total
        lines = [f"{describe(component)} failed {len(self.failures)} of {total} conformance checks: "
                 f"{', '.join(self.failures)}"]
        lines += [f"  {cid}: {msg}" for cid, msg in self.failures.items()]
        super().__init__("\n".join(lines))


class Check(NamedTuple):
    """One check bound to one component: its ``id`` and ``run``, which raises :class:`CheckFailed`.

    Unpacks as ``(id, run)``; calling the check runs it.
    """

    id: str
    run: Callable[[], None]

    def __call__(self) -> None:
        self.run()


@dataclass(frozen=True)
class _Spec:
    id: str
    func: Callable[[Any, Any], None]
    applies: Callable[[Any], bool] | None


_CHECKS: dict[str, list[_Spec]] = {k: [] for k in KINDS}
_CONTEXTS: dict[str, Callable[..., Any]] = {}
_OPTIONS: dict[str, tuple[str, ...]] = {k: () for k in KINDS}


def register(check_id: str, *, applies: Callable[[Any], bool] | None = None
             ) -> Callable[[Callable[[Any, Any], None]], Callable[[Any, Any], None]]:
    """Register the decorated ``check(component, context)`` under ``check_id`` (``kind:rule``).

    ``applies(component)`` decides whether the check is run on a component at all (e.g. the monotonicity
    check only on objectives that declare ``monotone``); an ``applies`` that raises counts as True.
    """
    kind = check_id.split(":", 1)[0]
    if kind not in _CHECKS:
        raise ValueError(f"check id {check_id!r} does not start with a kind ({', '.join(KINDS)})")

    def deco(func: Callable[[Any, Any], None]) -> Callable[[Any, Any], None]:
        if any(s.id == check_id for s in _CHECKS[kind]):
            raise ValueError(f"check id {check_id!r} is registered twice")
        _CHECKS[kind].append(_Spec(check_id, func, applies))
        return func

    return deco


def register_context(kind: str, options: tuple[str, ...]) -> Callable[[Any], Any]:
    """Register the decorated class as the context of ``kind``; it takes ``(component, **options)``."""

    def deco(cls: Any) -> Any:
        _CONTEXTS[kind] = cls
        _OPTIONS[kind] = options
        return cls

    return deco


def option_names(kind: str) -> tuple[str, ...]:
    """The keyword options the checks of ``kind`` accept."""
    return _OPTIONS[kind]


def kind_of(component: object) -> str:
    """The kind of ``component`` from the interface it subclasses; TypeError when it subclasses none."""
    for kind, base in INTERFACES.items():
        if isinstance(component, base):
            return kind
    raise TypeError(f"{component!r} is not a sensorsched component: it subclasses none of "
                    f"{', '.join('sensorsched.' + b.__name__ for b in INTERFACES.values())}")


def _applies(spec: _Spec, component: object) -> bool:
    if spec.applies is None:
        return True
    try:
        return bool(spec.applies(component))
    except Exception:
        return True


def _run(spec: _Spec, component: object, context: object) -> None:
    try:
        spec.func(component, context)
    except Violation as v:
        raise CheckFailed(spec.id, component, str(v)) from None
    except CheckFailed:
        raise
    except Exception as e:  # the component (or something it returned) broke the check itself
        raise CheckFailed(spec.id, component, f"raised {type(e).__name__}: {e}") from e


def checks_for(component: Component, **options: Any) -> Iterator[Check]:
    """Every conformance check of ``component``'s kind, bound to it, in a stable order.

    Parameters
    ----------
    component : Component
        A scheduler, path, footprint, objective or process model instance.
    **options
        Options of the kind's checks: ``problems``, ``objectives`` and ``initial_positions`` for a
        scheduler, ``samples`` for a path or footprint, ``n`` for a process model. An option the kind does
        not take is a TypeError.

    Returns
    -------
    iterator of Check
        ``(id, run)`` pairs; ``run()`` raises :class:`CheckFailed` when the check fails. The checks of one
        call share their context, so work such as planning is done once for all of them, when the first
        check that needs it runs. Options are validated at the call (TypeError).
    """
    kind = kind_of(component)
    unknown = sorted(set(options) - set(_OPTIONS[kind]))
    if unknown:
        raise TypeError(f"unknown option(s) {', '.join(unknown)} for the {kind} checks "
                        f"(they take: {', '.join(_OPTIONS[kind]) or 'no options'})")
    context = _CONTEXTS[kind](component, **options)
    return iter([Check(spec.id, partial(_run, spec, component, context)) for spec in _CHECKS[kind]
                 if _applies(spec, component)])


def all_check_ids(kind: str | None = None) -> list[str]:
    """The ids of every registered check (of ``kind``), whether or not it applies to a given component."""
    return [s.id for k in (KINDS if kind is None else (kind,)) for s in _CHECKS[k]]


def _validate_expected(kind: str, expected: Mapping[str, str] | None) -> dict[str, str]:
    expected = dict(expected or {})
    unknown = sorted(set(expected) - set(all_check_ids(kind)))
    if unknown:
        raise ValueError(f"expected_failed_checks names unknown {kind} check(s) {', '.join(unknown)} "
                         f"(known: {', '.join(all_check_ids(kind))})")
    return expected


def check_component(component: Component, *, expected_failed_checks: Mapping[str, str] | None = None,
                    **options: Any) -> None:
    """Run every conformance check of ``component``; raise naming every check that failed.

    Parameters
    ----------
    component : Component
        A scheduler, path, footprint, objective or process model instance.
    expected_failed_checks : mapping of check id to reason, optional
        Checks known to fail: they still run, but their failures are not raised.
    **options
        Passed to :func:`checks_for`.

    Raises
    ------
    ConformanceError
        (an AssertionError) naming each failing id with its message.
    """
    expected = _validate_expected(kind_of(component), expected_failed_checks)
    failures: dict[str, str] = {}
    total = 0
    for check in checks_for(component, **options):
        total += 1
        try:
            check.run()
        except CheckFailed as e:
            if check.id not in expected:
                failures[check.id] = e.detail
    if failures:
        raise ConformanceError(component, failures, total)


def _short(value: Any, width: int = 32) -> str:
    text = repr(value).replace(", ", ",").replace(": ", ":")
    return text if len(text) <= width else text[: width - 3] + "..."


def describe(component: object) -> str:
    """A short readable label: the registered name and the parameters that differ from their defaults.

    E.g. ``knockdown(lp='pulp',segments=120)``; used in failure messages and in test ids.
    """
    cls = type(component)
    name = getattr(cls, "name", "") or cls.__name__
    if not dataclasses.is_dataclass(component):
        return str(name)
    changed = []
    for f in dataclasses.fields(component):
        if not f.init or not f.repr:
            continue
        value = getattr(component, f.name, None)
        if f.default is not dataclasses.MISSING:
            default: Any = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            changed.append(f"{f.name}={_short(value)}")
            continue
        try:
            same = bool(value == default)
        except Exception:
            same = False
        if not same:
            changed.append(f"{f.name}={_short(value)}")
    return f"{name}({','.join(changed)})" if changed else str(name)


def tol(x: float) -> str:
    """A tolerance as people write it: ``1e-9`` rather than ``1e-09``."""
    if x > 0:
        e = math.log10(x)
        if abs(e - round(e)) < 1e-12 and abs(e) >= 3:
            return f"1e{int(round(e))}"
    return f"{x:g}"


def relative_excess(value: float, limit: float) -> str:
    """How far ``value`` is past ``limit``, as a percentage of ``limit`` (absolute when the limit is 0)."""
    excess = abs(value - limit)
    if limit == 0 or not math.isfinite(limit):
        return f"{excess:.3g}"
    pct = excess / abs(limit) * 100
    return f"{pct:.0f} %" if pct >= 100 else f"{pct:.3g} %"
