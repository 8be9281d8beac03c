"""The one validation layer for numbers in specs: every number finite and in range, never a boolean.

A spec value is checked against the type it is declared with (a spec model's field, or a component's
dataclass field) before pydantic converts it, so that what pydantic would quietly coerce is refused
with one line naming the field:

- a boolean where the type takes no boolean (``points.count: true`` is not 1);
- NaN anywhere;
- text where a number is expected that reads as a number (``"1e300"``, ``"nan"``): checked as that number,
  since pydantic would convert it;
- an infinity, unless the field says infinity is meaningful: a component lists such parameters in its
  class attribute :attr:`~sensorsched.interfaces.Component.infinite` (``tau: .inf`` is the random walk,
  ``correlation_length: .inf`` a fully correlated W); no field of the spec's own sections takes one;
- a finite number of magnitude above :data:`MAX_MAGNITUDE`: squares and products of such numbers
  overflow, and no quantity of a spec (a length, a speed, a variance, a time) is anywhere near it.

Text where a number is expected is read as the number pydantic would make of it and checked the same way
(YAML 1.1 reads ``1e101``, without a dot, as text).

Values of types the layer does not know (``Any``, plain ``dict``) are left to the field's own checks.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel

__all__ = ["MAX_MAGNITUDE", "number_problem", "check_component_numbers", "check_spec_numbers"]

#: the largest magnitude of a finite number in a spec: beyond it squares overflow (1e100 squared is 1e200)
MAX_MAGNITUDE = 1e100

_NUMBER_TYPES = (int, float, complex)


def _members(hint: Any) -> list[Any]:
    """The members of a union (``X | None``, ``Optional``, ``Annotated`` stripped); the hint alone otherwise."""
    origin = typing.get_origin(hint)
    if origin is typing.Annotated:
        return _members(typing.get_args(hint)[0])
    if origin in (typing.Union, types.UnionType):
        return [m for a in typing.get_args(hint) for m in _members(a)]
    return [hint]


def _takes_bool(members: list[Any]) -> bool:
    return any(m in (bool, Any, object) or isinstance(m, typing.TypeVar)
               or (typing.get_origin(m) is Literal and any(isinstance(x, bool) for x in typing.get_args(m)))
               for m in members)


def _takes_number(members: list[Any]) -> bool:
    return any((isinstance(m, type) and issubclass(m, _NUMBER_TYPES) and m is not bool)
               or m in (Any, object) or isinstance(m, typing.TypeVar) for m in members)


def _fields_of(cls: type) -> dict[str, Any]:
    """Field name -> type of a pydantic model or a dataclass; {} when the hints cannot be read."""
    try:
        hints = typing.get_type_hints(cls, include_extras=True)
    except Exception:  # a forward reference the layer cannot resolve: leave the field to its own checks
        return {}
    if isinstance(cls, type) and issubclass(cls, BaseModel):
        return {k: hints.get(k, Any) for k in cls.model_fields}
    if dataclasses.is_dataclass(cls):
        return {f.name: hints.get(f.name, Any) for f in dataclasses.fields(cls) if f.init}
    return {}


def _is_record_type(m: Any) -> bool:
    return isinstance(m, type) and ((issubclass(m, BaseModel)) or dataclasses.is_dataclass(m))


def _describe(x: Any) -> str:
    return "true" if x is True else "false" if x is False else repr(x)


def number_problem(value: Any, hint: Any, *, infinite: bool = False, path: str = "",
                   untyped: bool = True) -> tuple[str, str] | None:
    """The first problem with the numbers in ``value`` given as type ``hint``: (sub-path, message), or None.

    ``infinite``: whether +-infinity is meaningful for this value. ``untyped``: whether to check the
    numbers inside a value typed ``Any`` (NaN and range; infinity as ``infinite`` says) or leave it
    alone (a spec's component settings, checked against the component when it is built). The
    sub-path is relative to the value (``[2]``, ``.lat``), empty for the value itself.
    """
    members = _members(hint)
    if any(m in (Any, object) for m in members):
        return _inside_any(value, infinite, path) if untyped else None
    if isinstance(value, (bool, np.bool_)):
        if _takes_bool(members) or not _takes_number(members):
            return None  # a boolean field, or a type this layer leaves to pydantic (it says what it expects)
        whole = not any(isinstance(m, type) and issubclass(m, (float, complex)) for m in members)
        return path, (f"expected a {'whole ' if whole else ''}number, got {_describe(bool(value))} "
                      "(a boolean is not a number)")
    if isinstance(value, str) and _takes_number(members) and str not in members:
        try:  # text that pydantic would read as a number ("1e300", "nan") is checked as that number
            as_number = float(value.strip().replace("_", ""))
        except ValueError:
            return None  # not a number at all: pydantic says what it expects
        got = _number(as_number, infinite, path)
        return None if got is None else (got[0], f"{got[1]} (given as the text {value!r})")
    if isinstance(value, (float, np.floating, int, np.integer)):
        return _number(float(value) if isinstance(value, (float, np.floating)) else int(value), infinite, path)
    if isinstance(value, Mapping):
        records = [m for m in members if _is_record_type(m)]
        for m in records:
            fields = _fields_of(m)
            if fields and set(map(str, value)) <= set(fields):
                for k, v in value.items():
                    got = number_problem(v, fields[str(k)], infinite=infinite, path=f"{path}.{k}", untyped=untyped)
                    if got is not None:
                        return got
                return None
        value_hints = [typing.get_args(m)[1] for m in members
                       if typing.get_origin(m) in (dict, Mapping, typing.Mapping) and len(typing.get_args(m)) == 2]
        if value_hints:
            h = _union(value_hints)
            for k, v in value.items():
                got = number_problem(v, h, infinite=infinite, path=f"{path}.{k}", untyped=untyped)
                if got is not None:
                    return got
        return None
    if isinstance(value, (list, tuple)):
        items: list[Any] = []
        fixed: list[tuple[Any, ...]] = []
        for m in members:
            origin = typing.get_origin(m)
            args = typing.get_args(m)
            if origin in (list, Sequence, typing.Sequence, set, frozenset) and args:
                items.append(args[0])
            elif origin is tuple and args:
                if len(args) == 2 and args[1] is Ellipsis:
                    items.append(args[0])
                else:
                    fixed.append(args)
        for k, v in enumerate(value):
            hints = items + [a[k] for a in fixed if k < len(a)]
            if not hints:
                continue
            got = number_problem(v, _union(hints), infinite=infinite, path=f"{path}[{k}]", untyped=untyped)
            if got is not None:
                return got
    return None


def _union(hints: list[Any]) -> Any:
    """One hint for a value of any of ``hints`` (at least one): their union, or the one alone."""
    return typing.Union[tuple(hints)] if len(hints) > 1 else hints[0]  # noqa: UP007


def _number(x: float | int, infinite: bool, path: str) -> tuple[str, str] | None:
    if isinstance(x, int):
        return None  # whole numbers are exact; their fields bound them (counts, seeds)
    if math.isnan(x):
        return path, "must be a number, got nan"
    if math.isinf(x):
        if infinite:
            return None
        return path, f"must be finite, got {x} (this setting does not take infinity)"
    if abs(x) > MAX_MAGNITUDE:
        return path, f"{x:g} is out of range: numbers in a spec must lie within +-{MAX_MAGNITUDE:g}"
    return None


def _inside_any(value: Any, infinite: bool, path: str) -> tuple[str, str] | None:
    """Numbers inside a value of a type the layer does not know: NaN and out-of-range values only."""
    stack = [(value, path)]
    while stack:
        v, p = stack.pop()
        if isinstance(v, (float, np.floating)):
            got = _number(float(v), infinite, p)
            if got is not None:
                return got
        elif isinstance(v, Mapping):
            stack += [(x, f"{p}.{k}") for k, x in reversed(list(v.items()))]
        elif isinstance(v, (list, tuple)):
            stack += [(x, f"{p}[{k}]") for k, x in reversed(list(enumerate(v)))]
    return None


def check_component_numbers(cls: type, params: Mapping[str, Any]) -> tuple[str, str] | None:
    """The first number problem in a component's parameters: (parameter path, message), or None."""
    fields = _fields_of(cls)
    infinite = set(getattr(cls, "infinite", ()) or ())
    for k, v in params.items():
        got = number_problem(v, fields.get(k, Any), infinite=k in infinite)
        if got is not None:
            sub, msg = got
            return f"{k}{sub}", msg
    return None


def check_spec_numbers(raw: Mapping[str, Any], model: type[BaseModel]) -> tuple[str, str] | None:
    """The first number problem in a raw spec mapping read as ``model``: (field path, message), or None.
    Component settings (typed ``Any`` in the spec) are checked when the component is built."""
    got = number_problem(raw, model, untyped=False)
    if got is None:
        return None
    sub, msg = got
    return sub.lstrip("."), msg
