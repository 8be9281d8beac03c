"""The report's figures, fit for a paper: PNG at 300 dpi, and compact SVG and PDF (text kept as text).

- :func:`boxplots`: per objective, box plots per sweep point and schedule (normalised where the objective
  has a reference, raw values otherwise), one panel per evaluator (the paper's Fig. 4(c));
- :func:`sweep_figures`: per numeric sweep key and objective, the median value against the key with the
  interquartile band, one line per schedule, each set a little apart sideways so that equal values stay
  visible; axes are named by :func:`axis_label` (name and unit, not the raw key);
- :func:`timeseries`: the objectives against time over a chosen window (the paper's Fig. 4(b));
- :func:`scenario_drawings`: the path coloured by speed, the sensing regions, the points with their W,
  the footprint at the start, a scale bar and a legend, one panel per schedule (the paper's Fig. 4(a));
  for a team every vehicle's path, regions and start; on the Earth, metres east and north of the named
  origin.

Figures draw only through the public :class:`~sensorsched.interfaces.Path` and ``Footprint``
interfaces; points and sensing intervals come from the trial records.
"""

from __future__ import annotations

import math
import re
from collections import Counter, defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ...record import TrialRecord
from ..spec import unit_of
from .scene import Scene
from .tables import Reference, series_name

if TYPE_CHECKING:
    from ..rundir import RunDirectory

__all__ = ["boxplots", "sweep_figures", "timeseries", "scenario_drawings", "DPI", "FORMATS", "slug", "axis_label",
           "KEY_NAMES"]

DPI = 300
FORMATS = ("png", "svg", "pdf")
#: the look of every figure: small type for a column of a paper, text as text in SVG and PDF
STYLE = {"font.size": 8, "axes.titlesize": 8, "axes.labelsize": 8, "legend.fontsize": 7, "xtick.labelsize": 7,
         "ytick.labelsize": 7, "svg.fonttype": "none", "pdf.fonttype": 42, "axes.spines.top": False,
         "axes.spines.right": False, "savefig.dpi": DPI, "figure.dpi": 100, "svg.hashsalt": "sensorsched",
         "path.simplify": True}


def slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._=+-]+", "_", text).strip("_") or "_"


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


#: metadata that leaves out the time stamp, by format (reproducible files; PNG has none)
_NO_DATE: dict[str, dict[str, None]] = {"svg": {"Date": None}, "pdf": {"CreationDate": None}}


def _save(fig: Any, out: Path, stem: str) -> list[Path]:
    paths = []
    for ext in FORMATS:
        p = out / f"{stem}.{ext}"
        tmp = p.with_name(f".{p.name}.tmp.{ext}")
        fig.savefig(tmp, dpi=DPI, bbox_inches="tight", metadata=_NO_DATE.get(ext))
        tmp.replace(p)
        paths.append(p)
    _plt().close(fig)
    return paths


def _colors(n: int) -> list[Any]:
    plt = _plt()
    cmap = plt.get_cmap("tab10" if n <= 10 else "tab20")
    return [cmap(i % cmap.N) for i in range(n)]


def objective_label(objective: str, normalised: Reference | None = None) -> str:
    if normalised is not None:
        what = "bound" if normalised.kind == "bound" else "value"
        return f"{objective}, vs {normalised.label}'s {what} (%)"
    if objective.startswith("log"):
        return f"{objective} of $\\Sigma_\\infty$ (log of units$^{{2N}}$)"
    return f"{objective} of $\\Sigma_\\infty$ (units$^2$)"


def _series_names(series: Sequence[tuple[str, str]]) -> dict[tuple[str, str], str]:
    """The legend name of each (scheduler, planning objective): with the objective where the scheduler
    plans for more than one."""
    plans = Counter(sc for sc, _ in dict.fromkeys(series))
    return {(sc, po): series_name(sc, po, plans[sc] > 1) for sc, po in series}


def _series_of(rows: Sequence[Mapping[str, Any]]) -> tuple[list[tuple[str, str]], dict[tuple[str, str], str],
                                                            list[Any]]:
    """The schedules of ``rows`` in order of appearance, their legend names and their colours."""
    series = list(dict.fromkeys((r["scheduler"], r["plan_objective"]) for r in rows))
    return series, _series_names(series), _colors(len(series))


#: what a sweep key is called on an axis (its unit follows from :func:`~..spec.unit_of`)
KEY_NAMES = {
    "team.count": "vehicles in the team", "points.count": "number of points", "trials": "trials",
    "vehicle.v_min": "least speed v_min", "vehicle.v_max": "top speed v_max",
    "vehicle.a_max": "acceleration limit a_max", "vehicle.a_lat": "lateral-acceleration limit a_lat",
    "vehicle.j_max": "jerk limit j_max", "sensor.rate": "sampling rate", "sensor.V": "observation noise V",
    "evaluation.duration": "run length", "evaluation.window": "steady-state window",
    "path.perimeter": "path length", "path.turn_radius": "turn radius", "footprint.along": "footprint length",
    "footprint.across": "footprint width", "footprint.radius": "footprint radius",
    "footprint.altitude": "altitude", "process.correlation_length": "correlation length",
    "process.tau": "reversion time tau",
}


def axis_label(key: str) -> str:
    """A sweep key as an axis label: its name and unit (``team.count`` -> ``vehicles in the team``,
    ``vehicle.v_max`` -> ``top speed v_max (m/s)``); a key without a known name reads as its last part,
    e.g. ``schedulers[1].segments`` -> ``segments``."""
    k = key[len("scenario."):] if key.startswith("scenario.") else key
    name = KEY_NAMES.get(re.sub(r"\[\d+\]", "", k)) or k.rsplit(".", 1)[-1].replace("_", " ")
    unit = unit_of(key)
    return f"{name} ({unit})" if unit else name


def _sweep_axis_label(sweeps: Sequence[str]) -> tuple[str, list[str]]:
    """The x label and tick labels of categorical sweep points: the key's name and unit and the values when
    the sweep has one key; the labels themselves otherwise."""
    keys = {s.split("=", 1)[0] for s in sweeps if "=" in s}
    if len(keys) == 1 and all("," not in s for s in sweeps):
        key = keys.pop()
        return axis_label(key), [s.split("=", 1)[1] for s in sweeps]
    return "sweep point", [s.replace(",", "\n") for s in sweeps]


def _label_panel(ax: Any, ylabel: str, title: str, zero_line: bool, **grid: Any) -> None:
    """A panel's y label and title, the 0 % line of normalised values (``zero_line``) and its grid."""
    ax.set_ylabel(ylabel)
    if zero_line:
        ax.axhline(0.0, color="0.3", lw=0.6, ls="--", zorder=0)
    ax.set_title(title)
    ax.grid(alpha=0.3, lw=0.5, **grid)


def _boxes(ax: Any, vals: Mapping[tuple, list[float]], ev: str, sweeps: Sequence[str],
           series: Sequence[tuple[str, str]], colors: Sequence[Any]) -> float:
    """Evaluator ``ev``'s panel: a box per sweep point and schedule, its median marked in the schedule's
    colour, and the unbounded values counted above it (never drawn or averaged). Returns the height (pt)
    of the tallest count above the panel, 0 without one."""
    S = len(series)
    pos, box, cols, unbounded = [], [], [], []
    for i, sw in enumerate(sweeps):
        for j, s in enumerate(series):
            v = vals.get((ev, sw, *s), [])
            fin = [x for x in v if math.isfinite(x)]
            x = i * (S + 1) + j
            if len(v) > len(fin):
                unbounded.append((x, len(v) - len(fin), sum(xv == -math.inf for xv in v)))
            if fin:
                pos.append(x)
                box.append(fin)
                cols.append(colors[j])
    if box:
        bp = ax.boxplot(box, positions=pos, widths=0.7, patch_artist=True, showfliers=True,
                        medianprops={"color": "black", "lw": 1.0},
                        flierprops={"marker": ".", "markersize": 2.5, "alpha": 0.6})
        for patch, c in zip(bp["boxes"], cols, strict=True):
            patch.set_facecolor(c)
            patch.set_alpha(0.55)
        # the median as a marker of the schedule's colour too: a box of equal values (every trial at its
        # bound, 0 %) has no height and would show as a black line only
        for x, b, c in zip(pos, box, cols, strict=True):
            ax.plot(x, float(np.median(b)), marker="D", ms=3.2, color=c, mec="black", mew=0.5, ls="none", zorder=4)
    tallest = 0.0
    for x, n, low in unbounded:
        parts = (f"{n - low} inf" if n > low else "", f"{low} -inf" if low else "")
        text = ", ".join(t for t in parts if t)
        ax.annotate(text, (x, 1.0), xycoords=("data", "axes fraction"), ha="center", va="bottom", fontsize=5.5,
                    color="darkred", rotation=90)
        tallest = max(tallest, 0.55 * 5.5 * len(text) + 1.0)  # a character of DejaVu Sans: about 0.55 em
    return tallest


def _box_frame(ax: Any, sweeps: Sequence[str], S: int, ylabel: str, title: str, zero_line: bool) -> None:
    """A box panel's axes: a tick per sweep point (under its ``S`` boxes), labels, the 0 % line, grid."""
    xlabel, ticks = _sweep_axis_label(sweeps)
    ax.set_xticks([i * (S + 1) + (S - 1) / 2 for i in range(len(sweeps))], ticks)
    ax.set_xlim(-1, len(sweeps) * (S + 1) - 1)
    ax.set_xlabel(xlabel)
    _label_panel(ax, ylabel, title, zero_line, axis="y")


def _box_legend(fig: Any, colors: Sequence[Any], labels: list[str]) -> None:
    """The legend: each schedule's box and median marker side by side."""
    from matplotlib.legend_handler import HandlerTuple

    plt = _plt()
    handles = [(plt.Rectangle((0, 0), 1, 1, fc=c, alpha=0.55),
                plt.Line2D([], [], marker="D", ms=3.2, color=c, mec="black", mew=0.5, ls="none"))
               for c in colors]
    fig.legend(handles, labels, loc="center left", bbox_to_anchor=(1.0, 0.5), frameon=False,
               title="schedule (box,\nmedian)", handler_map={tuple: HandlerTuple(ndivide=1)})


def boxplots(rows: list[dict[str, Any]], refs: Mapping[str, Reference], out: Path) -> list[Path]:
    """One figure per objective: box plots per sweep point and schedule, a panel per evaluator."""
    plt = _plt()
    paths: list[Path] = []
    objectives = list(dict.fromkeys(r["objective"] for r in rows if r.get("objective")))
    for o in objectives:
        ref = refs.get(o)
        key = "normalised" if ref is not None else "value"
        data = [r for r in rows if r.get("objective") == o and r.get(key) is not None]
        if not data:
            continue
        evaluators = list(dict.fromkeys(r["evaluator"] for r in data))
        sweeps = list(dict.fromkeys(r["sweep"] for r in data))
        series, names, colors = _series_of(data)
        vals: dict[tuple, list[float]] = defaultdict(list)
        for r in data:
            vals[(r["evaluator"], r["sweep"], r["scheduler"], r["plan_objective"])].append(float(r[key]))
        S = len(series)
        with plt.rc_context(STYLE):
            width = min(7.0, max(3.2, 0.28 * len(sweeps) * (S + 1)))
            ncols = 1 if width > 4.5 else min(2, len(evaluators))
            nrows = math.ceil(len(evaluators) / ncols)
            fig, axes = plt.subplots(nrows, ncols, figsize=(width * ncols, 2.6 * nrows), squeeze=False)
            for ax in axes.flat[len(evaluators):]:
                ax.set_visible(False)
            for ax, ev in zip(axes.flat, evaluators, strict=False):
                above = _boxes(ax, vals, ev, sweeps, series, colors)
                _box_frame(ax, sweeps, S, objective_label(o, ref), f"evaluator: {ev}", ref is not None)
                if above:  # the title above the counts of unbounded values, not across them
                    ax.set_title(ax.get_title(), pad=6.0 + above)
            _box_legend(fig, colors, [names[s] for s in series])
            fig.tight_layout()
            paths += _save(fig, out, f"boxplot-{slug(o)}")
    return paths


def _numeric_keys(sweep_values: Mapping[str, Mapping[str, Any]]) -> list[str]:
    keys = dict.fromkeys(k for s in sweep_values.values() for k in s)

    def numeric(v: Any) -> bool:
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))

    return [k for k in keys if all(numeric(s.get(k)) for s in sweep_values.values())
            and len({float(s[k]) for s in sweep_values.values()}) > 1]


def _corner_note(ax: Any, note: str | None) -> None:
    """``note``, if any, in small type at the panel's top left."""
    if note:
        ax.text(0.02, 0.98, note, transform=ax.transAxes, ha="left", va="top", fontsize=5, color="0.25")


def unbounded_note(cells: Sequence[tuple[str, str, Mapping[str, Any]]], most: int = 4,
                   table: str = "faults.csv") -> str | None:
    """The text a panel carries about its unbounded runs (left out of its mean and percentile): one line
    per (schedule, fault label, fault-table row) that has any, at most ``most`` of them (the rest are in
    ``table``); None when none has."""
    gone = [f"{name}, {' '.join(label.split())}: {t['unbounded']} of {t['runs']}" for name, label, t in cells
            if t.get("unbounded")]
    if not gone:
        return None
    more = f"\n... and {len(gone) - most} more ({table})" if len(gone) > most else ""
    return "unbounded runs, left out:\n" + "\n".join(gone[:most]) + more


def sweep_figures(rows: list[dict[str, Any]], sweep_values: Mapping[str, Mapping[str, Any]],
                  out: Path, refs: Mapping[str, Reference] | None = None) -> list[Path]:
    """Per numeric sweep key and objective: median against the key, interquartile band, a line per schedule;
    panels per evaluator (columns) and per value of the other sweep keys (rows). Raw values always, and
    the normalised values too where the objective has a reference (``refs``)."""
    paths: list[Path] = []
    for key in _numeric_keys(sweep_values):
        for o in dict.fromkeys(r["objective"] for r in rows if r.get("objective")):
            paths += _sweep_figure(rows, sweep_values, out, key, o, "value", None)
            if refs and o in refs:
                paths += _sweep_figure(rows, sweep_values, out, key, o, "normalised", refs[o])
    return paths


#: a schedule's (marker, dashes) in a sweep figure: schedules that coincide (first-order is often constant
#: speed) stay visible
SWEEP_MARKS = [("o", "-"), ("s", (0, (4, 2))), ("^", (0, (1, 1.5))), ("D", (0, (6, 2, 1, 2))), ("v", "-"),
               ("P", (0, (4, 2)))]


@dataclass(frozen=True)
class _SweepAxis:
    """The x axis of a sweep figure: the swept ``key`` and its values ``xs`` (sorted), on a log axis when
    they span a decade or more (a log axis spaces them evenly)."""

    key: str
    xs: list[float]

    @property
    def log(self) -> bool:
        return self.xs[0] > 0 and self.xs[-1] / self.xs[0] >= 10

    def dodge(self, x: np.ndarray, n: int, count: int) -> np.ndarray:
        """Schedule n's points moved sideways by its share of 1.5 % of the axis per schedule, so that
        schedules of equal values (knockdown and coordinated often are) stay side by side, not hidden."""
        xs = self.xs
        d = (n - (count - 1) / 2) * 0.015
        if self.log:
            return x * (xs[-1] / xs[0]) ** d  # type: ignore[no-any-return]
        return x + d * (xs[-1] - xs[0])


def _combo(settings: Mapping[str, Any], others: Sequence[str]) -> tuple[tuple[str, str], ...]:
    """The values of the other sweep keys at a sweep point: the row of panels it belongs to."""
    return tuple((k, repr(settings.get(k))) for k in others)


def _sweep_lines(ax: Any, cells: Mapping[tuple, list[float]], axis: _SweepAxis, series: Sequence[tuple[str, str]],
                 names: Mapping[tuple[str, str], str], colors: Sequence[Any]) -> list[tuple[str, str, dict]]:
    """Each schedule's median against the swept value with its interquartile band; ``cells`` holds the
    values by (scheduler, planning objective, swept value). Returns the unbounded runs left out, per
    schedule and value (for :func:`unbounded_note`)."""
    gone = []
    for n, (s, c) in enumerate(zip(series, colors, strict=True)):
        marker, ls = SWEEP_MARKS[n % len(SWEEP_MARKS)]
        pts = []
        for x in axis.xs:
            v = np.array(cells.get((*s, x), []), dtype=float)
            inf = int(np.sum(~np.isfinite(v) & ~(v == -np.inf)))
            if inf:
                gone.append((names[s], f"{x:g}", {"unbounded": inf, "runs": int(v.size)}))
            v = v[np.isfinite(v)]
            if v.size:
                pts.append((x, *np.percentile(v, [25, 50, 75])))
        if not pts:
            continue
        p = np.array(pts)
        xd = axis.dodge(p[:, 0], n, len(series))
        ax.fill_between(xd, p[:, 1], p[:, 3], color=c, alpha=0.18, lw=0)
        ax.plot(xd, p[:, 2], color=c, marker=marker, ms=3.5, lw=1.2, ls=ls, label=names[s],
                markerfacecolor="none" if n % 2 else c)
    return gone


def _sweep_frame(ax: Any, axis: _SweepAxis, ylabel: str, title: str, zero_line: bool) -> None:
    """A sweep panel's axes: the swept values as ticks, labels, the 0 % line of normalised values, grid."""
    if axis.log:
        ax.set_xscale("log")
    ax.set_xticks(axis.xs, [f"{x:g}" for x in axis.xs])
    ax.minorticks_off()
    ax.set_xlabel(axis_label(axis.key))
    _label_panel(ax, ylabel, title, zero_line)


def _sweep_figure(rows: list[dict[str, Any]], sweep_values: Mapping[str, Mapping[str, Any]], out: Path, key: str,
                  o: str, value_key: str, ref: Reference | None) -> list[Path]:
    """The sweep figure of objective ``o`` against ``key``: panels per evaluator (columns) and per value
    of the other sweep keys (rows), of ``value_key`` (``value`` or ``normalised`` by ``ref``)."""
    plt = _plt()
    others = [k for k in dict.fromkeys(k for s in sweep_values.values() for k in s) if k != key]
    mine = [r for r in rows if r.get(value_key) is not None and r["sweep"] in sweep_values and r["objective"] == o]
    if not mine:
        return []
    evaluators = list(dict.fromkeys(r["evaluator"] for r in mine))
    combos = list(dict.fromkeys(_combo(sweep_values[r["sweep"]], others) for r in mine))
    series, names, colors = _series_of(mine)
    cells: dict[tuple, dict[tuple, list[float]]] = defaultdict(lambda: defaultdict(list))
    for r in mine:
        sv = sweep_values[r["sweep"]]
        cells[(r["evaluator"], _combo(sv, others))][(r["scheduler"], r["plan_objective"], float(sv[key]))].append(
            float(r[value_key]))
    axis = _SweepAxis(key, sorted({float(s[key]) for s in sweep_values.values()}))
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(len(combos), len(evaluators), figsize=(3.0 * len(evaluators), 2.4 * len(combos)),
                                 squeeze=False)
        for a, combo in enumerate(combos):
            for b, ev in enumerate(evaluators):
                ax = axes[a, b]
                # unbounded runs are out of the percentiles: the panel says how many
                gone = _sweep_lines(ax, cells[(ev, combo)], axis, series, names, colors)
                _corner_note(ax, unbounded_note(gone, table="summary.csv"))
                title = f"evaluator: {ev}" + ("\n" + ", ".join(f"{k}={v}" for k, v in combo) if combo else "")
                _sweep_frame(ax, axis, objective_label(o, ref), title, ref is not None)
        handles = [plt.Line2D([], [], color=c, marker=SWEEP_MARKS[n % len(SWEEP_MARKS)][0],
                              ls=SWEEP_MARKS[n % len(SWEEP_MARKS)][1], ms=3.5, lw=1.2,
                              markerfacecolor="none" if n % 2 else c) for n, c in enumerate(colors)]
        fig.legend(handles, [names[s] for s in series], loc="center left", bbox_to_anchor=(1.0, 0.5),
                   frameon=False, title="schedule (median,\ninterquartile band;\nset apart sideways)")
        fig.tight_layout()
        suffix = "-normalised" if ref is not None else ""
        return _save(fig, out, f"sweep-{slug(key)}-{slug(o)}{suffix}")


def timeseries(records: Sequence[TrialRecord], out: Path, window: tuple[float, float] | None = None) -> list[Path]:
    """The objectives against time for every schedule of the first trial that records them (the paper's
    Fig. 4(b)); ``window`` (s) is the time range drawn, default the steady-state window and as much before."""
    rec = next((r for r in records if r.series), None)
    if rec is None:
        return []
    plt = _plt()
    series = rec.series or []
    objectives = list(dict.fromkeys(s["objective"] for s in series))
    keys = list(dict.fromkeys((s["scheduler"], s["plan_objective"]) for s in series))
    names = _series_names(keys)
    colors = dict(zip(keys, _colors(len(keys)), strict=True))
    # dash styles too: schedules that coincide (first-order is often constant speed) stay visible
    styles = dict(zip(keys, [("-", 1.0), ((0, (4, 2)), 1.0), ((0, (1, 1.5)), 1.3), ((0, (6, 2, 1, 2)), 1.0)]
                      * (len(keys) // 4 + 1), strict=False))
    w0 = rec.duration - rec.window
    t0, t1 = window if window is not None else (max(0.0, rec.duration - 2 * max(rec.window, 1e-9)), rec.duration)
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(len(objectives), 1, figsize=(6.0, 1.9 * len(objectives) + 0.4), sharex=True,
                                 squeeze=False)
        for ax, o in zip(axes[:, 0], objectives, strict=True):
            for s in series:
                if s["objective"] != o:
                    continue
                t = np.asarray(s["t"], dtype=float)
                pre, post = np.asarray(s["pre"], dtype=float), np.asarray(s["post"], dtype=float)
                keep = (t >= t0) & (t <= t1)
                # a sawtooth: grow to the pre-update value, drop to the post-update value at each sample
                tt = np.repeat(t[keep], 2)
                yy = np.column_stack([pre[keep], post[keep]]).ravel()
                k = (s["scheduler"], s["plan_objective"])
                ls, lw = styles[k]
                ax.plot(tt, yy, lw=lw, ls=ls, color=colors[k], label=names[k])
            if w0 < t1:
                ax.axvspan(max(w0, t0), t1, color="0.92", zorder=0, lw=0)
            ax.set_ylabel(objective_label(o))
            ax.grid(alpha=0.3, lw=0.5)
        axes[-1, 0].set_xlim(t0, t1)
        axes[-1, 0].set_xlabel("time (s)")
        handles, labels = axes[0, 0].get_legend_handles_labels()
        handles.append(plt.Rectangle((0, 0), 1, 1, fc="0.92"))
        labels.append("steady-state window")
        fig.legend(handles, labels, loc="center left", bbox_to_anchor=(1.0, 0.5), frameon=False,
                   title=f"sweep {rec.sweep}, trial {rec.trial},\nfrom theta(0) = {rec.initial_positions[0]:g} m")
        fig.tight_layout()
        return _save(fig, out, "timeseries")


def _nice(length: float) -> float:
    """A round length (1, 2 or 5 times a power of ten) near ``length``."""
    e = math.floor(math.log10(length))
    for m in (5, 2, 1):
        if m * 10**e <= length:
            return float(m * 10**e)
    return float(10**e)


def _origin_text(origin: Any) -> str:
    lat, lon = float(origin.lat), float(origin.lon)
    deg = "\N{DEGREE SIGN}"
    return f"{abs(lat):.5f}{deg} {'N' if lat >= 0 else 'S'}, {abs(lon):.5f}{deg} {'E' if lon >= 0 else 'W'}"


def _speed_scale(scene: Scene, scheds: Sequence[Any]) -> tuple[Any, Any, float, float]:
    """The speed colours of a drawing: colour map, norm and the least and top speeds (m/s) of its schedules."""
    from matplotlib.colors import LinearSegmentedColormap, LogNorm, Normalize

    speeds = [[1.0 / a for a in scene.alphas(s)] for s in scheds]
    lo = min(float(v.min()) for vs in speeds for v in vs)
    hi = max(float(v.max()) for vs in speeds for v in vs)
    norm = LogNorm(vmin=lo, vmax=hi) if hi > lo * 1.0001 else Normalize(vmin=lo * 0.9, vmax=hi * 1.1)
    # slow (where the vehicle dwells) dark, fast light: the eye goes to the dwells
    cmap = LinearSegmentedColormap.from_list("speed", _plt().get_cmap("Blues_r")(np.linspace(0.0, 0.72, 256)))
    return cmap, norm, lo, hi


def _draw_schedule(ax: Any, scene: Scene, s: Any, regions: list[np.ndarray], w_diag: np.ndarray,
                   cmap: Any, norm: Any) -> None:
    """One schedule's panel: paths coloured by speed, sensing regions, points with their W, and every
    vehicle with its footprint where the schedule starts it."""
    from matplotlib.collections import LineCollection

    pieces, speeds = scene.speed_runs(s)
    ax.add_collection(LineCollection(pieces, colors=[cmap(norm(v)) for v in speeds], linewidths=1.6,
                                     capstyle="butt", zorder=2))
    ax.add_collection(LineCollection(regions, colors="tab:orange", linewidths=2.6, capstyle="butt", zorder=1))
    pxy = scene.points
    ax.plot(pxy[:, 0], pxy[:, 1], "^", color="black", ms=3.5, zorder=3, ls="none")
    for i, (x, y) in enumerate(pxy):
        if np.isfinite(x):
            ax.annotate(f"{w_diag[i]:.2g}", (x, y), textcoords="offset points", xytext=(2.5, 2.5),
                        fontsize=5.5, color="0.15")
    for v, start in enumerate(scene.starts(s)):
        pose, outline = scene.at_start(v, start)
        ax.add_collection(LineCollection(outline, colors="red", linewidths=0.8, zorder=4))
        ax.plot(*pose, "o", color="red", ms=2.5, zorder=5)
        if scene.count > 1:
            ax.annotate(f"v{v}", pose, textcoords="offset points", xytext=(-3, -7), fontsize=5.5,
                        color="red", ha="right")


def _frame_panel(ax: Any, scene: Scene, title: str, bottom: bool, left: bool, origin: Any) -> None:
    """A panel's title, equal axes, scale bar, and the axis labels of the bottom row and left column."""
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_title(title)
    bar = _nice(scene.extent / 5)
    ax.add_artist(AnchoredSizeBar(ax.transData, bar, f"{bar:g} m", "lower left", pad=0.3, frameon=False,
                                  size_vertical=scene.extent / 200, fontproperties={"size": 6}))
    if bottom:
        ax.set_xlabel("x (m)" if origin is None else "east (m)")
        ax.tick_params(labelbottom=True)
    if left:
        ax.set_ylabel("y (m)" if origin is None else "north (m)")


def _speed_colorbar(fig: Any, axes: Any, cmap: Any, norm: Any, lo: float, hi: float) -> None:
    """The colour bar of speed (m/s), ticked at round speeds and at the least and top ones."""
    sm = _plt().cm.ScalarMappable(norm=norm, cmap=cmap)
    cb = fig.colorbar(sm, ax=axes.ravel().tolist(), label="speed (m/s)", shrink=0.6, pad=0.02)
    ticks = [t for t in (0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50, 100, 200) if lo <= t <= hi] or [lo, hi]
    ticks = sorted(set(ticks) | {round(lo, 3), round(hi, 3)})
    cb.set_ticks(ticks, labels=[f"{t:.3g}" for t in ticks])
    cb.minorticks_off()


def _scenario_legend(fig: Any, rec: TrialRecord, scene: Scene, cmap: Any, origin: Any) -> None:
    """The legend below the panels, titled with the trial, its points and paths (and the origin)."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=cmap(0.6), lw=1.6), Line2D([], [], color="tab:orange", lw=2.6),
               Line2D([], [], color="black", marker="^", ms=3.5, ls="none"),
               Line2D([], [], color="red", lw=0.8), Line2D([], [], color="red", marker="o", ms=2.5, ls="none")]
    labels = ["vehicle path (colour: speed)", "sensing region", "point, labelled with its $W_i$ (per s)",
              "footprint at the start",
              "vehicle at theta = 0" if scene.count == 1 else "vehicle v at its start (t = 0)"]
    title = f"sweep {rec.sweep}, trial {rec.trial}: {len(rec.points)} points on {scene.path_text()}"
    if origin is not None:
        title += f"\nmetres east and north of (0, 0) = {_origin_text(origin)} (WGS 84)"
    fig.legend(handles, labels, loc="outside lower center", ncol=3, frameon=False, title=title)


def draw_scenario(rec: TrialRecord, path: Any, footprint: Any, out: Path, stem: str,
                  max_columns: int = 3, *, fleet: Sequence[tuple[Any, Any]] | None = None,
                  origin: Any = None) -> list[Path]:
    """One trial's scenario, a panel per schedule (see the module docstring).

    ``fleet``: every vehicle's (path, footprint) for a team (default: the one ``path`` and ``footprint``):
    each vehicle's path is drawn coloured by its own speed, with its sensing regions, and the vehicle with
    its footprint where the schedule starts it. ``origin``: where the plane lies on the Earth (a
    :class:`~sensorsched.geo.GeoOrigin`): the axes are then metres east and north of it, named.
    """
    plt = _plt()
    scheds = rec.schedules
    if not scheds:
        return []
    scene = Scene.of(rec, list(fleet) if fleet else [(path, footprint)])
    n = len(scheds)
    ncols = min(n, max_columns)
    nrows = math.ceil(n / ncols)
    cmap, norm, lo, hi = _speed_scale(scene, scheds)
    W = np.asarray(rec.W, dtype=float)
    w_diag = W if W.ndim == 1 else np.diag(W)
    names = _series_names([(s.scheduler, s.plan_objective) for s in scheds])
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(nrows, ncols, figsize=(2.4 * ncols + 0.9, 2.5 * nrows + 0.7), squeeze=False,
                                 sharex=True, sharey=True, layout="constrained")
        for ax in axes.flat[n:]:
            ax.set_visible(False)
        regions = scene.region_lines(rec)
        for k, (ax, s) in enumerate(zip(axes.flat, scheds, strict=False)):
            _draw_schedule(ax, scene, s, regions, w_diag, cmap, norm)
            title = f"{names[(s.scheduler, s.plan_objective)]}\ncycle T = {s.cycle_time:.1f} s"
            _frame_panel(ax, scene, title, k // ncols == nrows - 1 or k + ncols >= n, k % ncols == 0, origin)
        x0, x1, y0, y1 = scene.limits()
        axes[0, 0].set_xlim(x0, x1)
        axes[0, 0].set_ylim(y0, y1)
        _speed_colorbar(fig, axes, cmap, norm, lo, hi)
        _scenario_legend(fig, rec, scene, cmap, origin)
        return _save(fig, out, stem)


def scenario_drawings(records: Sequence[TrialRecord], run: RunDirectory, out: Path,
                      max_figures: int = 6) -> tuple[list[Path], list[str]]:
    """The first trial of each sweep point (up to ``max_figures``): ``scenario`` for the first sweep point,
    ``scenario-SWEEP`` for the others, drawn with the components of ``run``'s experiment; returns the files
    and notes on what could not be drawn."""
    if not records or not isinstance(run.document.get("spec"), dict):
        return [], []
    try:
        points = run.points()
    except Exception as e:  # a component whose plugin is missing here: no drawing, but say why
        return [], [f"scenario drawing skipped: the spec's components cannot be built here ({e})"]
    firsts: dict[str, TrialRecord] = {}
    for r in records:
        firsts.setdefault(r.sweep, r)
    paths: list[Path] = []
    for k, (label, rec) in enumerate(firsts.items()):
        if k >= max_figures or label not in points:
            break
        p = points[label]
        stem = "scenario" if k == 0 else f"scenario-{slug(label)}"  # scenario.png: the first sweep point
        fleet = [(fv.path, fv.footprint) for fv in p.fleet] if len(p.fleet) > 1 else None
        paths += draw_scenario(rec, p.path, p.footprint, out, stem, fleet=fleet, origin=p.origin)
    return paths, []
