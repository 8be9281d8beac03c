"""Rules every component shares, whatever its kind."""

from __future__ import annotations

import dataclasses

from ._core import INTERFACES, fail

__all__ = ["is_component", "TOL"]

#: Relative tolerance of the numeric comparisons where rounding is the only excuse for a difference.
TOL = 1e-9


def is_component(component: object, kind: str) -> None:
    """A component subclasses its interface, is a frozen dataclass, and has a non-empty class ``name``."""
    base = INTERFACES[kind]
    cls = type(component)
    if not isinstance(component, base):
        fail(f"{cls.__name__} does not subclass sensorsched.{base.__name__}")
    name = getattr(cls, "name", None)
    if not (isinstance(name, str) and name):
        fail(f"{cls.__name__} has no class attribute 'name' (the registered name a spec uses), got {name!r}")
    if not dataclasses.is_dataclass(cls):
        fail(f"{cls.__name__} is not a dataclass; decorate it with @dataclass(frozen=True, kw_only=True)")
    params = getattr(cls, "__dataclass_params__", None)
    if params is not None and not params.frozen:
        fail(f"{cls.__name__} is not a frozen dataclass; use @dataclass(frozen=True, kw_only=True)")
    if getattr(cls, "kind", None) != kind:
        fail(f"{cls.__name__}.kind is {getattr(cls, 'kind', None)!r}, not {kind!r}")
