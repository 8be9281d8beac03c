"""The report's figure of faulty evaluations: each schedule's mean, 95th percentile and share of runs
above its bound (the table :func:`~.tables.fault_table`) against the fault level (:func:`fault_figures`),
the level from each fault model's :meth:`~sensorsched.interfaces.FaultModel.severity`
(:func:`fault_axes`)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .figures import STYLE, _corner_note, _plt, _save, _series_of, objective_label, slug, unbounded_note
from .tables import FAULT_COLUMNS, NO_FAULT, fault_table, has_faults

__all__ = ["FAULT_COLUMNS", "NO_FAULT", "FaultAxis", "fault_axes", "fault_table", "fault_figures", "has_faults"]

#: a schedule's marker (by its place in the legend)
MARKERS = "os^Dv<>P*X"


@dataclass(frozen=True)
class FaultAxis:
    """Where a fault model sits on its figure: its kind (one panel per kind), its level and what that
    level measures (NaN level: the panel is categorical)."""

    kind: str
    level: float
    level_name: str


def fault_axes(spec_json: Mapping[str, Any] | None) -> dict[str, FaultAxis]:
    """Each fault label of the spec's ``evaluation.faults``, with its kind and level (from the fault
    model's :meth:`~sensorsched.interfaces.FaultModel.severity`). Labels whose model cannot be built
    here (a plugin not installed) are left out: they are drawn as categories."""
    from ..registry import get_registry
    from ..resolve import build_component

    out: dict[str, FaultAxis] = {}
    entries = ((spec_json or {}).get("evaluation") or {}).get("faults") or []
    for k, entry in enumerate(entries):
        try:
            model = build_component("fault", entry, registry=get_registry(), field=f"evaluation.faults[{k}]")
        except Exception:  # a report must not fail on a fault plugin it cannot load
            continue
        level = float(model.severity())  # type: ignore[attr-defined]
        out[model.display] = FaultAxis(str(entry.get("type")), level,  # type: ignore[attr-defined]
                                       str(getattr(model, "severity_name", "")))
    return out


def _positions(labels: Sequence[str], axes: Mapping[str, FaultAxis]) -> tuple[list[float], list[str], str]:
    """x positions, tick labels and axis label of one panel's fault labels (``none`` included); the axis
    label is ``fault model`` when the panel is categorical."""
    faulty = [lab for lab in labels if lab != NO_FAULT]
    levels = [axes[lab].level if lab in axes else math.nan for lab in faulty]
    numeric = bool(faulty) and all(math.isfinite(x) for x in levels) and len(set(levels)) == len(levels)
    if numeric:
        xs = dict(zip(faulty, levels, strict=True))
        if NO_FAULT in labels and 0.0 not in levels:
            xs[NO_FAULT] = 0.0
        name = axes[faulty[0]].level_name or "fault level"
        return [xs.get(lab, math.nan) for lab in labels], [f"{xs[lab]:g}" if lab in xs else "" for lab in labels], name
    return [float(i) for i in range(len(labels))], [lab.replace(" ", "\n", 1) for lab in labels], "fault model"


def _kind_of(label: str, axes: Mapping[str, FaultAxis]) -> str:
    """The panel a fault label is drawn in: its model's kind, or the label itself when not built here."""
    return axes[label].kind if label in axes else label


def _panels(faults: Sequence[str], axes: Mapping[str, FaultAxis]) -> dict[str, list[str]]:
    """The fault labels of each panel (one per kind), each with the fault-free runs (``none``) first."""
    kinds = list(dict.fromkeys(_kind_of(f, axes) for f in faults if f != NO_FAULT))
    return {k: [NO_FAULT] * (NO_FAULT in faults) + [f for f in faults if f != NO_FAULT and _kind_of(f, axes) == k]
            for k in kinds}


def _fault_column(col: Any, labels: list[str], axes: Mapping[str, FaultAxis], series: Sequence[tuple[str, str]],
                  names: Mapping[tuple[str, str], str], colors: Sequence[Any],
                  cell: Mapping[tuple[str, str, str], Mapping[str, Any]], bounded: Sequence[tuple[str, str]]) -> None:
    """One kind of fault: mean and 95th percentile per schedule in ``col[0]``, the share of runs above the
    bound in ``col[1]`` (when any schedule has a bound), the unbounded runs counted in the first."""
    xs, ticks, xname = _positions(labels, axes)
    order = np.argsort(xs, kind="stable")
    x = np.asarray(xs)[order]
    categorical = xname == "fault model"
    ls_mean, ls_p95 = ("-", (0, (3, 2))) if not categorical else ("none", "none")
    for n, (s, c) in enumerate(zip(series, colors, strict=True)):
        ts = [cell.get((*s, labels[i])) for i in order]
        # categories: each schedule a little aside, so coinciding markers stay visible
        xn = x + (0.5 * (n - (len(series) - 1) / 2) / len(series) if categorical else 0.0)
        mean = np.array([t["mean"] if t else math.nan for t in ts], dtype=float)
        p95 = np.array([t["p95"] if t else math.nan for t in ts], dtype=float)
        p95 = np.where(np.isinf(p95), np.nan, p95)  # unbounded tails: a gap, counted in the table
        mk = MARKERS[n % len(MARKERS)]
        col[0].plot(xn, mean, color=c, marker=mk, ms=3, lw=1.1, ls=ls_mean, label=names[s])
        col[0].plot(xn, p95, color=c, marker=mk, ms=3, lw=0.9, ls=ls_p95, markerfacecolor="none")
        if s in bounded:
            share = np.array([100 * t["above_bound"] if t and t["above_bound"] is not None else math.nan
                              for t in ts], dtype=float)
            col[1].plot(xn, share, color=c, marker=mk, ms=3, lw=1.1, ls=ls_mean)
    # runs that left a point unobserved are out of the mean and the percentile: say how many
    _corner_note(col[0], unbounded_note([(names[s], ticks[i], t) for s in series for i in order
                                         if (t := cell.get((*s, labels[i])))]))
    for a in col:
        a.set_xticks(x, [ticks[i] for i in order])
        a.set_xlabel(xname)
        a.grid(alpha=0.3, lw=0.5)


def _fault_legend(fig: Any, colors: Sequence[Any], labels: list[str]) -> None:
    """The legend: a marker per schedule, then what the filled and open markers mean."""
    plt = _plt()
    handles = [plt.Line2D([], [], color=c, marker=MARKERS[n % len(MARKERS)], ms=3, lw=1.1)
               for n, c in enumerate(colors)]
    handles += [plt.Line2D([], [], color="0.3", marker="o", ms=3, lw=1.1),
                plt.Line2D([], [], color="0.3", marker="o", ms=3, lw=0.9, ls=(0, (3, 2)), markerfacecolor="none")]
    fig.legend(handles, labels + ["mean (filled)", "95th percentile (open)"], loc="center left",
               bbox_to_anchor=(1.0, 0.5), frameon=False, title="schedule")


def fault_figures(table: Sequence[Mapping[str, Any]], axes: Mapping[str, FaultAxis], out: Path) -> list[Path]:
    """Per objective and sweep point: one panel per kind of fault, each schedule's mean (solid) and 95th
    percentile (dashed) against the fault level (the fault-free runs at level 0); below, the share of runs
    above the bound for the schedules that have one. Kinds whose models have no common numeric level are
    drawn against their labels. Unbounded runs (left out of the mean and the percentile) are counted in
    the panel, per schedule and fault model."""
    plt = _plt()
    paths: list[Path] = []
    sweeps = list(dict.fromkeys(t["sweep"] for t in table))
    for sw in sweeps:
        for o in dict.fromkeys(t["objective"] for t in table if t["sweep"] == sw):
            mine = [t for t in table if t["sweep"] == sw and t["objective"] == o]
            faults = list(dict.fromkeys(t["fault"] for t in mine))
            panels = _panels(faults, axes)
            series, names, colors = _series_of(mine)
            cell = {(t["scheduler"], t["plan_objective"], t["fault"]): t for t in mine}
            bounded = [s for s in series if any(cell.get((*s, f), {}).get("above_bound") is not None
                                                for f in faults)]
            nrows = 2 if bounded else 1
            with plt.rc_context(STYLE):
                fig, ax = plt.subplots(nrows, len(panels), figsize=(2.6 * len(panels) + 0.4, 2.3 * nrows + 0.3),
                                       squeeze=False, sharey="row")
                for j, (kind, labels) in enumerate(panels.items()):
                    _fault_column(ax[:, j], labels, axes, series, names, colors, cell, bounded)
                    ax[0, j].set_title(kind)
                ax[0, 0].set_ylabel(objective_label(o))
                if bounded:
                    ax[1, 0].set_ylabel("runs above the bound (%)")
                    for a in ax[1]:
                        a.set_ylim(-3, 103)
                _fault_legend(fig, colors, [names[s] for s in series])
                fig.suptitle(f"{o} under faults" + (f", {sw}" if len(sweeps) > 1 else ""), fontsize=8)
                fig.tight_layout()
                paths += _save(fig, out, f"faults-{slug(o)}" + (f"-{slug(sw)}" if len(sweeps) > 1 else ""))
    return paths
