"""Reports of a results directory: summary tables (Markdown, CSV, text) and figures (PNG, SVG).

Normalisation (the paper's Eq. 21): for each trial, 100 (value - lambda_wc) / lambda_wc, with lambda_wc
the spectral-radius bound of the reference scheduler's schedule in the same trial (``normalise_by``,
default ``knockdown`` when the run has it). Unbounded (infinite) results are counted apart and never
averaged.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..record import TrialRecord, read_records
from .results import read_results_csv, rows_to_csv, write_atomic

__all__ = ["summarise", "summary_text", "normalise", "robustness", "write_report", "load_run"]

GROUP = ("sweep", "scheduler", "plan_objective", "evaluator", "objective")
STATS = ("n", "unbounded", "median", "q1", "q3", "mean", "min", "max")


def _stats(values: Sequence[float]) -> dict[str, Any]:
    v = np.asarray(values, dtype=float)
    fin = v[np.isfinite(v)]
    d: dict[str, Any] = {"n": int(v.size), "unbounded": int((~np.isfinite(v)).sum())}
    if fin.size:
        q1, med, q3 = np.percentile(fin, [25, 50, 75])
        d.update(median=float(med), q1=float(q1), q3=float(q3), mean=float(fin.mean()), min=float(fin.min()),
                 max=float(fin.max()))
    else:
        d.update(median=math.nan, q1=math.nan, q3=math.nan, mean=math.nan, min=math.nan, max=math.nan)
    return d


def summarise(rows: Iterable[dict[str, Any]], key: str = "value") -> list[dict[str, Any]]:
    """Per sweep point, scheduler, planning objective, evaluator and objective: count, unbounded results
    (counted apart), and median, quartiles, mean, min and max of the finite values of ``key``."""
    groups: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if r.get(key) is None:
            continue
        groups[tuple(r[k] for k in GROUP)].append(r)
    out = []
    for k, rs in groups.items():
        d = dict(zip(GROUP, k, strict=True))
        d.update(_stats([float(r[key]) for r in rs]))
        b = [float(r["bound"]) for r in rs if r.get("bound") not in (None, "")]
        d["mean_bound"] = float(np.mean(b)) if b else math.nan
        out.append(d)
    return out


def _fmt(x: Any) -> str:
    if isinstance(x, float):
        return "-" if math.isnan(x) else f"{x:.4g}"
    return str(x)


def _table_text(table: list[dict[str, Any]], cols: Sequence[str]) -> str:
    cells = [list(cols)] + [[_fmt(r.get(c, "")) for c in cols] for r in table]
    widths = [max(len(row[i]) for row in cells) for i in range(len(cols))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip() for row in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _table_md(table: list[dict[str, Any]], cols: Sequence[str]) -> str:
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    lines += ["| " + " | ".join(_fmt(r.get(c, "")) for c in cols) + " |" for r in table]
    return "\n".join(lines)


def summary_text(rows: Iterable[dict[str, Any]]) -> str:
    """The summary as an aligned plain-text table (normalised figures too, where the run has a bound)."""
    rows = list(rows)
    text = _table_text(summarise(rows), list(GROUP) + list(STATS) + ["mean_bound"])
    norm = [r for r in rows if r.get("normalised") is not None]
    if norm:
        text += "\n\nnormalised (100 (value - bound) / bound, Eq. 21):\n"
        text += _table_text(summarise(norm, "normalised"), ["sweep", "scheduler", "objective"] + list(STATS))
    return text


def load_run(directory: str | Path) -> tuple[list[dict[str, Any]], list[TrialRecord]]:
    d = Path(directory)
    rows = read_results_csv(d / "results.csv")
    return rows, list(read_records(d / "trials.jsonl"))


def reference_label(records: Sequence[TrialRecord], prefer: str | None = None) -> str | None:
    """The scheduler label whose spectral-radius bound normalises the run: ``prefer`` when given (None when
    the run has no such label), else the first label, in the spec's order, whose schedules planned for the
    spectral radius carry a bound (the paper's Eq. 21 normalises to the knockdown bound)."""
    labels = list(dict.fromkeys(s.scheduler for r in records for s in r.schedules))
    if prefer:
        return prefer if prefer in labels else None
    bounded = {s.scheduler for r in records for s in r.schedules
               if s.plan_objective == "spectral-radius" and s.bound is not None}
    return next((label for label in labels if label in bounded), None)


def normalise(rows: list[dict[str, Any]], records: Sequence[TrialRecord], reference: str | None) -> None:
    """Add ``normalised`` (Eq. 21) to every spectral-radius row, in place."""
    if reference is None:
        return
    wc = {}
    for r in records:
        s = r.schedule(reference, "spectral-radius")
        if s is not None and s.bound:
            wc[(r.sweep, r.trial)] = float(s.bound)
    for row in rows:
        b = wc.get((row["sweep"], row["trial"]))
        if row["objective"] == "spectral-radius" and b:
            v = float(row["value"])
            row["normalised"] = 100.0 * (v - b) / b if math.isfinite(v) else math.inf


def robustness(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Range across initial positions of the normalised value, per trial, summarised per scheduler.

    Returns per (sweep, scheduler): trials, average range, worst range, share of trials with a range
    above 1 (percentage points), and the number of trials with an unbounded result (left out).
    """
    per: dict[tuple, list[float]] = defaultdict(list)
    for r in rows:
        if r.get("normalised") is None or r["evaluator"] != "simulate":
            continue
        per[(r["sweep"], r["scheduler"], r["trial"])].append(float(r["normalised"]))
    agg: dict[tuple, list[float]] = defaultdict(list)
    inf: dict[tuple, int] = defaultdict(int)
    for (sw, sc, _), vals in per.items():
        v = np.array(vals)
        if len(v) < 2:
            continue
        if not np.all(np.isfinite(v)):
            inf[(sw, sc)] += 1
            continue
        agg[(sw, sc)].append(float(v.max() - v.min()))
    out = []
    for (sw, sc), rg in sorted(agg.items()):
        a = np.array(rg)
        out.append({"sweep": sw, "scheduler": sc, "trials": int(a.size), "mean_range": float(a.mean()),
                    "worst_range": float(a.max()), "share_over_1": float(100.0 * np.mean(a > 1.0)),
                    "unbounded_trials": inf[(sw, sc)]})
    return out


# --- figures ----------------------------------------------------------------------------------------
def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, out: Path, stem: str) -> list[Path]:
    paths = []
    for ext in ("png", "svg"):
        p = out / f"{stem}.{ext}"
        tmp = p.with_name(f".{p.name}.tmp.{ext}")
        fig.savefig(tmp, dpi=130, bbox_inches="tight")
        tmp.replace(p)
        paths.append(p)
    _plt().close(fig)
    return paths


def boxplot(rows: list[dict[str, Any]], out: Path, key: str = "normalised") -> list[Path]:
    """Box plots per sweep point and scheduler, in the style of the paper's Fig. 4(c)."""
    plt = _plt()
    data = [r for r in rows if r.get(key) is not None and r["evaluator"] == "simulate"
            and r["objective"] == "spectral-radius"]
    if not data:
        return []
    sweeps = list(dict.fromkeys(r["sweep"] for r in data))
    scheds = list(dict.fromkeys(r["scheduler"] for r in data))
    fig, ax = plt.subplots(figsize=(max(5, 1.6 * len(sweeps) * len(scheds) / 2), 4))
    pos, vals, colors, ticks = [], [], [], []
    unbounded: list[tuple[float, int]] = []
    cmap = plt.get_cmap("tab10")
    for i, sw in enumerate(sweeps):
        for j, sc in enumerate(scheds):
            v = [float(r[key]) for r in data if r["sweep"] == sw and r["scheduler"] == sc]
            n_all = len(v)
            v = [x for x in v if math.isfinite(x)]
            if n_all > len(v):
                unbounded.append((i * (len(scheds) + 1) + j, n_all - len(v)))
            if not v:
                continue
            pos.append(i * (len(scheds) + 1) + j)
            vals.append(v)
            colors.append(cmap(j % 10))
        ticks.append(i * (len(scheds) + 1) + (len(scheds) - 1) / 2)
    bp = ax.boxplot(vals, positions=pos, widths=0.7, patch_artist=True, showfliers=True,
                    medianprops={"color": "red"})
    for patch, c in zip(bp["boxes"], colors, strict=True):
        patch.set_facecolor(c)
        patch.set_alpha(0.45)
    for x, n in unbounded:  # unbounded results are counted, never drawn or averaged
        ax.annotate(f"{n} inf", (x, 1.0), xycoords=("data", "axes fraction"), ha="center", va="bottom",
                    fontsize=7, color="darkred")
    ax.set_xticks(ticks, [s.replace(",", "\n") for s in sweeps])
    ax.axhline(0.0, color="k", lw=0.8, ls="--")
    ax.set_ylabel("normalised $\\lambda_{max}^\\infty$ (%)" if key == "normalised" else key)
    handles = [plt.Rectangle((0, 0), 1, 1, fc=cmap(j % 10), alpha=0.45) for j in range(len(scheds))]
    ax.legend(handles, scheds, loc="best", fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    return _save(fig, out, "boxplot")


def timeseries(records: Sequence[TrialRecord], out: Path) -> list[Path]:
    """The maximum eigenvalue against time of each controller (the paper's Fig. 4(b))."""
    series = [(r, s) for r in records for s in (r.series or [])]
    if not series:
        return []
    plt = _plt()
    rec0 = series[0][0]
    fig, ax = plt.subplots(figsize=(7, 3.6))
    styles = ["-", "--", ":", "-."]
    k = -1
    for r, s in series:
        if r is not rec0 or s["objective"] != "spectral-radius":
            continue
        k += 1
        t = np.asarray(s["t"])
        pre, post = np.asarray(s["pre"]), np.asarray(s["post"])
        # a sawtooth: grow to the pre-update value, drop to the post-update value at each sample
        tt = np.repeat(t, 2)
        yy = np.column_stack([pre, post]).ravel()
        ax.plot(tt, yy, lw=0.9, ls=styles[k % len(styles)], label=s["scheduler"])
    ax.axvspan(rec0.duration - rec0.window, rec0.duration, color="0.9", zorder=0, label="window")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("$\\lambda_{max}(\\Sigma)$")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, out, "timeseries")


def scenario_drawing(records: Sequence[TrialRecord], spec_json: dict[str, Any] | None, out: Path) -> list[Path]:
    """Path, points, sensing regions and the speed along the path of the first trial (Fig. 4(a) style)."""
    if not records or spec_json is None:
        return []
    from .registry import get_registry
    from .resolve import build_component

    reg = get_registry()
    try:
        path = build_component("path", spec_json["scenario"]["path"], registry=reg, source="spec",
                               field="scenario.path")
        fp = build_component("footprint", spec_json["scenario"]["footprint"], registry=reg, source="spec",
                             field="scenario.footprint")
    except Exception:
        return []
    plt = _plt()
    rec = records[0]
    L = float(rec.path_length)
    scheds = rec.schedules
    fig, axes = plt.subplots(1, len(scheds), figsize=(4.2 * len(scheds), 4.2), squeeze=False)
    th = np.linspace(0, L, 2001)
    xy = path.position(th)  # type: ignore[attr-defined]
    for ax, s in zip(axes[0], scheds, strict=True):
        alpha = np.asarray(s.alpha)
        J = alpha.size
        speed = 1.0 / alpha[np.minimum((th / (L / J)).astype(int), J - 1)]
        from matplotlib.colors import LogNorm

        sc = ax.scatter(xy[:, 0], xy[:, 1], c=speed, s=6, cmap="viridis",
                        norm=LogNorm(vmin=max(rec.v_min, rec.v_max / 100), vmax=rec.v_max))
        for i, p in enumerate(rec.points):
            for a, b in p.intervals:
                seg = np.linspace(a, b if b > a else b + L, 50)
                q = path.position(seg)  # type: ignore[attr-defined]
                hd = path.heading(seg)  # type: ignore[attr-defined]
                off = 0.03 * np.ptp(xy, axis=0).max()  # drawn just left of the path
                ax.plot(q[:, 0] - off * np.sin(hd), q[:, 1] + off * np.cos(hd), color="orange", lw=3,
                        solid_capstyle="butt")
            ax.plot(*(p.xy or (0.0, 0.0)), "k^", ms=6)
            ax.annotate(f"q{i + 1}", p.xy, textcoords="offset points", xytext=(4, 4), fontsize=7)
        # the footprint drawn once, at theta = 0
        pose = path.position(np.array(0.0))  # type: ignore[attr-defined]
        h = float(path.heading(np.array(0.0)))  # type: ignore[attr-defined]
        gx, gy = np.meshgrid(np.linspace(-fp.reach, fp.reach, 121), np.linspace(-fp.reach, fp.reach, 121))  # type: ignore[attr-defined]
        inside = fp.contains(np.stack([gx, gy], -1), np.full(gx.shape, h))  # type: ignore[attr-defined]
        ax.contour(gx + pose[0], gy + pose[1], inside.astype(float), levels=[0.5], colors="red", linewidths=0.8)
        ax.plot(*pose, "ro", ms=4)
        ax.set_aspect("equal")
        ax.set_title(f"{s.scheduler}: T = {s.cycle_time:.3g} s", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.colorbar(sc, ax=axes[0].tolist(), label="speed (m/s)", shrink=0.8)
    return _save(fig, out, "scenario")


def write_report(directory: str | Path, *, normalise_by: str | None = None) -> dict[str, Any]:
    """Write ``DIR/report/``: summary.md, summary.csv, robustness.csv and the figures. Returns a dict of
    what was written and the summary tables."""
    d = Path(directory)
    rows, records = load_run(d)
    spec_json = None
    resolved = d / "spec.resolved.yaml"
    if resolved.exists():
        import yaml

        spec_json = yaml.safe_load(resolved.read_text()).get("spec")
    ref = reference_label(records, normalise_by)
    normalise(rows, records, ref)
    out = d / "report"
    out.mkdir(exist_ok=True)
    cols = list(GROUP) + list(STATS) + ["mean_bound"]
    summary = summarise(rows)
    norm_rows = [r for r in rows if r.get("normalised") is not None]
    norm = summarise(norm_rows, "normalised")
    ncols = ["sweep", "scheduler", "evaluator", "objective"] + list(STATS)
    rob = robustness(rows)
    rcols = ["sweep", "scheduler", "trials", "mean_range", "worst_range", "share_over_1", "unbounded_trials"]
    md = [f"# Report of `{d}`", "", "## Values", "", _table_md(summary, cols)]
    if norm:
        md += ["", f"## Normalised to the bound of `{ref}` (Eq. 21, %)", "", _table_md(norm, ncols)]
    if rob:
        md += ["", "## Range across initial positions (normalised, percentage points)", "", _table_md(rob, rcols)]
    write_atomic(out / "summary.md", "\n".join(md) + "\n")
    write_atomic(out / "summary.csv", rows_to_csv(summary, cols))
    if norm:
        write_atomic(out / "normalised.csv", rows_to_csv(norm, ncols))
    if rob:
        write_atomic(out / "robustness.csv", rows_to_csv(rob, rcols))
    figures = boxplot(rows, out) + timeseries(records, out) + scenario_drawing(records, spec_json, out)
    return {"directory": out, "summary": summary, "normalised": norm, "robustness": rob, "figures": figures,
            "reference": ref, "rows": rows, "records": records}
