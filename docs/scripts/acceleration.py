"""Run specs/examples/acceleration.yaml and write docs/acceleration.md (the values, bounds and cycle times).

usage: python docs/scripts/acceleration.py [--trials N] [--from-data] [--check] [--spot]

Two runs, both with the spec's seed, so trial t is the same scenario in both:

- ``spec``: specs/examples/acceleration.yaml as it is (constant, first-order, knockdown, periodic-riccati;
  knockdown with its default ``plan_limits: true``);
- ``then-limited``: the same spec with knockdown alone, ``plan_limits: false`` (planned as if unlimited,
  then flown as the fastest trajectory within a_max), labelled ``knockdown-then-limited``.

Every number of the page comes from the two results tables and trial records (through the digest
docs/scripts/data/acceleration.json; see _docgen.py for the options).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
from _docgen import (
    SPECS,
    Figure,
    Run,
    Source,
    failures_text,
    fixed,
    lower,
    main,
    median,
    notes,
    num,
    plural,
    pyplot,
    reduced,
    regenerate,
    save,
    style,
    table,
)

PAGE = "acceleration"
KEY = "vehicle.a_max"
THEN = "knockdown-then-limited"
THEN_SET = f"schedulers=[{{type: knockdown, segments: 200, plan_limits: false, label: {THEN}}}]"
SOURCES = [
    Source("spec", SPECS / "acceleration.yaml", spot=("vehicle.a_max=10.0",)),
    Source("then-limited", SPECS / "acceleration.yaml", (THEN_SET,), spot=("vehicle.a_max=10.0",), trial_info=False),
]
FIGURE = "acceleration-values.png"


def a_label(settings: dict[str, Any], unit: bool = False) -> str:
    a = settings.get(KEY)
    return "unlimited" if a is None else f"{a:g}" + (" m/s^2" if unit else "")


def _label_order(base: Run) -> list[str]:
    labels = base.labels()
    k = labels.index("knockdown") + 1 if "knockdown" in labels else len(labels)
    return labels[:k] + [THEN] + labels[k:]


def _run_of(label: str, base: Run, then: Run) -> Run:
    return then if label == THEN else base


def values_table(base: Run, then: Run) -> str:
    labels = _label_order(base)
    rows = []
    for sweep, settings in base.sweep.items():
        cells = [a_label(settings)]
        for lb in labels:
            run = _run_of(lb, base, then)
            ex, si = run.values(sweep, lb, "exact"), run.values(sweep, lb, "simulate")
            inf = sum(1 for v in ex + si if not math.isfinite(v))
            cells.append(f"{num(median(ex))} ({num(median(si))})" + (f", {inf} unbounded" if inf else ""))
        rows.append(cells)
    return table(["a_max (m/s^2)"] + labels, rows)


def _bounds(run: Run, sweep: str, label: str) -> dict[str, np.ndarray]:
    es = run.schedules(sweep, label)
    flown = np.array([math.nan if e.bound is None else e.bound for e in es], dtype=float)
    # bound_planned: the plan's own bound without the limits (absent when there is no limit: the plan flies)
    planned = np.array([math.nan if b is None else b for b in
                        (e.bound if e.bound_planned is None else e.bound_planned for e in es)], dtype=float)
    dwell = np.array([sum(e.dwell or []) for e in es], dtype=float)
    ones = np.array([all(d == 1 for d in (e.dwell or [])) for e in es], dtype=bool)
    full = np.array([e.full_speed or (e.cycle_time is not None and _at_v_max(run, e.cycle_time)) for e in es],
                    dtype=bool)
    return {"flown": flown, "planned": planned, "dwell": dwell, "ones": ones, "full_speed": full,
            "trials": np.array([e.trial for e in es])}


def _at_v_max(run: Run, cycle_time: float) -> bool:
    """Whether a cycle time is that of flying the whole loop at v_max."""
    sc = run.spec["scenario"]
    return math.isclose(cycle_time, sc["path"]["perimeter"] / sc["vehicle"]["v_max"], rel_tol=1e-9)


def bounds_data(base: Run, then: Run) -> list[dict[str, Any]]:
    out = []
    for sweep, settings in base.sweep.items():
        w, t = _bounds(base, sweep, "knockdown"), _bounds(then, sweep, THEN)
        assert np.array_equal(w["trials"], t["trials"]), sweep
        d = w["flown"] - t["flown"]
        tol = 1e-9 * np.maximum(np.abs(t["flown"]), 1.0)
        out.append({"a": a_label(settings), "a_max": settings.get(KEY), "sweep": sweep, "with": w, "then": t,
                    "lower": int(np.sum(d < -tol)), "equal": int(np.sum(np.abs(d) <= tol)),
                    "higher": int(np.sum(d > tol)), "n": int(d.size),
                    "change": median(100.0 * d / t["flown"])})
    return out


def bounds_table(data: list[dict[str, Any]]) -> str:
    rows = []
    for b in data:
        w, t = b["with"], b["then"]
        rows.append([b["a"], num(median(w["flown"])), num(median(t["flown"])), fixed(b["change"], 1, sign=True),
                     f"{b['lower']} / {b['equal']} / {b['higher']}", num(median(w["planned"])),
                     num(median(t["planned"]))])
    return table(["a_max (m/s^2)", "flown bound, with limits", "flown bound, then limited", "with vs then (%)",
                  "trials lower / equal / higher", "plan's bound, with limits", "plan's bound, then limited"],
                 rows)


def cycle_table(base: Run, then: Run, data: list[dict[str, Any]]) -> str:
    labels = _label_order(base)
    rows = []
    for (sweep, settings), b in zip(base.sweep.items(), data, strict=True):
        cells = [a_label(settings)]
        for lb in labels:
            run = _run_of(lb, base, then)
            cells.append(num(median(e.cycle_time for e in run.schedules(sweep, lb))))
        for k in ("with", "then"):
            cells.append(f"{median(b[k]['dwell']):g} ({int(b[k]['ones'].sum())})")
        rows.append(cells)
    return table(["a_max (m/s^2)"] + labels + ["sum d_i, with limits (all d_i = 1)",
                                               "sum d_i, then limited (all d_i = 1)"], rows)


def _same_everywhere(base: Run, label: str, other: str) -> bool:
    """Whether ``label`` and ``other`` have the same values in every trial and sweep point (both evaluators)."""
    for sweep in base.sweep:
        a = {e.trial: (e.exact, e.simulate) for e in base.schedules(sweep, label)}
        b = {e.trial: (e.exact, e.simulate) for e in base.schedules(sweep, other)}
        if a.keys() != b.keys():
            return False
        for t in a:
            xa, xb = [a[t][0], *a[t][1]], [b[t][0], *b[t][1]]
            if len(xa) != len(xb) or not all(
                    (x is None and y is None) or (x is not None and y is not None and math.isclose(x, y, rel_tol=1e-9))
                    for x, y in zip(xa, xb, strict=True)):
                return False
    return True


def _flat(base: Run, label: str) -> bool:
    """Whether ``label``'s exact value of every trial is the same at every a_max."""
    per = [base.per_trial(sweep, label) for sweep in base.sweep]
    return all(p.keys() == per[0].keys() and all(math.isclose(p[t], per[0][t], rel_tol=1e-9) for t in p)
               for p in per)


def bound_checks(base: Run, then: Run) -> str:
    """Knockdown's values against its flown bound: time domain never above, exact equal (diagonal W)."""
    above, n_sim, off, n_ex, worst = 0, 0, 0, 0, 0.0
    for run, label in ((base, "knockdown"), (then, THEN)):
        for sweep in base.sweep:
            for e in run.schedules(sweep, label):
                if e.bound is None:
                    continue
                for v in e.simulate:
                    n_sim += 1
                    if v > e.bound * (1 + 1e-9):
                        above += 1
                        worst = max(worst, (v - e.bound) / e.bound)
                if e.exact is not None:
                    n_ex += 1
                    off += not math.isclose(e.exact, e.bound, rel_tol=1e-9)
    sim = (f"no time-domain value of knockdown (either way of planning) is above its flown bound ({n_sim} "
           "values)" if above == 0 else
           f"**{above} of {n_sim} time-domain values of knockdown are above its flown bound** (by up to "
           f"{100 * worst:.2g} %)")
    ex = (f"the exact evaluator's worst case equals the bound to 1e-9 in all {n_ex} trials"
          if off == 0 else f"**the exact evaluator's worst case differs from the bound in {off} of {n_ex} trials**")
    return f"- **The bound holds.** Over every a_max, {sim}, and {ex}."


def findings(base: Run, then: Run, data: list[dict[str, Any]]) -> str:
    lines = []
    sweeps = list(base.sweep)
    limited = [b for b in data if b["a_max"] is not None]
    free = next((b for b in data if b["a_max"] is None), None)
    const_flat = _flat(base, "constant")
    fo_same = _same_everywhere(base, "first-order", "constant")
    v_max = float(base.spec["scenario"]["vehicle"]["v_max"])
    rate = float(base.spec["scenario"]["sensor"]["rate"])
    shortest = min(min(t.regions) for t in base.trial_info)
    lines.append(
        ("- **Constant speed does not feel the limit.** Its exact value in every trial is the same at every a_max"
         if const_flat else "- **Constant speed changes with a_max.** Its exact values differ between a_max")
        + f" (median {num(median(base.values(sweeps[0], 'constant', 'exact')))}). "
        + ("First-order has the same values as constant speed in every trial at every a_max"
           if fo_same else "First-order differs from constant speed in some trials")
        + f"; the shortest sensing region of any trial is {num(shortest)} m, "
        + ("at least" if shortest >= v_max / rate else "less than")
        + f" v_max / rate = {num(v_max / rate)} m"
        + (", so flying v_max already takes a sample of every point on every pass and first-order's LP has "
           "nothing to slow down for." if shortest >= v_max / rate else "."))
    lines.append(bound_checks(base, then))
    if free is not None and limited:
        lo = limited[0]
        w_lo, t_lo, p_lo = median(lo["with"]["flown"]), median(lo["then"]["flown"]), median(lo["then"]["planned"])
        n_lower = sum(b["lower"] for b in limited)
        n_higher = sum(b["higher"] for b in limited)
        n_all = sum(b["n"] for b in limited)
        changes = [(b["a"], b["change"]) for b in limited]
        biggest = min(changes, key=lambda c: c[1])
        head = ("Planning with the limits gives the lower guarantee" if n_lower > n_higher else
                "Planning with the limits does not give the lower guarantee")
        monotone = all(abs(changes[i][1]) >= abs(changes[i + 1][1]) for i in range(len(changes) - 1))
        lines.append(
            f"- **{head}.** Over the limited a_max, planning with the limits gives the lower flown bound in "
            f"{n_lower} of {plural(n_all, 'trial')}, the same in {n_all - n_lower - n_higher} and a higher one in "
            f"{n_higher}. The median change is largest at a_max = {biggest[0]} m/s^2 ({fixed(biggest[1], 1, True)} "
            "%)" + (" and shrinks as a_max grows" if monotone else "") + f". At a_max = {lo['a']} m/s^2 the median "
            f"flown bound is {num(w_lo)} planned with the limits and {num(t_lo)} planned without them and then "
            f"limited; the plan made without limits promises {num(p_lo)} (its unlimited bound), and flying it "
            "within the limit lengthens its median cycle from "
            f"{num(median(e.cycle_time for e in then.schedules(free['sweep'], THEN)))} s to "
            f"{num(median(e.cycle_time for e in then.schedules(lo['sweep'], THEN)))} s. Without a limit the two "
            "are the same schedule"
            + (" (equal bounds in every trial)" if free["equal"] == free["n"] else
               f" (but only {free['equal']} of {free['n']} trials have equal bounds)")
            + f", median bound {num(median(free['with']['flown']))}.")
        if n_higher:
            worse = [f"a_max = {b['a']} m/s^2, trial {int(t)}: {num(fw)} with the limits (sum d_i = {dw:g}) "
                     f"against {num(ft)} (sum d_i = {dt:g})"
                     for b in limited for t, fw, ft, dw, dt in zip(b["with"]["trials"], b["with"]["flown"],
                                                                   b["then"]["flown"], b["with"]["dwell"],
                                                                   b["then"]["dwell"], strict=True)
                     if fw > ft * (1 + 1e-9)]
            lines.append("- **Planning with the limits is not always better**: it gives the higher flown bound in "
                         + "; ".join(worse) + ". The greedy's braking term is a model of the flown cycle (it "
                         "charges every dwell two full ramps from v_max, although the ramps of neighbouring regions "
                         "can overlap), so the dwell counts it picks need not be the best for the flown trajectory.")
        ones = [f"{b['a']} m/s^2: {int(b['with']['ones'].sum())} of {b['n']}" for b in limited]
        n_ones = int(sum(b["with"]["ones"].sum() for b in limited))
        full = sum(int(np.sum(b["with"]["ones"] & b["with"]["full_speed"])) for b in limited)
        free_ones = int(free["with"]["ones"].sum())
        stops = int(limited[0]["with"]["ones"].sum()) > free_ones
        lines.append(
            ("- **With slow braking knockdown stops dwelling.** " if stops else "- **Dwelling under the limits.** ")
            + "Trials in which knockdown, planned with the limits, gives every point one observation per cycle "
            "(all d_i = 1): " + "; ".join(ones) + f"; without a limit {free_ones} of {free['n']}. Of the "
            f"{n_ones} such plans under a limit, {full} fly v_max all the way round (the constant-speed "
            "schedule). A dwell at u_i costs two ramps of (v_max - u_i)^2 / (2 a_max v_max) s each in the "
            "cycle time, which grows as a_max falls.")
        better, worse = [], []
        for sweep, b in zip(sweeps, data, strict=True):
            pr, kd = base.per_trial(sweep, "periodic-riccati"), base.per_trial(sweep, "knockdown")
            nb = sum(1 for t in pr if t in kd and lower(pr[t], kd[t]))
            nw = sum(1 for t in pr if t in kd and lower(kd[t], pr[t]))
            unit = " m/s^2" if b["a_max"] is not None else ""
            better.append(f"{b['a']}{unit}: {nb} of {len(pr)}")
            if nw:
                worse.append(f"{b['a']}{unit}: {nw}")
        lines.append("- **Periodic-riccati** starts from knockdown's dwell counts (planned with the limits) and "
                     "searches on the exact value of the flown schedule; trials in which it ends below knockdown's "
                     "exact value: " + "; ".join(better) + ". "
                     + ("It never ends above knockdown's exact value." if not worse else
                        "**It ends above knockdown's exact value in some trials** (" + "; ".join(worse)
                        + "): its exact value is that of its own schedule, padded to whole sampling periods."))
    lines.append(padding_text(base))
    return "\n".join(lines)


def padding_text(base: Run) -> str:
    """What periodic-riccati flies: the time-optimal trajectory below its plan padded to a whole number of
    sampling periods, and by how much (its diagnostics' unpadded cycle against the flown one)."""
    parts, pads = [], []
    for sweep, settings in base.sweep.items():
        pct_ = [100.0 * (e.cycle_time - e.cycle_time_unpadded) / e.cycle_time_unpadded
                for e in base.schedules(sweep, "periodic-riccati")
                if e.cycle_time is not None and e.cycle_time_unpadded]
        if pct_:
            pads += pct_
            unit = " m/s^2" if settings.get(KEY) is not None else ""
            parts.append(f"{a_label(settings)}{unit}: median {fixed(median(pct_), 1)} %, at most "
                         f"{fixed(max(pct_), 1)} %")
    if not pads:
        return "- **Periodic-riccati** records no unpadded cycle here."
    return ("- **What each schedule flies.** Constant, first-order and knockdown fly the time-optimal trajectory "
            "below their plans (`trajectory.limit`), unpadded. **Periodic-riccati** flies the time-optimal "
            "trajectory below its plan slowed outside the regions to a whole number of sampling periods (its "
            "diagnostics: `flown`, `cycle_time_unpadded`, `padding`), so that the exact worst case it searched "
            "on is the one flown; its lap is longer than the time-optimal one by (over trials) "
            + "; ".join(parts) + ".")


def figure(base: Run, then: Run, data: list[dict[str, Any]]) -> Figure:
    labels = _label_order(base)
    sweeps = list(base.sweep.items())
    x = np.arange(len(sweeps))

    def draw(path: Path) -> None:
        plt = pyplot()
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4.0))
        for lb in labels:
            run = _run_of(lb, base, then)
            y = [median(run.values(s, lb, "exact")) for s, _ in sweeps]
            c = [median(e.cycle_time for e in run.schedules(s, lb)) for s, _ in sweeps]
            st = style(lb, "knockdown" if lb == THEN else None)
            ax1.plot(x, y, **st)
            ax2.plot(x, c, **st)
        for ax in (ax1, ax2):
            ax.set_xticks(x, [a_label(s) for _, s in sweeps])
            ax.set_xlabel("acceleration limit a_max (m/s$^2$)")
        ax1.set_ylabel("median exact spectral radius (state units$^2$)")
        ax1.set_title("Median exact value (lower is better)")
        ax2.set_ylabel("median flown cycle time (s)")
        ax2.set_title("Median flown cycle time")
        handles, names = ax1.get_legend_handles_labels()
        fig.legend(handles, names, loc="lower center", ncol=len(labels), bbox_to_anchor=(0.5, -0.06), frameon=False)
        fig.tight_layout(rect=(0, 0.05, 1, 1))
        save(fig, path)

    return draw


def render(runs: dict[str, Run], meta: dict[str, Any]) -> tuple[str, dict[str, Figure]]:
    base, then = runs["spec"], runs["then-limited"]
    # the same seed and sweep, so the same scenarios trial by trial
    assert {(e.sweep, e.trial) for e in base.entries} == {(e.sweep, e.trial) for e in then.entries}
    spec = base.spec
    sc = spec["scenario"]
    data = bounds_data(base, then)
    ev = spec["evaluation"]
    n_pos = len(ev["initial_positions"])
    a_values = ", ".join(a_label(s) for s in base.sweep.values())
    text = f"""# Acceleration limits{reduced(meta['trials'])}

A vehicle with an acceleration limit a_max (m/s^2, `scenario.vehicle.a_max`: the largest change of speed
per second along the path, braking and accelerating alike) cannot jump from v_max to a dwell speed at the
edge of a sensing region. Every schedule is then flown as a trajectory: `sensorsched.trajectory.limit`
turns the planned piecewise-constant profile into the fastest motion that never exceeds the planned speed
and changes speed by at most a_max, so no region is crossed faster than planned and every planned sample
is still taken, but the cycle is longer (the braking ramps lie outside the regions); periodic-riccati then
pads that lap to a whole number of sampling periods (by how much: the last finding below). The evaluators
and the bounds use the flown trajectory.

Knockdown can plan in two ways (its `plan_limits` parameter):

- **with the limits** (`plan_limits: true`, the default): the greedy's cycle time (Eq. 18) includes the
  braking into and out of every dwell, (v_max - u_i)^2 / (a_max v_max) s for a point flown at u_i =
  |F_i| rate / d_i, so a dwell is only bought when it is worth its ramps;
- **planned then limited** (`plan_limits: false`): the greedy and the LP plan as without a limit, and the
  plan is then flown within a_max.

Either way the bound reported (`bound` in `trials.jsonl`) is recomputed for the flown trajectory's cycle
time; `bound_planned` is the bound of the plan's own (unlimited) cycle time.

The experiment is `specs/examples/acceleration.yaml`: the paper's nominal scenario ({sc['points']['count']}
points on the {sc['path']['perimeter']:g} m circle, V = {sc['sensor']['V']:g}, v_max = {sc['vehicle']['v_max']:g} m/s,
W_i ~ U[{sc['process']['low']:g}, {sc['process']['high']:g}], rate {sc['sensor']['rate']:g} Hz), a_max swept over
{a_values}, {plural(base.trials, 'trial')} per a_max (seed {spec['seed']}), beside a second run of the same
trials with knockdown planned then limited. {failures_text([base, then])}

{regenerate(PAGE, meta['command'], SOURCES)}

All values are the spectral radius of the steady-state covariance (the largest point variance here, W
diagonal), in the units of the state squared (W_i is in those units per second); lower is better.

## Values

Median over trials of the `exact` evaluator (the worst case over every sampling phase, one value per
trial); in brackets the median of the `simulate` (time-domain) values, one per trial and initial position
({n_pos} initial positions, the maximum over the last {ev['window']:g} s of a {ev['duration']:g} s run).

{values_table(base, then)}

![Median exact value and median flown cycle time of every scheduler against a_max](figures/{FIGURE})

## Knockdown's bounds: planned with the limits or planned then limited

Medians over trials. "Flown bound": the bound for the flown trajectory (what the schedule guarantees);
"plan's bound": the bound for the plan's own cycle time, before limiting (the same as the flown bound
without a limit). "with vs then": the median over trials of 100 (with - then) / then, %. Trials lower /
equal / higher: how often planning with the limits gives a lower, equal or higher flown bound than
planning then limiting.

{bounds_table(data)}

## Cycle times

Median over trials of the flown cycle time (s): the trajectory's with a limit, the plan's without one.
sum d_i: the median number of observations per cycle over all points, and in brackets the number of
trials in which every point gets only one (d_i = 1).

{cycle_table(base, then, data)}

## What the tables show

{findings(base, then, data)}

The spec's notes: {' '.join(notes(spec))}
"""
    return text, {FIGURE: figure(base, then, data)}


if __name__ == "__main__":
    sys.exit(main(__doc__ or "", PAGE, SOURCES, render, sys.argv[1:]))
