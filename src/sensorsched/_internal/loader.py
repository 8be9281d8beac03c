"""The safe loader of spec files: YAML and TOML text into plain data, within stated limits.

Whatever a file holds, reading it ends in data or in one :class:`~sensorsched.errors.SpecError` line
naming the file (and the line where there is one); it never runs code, never expands without bound
and never recurses past Python's stack:

- bytes are decoded as UTF-8, or as UTF-16 or UTF-32 when a byte-order mark says so; anything else is
  refused naming the first byte that is not UTF-8;
- a file larger than :data:`MAX_BYTES` is refused before it is read;
- YAML: the safe loader's types only (no tags that construct objects), and an exponent without a decimal
  point (``1e300``) is a number as in YAML 1.2; a key given twice in one mapping
  is an error naming both lines; nesting deeper than :data:`MAX_DEPTH` and documents that expand
  (through aliases) to more than :data:`MAX_NODES` values are refused before anything is built;
- TOML: nesting deeper than :data:`MAX_DEPTH` is refused (TOML refuses duplicate keys itself).
"""

from __future__ import annotations

import codecs
import re
import tomllib
from collections.abc import Iterator
from typing import Any

import yaml

from ..errors import SpecError

__all__ = ["MAX_BYTES", "MAX_DEPTH", "MAX_NODES", "LimitError", "decode", "load_yaml", "load_toml", "check_depth"]

#: the largest spec file read, in bytes (a spec is a few kilobytes)
MAX_BYTES = 16 * 1024 * 1024
#: the deepest nesting of mappings and lists in a spec (a spec nests about 6 deep)
MAX_DEPTH = 64
#: the most values a YAML document may hold once every alias is expanded
MAX_NODES = 1_000_000

_BOMS = ((codecs.BOM_UTF32_LE, "utf-32"), (codecs.BOM_UTF32_BE, "utf-32"), (codecs.BOM_UTF8, "utf-8-sig"),
         (codecs.BOM_UTF16_LE, "utf-16"), (codecs.BOM_UTF16_BE, "utf-16"))


class LimitError(SpecError):
    """Text the safe loader refuses whatever its context: beyond a limit, or a key given twice."""


class _Refused(yaml.YAMLError):
    """A limit of the safe loader, with where it was hit."""

    def __init__(self, problem: str, mark: Any = None):
        super().__init__(problem)
        self.problem, self.problem_mark = problem, mark


def decode(data: bytes, source: str) -> str:
    """The text of a spec file's bytes: UTF-8, or UTF-16/32 with a byte-order mark; else one line."""
    for bom, codec in _BOMS:
        if data.startswith(bom):
            try:
                return data.decode(codec)
            except UnicodeDecodeError as e:
                raise SpecError(f"not valid {codec.split('-sig')[0].upper()} text (it starts with that byte-order "
                                f"mark): {e.reason} at byte {e.start}", source=source) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        col = e.start - (data.rfind(b"\n", 0, e.start) + 1) + 1
        raise SpecError(f"not UTF-8 text: byte 0x{data[e.start]:02x} at line {line}, column {col} is not UTF-8 "
                        "(save the file as UTF-8)", source=source) from None
    if "\x00" in text:
        raise SpecError("holds NUL bytes: UTF-16 or UTF-32 text without a byte-order mark? (save the file as "
                        "UTF-8)", source=source)
    return text


class _Loader(yaml.SafeLoader):
    """The safe loader with a nesting limit while composing and duplicate keys refused while building."""

    def __init__(self, stream: str):
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _Refused(f"nested deeper than {MAX_DEPTH} levels", self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        if isinstance(node, yaml.MappingNode):
            first: dict[Any, Any] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue  # '<<' merges: a key given beside it overrides the merged one, as YAML says
                key = self.construct_object(key_node, deep=True)
                try:
                    prior = first.get(key)
                except TypeError:
                    continue  # an unhashable key: the base constructor says so
                if prior is not None:
                    raise _Refused(f"key {key!r} is given twice in one mapping (first at line {prior.line + 1}); "
                                   "give each key once", key_node.start_mark)
                first[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)


# YAML 1.1 (PyYAML) reads 1e300 or 2E-3 (an exponent without a decimal point) as a string, which pydantic
# would then turn into a float behind the number layer's back; YAML 1.2 and every other reader take them as
# numbers, and so does this loader
_EXPONENT = re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$")
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _EXPONENT, list("-+0123456789"))


def _children(node: Any) -> Iterator[Any]:
    if isinstance(node, yaml.SequenceNode):
        yield from node.value
    elif isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            yield k
            yield v


def _expanded(node: Any) -> int:
    """How many values the node graph holds with every alias expanded (memoised, so an alias bomb is
    counted without being expanded); refuses an expanded nesting beyond :data:`MAX_DEPTH`."""
    sizes: dict[int, int] = {}
    depths: dict[int, int] = {}

    def visit(n: Any, level: int) -> tuple[int, int]:
        key = id(n)
        if level + depths.get(key, 0) > MAX_DEPTH:  # a node met before counts with its own depth
            raise _Refused(f"nested deeper than {MAX_DEPTH} levels once its aliases are expanded", n.start_mark)
        if key in sizes:
            return sizes[key], depths[key]
        sizes[key], depths[key] = 0, MAX_DEPTH + 1  # a node met again while visiting it: a cycle
        size, depth = 1, 0
        for c in _children(n):
            s, d = visit(c, level + 1)
            size, depth = size + s, max(depth, d + 1)
            if size > MAX_NODES:
                raise _Refused(f"expands to more than {MAX_NODES:,} values through its aliases (an alias bomb?)",
                               n.start_mark)
        sizes[key], depths[key] = size, depth
        return size, depth

    return visit(node, 1)[0]


def load_yaml(text: str, source: str) -> Any:
    """One YAML document as plain data (the safe types only), within the limits; errors are one line."""
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded(node)
        return loader.construct_document(node)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).strip().splitlines()[0]
        cls = LimitError if isinstance(e, _Refused) else SpecError
        raise cls(f"not valid YAML{where}: {problem}", source=source) from None
    except RecursionError:  # pragma: no cover - the depth limit comes first
        raise SpecError(f"not valid YAML: nested deeper than {MAX_DEPTH} levels", source=source) from None
    finally:
        loader.dispose()


def load_toml(text: str, source: str) -> Any:
    """A TOML document as plain data, within the nesting limit; errors are one line."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SpecError(f"not valid TOML: {str(e).splitlines()[0]}", source=source) from None
    except RecursionError:
        raise LimitError(f"not valid TOML: nested deeper than {MAX_DEPTH} levels", source=source) from None
    check_depth(data, source)
    return data


def check_depth(data: Any, source: str) -> None:
    """Refuse data nested deeper than :data:`MAX_DEPTH` (walked without recursion)."""
    stack = [(data, 1)]
    while stack:
        node, level = stack.pop()
        if level > MAX_DEPTH:
            raise LimitError(f"nested deeper than {MAX_DEPTH} levels", source=source)
        if isinstance(node, dict):
            stack += [(v, level + 1) for v in node.values()]
        elif isinstance(node, (list, tuple)):
            stack += [(v, level + 1) for v in node]
