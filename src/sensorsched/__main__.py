"""``python -m sensorsched``: the command line."""

from ._internal.cli import entry

entry()
