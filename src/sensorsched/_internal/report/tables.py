"""The report's tables: summaries keyed by every group key, normalisation, robustness, failures.

Every table is keyed by the full group (sweep point, scheduler label, planning objective, evaluator,
objective), so schedules planned for different objectives or evaluated differently never pool.

Normalisation (the paper's Eq. 21, for any objective): each value is compared with a reference from the
same trial. The reference of an objective is

- the **bound** of a scheduler label's schedule planned for that objective (default: the first label, in
  the spec's order, whose schedules planned for the objective carry a bound on it), or
- the **value** of a named schedule (``normalise_by=LABEL`` for a label without such a bound): the same
  evaluator, objective and initial position.

For an objective on a linear scale, normalised = 100 (v - r) / r (%); for a logarithmic one (log-det),
normalised = 100 (exp((v - r) / N) - 1) (%), the change of the geometric-mean variance of the N points.
Unbounded (infinite) values are counted apart and never averaged.
"""

from __future__ import annotations

import difflib
import math
from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import ResultsError
from ...record import TrialRecord
from ..registry import time_domain

__all__ = ["FAULT_COLUMNS", "NO_FAULT", "fault_table", "has_faults", "GROUP", "STATS", "group_keys",
           "value_columns", "normalised_columns", "Reference", "summarise", "references", "normalise",
           "robustness", "failures", "reference_label", "summary_text", "table_text", "table_md", "fmt",
           "labels_of", "series_name", "change"]

GROUP = ("sweep", "scheduler", "plan_objective", "evaluator", "objective")
STATS = ("n", "unbounded", "median", "q1", "q3", "mean", "min", "max")


@dataclass(frozen=True)
class Reference:
    """What an objective's values are normalised to: a label's ``bound`` or its ``value``."""

    objective: str
    label: str
    kind: str  # "bound" or "value"
    logarithmic: bool = False

    def describe(self) -> str:
        what = f"the bound of {self.label}" if self.kind == "bound" else f"the value of {self.label}"
        how = "100 (exp((v - r) / N) - 1), %" if self.logarithmic else "100 (v - r) / r, %"
        return f"{self.objective}: {what} ({how})"


def _stats(values: Sequence[float] | np.ndarray) -> dict[str, Any]:
    """Count, unbounded (+inf) results, and the statistics of the others. A value of -inf (the log-det of
    a covariance that is singular: a point known exactly) is a value, not unbounded: it enters the order
    statistics (each then the nearest of the sorted values, so no -inf is interpolated into NaN), and the
    mean and min are -inf."""
    v = np.asarray(values, dtype=float)
    kept = v[~np.isnan(v) & (v != np.inf)]  # the finite values and any -inf
    d: dict[str, Any] = {"n": int(v.size), "unbounded": int(v.size - kept.size)}
    if not kept.size:
        return {**d, **dict.fromkeys(("median", "q1", "q3", "mean", "min", "max"), math.nan)}
    low = bool(np.any(kept == -np.inf))
    q1, med, q3 = np.percentile(kept, [25, 50, 75], method="nearest" if low else "linear")
    d.update(median=float(med), q1=float(q1), q3=float(q3), mean=float(kept.mean()), min=float(kept.min()),
             max=float(kept.max()))
    return d


def summarise(rows: Iterable[dict[str, Any]], key: str = "value") -> list[dict[str, Any]]:
    """Per sweep point, scheduler, planning objective, evaluator and objective: count, unbounded results
    (counted apart), and median, quartiles, mean, min and max of the finite values of ``key``. Failure
    rows (no value) are left out; :func:`failures` counts them."""
    rows = list(rows)
    keys = group_keys(rows)
    groups: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if r.get(key) is None:
            continue
        groups[tuple(r.get(k) or "" for k in keys)].append(r)
    out = []
    for k, rs in groups.items():
        d = dict(zip(keys, k, strict=True))
        d.update(_stats([float(r[key]) for r in rs]))
        b = [float(r["bound"]) for r in rs if r.get("bound") not in (None, "")]
        d["mean_bound"] = float(np.mean(b)) if b else math.nan
        _lower(d, rs)
        out.append(d)
    return out


def _lower(d: dict[str, Any], rs: Sequence[Mapping[str, Any]]) -> None:
    """The group's mean lower bound, median gap to it (%, finite gaps) and count of rows worse than constant
    speed (:mod:`.gaps`), where the rows carry them."""
    lbs = [float(r["lower_bound"]) for r in rs if r.get("lower_bound") is not None]
    if lbs:
        fin = [x for x in lbs if math.isfinite(x)]
        if len(fin) == len(lbs):
            d["lower_bound"] = float(np.mean(fin))
        else:  # every bound the same infinity, or a mixture that has no mean
            d["lower_bound"] = lbs[0] if len(set(lbs)) == 1 else math.nan
        gaps = [float(r["gap"]) for r in rs if r.get("gap") is not None]
        fin_gaps = [g for g in gaps if math.isfinite(g)]
        d["gap"] = float(np.median(fin_gaps)) if fin_gaps else (math.inf if gaps else math.nan)
    flags = [bool(r["worse_than_constant"]) for r in rs if r.get("worse_than_constant") is not None]
    if flags:
        d["worse_than_constant"] = int(sum(flags))


def group_keys(rows: Iterable[Mapping[str, Any]]) -> tuple[str, ...]:
    """The keys the summaries group by: :data:`GROUP`, and ``fault`` when some row has a fault."""
    return GROUP + ("fault",) if has_faults(rows) else GROUP


def value_columns(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """The columns of the values table of ``rows`` (the group keys, with ``fault`` when grouped by it,
    :data:`STATS` and ``mean_bound``; and the lower bound, the gap to it and the count of rows worse than
    constant speed where the rows carry them: :mod:`.gaps`)."""
    rows = list(rows)
    cols = list(group_keys(rows)) + list(STATS) + ["mean_bound"]
    if any(r.get("lower_bound") is not None for r in rows):
        cols += ["lower_bound", "gap"]
    if any(r.get("worse_than_constant") is not None for r in rows):
        cols.append("worse_than_constant")
    return cols


def normalised_columns(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    return list(group_keys(rows)) + ["reference"] + list(STATS)


def labels_of(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """The scheduler labels of the rows, in order of first appearance (the spec's order)."""
    return list(dict.fromkeys(r["scheduler"] for r in rows if r.get("scheduler")))


def series_name(scheduler: str, plan_objective: str, several: bool) -> str:
    """A schedule's name in figures: the label, and the planning objective when the label has several."""
    return f"{scheduler} [{plan_objective}]" if several else scheduler


def _logarithmic(objective: str) -> bool:
    from ..registry import get_registry

    try:
        return bool(getattr(get_registry().get("objective", objective), "logarithmic", False))
    except Exception:  # an objective whose plugin is not installed here: compare on a linear scale
        return False


def change(value: float, ref: float, logarithmic: bool, n_points: int) -> float:
    """The change (%) of ``value`` from ``ref``: 100 (exp((v - r) / N) - 1) on a logarithmic objective of
    ``n_points`` points, else 100 (v - r) / |r| (module docstring)."""
    if logarithmic:
        return 100.0 * math.expm1((value - ref) / n_points)
    return 100.0 * (value - ref) / abs(ref)


def references(rows: Sequence[Mapping[str, Any]], prefer: str | None = None) -> dict[str, Reference]:
    """The reference of every objective of ``rows`` (see the module docstring).

    ``prefer`` names a scheduler label (its bound where it has one for the objective, else its values);
    an unknown label is a :class:`ResultsError` with a suggestion.
    """
    labels = labels_of(rows)
    if prefer is not None and prefer not in labels:
        close = difflib.get_close_matches(prefer, labels, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ResultsError(f"--normalise-by: no schedule is labelled {prefer!r}{hint} "
                           f"(labels: {', '.join(labels) or 'none'})")
    objectives = list(dict.fromkeys(r["objective"] for r in rows if r.get("objective")))
    bounded: dict[str, set[str]] = defaultdict(set)
    for r in rows:
        if r.get("bound") is not None and r.get("objective") and r["plan_objective"] == r["objective"]:
            bounded[r["objective"]].add(r["scheduler"])
    out = {}
    for o in objectives:
        log = _logarithmic(o)
        if prefer is not None:
            out[o] = Reference(o, prefer, "bound" if prefer in bounded[o] else "value", log)
            continue
        label = next((lb for lb in labels if lb in bounded[o]), None)
        if label is not None:
            out[o] = Reference(o, label, "bound", log)
    return out


def reference_label(records: Sequence[TrialRecord], prefer: str | None = None) -> str | None:
    """The scheduler label whose spectral-radius bound normalises the run (kept for scripts): ``prefer`` when
    the run has it, else the first label whose schedules planned for the spectral radius carry a bound."""
    labels = list(dict.fromkeys(s.scheduler for r in records for s in r.schedules))
    if prefer:
        return prefer if prefer in labels else None
    bounded = {s.scheduler for r in records for s in r.schedules
               if s.plan_objective == "spectral-radius" and s.bound is not None}
    return next((label for label in labels if label in bounded), None)


def normalise(rows: list[dict[str, Any]], records: Sequence[TrialRecord] | Callable[[], Sequence[TrialRecord]],
              reference: str | Mapping[str, Reference] | None) -> dict[str, Reference]:
    """Add ``normalised`` to every row whose objective has a reference, in place; returns the references.

    ``records``: the trial records, or a function returning them (called only when a logarithmic
    objective needs each trial's number of points: parsing every record is most of a summary's cost).
    ``reference``: the references by objective (:func:`references`), or a scheduler label (its bound or
    values normalise every objective), or None for the default references.
    """
    refs = dict(reference) if isinstance(reference, Mapping) else references(rows, reference)
    if not refs:
        return refs
    n_points: dict[tuple[str, int], int] | None = None
    plans: dict[str, list[str]] = defaultdict(list)  # planning objectives of each label, in order
    bound: dict[tuple, float] = {}
    value: dict[tuple, float] = {}
    for r in rows:
        if r.get("value") is None:
            continue
        lb, po = r["scheduler"], r["plan_objective"]
        if po not in plans[lb]:
            plans[lb].append(po)
        if r.get("bound") is not None:
            bound.setdefault((r["sweep"], r["trial"], lb, po, r["objective"]), float(r["bound"]))
        value[(r["sweep"], r["trial"], lb, po, r["evaluator"], r["objective"], r["initial_position"])] = \
            float(r["value"])
    for row in rows:
        o = row.get("objective")
        ref = refs.get(o) if o else None
        if ref is None or row.get("value") is None:
            continue
        own = [o] if o in plans[ref.label] else []
        candidates = own + [p for p in plans[ref.label] if p != o]
        base = None
        for po in candidates:  # the reference planned for this objective first, else its other plans
            if ref.kind == "bound":
                base = bound.get((row["sweep"], row["trial"], ref.label, po, o))
            else:
                base = value.get((row["sweep"], row["trial"], ref.label, po, row["evaluator"], o,
                                  row["initial_position"]))
            if base is not None:
                break
        if base is None or not math.isfinite(base):
            continue
        v = float(row["value"])
        if not math.isfinite(v):
            row["normalised"] = math.inf
        elif ref.logarithmic:
            if n_points is None:
                n_points = {(r.sweep, r.trial): len(r.points) for r in (records() if callable(records) else records)}
            n = n_points.get((row["sweep"], row["trial"]))
            if n:
                row["normalised"] = change(v, base, True, n)
        elif base != 0:
            row["normalised"] = change(v, base, False, 1)
    return refs


def robustness(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Range across initial positions of the normalised value, per trial, summarised per schedule.

    Returns per (sweep, scheduler, planning objective, objective) of the time-domain rows: trials, average
    range, worst range, share of trials with a range above 1 (percentage points), and the number of
    trials with an unbounded result (left out).
    """
    per: dict[tuple, list[float]] = defaultdict(list)
    for r in rows:
        if r.get("normalised") is None or not time_domain(r["evaluator"]):
            continue
        per[(r["sweep"], r["scheduler"], r["plan_objective"], r["objective"], r["trial"])].append(
            float(r["normalised"]))
    agg: dict[tuple, list[float]] = defaultdict(list)
    inf: dict[tuple, int] = defaultdict(int)
    for (sw, sc, po, ob, _), vals in per.items():
        v = np.array(vals)
        if len(v) < 2:
            continue
        if not np.all(np.isfinite(v)):
            inf[(sw, sc, po, ob)] += 1
            continue
        agg[(sw, sc, po, ob)].append(float(v.max() - v.min()))
    out = []
    for key in dict.fromkeys(k[:4] for k in per):
        rg = agg.get(key, [])
        if not rg and not inf.get(key):
            continue
        a = np.array(rg)
        sw, sc, po, ob = key
        out.append({"sweep": sw, "scheduler": sc, "plan_objective": po, "objective": ob, "trials": int(a.size),
                    "mean_range": float(a.mean()) if a.size else math.nan,
                    "worst_range": float(a.max()) if a.size else math.nan,
                    "share_over_1": float(100.0 * np.mean(a > 1.0)) if a.size else math.nan,
                    "unbounded_trials": inf.get(key, 0)})
    return out


def failures(rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The failure rows, counted per sweep point, scheduler, planning objective and evaluator, with the
    first reason (a trial whose scenario could not be built has an empty scheduler)."""
    groups: dict[tuple, list[Mapping[str, Any]]] = defaultdict(list)
    for r in rows:
        if r.get("error"):
            groups[(r["sweep"], r["scheduler"] or "", r["plan_objective"] or "", r["evaluator"] or "")].append(r)
    out = []
    for (sw, sc, po, ev), rs in groups.items():
        reasons = list(dict.fromkeys(str(r["error"]) for r in rs))
        out.append({"sweep": sw, "scheduler": sc or "(scenario)", "plan_objective": po, "evaluator": ev,
                    "failed_trials": len({r["trial"] for r in rs}), "reasons": len(reasons),
                    "first_reason": reasons[0]})
    return out


# --- text ------------------------------------------------------------------------------------------
def fmt(x: Any) -> str:
    if isinstance(x, float):
        return "-" if math.isnan(x) else f"{x:.4g}"
    return "" if x is None else str(x)


def table_text(table: list[dict[str, Any]], cols: Sequence[str]) -> str:
    cells = [list(cols)] + [[fmt(r.get(c, "")) for c in cols] for r in table]
    widths = [max(len(row[i]) for row in cells) for i in range(len(cols))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip() for row in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def table_md(table: list[dict[str, Any]], cols: Sequence[str]) -> str:
    def cell(x: Any) -> str:
        return fmt(x).replace("|", "\\|")

    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    lines += ["| " + " | ".join(cell(r.get(c, "")) for c in cols) + " |" for r in table]
    return "\n".join(lines)


GAP_NOTE = ("lower_bound: the certified lower bound no schedule within the speed limits can beat "
            "(sensorsched.lower_bound); gap: the median gap to it, 100 (v - LB) / LB % (log-det: the change of the "
            "geometric-mean variance, 100 (exp((v - LB) / N) - 1) %).")
ROBUSTNESS_COLUMNS = ["sweep", "scheduler", "plan_objective", "objective", "trials", "mean_range", "worst_range",
                      "share_over_1", "unbounded_trials"]
FAILURE_COLUMNS = ["sweep", "scheduler", "plan_objective", "evaluator", "failed_trials", "reasons", "first_reason"]


def normalised_table(rows: list[dict[str, Any]], refs: Mapping[str, Reference]) -> list[dict[str, Any]]:
    """:func:`summarise` of the normalised values, with the reference of each row's objective."""
    table = summarise([r for r in rows if r.get("normalised") is not None], "normalised")
    for t in table:
        ref = refs[t["objective"]]
        t["reference"] = f"{ref.label} ({ref.kind})"
        t.pop("mean_bound", None)
    return table


def summary_text(rows: Iterable[dict[str, Any]], refs: Mapping[str, Reference] | None = None,
                 notes: Sequence[str] = ()) -> str:
    """The summary as aligned plain-text tables: values, normalised values (where the run has a reference)
    and failures, each keyed by every group key. ``notes`` follow the values (the "worse than constant"
    line of :func:`.gaps.constant_note`)."""
    rows = list(rows)
    text = table_text(summarise(rows), value_columns(rows))
    if any(r.get("lower_bound") is not None for r in rows):
        text += "\n\n" + GAP_NOTE
    for note in notes:
        text += "\n" + note
    if refs:
        norm = normalised_table(rows, refs)
        if norm:
            text += "\n\nnormalised (%; " + "; ".join(r.describe() for r in refs.values()) + "):\n"
            text += table_text(norm, normalised_columns(rows))
    faulty = fault_table(rows)
    if faulty:
        text += "\n\nunder faults (mean of finite values, 95th percentile, share of runs above the bound):\n"
        text += table_text(faulty, FAULT_COLUMNS)
    fails = failures(rows)
    if fails:
        text += f"\n\nfailures ({sum(f['failed_trials'] for f in fails)} schedule(s) of trials; reasons in " \
                "results.csv, column error):\n" + table_text(fails, FAILURE_COLUMNS)
    return text


# --- faulty evaluations -----------------------------------------------------------------------------------
# Rows without a fault (the fault-free evaluation every faulty run sits beside) appear as fault ``none``.
# The 95th percentile is the smallest value that at least 95 % of the runs do not exceed (the inverted
# empirical distribution function), so it is infinite exactly when more than 5 % of the runs leave a point
# unobserved. The mean is over the finite values; unbounded runs are counted apart, as everywhere in the
# report. A run is above its bound when its value exceeds the bound by more than 1e-9 relative (an
# unbounded value always is).
NO_FAULT = "none"
FAULT_COLUMNS = ["sweep", "scheduler", "plan_objective", "objective", "fault", "runs", "unbounded", "mean", "p95",
                 "bound", "above_bound"]
ABOVE_RTOL = 1e-9


def has_faults(rows: Iterable[Mapping[str, Any]]) -> bool:
    return any(r.get("fault") for r in rows)


def _p95(v: np.ndarray) -> float:
    return float(np.percentile(v, 95, method="inverted_cdf")) if v.size else math.nan


def fault_table(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per sweep point, schedule, objective and fault model (``none`` for the fault-free rows): the number
    of runs, the unbounded ones, the mean of the finite values, the 95th percentile, the mean bound and
    the share of runs above the bound (empty where the schedule has none). Time-domain rows of runs that
    have faults only; empty for a run without faults."""
    if not has_faults(rows):
        return []
    groups: dict[tuple, list[Mapping[str, Any]]] = defaultdict(list)
    for r in rows:
        if r.get("value") is None or not time_domain(r.get("evaluator")):
            continue
        key = (r["sweep"], r["scheduler"], r["plan_objective"], r["objective"], r.get("fault") or NO_FAULT)
        groups[key].append(r)
    out = []
    for key, rs in groups.items():
        v = np.array([float(r["value"]) for r in rs])
        st = _stats(v)  # a log-det of -inf is a value, not unbounded
        d: dict[str, Any] = dict(zip(FAULT_COLUMNS[:5], key, strict=True))
        d.update(runs=st["n"], unbounded=st["unbounded"], mean=st["mean"], p95=_p95(v))
        bounded = [(float(r["value"]), float(r["bound"])) for r in rs if r.get("bound") not in (None, "")]
        if bounded:
            val, b = np.array(bounded).T
            above = ~(val <= b * (1 + ABOVE_RTOL))  # NaN or inf values count as above
            d.update(bound=float(np.mean(b)), above_bound=float(above.mean()))
        else:
            d.update(bound=math.nan, above_bound=None)
        out.append(d)
    return out
