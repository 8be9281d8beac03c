"""Run specs/examples/turns.yaml and write docs/turns.md (turn caps and S-curves: values, bounds, cycle times).

usage: python docs/scripts/turns.py [--trials N] [--from-data] [--check] [--spot]

One run, the spec as it is: the paper's circle and a rectangle with corners, the lateral-acceleration limit
a_lat and the jerk limit j_max swept (a_max = 1 m/s^2). Every number of the page comes from its results
table and trial records, through the digest docs/scripts/data/turns.json (see _docgen.py for the options);
the flown speeds of the figure are sampled from the records' trajectories into the same digest.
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
    bound_tally,
    failures_text,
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

PAGE = "turns"
LAT, JERK = "vehicle.a_lat", "vehicle.j_max"
RECT = {"type": "polygon", "waypoints": [[0.0, 0.0], [200.0, 0.0], [200.0, 50.0], [0.0, 50.0]]}
SOURCES = [Source("spec", SPECS / "turns.yaml",
                  spot=('path={"type":"polygon","waypoints":[[0.0,0.0],[200.0,0.0],[200.0,50.0],[0.0,50.0]]},'
                        'vehicle.a_lat=2.0,vehicle.j_max=0.5',
                        'path={"type":"circle","perimeter":500.0},vehicle.a_lat=5.0,vehicle.j_max=None'))]
VALUES, SPEEDS = "turns-values.png", "turns-speeds.png"
#: the sweep points whose flown speeds (trial 0, knockdown) the second figure draws, as (path, a_lat, j_max)
PANELS = ("rectangle", "rounded rectangle", "circle")
SPEED_POINTS = [(p, a, j) for p in PANELS for a, j in ((None, None), (2.0, None), (2.0, 0.5))]
SPEED_SAMPLES = 1000


def path_name(settings: dict[str, Any]) -> str:
    p = settings["path"]
    if p["type"] == "circle":
        return "circle"
    return "rectangle" if p.get("turn_radius") is None else "rounded rectangle"


def lim(x: float | None) -> str:
    return "unlimited" if x is None else f"{x:g}"


def _point(run: Run, path: str, a_lat: float | None, j_max: float | None) -> str:
    return next(sw for sw, s in run.sweep.items()
                if path_name(s) == path and s.get(LAT) == a_lat and s.get(JERK) == j_max)


def flown_speeds(name: str, directory: Path) -> dict[str, Any]:
    """The flown speed of knockdown along the path in trial 0 of each of SPEED_POINTS (the digest's extra)."""
    from sensorsched.record import read_records
    from sensorsched.trajectory import Trajectory

    out: dict[str, Any] = {}
    for rec in read_records(directory):
        if rec.trial != 0:
            continue
        s = rec.schedule("knockdown", "spectral-radius")
        if s is None:
            continue
        motion = s.flown(rec.path_length)
        theta = np.linspace(0.0, rec.path_length, SPEED_SAMPLES, endpoint=False)
        if isinstance(motion, Trajectory):
            v = np.asarray(motion.speed_at(theta), dtype=float)
        else:
            seg = rec.path_length / len(s.alpha)
            v = 1.0 / np.asarray(s.alpha)[np.minimum((theta / seg).astype(int), len(s.alpha) - 1)]
        out[rec.sweep] = {"length": rec.path_length, "speed": v.tolist(), "cycle_time": s.cycle_time}
    return out


def values_table(run: Run) -> str:
    labels = run.labels()
    rows = []
    for sweep, s in run.sweep.items():
        cells = [path_name(s), lim(s.get(LAT)), lim(s.get(JERK))]
        for lb in labels:
            ex, si = run.values(sweep, lb, "exact"), run.values(sweep, lb, "simulate")
            inf = sum(1 for v in ex + si if not math.isfinite(v))
            failed = sum(1 for e in run.entries if e.sweep == sweep and e.label == lb and e.error)
            cell = f"{num(median(ex))} ({num(median(si))})" + (f", {inf} unbounded" if inf else "")
            cells.append(cell + (f", {failed} failed" if failed else ""))
        rows.append(cells)
    return table(["path", "a_lat (m/s^2)", "j_max (m/s^3)"] + labels, rows)


def cycle_table(run: Run) -> str:
    labels = run.labels()
    rows = []
    for sweep, s in run.sweep.items():
        cells = [path_name(s), lim(s.get(LAT)), lim(s.get(JERK))]
        cells += [num(median(e.cycle_time for e in run.schedules(sweep, lb))) for lb in labels]
        kd = run.schedules(sweep, "knockdown")
        cells.append(f"{median(sum(e.dwell or []) for e in kd):g}")
        rows.append(cells)
    return table(["path", "a_lat (m/s^2)", "j_max (m/s^3)"] + labels + ["knockdown's sum d_i"], rows)


def caps_table(run: Run) -> str:
    """The turn cap on the circle, sqrt(a_lat r), against the constant schedule's flown speed L / T."""
    sc = run.spec["scenario"]
    v_max, v_min = float(sc["vehicle"]["v_max"]), float(sc["vehicle"]["v_min"])
    rows = []
    for sweep, s in run.sweep.items():
        if s.get(JERK) is not None:
            continue
        a_lat = s.get(LAT)
        if path_name(s) == "circle":
            L = float(s["path"]["perimeter"])
            r = L / (2 * math.pi)
            cap = math.inf if a_lat is None else math.sqrt(a_lat * r)
            what = f"sqrt(a_lat r) = {num(cap)} m/s" if a_lat is not None else "none"
            flown = [L / e.cycle_time for e in run.schedules(sweep, "constant")]
            rows.append(["circle", lim(a_lat), what, num(min(cap, v_max)), num(median(flown)), num(min(flown)),
                         num(max(flown))])
        elif path_name(s) == "rectangle":
            what = f"v_min = {v_min:g} m/s at the 4 corners" if a_lat is not None else "none (turns on the spot)"
            L = 2 * (200.0 + 50.0)
            flown = [L / e.cycle_time for e in run.schedules(sweep, "constant")]
            rows.append(["rectangle", lim(a_lat), what, "-", num(median(flown)), num(min(flown)), num(max(flown))])
        else:
            r = float(s["path"]["turn_radius"])
            cap = math.inf if a_lat is None else math.sqrt(a_lat * r)
            what = f"sqrt(a_lat r) = {num(cap)} m/s on the 4 arcs" if a_lat is not None else "none"
            L = 2 * (200.0 + 50.0) - 8 * r + 2 * math.pi * r
            flown = [L / e.cycle_time for e in run.schedules(sweep, "constant")]
            rows.append(["rounded rectangle", lim(a_lat), what, "-", num(median(flown)), num(min(flown)),
                         num(max(flown))])
    return table(["path", "a_lat (m/s^2)", "turn cap", "constant's speed wanted (m/s)",
                  "constant's mean flown speed L / T, median (m/s)", "min", "max"], rows)


def _same(run: Run, label: str, a: str, b: str) -> bool:
    x = {e.trial: (e.exact, tuple(e.simulate)) for e in run.schedules(a, label)}
    y = {e.trial: (e.exact, tuple(e.simulate)) for e in run.schedules(b, label)}
    if x.keys() != y.keys():
        return False
    for t in x:
        va, vb = [x[t][0], *x[t][1]], [y[t][0], *y[t][1]]
        if len(va) != len(vb) or not all((p is None and q is None) or (p is not None and q is not None
                                                                        and math.isclose(p, q, rel_tol=1e-9))
                                         for p, q in zip(va, vb, strict=True)):
            return False
    return True


def findings(run: Run) -> str:
    lines = []
    t = bound_tally(run)
    above, n_sim, exact_above, n_ex, tight, worst = t.above, t.n_sim, t.exact_above, t.n_exact, t.tight, t.worst
    lines.append("- **Knockdown's bound holds on what is flown.** "
                 + (f"No time-domain value of knockdown is above its flown bound ({n_sim} values over every path "
                    "and limit)" if above == 0 else
                    f"**{above} of {n_sim} time-domain values are above the flown bound** (by up to "
                    f"{100 * worst:.2g} %)")
                 + (f", and no exact value is ({n_ex} trials; {tight} of them equal to the bound to 1e-9, the others "
                    "below it: a turn cap slows a region below its planned speed, so some sampling phases get an "
                    "observation more than the bound counts)." if exact_above == 0 else
                    f"; **{exact_above} of {n_ex} exact values are above it**."))
    circle = {s.get(LAT): sw for sw, s in run.sweep.items() if path_name(s) == "circle" and s.get(JERK) is None}
    sc = run.spec["scenario"]
    v_max = float(sc["vehicle"]["v_max"])
    r = float(next(s for s in run.sweep.values() if path_name(s) == "circle")["path"]["perimeter"]) / (2 * math.pi)
    need = v_max * v_max / r
    loose = [a for a in circle if a is not None and a >= need]
    if loose and None in circle:
        same = all(_same(run, lb, circle[a], circle[None]) for a in loose for lb in run.labels())
        lines.append(f"- **A turn cap above v_max changes nothing.** v_max = {v_max:g} m/s on the circle (r = "
                     f"{num(r)} m) needs v_max^2 / r = {num(need)} m/s^2; at a_lat = "
                     + ", ".join(f"{a:g}" for a in loose) + " m/s^2 every scheduler's values are "
                     + ("the same as without a_lat in every trial." if same else
                        "**not** all the same as without a_lat."))
    jerk_free = []
    for sweep, s in run.sweep.items():
        if path_name(s) == "circle" and s.get(JERK) is not None:
            base = _point(run, "circle", s.get(LAT), None)
            jerk_free.append(_same(run, "constant", sweep, base))
    if jerk_free:
        lines.append("- **A constant speed needs no jerk.** On the circle the constant schedule flies one speed all "
                     "the way round (the plan's, or the turn cap where it is lower), so j_max leaves its values "
                     + ("unchanged in every trial." if all(jerk_free) else "**changed in some trials**."))
    rnd = {a: _point(run, "rounded rectangle", a, None) for a in dict.fromkeys(s.get(LAT) for s in run.sweep.values())}
    same_rect = all(_same(run, lb, _point(run, "rectangle", a, None), _point(run, "rectangle", 2.0, None))
                    for a in rnd if a is not None for lb in run.labels())
    rounded = ", ".join(f"{num(median(run.values(sw, 'knockdown', 'exact')))} at a_lat = {lim(a)}"
                        for a, sw in rnd.items())
    lines.append("- **On sharp corners a_lat is all or nothing.** The rectangle's edges are straight, so a_lat only "
                 "adds the stop-and-turn at each corner, at v_min whatever a_lat: "
                 + ("every scheduler's values are the same at every a_lat set, in every trial. " if same_rect else
                    "**the values differ between the a_lat set**. ")
                 + "On the rounded rectangle the arcs cap the speed at sqrt(20 a_lat) (m/s), and knockdown's median "
                 f"exact value is {rounded}.")
    rect_free = _point(run, "rectangle", None, None)
    rect_cap = _point(run, "rectangle", 2.0, None)
    rect_jerk = _point(run, "rectangle", 2.0, 0.5)
    t0 = median(e.cycle_time for e in run.schedules(rect_free, "constant"))
    t1 = median(e.cycle_time for e in run.schedules(rect_cap, "constant"))
    t2 = median(e.cycle_time for e in run.schedules(rect_jerk, "constant"))
    k0 = median(run.values(rect_free, "knockdown", "exact"))
    k1 = median(run.values(rect_cap, "knockdown", "exact"))
    lines.append(f"- **Corners cost their stops.** On the rectangle the constant schedule's median cycle is "
                 f"{num(t0)} s without a_lat (it turns on the spot at speed), {num(t1)} s with a_lat = 2 m/s^2 "
                 f"(every corner a stop-and-turn at v_min = {float(sc['vehicle']['v_min']):g} m/s, braking into it and "
                 f"accelerating out of it at a_max = {float(sc['vehicle']['a_max']):g} m/s^2) and {num(t2)} s with "
                 f"j_max = 0.5 m/s^3 too; knockdown's median exact value goes from {num(k0)} to {num(k1)}.")
    better, above, pr_above = [], 0, 0
    for sweep, s in run.sweep.items():
        kd, co = run.per_trial(sweep, "knockdown"), run.per_trial(sweep, "constant")
        pr = run.per_trial(sweep, "periodic-riccati")
        n = sum(1 for t in kd if t in co and kd[t] < co[t] * (1 - 1e-9))
        above += sum(1 for t in kd if t in co and kd[t] > co[t] * (1 + 1e-9))
        pr_above += sum(1 for t in pr if t in co and t in kd and pr[t] > min(co[t], kd[t]) * (1 + 1e-9))
        better.append((f"{path_name(s)} {lim(s.get(LAT))} / {lim(s.get(JERK))}", n, len(kd)))
    worst_pt = min(better, key=lambda b: b[1] / max(b[2], 1))
    lines.append(f"- **Knockdown against constant speed.** Knockdown's exact value is below constant speed's in "
                 f"{sum(b[1] for b in better)} of {sum(b[2] for b in better)} (sweep point, trial) pairs; the fewest "
                 f"at {worst_pt[0]} ({worst_pt[1]} of {worst_pt[2]}). It is above it in {above} pairs: a single "
                 "vehicle's knockdown plan is the paper's method with the turns in its cycle-time model, and it "
                 "is not compared with constant speed (a team's is); periodic-riccati, which keeps the best of "
                 "its search, constant speed and knockdown as flown, is above the lower of the two in "
                 f"{pr_above} pairs.")
    return "\n".join(lines)


def values_figure(run: Run) -> Figure:
    labels = run.labels()
    lats = list(dict.fromkeys(s.get(LAT) for s in run.sweep.values()))

    def draw(path: Path) -> None:
        plt = pyplot()
        fig, axes = plt.subplots(1, 3, figsize=(13, 4.0), sharey=False)
        x = np.arange(len(lats))
        for ax, name in zip(axes, PANELS[::-1], strict=True):
            for lb in labels:
                y = [median(run.values(_point(run, name, a, None), lb, "exact")) for a in lats]
                ax.plot(x, y, **style(lb))
            for j, ls in ((2.0, (0, (4, 2))), (0.5, (0, (1, 1)))):
                y = [median(run.values(_point(run, name, a, j), "knockdown", "exact")) for a in lats]
                ax.plot(x, y, color="C2", linestyle=ls, marker="D", markersize=4, linewidth=1.4,
                        label=f"knockdown, j_max = {j:g} m/s$^3$")
            ax.set_xticks(x, [lim(a) for a in lats])
            ax.set_xlabel("lateral-acceleration limit a_lat (m/s$^2$)")
            ax.set_ylabel("median exact spectral radius (state units$^2$)")
            ax.set_title(f"The {name}" + {"circle": " (r = 79.6 m)", "rectangle": " (4 sharp corners)",
                                           "rounded rectangle": " (arcs of 20 m)"}[name])
        handles, names = axes[0].get_legend_handles_labels()
        fig.legend(handles, names, loc="lower center", ncol=3, bbox_to_anchor=(0.5, -0.12), frameon=False)
        fig.tight_layout(rect=(0, 0.08, 1, 1))
        save(fig, path)

    return draw


def speeds_figure(run: Run, extra: dict[str, Any]) -> Figure:
    def draw(path: Path) -> None:
        plt = pyplot()
        fig, axes = plt.subplots(3, 1, figsize=(10, 10.0))
        for ax, name in zip(axes, PANELS, strict=True):
            for p, a, j in SPEED_POINTS:
                if p != name:
                    continue
                d = extra[_point(run, p, a, j)]
                theta = np.linspace(0.0, d["length"], len(d["speed"]), endpoint=False)
                what = ("a_max only" if a is None else f"a_lat = {a:g} m/s$^2$") + (
                    "" if j is None else f", j_max = {j:g} m/s$^3$")
                ax.plot(theta, d["speed"], linewidth=1.3, label=f"{what} (T = {d['cycle_time']:.1f} s)")
            if name == "rectangle":
                for c in (0.0, 200.0, 250.0, 450.0):
                    ax.axvline(c, color="0.6", linewidth=0.8, linestyle=":")
            ax.set_xlabel("arc length theta (m)" + ("; dotted: the corners" if name == "rectangle" else ""))
            ax.set_ylabel("flown speed (m/s)")
            ax.set_title(f"Knockdown's flown speed on the {name}, trial 0 (a_max = 1 m/s$^2$)")
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=3, fontsize=8, frameon=False)
        fig.tight_layout()
        save(fig, path)

    return draw


def render(runs: dict[str, Run], meta: dict[str, Any]) -> tuple[str, dict[str, Figure]]:
    run = runs["spec"]
    spec = run.spec
    sc = spec["scenario"]
    ev = spec["evaluation"]
    extra = meta.get("extra", {}).get("spec", {})
    lats = ", ".join(lim(a) for a in dict.fromkeys(s.get(LAT) for s in run.sweep.values()))
    jerks = ", ".join(lim(j) for j in dict.fromkeys(s.get(JERK) for s in run.sweep.values()))
    text = f"""# Turns and jerk{reduced(meta['trials'])}

An acceleration limit a_max only limits speed changes along the path. Two more limits of a real vehicle
are flown:

- **Turns** (`scenario.vehicle.a_lat`, m/s^2): the lateral acceleration v^2 kappa on the path's curvature
  kappa may not exceed a_lat, so the speed is capped at sqrt(a_lat / kappa) wherever the path turns (every
  path plugin gives its curvature; `sensorsched.geometry.speed_caps` makes the caps, safe on every
  stretch). A sharp corner of a polygon or route is a stop-and-turn: the vehicle passes the vertex at
  v_min, braking into it and accelerating out of it (a `turn_radius` rounds the corners instead, and its
  arcs are capped). The caps are data of the problem: each vehicle's `speed_caps`, recorded in
  `trials.jsonl` as `speed_caps` [[start, end, cap], ...] (per vehicle in `vehicle_limits`).
- **Jerk** (`scenario.vehicle.j_max`, m/s^3, with a_max): the acceleration changes at most at j_max, so
  every speed change is an S-curve (jerk +-j_max, then a_max, then -+j_max). The record keeps such a
  trajectory as `scurve`: knots [[t, theta, v, a, jerk], ...] with the jerk constant from each knot to the
  next (theta(t) = theta_k + v_k tau + a_k tau^2 / 2 + jerk_k tau^3 / 6), which any implementation
  re-flies exactly, and the caps, a_max and j_max it was made below.

Every schedule is flown by one function, `sensorsched.flying.fly(plan, vehicle)`: the time-optimal
trajectory below the plan, v_max and the turn caps within a_max (`sensorsched.trajectory.limit_caps`),
its speed changes S-curves under j_max (`sensorsched.scurve.jerk_limit`, never faster than the a_max
trajectory anywhere), so no sensing region is crossed faster than planned. The jerk-limited trajectory is
provably feasible but not exactly time-optimal (it keeps zero acceleration at every plateau's end); how
far it is from a fine numerical optimum is measured by `benchmarks/scurve_optimum.py` (its docstring and
that of `sensorsched.scurve` give the figures). Knockdown plans with the turns and the S-curves in its
cycle-time model (`TurnCycle`), and every bound is recomputed for the flown trajectory.

The experiment is `specs/examples/turns.yaml`: the paper's nominal scenario ({sc['points']['count']} points,
V = {sc['sensor']['V']:g}, v_max = {sc['vehicle']['v_max']:g} m/s, a_max = {sc['vehicle']['a_max']:g} m/s^2,
W_i ~ U[{sc['process']['low']:g}, {sc['process']['high']:g}], rate {sc['sensor']['rate']:g} Hz) on the paper's
500 m circle, on a 200 m x 50 m rectangle (500 m, four sharp corners) and on the same rectangle with its
corners rounded by arcs of 20 m radius, a_lat swept over {lats} m/s^2 and
j_max over {jerks} m/s^3, {plural(run.trials, 'trial')} per sweep point (seed {spec['seed']}).
{failures_text([run])}

{regenerate(PAGE, meta['command'], SOURCES)}

All values are the spectral radius of the steady-state covariance (the largest point variance here, W
diagonal), in the units of the state squared; lower is better.

## The turn caps

On the circle the cap is one number, sqrt(a_lat r), and on the rounded rectangle's arcs too; the constant
schedule plans v_max and flies the cap where it is lower (braking into the arcs and the corners at a_max).
Its mean flown speed L / T over the trials:

{caps_table(run)}

## Values

Median over trials of the `exact` evaluator (the worst case over every sampling phase); in brackets the
median of the `simulate` values, one per trial and initial position ({len(ev['initial_positions'])} initial
positions, the maximum over the last {ev['window']:g} s of a {ev['duration']:g} s run).

{values_table(run)}

![Median exact value of every scheduler against a_lat on the three paths, and knockdown's under j_max](figures/{VALUES})

## Cycle times

Median over trials of the flown cycle time (s), and knockdown's median number of observations per cycle
over all points.

{cycle_table(run)}

![Knockdown's flown speed on the three paths in trial 0: a_max alone, with a_lat, with j_max too](figures/{SPEEDS})

## What the tables show

{findings(run)}

The spec's notes: {' '.join(notes(spec))}
"""
    return text, {VALUES: values_figure(run), SPEEDS: speeds_figure(run, extra)}


if __name__ == "__main__":
    sys.exit(main(__doc__ or "", PAGE, SOURCES, render, sys.argv[1:], extra=flown_speeds))
