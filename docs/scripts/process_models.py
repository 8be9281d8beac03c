"""Run specs/examples/ornstein-uhlenbeck.yaml, gaussian-field.yaml and coupled-drift.yaml and write
docs/process-models.md.

usage: python docs/scripts/process_models.py [--trials N] [--from-data] [--check] [--spot]

Three runs: ``ornstein-uhlenbeck`` (the paper's nominal scenario with points that revert to their mean, time
constant tau swept over 10, 60, 600 s and infinity, every scheduler), ``gaussian-field`` (20 points of a
separable spatio-temporal Gaussian field, full W) and ``coupled-drift`` (points that forget and exchange with
their neighbours: a full drift A). Every number of the page comes from the results tables and trial records
(through the digest docs/scripts/data/process-models.json; see _docgen.py).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
from _docgen import (
    SPECS,
    Entry,
    Figure,
    Run,
    Source,
    bound_tally,
    failures_text,
    fixed,
    lower,
    main,
    median,
    notes,
    num,
    pct,
    plural,
    pyplot,
    reduced,
    regenerate,
    save,
    style,
    table,
)

PAGE = "process-models"
KEY = "process.tau"
OU, GF, CD = "ornstein-uhlenbeck", "gaussian-field", "coupled-drift"
PR = "periodic-riccati"
SOURCES = [
    Source(OU, SPECS / "ornstein-uhlenbeck.yaml", spot=("process.tau=60.0", "process.tau=inf")),
    Source(GF, SPECS / "gaussian-field.yaml", spot=("base",)),
    Source(CD, SPECS / "coupled-drift.yaml", spot=("base",)),
]
FIG_OU, FIG_GF = "process-models-ou.png", "process-models-gaussian-field.png"


def taus(run: Run) -> list[tuple[str, float]]:
    return [(sweep, float(settings[KEY])) for sweep, settings in run.sweep.items()]


def tau_label(tau: float, unit: bool = False) -> str:
    return "inf" if math.isinf(tau) else f"{tau:g}" + (" s" if unit else "")


# --- Ornstein-Uhlenbeck ------------------------------------------------------------------------------------
def value_table(run: Run) -> str:
    rows = []
    for sweep, tau in taus(run):
        cells = [tau_label(tau)]
        for lb in run.labels():
            ex, si = run.values(sweep, lb, "exact"), run.values(sweep, lb, "simulate")
            inf = sum(1 for v in ex + si if not math.isfinite(v))
            cells.append(f"{num(median(ex))} ({num(median(si))})" + (f", {inf} unbounded" if inf else ""))
        rows.append(cells)
    return table(["tau (s)"] + run.labels(), rows)


def ranking(run: Run, sweep: str) -> dict[str, Any]:
    """Schedulers ordered by their median exact value, and per scheduler the trials in which it is best
    (within 1e-9 relative: ties count for every tied scheduler)."""
    labels = run.labels()
    per = {lb: run.per_trial(sweep, lb) for lb in labels}
    order = sorted(labels, key=lambda lb: median(per[lb].values()))
    trials = sorted(set.intersection(*(set(p) for p in per.values())))
    best = {lb: 0 for lb in labels}
    for t in trials:
        lo = min(per[lb][t] for lb in labels)
        for lb in labels:
            if not lower(lo, per[lb][t]):
                best[lb] += 1
    groups: list[list[str]] = []  # the order with ties (medians within 1e-9) grouped
    for lb in order:
        m = median(per[lb].values())
        if groups and math.isclose(m, median(per[groups[-1][0]].values()), rel_tol=1e-9):
            groups[-1].append(lb)
        else:
            groups.append([lb])
    return {"order": order, "groups": groups, "best": best, "n": len(trials)}


def count(x: float) -> str:
    """A (median) count: 9, 9.5."""
    return "-" if math.isnan(x) else f"{x:g}"


def ranking_text(groups: list[list[str]]) -> str:
    return " < ".join(" = ".join(g) for g in groups)


def ranking_table(run: Run) -> str:
    rows = []
    for sweep, tau in taus(run):
        r = ranking(run, sweep)
        rows.append([tau_label(tau), ranking_text(r["groups"])]
                    + [f"{r['best'][lb]} of {r['n']}" for lb in run.labels()])
    return table(["tau (s)", "schedulers by median exact value (lowest first)"]
                 + [f"{lb} best in" for lb in run.labels()], rows)


def dwell_data(run: Run) -> list[dict[str, Any]]:
    """Knockdown's dwell per tau: totals, the dwell of the point with the largest W, its share."""
    out = []
    for sweep, tau in taus(run):
        es = [e for e in run.schedules(sweep, "knockdown") if e.dwell]
        total, top, share, dwelt, cyc, sat, gain, kd_sat = [], [], [], [], [], [], [], []
        const = run.per_trial(sweep, "constant")
        for e in es:
            info = run.info(sweep, e.trial)
            d = np.asarray(e.dwell, dtype=float)
            i = int(np.argmax(info.W))
            total.append(float(d.sum()))
            top.append(float(d[i]))
            share.append(float((d[i] - 1) / (d.sum() - d.size)) if d.sum() > d.size else math.nan)
            dwelt.append(int(np.sum(d > 1)))
            cyc.append(e.cycle_time)
            if e.trial in const and e.exact is not None:
                gain.append(-pct(e.exact, const[e.trial]))
            if math.isfinite(tau) and e.trial in const:
                sat.append(const[e.trial] / (max(info.W) * tau / 2))
                if e.exact is not None:
                    kd_sat.append(e.exact / (max(info.W) * tau / 2))
        out.append({"tau": tau, "sweep": sweep, "total": total, "top": top, "share": share, "dwelt": dwelt,
                    "cycle": cyc, "gain": gain, "saturation": sat, "kd_saturation": kd_sat, "n": len(es),
                    "all_top": sum(1 for s in share if s == 1.0)})
    return out


def dwell_table(data: list[dict[str, Any]], n_points: int) -> str:
    rows = []
    for b in data:
        rows.append([tau_label(b["tau"]), count(median(b["total"])), count(median(b["top"])),
                     f"{fixed(100 * median(b['share']), 0)} % ({b['all_top']} of {b['n']})",
                     count(median(b["dwelt"])), num(median(b["cycle"])), fixed(median(b["gain"]), 1),
                     fixed(median(b["saturation"]), 3) if b["saturation"] else "-",
                     fixed(median(b["kd_saturation"]), 3) if b["kd_saturation"] else "-"])
    return table(["tau (s)", f"sum d_i ({n_points} points)", "d_i of the point with the largest W",
                  "share of the extra samples at that point (trials with all of them)", "points with d_i > 1",
                  "cycle time (s)", "knockdown's gain over constant (%)",
                  "constant's value / largest stationary variance",
                  "knockdown's value / largest stationary variance"], rows)


def bound_checks(run: Run) -> str:
    t = bound_tally(run)
    above, n_sim, off, n_ex, worst = t.above, t.n_sim, t.n_exact - t.tight, t.n_exact, t.worst
    sim = (f"no time-domain value of knockdown is above its bound ({n_sim} values)" if above == 0 else
           f"**{above} of {n_sim} time-domain values of knockdown are above its bound** (by up to {100 * worst:.2g} %)")
    ex = (f"the exact evaluator's worst case equals the bound to 1e-9 in all {n_ex} trials" if off == 0 else
          f"**the exact evaluator's worst case differs from the bound in {off} of {n_ex} trials**")
    return f"- **Knockdown's generalised bound holds.** Over every tau, {sim}, and {ex}."


def ou_findings(run: Run, data: list[dict[str, Any]]) -> str:
    lines = []
    pts = taus(run)
    finite_b = [b for b in data if math.isfinite(b["tau"])]
    fast = data[0]
    slow = data[-1]
    more = median(fast["total"]) > median(slow["total"])
    lines.append(
        f"- **Knockdown's dwell {'grows' if more else 'does not grow'} as the points forget faster, and "
        f"{'concentrates' if median(fast['share']) > median(slow['share']) else 'does not concentrate'} on one "
        + ("point**: not the short dwell one might expect for points that forget." if more else "point**.")
        + f" At tau = {tau_label(fast['tau'], True)} the median plan takes {count(median(fast['total']))} samples "
        f"per cycle, {count(median(fast['top']))} of them at the point with the largest W (all the extra samples "
        f"there in {fast['all_top']} of {plural(fast['n'], 'trial')}), in a {num(median(fast['cycle']))} s cycle; "
        f"at tau = {tau_label(slow['tau'], True)} it takes {count(median(slow['total']))} samples "
        f"({count(median(slow['top']))} at that point) in {num(median(slow['cycle']))} s. The spectral radius is "
        "the largest variance. "
        + (f"At tau = {tau_label(fast['tau'], True)} the other points, away for about a cycle "
           f"({fixed(median(fast['cycle']) / fast['tau'], 1)} tau, median), sit near their stationary variances "
           "W_i tau / 2, so a longer cycle costs them little, while the worst point's gap (the time spent "
           "elsewhere) does not grow with its own dwell, so every extra sample there still lowers its peak a "
           "little." if math.isfinite(fast["tau"]) and median(fast["cycle"]) > 3 * fast["tau"] else "")
        + (f" The dwell buys little: at tau = {tau_label(fast['tau'], True)} knockdown's value is "
           f"{fixed(100 * median(fast['kd_saturation']), 0)} % of the largest stationary variance against "
           f"{fixed(100 * median(fast['saturation']), 0)} % for constant speed (medians)."
           if fast["kd_saturation"] else ""))
    gains = [(b["tau"], median(b["gain"])) for b in data]
    top_gain = max(gains, key=lambda g: g[1])
    if finite_b:
        lines.append(
            f"- **The gain over constant speed is largest at tau = {tau_label(top_gain[0], True)}** "
            f"({fixed(top_gain[1], 1)} % median) and is "
            + ", ".join(f"{fixed(g, 1)} % at {tau_label(t, True)}" for t, g in gains if t != top_gain[0])
            + (": it grows with tau, the less the points forget the more a schedule has to win."
               if all(gains[i][1] < gains[i + 1][1] for i in range(len(gains) - 1)) else "."))
    orders = [tuple(map(tuple, ranking(run, s)["groups"])) for s, _ in pts]
    same = all(o == orders[0] for o in orders)
    lines.append(
        f"- **The ranking does not change with tau**: {ranking_text([list(g) for g in orders[0]])} (median exact "
         "values, lowest first) at every tau." if same else
         "- **The ranking changes with tau** (median exact values, lowest first): "
         + "; ".join(f"{tau_label(t, True)}: {ranking_text([list(g) for g in o])}"
                     for (_, t), o in zip(pts, orders, strict=True)) + ".")
    window = float(run.spec["evaluation"]["window"])
    long = [(s, e) for s, _ in pts for lb in run.labels() for e in run.schedules(s, lb)
            if 2 * (e.cycle_time or 0.0) > window * (1 + 1e-9)]
    if long:
        diffs = [abs(max(e.simulate) - e.exact) / e.exact for _, e in long if e.simulate and e.exact]
        agree = (f"to a relative {max(diffs):.1e} at most" if max(diffs) > 0 else
                 "to every digit the digest keeps (10 significant figures)")
        where = sorted({tau_label(float(run.sweep[s][KEY]), True) for s, _ in long})
        lines.append(f"- **The time-domain window is short for the long cycles**: {plural(len(long), 'schedule')} "
                     f"(at tau = {', '.join(where)}) fly a cycle longer than half the {window:g} s steady-state "
                     "window (`sensorsched run` warns about such schedules); their time-domain values still agree "
                     "with the exact ones "
                     f"{agree}.")
    lines.append(bound_checks(run))
    pr_better = sum(1 for s, _ in pts for t, v in run.per_trial(s, PR).items()
                    if t in run.per_trial(s, "knockdown") and lower(v, run.per_trial(s, "knockdown")[t]))
    pr_worse = sum(1 for s, _ in pts for t, v in run.per_trial(s, PR).items()
                   if t in run.per_trial(s, "knockdown") and lower(run.per_trial(s, "knockdown")[t], v))
    n = sum(len(run.per_trial(s, PR)) for s, _ in pts)
    lines.append(f"- **Periodic-riccati** (started from knockdown's dwell counts) ends below knockdown's exact "
                 f"value in {pr_better} of {plural(n, 'trial')} and above it in {pr_worse}.")
    fo = all(math.isclose(a, b, rel_tol=1e-9) for s, _ in pts
             for a, b in zip(run.values(s, "first-order", "exact"), run.values(s, "constant", "exact"), strict=True))
    sc = run.spec["scenario"]
    crossing = float(sc["vehicle"]["v_max"]) / float(sc["sensor"]["rate"])
    shortest = min(min(t.regions) for t in run.trial_info)
    lines.append(("- First-order has the same exact value as constant speed in every trial at every tau"
                  if fo else "- First-order differs from constant speed in some trials")
                 + f" (the shortest sensing region of any trial is {num(shortest)} m, "
                 + ("at least" if shortest >= crossing else "less than") + f" v_max / rate = {num(crossing)} m).")
    return "\n".join(lines)


# --- the Gaussian field ------------------------------------------------------------------------------------
def gf_data(run: Run) -> dict[str, Any]:
    sweep = next(iter(run.sweep))
    labels = run.labels()
    others = [lb for lb in labels if lb != PR]
    per = {lb: run.per_trial(sweep, lb) for lb in labels}
    rows = []
    for e in run.schedules(sweep, PR):
        t = e.trial
        vals = {lb: per[lb][t] for lb in others if t in per[lb]}
        best = min(vals, key=lambda lb: vals[lb]) if vals else None
        info = run.info(sweep, t)
        rows.append({"trial": t, "values": vals, PR: per[PR].get(t), "best": best,
                     "win": -pct(per[PR][t], vals[best]) if best and t in per[PR] else math.nan,
                     "dwell": e.dwell, "neighbours": _neighbours(run, info, e)})
    kd = run.schedules(sweep, "knockdown")
    kd_ones = sum(1 for e in kd if e.dwell and all(d == 1 for d in e.dwell))
    kd_const = sum(1 for e in kd if e.trial in per["constant"] and e.exact is not None
                   and math.isclose(e.exact, per["constant"][e.trial], rel_tol=1e-9))
    return {"sweep": sweep, "rows": rows, "others": others, "kd_ones": kd_ones, "kd_const": kd_const,
            "kd_n": len(kd), "kd_bound": sum(1 for e in kd if e.bound is not None)}


def _neighbours(run: Run, info: Any, e: Entry) -> tuple[float, float]:
    """Mean number of other points within one length scale (along the path) of the points periodic-riccati
    dwells at (d_i > 1), and of the others."""
    proc = run.spec["scenario"]["process"]
    ell = float(proc.get("length_scale") or 0.0)
    L = float(run.spec["scenario"]["path"]["perimeter"])
    pos = np.asarray([math.nan if p is None else p for p in info.positions], dtype=float)
    if not e.dwell or not ell or np.isnan(pos).any():
        return math.nan, math.nan
    gap = np.abs(pos[:, None] - pos[None, :])
    gap = np.minimum(gap, L - gap)
    near = (gap <= ell).sum(axis=1) - 1
    d = np.asarray(e.dwell)
    a, b = near[d > 1], near[d == 1]
    return (float(a.mean()) if a.size else math.nan), (float(b.mean()) if b.size else math.nan)


def gf_table(d: dict[str, Any]) -> str:
    rows = []
    for r in d["rows"]:
        dw = r["dwell"] or []
        rows.append([str(r["trial"])] + [num(r["values"].get(lb)) for lb in d["others"]]
                    + [num(r[PR]), fixed(r["win"], 2), f"{sum(dw)} ({sum(1 for x in dw if x > 1)})",
                       f"{fixed(r['neighbours'][0], 1)} / {fixed(r['neighbours'][1], 1)}"])
    return table(["trial"] + d["others"] + [PR, f"{PR} wins over the best other (%)",
                                            f"{PR}'s sum d_i (points with d_i > 1)",
                                            "neighbours within one length scale: dwelt / not dwelt"], rows)


def gf_findings(run: Run, d: dict[str, Any]) -> str:
    wins = [r["win"] for r in d["rows"] if math.isfinite(r["win"])]
    n = len(wins)
    pos = sum(1 for w in wins if w > 1e-7)
    neg = sum(1 for w in wins if w < -1e-7)
    head = (f"Periodic-riccati wins {fixed(median(wins), 1)} % on the Gaussian field" if pos > neg else
            f"Periodic-riccati does not win on the Gaussian field (median {fixed(median(wins), 1)} %)")
    lines = [f"- **{head}** over the best of the other schedulers (median over {plural(n, 'trial')}, from "
             f"{fixed(min(wins), 1)} % to {fixed(max(wins), 1)} %; better in {pos}, worse in {neg})."]
    lines.append(
        f"- **Knockdown is constant speed here**: its dwell counts are all 1 in {d['kd_ones']} of "
        f"{plural(d['kd_n'], 'trial')}, and its exact value equals constant speed's in {d['kd_const']}. "
        if d["kd_ones"] == d["kd_n"] else
        f"- Knockdown's dwell counts are all 1 in {d['kd_ones']} of {plural(d['kd_n'], 'trial')}. ")
    if run.trial_info:
        def same(xs: Any) -> bool:
            a = np.asarray(xs, dtype=float)
            return bool(np.allclose(a, a.flat[0], rtol=1e-9))

        equal = all(same(t.W) and (t.A is None or same(t.A)) and same(t.regions) for t in run.trial_info)
        w0 = run.trial_info[0].W[0]
        lines[-1] += ((f"In every trial all points have the same W_ii ({num(w0)} per second), the same drift and "
                       "sensing regions of the same length, so on the diagonal that knockdown plans with every "
                       "point's peak is the same: a dwell at one point lengthens the cycle for all the others "
                       "and cannot lower the largest peak, and the greedy stops at once. " if equal else "")
                      + f"With a full W knockdown reports no bound ({d['kd_bound']} of {d['kd_n']} trials have "
                      "one): its bound covers the diagonal only.")
    nb = [r["neighbours"] for r in d["rows"] if all(math.isfinite(x) for x in r["neighbours"])]
    if nb:
        a, b = median(x[0] for x in nb), median(x[1] for x in nb)
        lines.append(f"- The points periodic-riccati dwells at have {fixed(a, 1)} other points within one length "
                     f"scale along the path, the others {fixed(b, 1)} (medians over trials of the means): it "
                     + ("dwells where points are crowded (with a full W, a sample of one point also informs its "
                           "correlated neighbours)."
                        if a > b else "does not dwell preferentially where points are crowded."))
    return "\n".join(lines)


# --- the coupled drift ----------------------------------------------------------------------------------------
def cd_data(run: Run) -> dict[str, Any]:
    sweep = next(iter(run.sweep))
    planned = [lb for lb in run.labels() if run.per_trial(sweep, lb)]
    others = [lb for lb in planned if lb != PR]
    per = {lb: run.per_trial(sweep, lb) for lb in planned}
    rows = []
    for e in run.schedules(sweep, PR):
        t = e.trial
        vals = {lb: per[lb][t] for lb in others if t in per[lb]}
        best = min(vals, key=lambda lb: vals[lb]) if vals else None
        rows.append({"trial": t, "values": vals, PR: per[PR].get(t), "best": best, "dwell": e.dwell,
                     "win": -pct(per[PR][t], vals[best]) if best and t in per[PR] else math.nan,
                     "above": sum(1 for v in e.simulate if e.bound is not None and v > e.bound * (1 + 1e-9)),
                     "sims": len(e.simulate)})
    refused = [e for e in run.entries if e.error]
    return {"rows": rows, "others": others, "refused": refused, "labels": run.labels(), "sweep": sweep}


def cd_table(d: dict[str, Any]) -> str:
    rows = []
    for r in d["rows"]:
        dw = r["dwell"] or []
        rows.append([str(r["trial"])] + [num(r["values"].get(lb)) for lb in d["others"]]
                    + [num(r[PR]), fixed(r["win"], 2), f"{sum(dw)} ({sum(1 for x in dw if x > 1)})"])
    return table(["trial"] + d["others"] + [PR, f"{PR} wins over the best other (%)",
                                            f"{PR}'s sum d_i (points with d_i > 1)"], rows)


def cd_findings(run: Run, d: dict[str, Any]) -> str:
    wins = [r["win"] for r in d["rows"] if math.isfinite(r["win"])]
    pos = sum(1 for w in wins if w > 1e-7)
    neg = sum(1 for w in wins if w < -1e-7)
    lines = [f"- **Periodic-riccati plans on the coupled drift and wins {fixed(median(wins), 1)} %** over the best "
             f"of the other schedulers that plan (median over {plural(len(wins), 'trial')}, from "
             f"{fixed(min(wins), 1)} % to {fixed(max(wins), 1)} %; better in {pos}, worse in {neg}). It starts "
             "from knockdown's dwell counts on the diagonal part of A (each point's own dynamics) and searches "
             "on the exact steady state of the coupled model."]
    kd = [e for e in d["refused"] if e.label == "knockdown"]
    if kd:
        lines.append(f"- **Knockdown refuses** in {len(kd)} of {plural(run.trials, 'trial')}, and says which "
                     f"scheduler plans: \"{kd[0].error}\"")
    sims = sum(r["sims"] for r in d["rows"])
    above = sum(r["above"] for r in d["rows"])
    lines.append(f"- Periodic-riccati's bound (its exact worst case) holds in the time domain: no value is above "
                 f"it ({sims} values)." if above == 0 else
                 f"- **{above} of {sims} time-domain values of periodic-riccati are above its bound.**")
    return "\n".join(lines)


# --- figures -------------------------------------------------------------------------------------------------
def fig_ou(run: Run, data: list[dict[str, Any]]) -> Figure:
    def draw(path: Path) -> None:
        plt = pyplot()
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4.0))
        pts = taus(run)
        x = np.arange(len(pts))
        labels = run.labels()
        for lb in labels:
            y = []
            for s, _ in pts:
                c, v = run.per_trial(s, "constant"), run.per_trial(s, lb)
                y.append(median(v[t] / c[t] for t in v if t in c))
            ax1.plot(x, y, **style(lb))
        ax1.set_ylabel("median exact value / constant speed's (1)")
        ax1.set_title("Value relative to constant speed (lower is better)")
        ax1.legend(loc="center right")
        ax2.plot(x, [median(b["total"]) for b in data], marker="D", label="sum d_i (all points)", color="C2")
        ax2.plot(x, [median(b["top"]) for b in data], marker="o", label="d_i of the point with the largest W",
                 color="C4")
        ax2.set_yscale("log")
        from matplotlib.ticker import FixedLocator, NullLocator, ScalarFormatter

        ax2.yaxis.set_major_locator(FixedLocator([1, 2, 3, 5, 10, 20, 30, 50, 100, 200]))
        ax2.yaxis.set_major_formatter(ScalarFormatter())
        ax2.yaxis.set_minor_locator(NullLocator())
        ax2.set_ylabel("knockdown's samples per cycle (median)")
        ax2.set_title("Knockdown's dwell")
        ax2.legend(loc="upper right")
        for ax in (ax1, ax2):
            ax.set_xticks(x, [tau_label(t) for _, t in pts])
            ax.set_xlabel("time constant tau (s)")
        fig.tight_layout()
        save(fig, path)

    return draw


def fig_gf(d: dict[str, Any]) -> Figure:
    def draw(path: Path) -> None:
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        labels = d["others"] + [PR]
        width = 0.12
        x = np.arange(len(d["rows"]))
        for i, lb in enumerate(labels):
            y = [r[PR] if lb == PR else r["values"].get(lb, math.nan) for r in d["rows"]]
            st = style(lb)
            ax.plot(x + (i - (len(labels) - 1) / 2) * width, y, linestyle="none", marker=st["marker"],
                    color=st["color"], markersize=8, markerfacecolor=st.get("markerfacecolor", st["color"]),
                    label=lb)
        allv = [v for r in d["rows"] for v in [r[PR], *r["values"].values()] if v is not None]
        lo, hi = min(allv), max(allv)
        ax.set_ylim(lo - 0.1 * (hi - lo), hi + 0.45 * (hi - lo))
        ax.set_xticks(x, [str(r["trial"]) for r in d["rows"]])
        ax.set_xlabel("trial")
        ax.set_ylabel("exact spectral radius (state units$^2$)")
        ax.set_title("gaussian-field.yaml: every trial (lower is better)")
        ax.legend(loc="upper left", ncol=2, fontsize=8)
        save(fig, path)

    return draw


def render(runs: dict[str, Run], meta: dict[str, Any]) -> tuple[str, dict[str, Figure]]:
    ou, gf, cd = runs[OU], runs[GF], runs[CD]
    sc, gsc, csc = ou.spec["scenario"], gf.spec["scenario"], cd.spec["scenario"]
    data = dwell_data(ou)
    g = gf_data(gf)
    c = cd_data(cd)
    cproc = csc["process"]
    proc = gsc["process"]
    n_ou = sc["points"]["count"]
    tau_values = ", ".join(tau_label(t) for _, t in taus(ou))
    text = f"""# Process models with dynamics{reduced(meta['trials'])}

A process model gives W (per second) and a drift A: x' = A x + w. The random walk (`wiener`) has A = 0;
`ornstein-uhlenbeck` has A = -1 / tau per point, so a point left unobserved saturates at its stationary
variance W_i tau / 2, and with `diffusion` its points also move towards their neighbours' values (a full,
coupled A); `gaussian-field` is a separable spatio-temporal field (exponential in time,
squared-exponential in space along the path), with a diagonal A and a full W. The core discretises the
model for every step (Phi = expm(A tau), Q by Van Loan's method); knockdown's bound carries over for a
diagonal A (the growth between samples is P -> phi^2 P + q, still a linear-fractional map) and
periodic-riccati works with any A.

Three experiments: `specs/examples/ornstein-uhlenbeck.yaml` (the paper's nominal scenario, {n_ou} points on
the {sc['path']['perimeter']:g} m circle, V = {sc['sensor']['V']:g}, W_i ~ U[{sc['process']['low']:g},
{sc['process']['high']:g}] per second, tau = {tau_values} s; {plural(ou.trials, 'trial')} per tau, seed
{ou.spec['seed']}), `specs/examples/gaussian-field.yaml` ({gsc['points']['count']} points on a
{gsc['path']['perimeter']:g} m circle, stationary variance {proc['variance']:g}, time constant
{proc['time_constant']:g} s, length scale {proc['length_scale']:g} m along the path, nugget {proc['nugget']:g},
V = {gsc['sensor']['V']:g}; {plural(gf.trials, 'trial')}, seed {gf.spec['seed']}) and
`specs/examples/coupled-drift.yaml` ({csc['points']['count']} points on the {csc['path']['perimeter']:g} m
circle, V = {csc['sensor']['V']:g}, W_i ~ U[{cproc['low']:g}, {cproc['high']:g}] per second, tau =
{cproc['tau']:g} s, diffusion kappa = {cproc['diffusion']:g} per second over {cproc['diffusion_length']:g}
m; {plural(cd.trials, 'trial')}, seed {cd.spec['seed']}). {failures_text([ou, gf])}

{regenerate(PAGE, meta['command'], SOURCES)}

Values are the spectral radius of the steady-state covariance, in the units of the state squared; lower
is better. With a diagonal W (the Ornstein-Uhlenbeck runs) it is the largest point variance; with the
field's full W it is the largest eigenvalue of the covariance matrix, which correlated points push above
any single variance. "Exact" is the worst case over every sampling phase; "simulate" the maximum over the
steady-state window of time-domain runs from several initial positions.

## Points that forget (ornstein-uhlenbeck.yaml)

Median over trials of the exact value; in brackets the median of the time-domain values.

{value_table(ou)}

![Value relative to constant speed, and knockdown's dwell, against the time constant](figures/{FIG_OU})

### Knockdown's dwell

Medians over trials. The point with the largest W is the one with the largest stationary variance (all
points share tau). "Share of the extra samples": (d_i - 1) / (sum d_j - N) for that point, the part of
the samples beyond one per point that knockdown spends there. Last column: constant speed's exact value
over max_i W_i tau / 2, how close the unmanaged field already is to saturation.

{dwell_table(data, n_ou)}

### Ranking

{ranking_table(ou)}

### What the Ornstein-Uhlenbeck tables show

{ou_findings(ou, data)}

## The Gaussian field (gaussian-field.yaml)

Exact values per trial, the win of periodic-riccati (the exact lifted Riccati objective, which sees the
correlations) over the best of the others, 100 (best - periodic-riccati) / best, %, its dwell counts,
and how crowded the points it dwells at are.

{gf_table(g)}

![Exact value per trial of every scheduler on the Gaussian field](figures/{FIG_GF})

{gf_findings(gf, g)}

## A coupled drift (coupled-drift.yaml)

x_i' = -x_i / tau + kappa sum_j c_ij (x_j - x_i) + w_i with c_ij = exp(-d_ij^2 / (2 l^2)) over the
distance along the path: A = -I / tau - kappa L, L the graph Laplacian of c, a full, symmetric, stable
matrix. Exact values per trial of the schedulers that plan, and the win of periodic-riccati over the
best of the others, 100 (best - periodic-riccati) / best, %.

{cd_table(c)}

{cd_findings(cd, c)}

The specs' notes: {' '.join(dict.fromkeys(notes(ou.spec) + notes(gf.spec) + notes(cd.spec)))}
"""
    return text, {FIG_OU: fig_ou(ou, data), FIG_GF: fig_gf(g)}


if __name__ == "__main__":
    sys.exit(main(__doc__ or "", PAGE, SOURCES, render, sys.argv[1:]))
