"""One row of results: the columns every row has, typed, and the ones an evaluator or a plugin adds.

A trial writes its rows as :class:`ResultRow` (the store keeps :meth:`ResultRow.as_dict`, one JSON object
per row), results.csv writes each cell by :func:`format_cell`, and its readers type the cells back by
:func:`row_from_cells`: one schema for both directions. The column order of a row is :data:`COLUMNS`,
then ``plugin``, then the added columns in the order they were added (what ``results.csv`` and the store
hold, byte for byte).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = ["COLUMNS", "FLOAT_COLUMNS", "TEXT_COLUMNS", "ResultRow", "format_cell", "row_from_cells"]

#: the columns every row of results.csv has, in order
COLUMNS = ["sweep", "trial", "scheduler", "plan_objective", "evaluator", "objective", "initial_position",
           "value", "bound", "cycle_time"]
#: the number columns among them (read back as floats, ``inf`` included; an empty cell is None)
FLOAT_COLUMNS = ("initial_position", "value", "bound", "cycle_time")
#: added columns that hold text (the readers leave them as text, an empty ``error`` None)
TEXT_COLUMNS = ("plugin", "error")


@dataclass
class ResultRow:
    """One results row: a value of one objective for one schedule of one trial under one evaluator.

    ``initial_position`` (m) is None for an evaluator that takes the worst case over phases (``exact``);
    ``value``, ``bound`` and ``cycle_time`` (s) are None where they do not apply (a failure row, a schedule
    without a bound). ``extra``: the columns an evaluator adds (``time_average``, ``fault``, ``repeat``,
    ``padded``, ...), ``bound_exceeded`` and, on a failure row, ``error`` (its one-line message)."""

    sweep: str
    trial: int
    scheduler: str
    plan_objective: str
    evaluator: str
    objective: str | None
    initial_position: float | None
    value: float | None
    bound: float | None
    cycle_time: float | None
    plugin: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """The row as the store keeps it: :data:`COLUMNS`, ``plugin``, then ``extra`` in its order."""
        d = {c: getattr(self, c) for c in COLUMNS}
        d["plugin"] = self.plugin
        d.update(self.extra)
        return d


def row_from_cells(header: Sequence[str], cells: Sequence[str]) -> dict[str, Any]:
    """The cells of one results.csv line as a row (a dict in the header's order, as :meth:`ResultRow.as_dict`
    gives for the row written): ``trial`` an int, the :data:`FLOAT_COLUMNS` floats (empty: None), an empty
    ``error`` None, the other added columns text. Raises ValueError for a number cell that is not one."""
    row: dict[str, Any] = dict(zip(header, cells, strict=True))
    row["trial"] = int(row["trial"])
    for k in FLOAT_COLUMNS:
        row[k] = None if row.get(k, "") == "" else float(row[k])
    if "error" in row and row["error"] == "":
        row["error"] = None
    return row


def format_cell(v: Any) -> str:
    """A value as results.csv writes it: empty for None, ``true``/``false``, floats by ``repr`` (``inf``,
    ``-inf``, ``nan`` spelled so)."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    return str(v)
