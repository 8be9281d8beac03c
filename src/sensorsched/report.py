"""Summary tables of a results table."""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable
from typing import Any

import numpy as np

__all__ = ["summarise", "summary_text"]

GROUP = ("sweep", "scheduler", "plan_objective", "evaluator", "objective")


def summarise(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per sweep point, scheduler, planning objective, evaluator and objective: count, unbounded results
    (counted apart, not averaged), and median, quartiles, mean, min and max of the finite values."""
    groups: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        groups[tuple(r[k] for k in GROUP)].append(r)
    out = []
    for key, rs in groups.items():
        v = np.array([float(r["value"]) for r in rs])
        fin = v[np.isfinite(v)]
        b = np.array([float(r["bound"]) for r in rs if r.get("bound") not in (None, "")])
        d = dict(zip(GROUP, key, strict=True))
        d.update(n=len(rs), unbounded=int((~np.isfinite(v)).sum()))
        if fin.size:
            q1, med, q3 = np.percentile(fin, [25, 50, 75])
            d.update(median=med, q1=q1, q3=q3, mean=fin.mean(), min=fin.min(), max=fin.max())
        else:
            d.update(median=math.nan, q1=math.nan, q3=math.nan, mean=math.nan, min=math.nan, max=math.nan)
        d["mean_bound"] = float(b.mean()) if b.size else math.nan
        out.append(d)
    return out


def _fmt(x: Any) -> str:
    if isinstance(x, float):
        return "-" if math.isnan(x) else f"{x:.4g}"
    return str(x)


def summary_text(rows: Iterable[dict[str, Any]]) -> str:
    """The summary as an aligned plain-text table."""
    table = summarise(rows)
    cols = list(GROUP) + ["n", "unbounded", "median", "q1", "q3", "mean", "min", "max", "mean_bound"]
    cells = [cols] + [[_fmt(r[c]) for c in cols] for r in table]
    widths = [max(len(row[i]) for row in cells) for i in range(len(cols))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip() for row in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)
