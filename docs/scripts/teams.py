"""Run specs/examples/team.yaml, two-loops.yaml and field-team.yaml and write docs/teams.md (value against K,
coordination).

usage: python docs/scripts/teams.py [--trials N] [--from-data] [--check] [--spot]

Three runs: ``team`` (specs/examples/team.yaml: the paper's circle with 12 points, K = 1, 2, 3, 4 identical
vehicles, every scheduler), ``two-loops`` (specs/examples/two-loops.yaml: a circle and a rectangle that
share two points, one vehicle each) and ``field-team`` (specs/examples/field-team.yaml: a drone team's
experiment, digested on the trace it plans for). Every number of the page comes from the results tables and trial
records (through the digest docs/scripts/data/teams.json; see _docgen.py for the options). This page's
digest adds, per team schedule of knockdown and coordinated, what its record's diagnostics say it flew
(``plans``: the plan chosen or the baseline kept, the laps and their padding).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import _docgen
import numpy as np
from _docgen import (
    SPECS,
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

PAGE = "teams"
#: The diagnostics of a team schedule this page reports (knockdown's and coordinated's records).
PLAN_KEYS = ("chosen", "kept", "cycle_time", "cycle_time_fastest", "padding", "laps", "lock", "evaluations",
             "stopped")
KEY = "team.count"
#: how the distribution table names the rows of field-team.yaml
FIELD_ROWS = "field-team.yaml (trace)"
COORD = "coordinated"
SOURCES = [
    Source("team", SPECS / "team.yaml", spot=("team.count=2",)),
    Source("two-loops", SPECS / "two-loops.yaml", spot=("base",)),
    Source("field-team", SPECS / "field-team.yaml", spot=("team.count=2",), trial_info=False, objective="trace"),
]
FIG_K, FIG_LOOPS = "teams-value-against-k.png", "teams-two-loops.png"


def plans_digest(directory: Path) -> dict[str, Any]:
    """Per team schedule of knockdown and coordinated: the diagnostics of :data:`PLAN_KEYS`."""
    from sensorsched._internal.report import load_run

    _, records = load_run(directory)
    out = []
    for rec in records:
        alone = None
        for s in rec.schedules:
            if s.scheduler not in ("knockdown", COORD) or not s.vehicles or len(s.vehicles) < 2:
                continue
            d = s.diagnostics
            if s.scheduler == COORD and rec.path_lengths and len(set(rec.path_lengths)) > 1:
                alone = alone_values(rec.problem(), s.plan_objective, len(s.alpha))
            out.append({"sweep": rec.sweep, "trial": rec.trial, "label": s.scheduler,
                        **{k: d.get(k) for k in PLAN_KEYS}, "alone": alone if s.scheduler == COORD else None})
    return _docgen.columns(out)


#: The most observations per lap tried for each point only one vehicle sees (:func:`alone_values`).
ALONE_DWELL = 9


def alone_values(problem: Any, objective: str, segments: int) -> list[float] | None:
    """A lower bound on any team schedule of dwell counts, laps and starts, per vehicle: the least worst
    peak over the points only its path sees that the vehicle can reach, exhaustively over 0 (or what v_max
    gives) to :data:`ALONE_DWELL` observations of each such point, the other points at what v_max gives
    (more only lengthens the lap), on its fastest whole lap (a longer one only raises every peak). Those
    points' peaks depend on this vehicle's flight alone, so no schedule of the family has a lower value
    than the largest of these (within the range searched). For the spectral radius only (None otherwise)."""
    import itertools

    from sensorsched import api
    from sensorsched_coordinated.flights import Fleet
    from sensorsched_coordinated.worst_case import team_worst_case

    if objective != "spectral-radius":
        return None
    obj = api.objective(objective)
    fleet = Fleet(problem, segments, "auto", "highs")
    out = []
    for v in range(problem.team_size):
        seen = fleet.seen[v]
        own = [k for k, i in enumerate(seen) if sum(bool(problem.points[i].intervals_on(u))
                                                    for u in range(problem.team_size)) == 1]
        best = float("inf")
        ranges = [range(int(fleet.floors[v][k]), min(int(fleet.caps[v][k]), ALONE_DWELL) + 1) for k in own]
        for combo in itertools.product(*ranges):
            d = [int(x) for x in fleet.floors[v]]
            for k, x in zip(own, combo, strict=True):
                d[k] = x
            n = fleet.fastest(v, tuple(d))
            f = fleet.flight(v, tuple(d), n) if n is not None else None
            if f is None:
                continue
            peaks = team_worst_case(problem, [f.passes], [0.0], [obj]).point_peaks
            best = min(best, float(np.max(peaks[[int(seen[k]) for k in own]])))
        out.append(best if own else 0.0)
    return out


_digest_run = _docgen.digest_run


def digest_run(directory: Path, trial_info: bool = True, objective: str = _docgen.OBJECTIVE) -> dict[str, Any]:
    """_docgen's digest of a run and this page's ``plans``."""
    d = _digest_run(directory, trial_info, objective)
    d["plans"] = _docgen._round(plans_digest(directory))
    return d


@dataclass
class TeamRun(Run):
    """A run's digest with its ``plans`` (:func:`plans_digest`)."""

    plans: list[dict[str, Any]] = field(default_factory=list)

    @classmethod
    def from_digest(cls, name: str, d: Any) -> TeamRun:
        base = Run.from_digest(name, d)
        return cls(**vars(base), plans=_docgen.dicts(d["plans"]) if "plans" in d else [])

    def plan(self, sweep: str, trial: int, label: str) -> dict[str, Any] | None:
        return next((p for p in self.plans if (p["sweep"], p["trial"], p["label"]) == (sweep, trial, label)), None)


_docgen.digest_run = digest_run  # the runs of this page are digested with their plans
_docgen.Run = TeamRun  # type: ignore[misc]


def ks(run: Run) -> list[tuple[str, int]]:
    return [(sweep, int(settings[KEY])) for sweep, settings in run.sweep.items()]


# --- team.yaml ---------------------------------------------------------------------------------------------
def value_table(run: Run) -> str:
    labels = run.labels()
    rows = []
    for sweep, k in ks(run):
        cells = [str(k)]
        for lb in labels:
            ex, si = run.values(sweep, lb, "exact"), run.values(sweep, lb, "simulate")
            inf = sum(1 for v in ex + si if not math.isfinite(v))
            cells.append(f"{num(median(ex))} ({num(median(si))})" + (f", {inf} unbounded" if inf else ""))
        rows.append(cells)
    return table(["K"] + labels, rows)


def marginal(run: Run, label: str) -> list[tuple[int, float, float]]:
    """Per added vehicle (K-1 -> K): the median over trials of the change of the exact value and of the
    change in % of the value with K - 1 vehicles."""
    out = []
    points = ks(run)
    for (s0, _), (s1, k1) in zip(points, points[1:], strict=False):
        a, b = run.per_trial(s0, label), run.per_trial(s1, label)
        common = [t for t in a if t in b]
        out.append((k1, median(b[t] - a[t] for t in common), median(pct(b[t], a[t]) for t in common)))
    return out


def marginal_table(run: Run) -> str:
    labels = run.labels()
    per = {lb: marginal(run, lb) for lb in labels}
    rows = []
    for i, (_, k) in enumerate(ks(run)[1:]):
        rows.append([f"{k - 1} -> {k}"] + [f"{fixed(per[lb][i][1], 2, True)} ({fixed(per[lb][i][2], 1, True)} %)"
                                          for lb in labels])
    ratio = []
    points = ks(run)
    (s1, k1), (sk, kk) = points[0], points[-1]
    for lb in labels:
        a, b = run.per_trial(s1, lb), run.per_trial(sk, lb)
        ratio.append(num(median(b[t] / a[t] for t in a if t in b), 3))
    rows.append([f"value with K = {kk} / value with K = {k1}"] + ratio)
    return table(["vehicles"] + labels, rows)


def coordination_team(run: Run) -> dict[str, Any]:
    """On team.yaml: coordinated against the best of the others and against team knockdown, per K."""
    out = []
    others = [lb for lb in run.labels() if lb != COORD]
    for sweep, k in ks(run):
        c = run.per_trial(sweep, COORD)
        per = {lb: run.per_trial(sweep, lb) for lb in others}
        best = {t: min(per[lb][t] for lb in others if t in per[lb]) for t in c}
        which = {t: min((lb for lb in others if t in per[lb]), key=lambda lb, t=t: per[lb][t]) for t in c}
        kd = per.get("knockdown", {})
        pr = per.get("periodic-riccati", {})
        out.append({
            "k": k, "n": len(c),
            "beats_best": sum(1 for t in c if lower(c[t], best[t])),
            "loses_best": sum(1 for t in c if lower(best[t], c[t])),
            "loses_kd": sum(1 for t in c if t in kd and lower(kd[t], c[t])),
            "beats_pr": sum(1 for t in c if t in pr and lower(c[t], pr[t])),
            "loses_pr": sum(1 for t in c if t in pr and lower(pr[t], c[t])),
            "beats_kd": sum(1 for t in c if t in kd and lower(c[t], kd[t])),
            "vs_kd": median(pct(c[t], kd[t]) for t in c if t in kd),
            "vs_pr": median(pct(c[t], pr[t]) for t in c if t in pr),
            "best_label": max(set(which.values()), key=list(which.values()).count) if which else "-",
            "vs_best": median(pct(c[t], best[t]) for t in c),
        })
    return {"per_k": out}


def coordination_table(co: dict[str, Any]) -> str:
    rows = [[str(r["k"]), fixed(r["vs_kd"], 2, True), f"{r['beats_kd']} / {r['n'] - r['beats_kd'] - r['loses_kd']} "
             f"/ {r['loses_kd']}", fixed(r["vs_pr"], 2, True), fixed(r["vs_best"], 2, True), r["best_label"]]
            for r in co["per_k"]]
    return table(["K", "coordinated vs knockdown (%)", "trials below / equal / above knockdown",
                  "coordinated vs periodic-riccati (%)", "coordinated vs the best other (%)",
                  "the best other most often"], rows)


def team_bounds(run: Run) -> str:
    """Team knockdown's bound against both evaluators."""
    t = bound_tally(run)
    above, n_sim, off, n_ex, worst = t.above, t.n_sim, t.n_exact - t.tight, t.n_exact, t.worst
    sim = ("no time-domain value of team knockdown is above its bound" if above == 0 else
           f"**{above} of {n_sim} time-domain values of team knockdown are above its bound** (by up to "
           f"{100 * worst:.2g} %)")
    ex = (f"the exact evaluator's worst case equals the bound to 1e-9 in all {n_ex} trials" if off == 0 else
          f"**the exact evaluator's worst case differs from the bound in {off} of {n_ex} trials**")
    return f"Over every K, {sim} ({n_sim} values), and {ex}."


def stale_bounds(run: Run) -> str:
    """Whether the recorded bounds of single-vehicle plans flown by a team are the team's exact worst case."""
    out, exact_everywhere = [], True
    for lb in run.labels():
        if lb in ("knockdown", COORD):
            continue
        ratios = []
        for sweep, k in ks(run):
            if k == 1:
                continue
            for e in run.schedules(sweep, lb):
                if e.bound is not None and e.exact is not None:
                    ratios.append(e.bound / e.exact)
        if ratios:
            exact_everywhere &= all(math.isclose(r, 1.0, rel_tol=1e-9) for r in ratios)
            out.append(f"{lb}'s recorded bound is {num(median(ratios), 3)} times its exact value (median over "
                       f"K > 1 and {plural(len(ratios), 'trial')})")
    if not out:
        return ""
    if exact_everywhere:
        return ("- **Bounds of single-vehicle plans flown by a team** are the team's own: " + "; ".join(out)
                + ", equal to 1e-9 in every trial. The recorded bound is the exact worst case over the team's "
                "common sampling phase (`sensorsched.evaluate.bound_team`), not that of one vehicle flying the "
                "plan alone, which the schedule's diagnostics keep as `one_vehicle_bounds`.")
    return ("- **Bounds of single-vehicle plans flown by a team.** " + "; ".join(out) + ": the bound recorded "
            "is not the team's exact worst case.")


def team_findings(run: Run, co: dict[str, Any]) -> str:
    lines = []
    labels = run.labels()
    pts = ks(run)
    mono = [lb for lb in labels if all(lower(median(run.values(s1, lb, "exact")), median(run.values(s0, lb, "exact")))
                                       for (s0, _), (s1, _) in zip(pts, pts[1:], strict=False))]
    m = {lb: marginal(run, lb) for lb in labels}
    shrinking = [lb for lb in labels if all(abs(m[lb][i][1]) > abs(m[lb][i + 1][1]) for i in range(len(m[lb]) - 1))]
    lines.append(f"- **Every added vehicle lowers the value** for {', '.join(mono) or 'no scheduler'}"
                 + ("" if len(mono) == len(labels) else
                    f" (not for {', '.join(lb for lb in labels if lb not in mono)})")
                 + "; the gain of each added vehicle "
                 + ("shrinks with K for every scheduler" if len(shrinking) == len(labels) else
                    f"shrinks with K for {', '.join(shrinking) or 'no scheduler'}")
                 + f" (table above: {pts[0][1]} -> {pts[1][1]} gains most).")
    last = pts[-1]
    best_k = min(labels, key=lambda lb: median(run.values(last[0], lb, "exact")))
    lines.append(f"- **Best with K = {last[1]}: {best_k}** (median exact value "
                 f"{num(median(run.values(last[0], best_k, 'exact')))}).")
    multi = [r for r in co["per_k"] if r["k"] > 1]
    lost = sum(r["loses_kd"] for r in multi)
    n = sum(r["n"] for r in multi)
    won = sum(r["beats_kd"] for r in multi)
    verdict = ("is never above team knockdown" if lost == 0 else
               f"**is above team knockdown in {plural(lost, 'trial')}**, which its fallbacks should exclude")
    lines.append(f"- **Coordinated {verdict}** (K > 1, {plural(n, 'trial')}): below it in {won}, equal in "
                 f"{n - won - lost}; median " + ", ".join(f"{fixed(r['vs_kd'], 2, True)} % at K = {r['k']}"
                                                          for r in multi)
                 + ". On one path with identical vehicles team knockdown's plan (the greedy for the pass period "
                 "T / K, its bound tight) is a warm start and a fallback of coordinated's search, which "
                 + ("found no lower exact value from it here." if won == 0 else
                    f"found a lower exact value in {plural(won, 'trial')}."))
    lines.append("- " + team_bounds(run))
    s = stale_bounds(run)
    if s:
        lines.append(s)
    if "first-order" in labels and "constant" in labels:
        fo = all(math.isclose(a, b, rel_tol=1e-9) for sweep in run.sweep
                 for a, b in zip(run.values(sweep, "first-order", "exact"), run.values(sweep, "constant", "exact"),
                                 strict=True))
        sc = run.spec["scenario"]
        crossing = float(sc["vehicle"]["v_max"]) / float(sc["sensor"]["rate"])
        shortest = min(min(t.regions) for t in run.trial_info)
        lines.append(("- First-order has the same exact value as constant speed in every trial" if fo else
                      "- First-order differs from constant speed in some trials")
                     + f"; the shortest sensing region of any trial is {num(shortest)} m, "
                     + ("at least" if shortest >= crossing else "less than") + f" v_max / rate = {num(crossing)} m.")
    return "\n".join(lines)


# --- two-loops.yaml ----------------------------------------------------------------------------------------
def loops_data(run: Run) -> dict[str, Any]:
    sweep = next(iter(run.sweep))
    c = run.per_trial(sweep, COORD)
    ind = [lb for lb in run.labels() if lb != COORD]
    per = {lb: run.per_trial(sweep, lb) for lb in ind}
    trials = []
    for t in sorted(c):
        vals = {lb: per[lb][t] for lb in ind if t in per[lb]}
        best = min(vals, key=lambda lb: vals[lb])
        trials.append({"trial": t, "values": vals, "best": best, "coordinated": c[t],
                       "win": -pct(c[t], vals[best])})
    return {"sweep": sweep, "trials": trials, "labels": ind}


def loops_table(run: Run, d: dict[str, Any]) -> str:
    rows = []
    for r in d["trials"]:
        rows.append([str(r["trial"])] + [num(r["values"][lb]) for lb in d["labels"]]
                    + [num(r["coordinated"]), r["best"], fixed(r["win"], 2)])
    return table(["trial"] + [f"{lb} (independent)" for lb in d["labels"]]
                 + [COORD, "best independent", "coordination wins (%)"], rows)


def loops_cycles(run: Run, d: dict[str, Any]) -> str:
    labels = run.labels()
    per = {lb: {e.trial: e for e in run.schedules(d["sweep"], lb)} for lb in labels}
    rows = []
    for r in d["trials"]:
        cells = [str(r["trial"])]
        for lb in labels:
            e = per[lb].get(r["trial"])
            vc = (e.vehicle_cycles or []) if e else []
            cells.append(" / ".join(num(c) for c in vc) + (f" ({num(e.exact_cycle)})" if e else ""))
        rows.append(cells)
    return table(["trial"] + labels, rows)


def loops_findings(run: Run, d: dict[str, Any]) -> str:
    sweep = d["sweep"]
    wins = [r["win"] for r in d["trials"]]
    n = len(wins)
    won = [r for r in d["trials"] if lower(r["coordinated"], r["values"][r["best"]])]
    lost = [r for r in d["trials"] if lower(r["values"][r["best"]], r["coordinated"])]
    info = run.info(sweep, d["trials"][0]["trial"]) if d["trials"] else None
    shared = sum(1 for s in info.seen_by if len(s) > 1) if info else 0
    best_counts = {lb: sum(1 for r in d["trials"] if r["best"] == lb) for lb in d["labels"]}
    best_txt = ", ".join(f"{lb} in {c}" for lb, c in best_counts.items() if c)
    if won:
        head = (f"Coordination wins in {len(won)} of {plural(n, 'trial')}" + (
            f" ({fixed(won[0]['win'], 1)} % in trial {won[0]['trial']})" if len(won) == 1 else
            f" ({fixed(min(r['win'] for r in won), 1)} % to {fixed(max(r['win'] for r in won), 1)} %)"))
    else:
        head = f"Coordination wins in none of the {plural(n, 'trial')}"
    lines = [f"- **{head}** over the best of the single-vehicle schedulers flown independently (best: {best_txt}); "
             f"median over all trials {fixed(median(wins), 1)} %, mean {fixed(float(np.mean(wins)), 1)} %; equal in "
             f"{n - len(won) - len(lost)}, higher in {len(lost)}."]
    if lost:
        lines.append("- **Coordinated is above the best independent plan in "
                     + ", ".join(f"trial {r['trial']}" for r in lost)
                     + "**, which its design (never worse than splitting the work) should exclude.")
    kept = [t for t in sorted({e.trial for e in run.schedules(sweep, COORD)})
            if (run.plan(sweep, t, COORD) or {}).get("kept")]  # type: ignore[attr-defined]
    own = [t for t in sorted({e.trial for e in run.schedules(sweep, COORD)}) if t not in kept]
    co = {e.trial: e for e in run.schedules(sweep, COORD)}
    locks = {t: ":".join(str(r) for r in (run.plan(sweep, t, COORD) or {}).get("lock") or []) or "free"  # type: ignore[attr-defined]
             for t in own}
    lines.append(f"- Coordinated flies its own search's schedule in {plural(len(own), 'trial')}"
                 + (" (" + ", ".join(f"trial {t}: laps "
                                     + " / ".join(num(c) for c in co[t].vehicle_cycles or [])
                                     + f" s, locked {locks[t]}" for t in own) + ")" if own else "")
                 + f" and keeps a fallback in {plural(len(kept), 'trial')}"
                 + (" (" + ", ".join(f"trial {t}: {(run.plan(sweep, t, COORD) or {}).get('kept')}"  # type: ignore[attr-defined]
                                     for t in kept) + ")" if kept else "") + ".")
    bounded = []
    for t in sorted(co):
        alone = (run.plan(sweep, t, COORD) or {}).get("alone")  # type: ignore[attr-defined]
        if alone and co[t].exact is not None and math.isclose(co[t].exact, max(alone), rel_tol=1e-9):
            bounded.append(t)
    if bounded:
        kd_of = {e.trial: e.exact for e in run.schedules(sweep, "knockdown")}
        tied = [t for t in bounded if kd_of.get(t) is not None and not lower(co[t].exact, kd_of[t])]
        lines.append(f"- **Coordinated reaches a lower bound of every team schedule** in "
                     f"{plural(len(bounded), 'trial')} (trial{'s' if len(bounded) > 1 else ''} "
                     f"{', '.join(map(str, bounded))}): its value equals the lowest worst peak one vehicle can "
                     "reach alone on the points only its path sees, found exhaustively over 0 to "
                     f"{ALONE_DWELL} observations of each of them (its other points at what v_max gives them; a "
                     "longer lap or more observations elsewhere only raise those peaks). Those peaks depend on "
                     "that vehicle alone, so no choice of dwell counts, laps and starts of the team is lower."
                     + (f" In {', '.join(f'trial {t}' for t in tied)} that bound is knockdown's own value (the worst "
                        "point is seen from one path only): no coordination can help there." if tied else ""))
    differ = [lb for lb in d["labels"] if any(e.vehicle_cycles and not math.isclose(min(e.vehicle_cycles),
                                                                                    max(e.vehicle_cycles), rel_tol=1e-9)
                                              for e in run.schedules(sweep, lb))]
    lines.append(f"- {plural(shared, 'point')} of the scenario {'is' if shared == 1 else 'are'} seen from both "
                 "paths. " + (f"Planned independently ({', '.join(differ)}), the two vehicles' cycles differ, so the "
                              "relative phase of their passes over the shared points changes from cycle to cycle "
                              "and the team repeats only after a common multiple of the two padded cycles (the "
                              "period in brackets above)." if differ else
                              "Planned independently, the two vehicles' cycles are equal."))
    return "\n".join(lines)


# --- what the team schedulers fly, and coordination against knockdown ------------------------------------
def _team_plans(run: TeamRun, label: str) -> list[tuple[int, dict[str, Any]]]:
    """(K, plan) of every team schedule of ``label`` (K > 1)."""
    out = []
    for sweep, k in ks(run) if KEY in run.spec.get("sweep", {}) else [(next(iter(run.sweep)), 0)]:
        for t in range(run.trials):
            pl = run.plan(sweep, t, label)
            if pl is not None:
                out.append((k, pl))
    return out


def knockdown_padding(run: TeamRun) -> dict[str, Any]:
    """Team knockdown's own plans: the padding of the lap to K whole pass periods over the time-optimal
    lap (%), per K; and how many plans kept a baseline."""
    per: dict[int, list[float]] = {}
    kept: dict[str, int] = {}
    n = 0
    for k, pl in _team_plans(run, "knockdown"):
        n += 1
        if pl.get("kept"):
            kept[pl["kept"]] = kept.get(pl["kept"], 0) + 1
        elif pl.get("cycle_time_fastest"):
            per.setdefault(k, []).append(pct(pl["cycle_time"], pl["cycle_time_fastest"]))
    return {"per_k": {k: (median(v), max(v)) for k, v in sorted(per.items())}, "kept": kept, "n": n,
            "all": [x for v in per.values() for x in v]}


def coordinated_flown(run: TeamRun) -> dict[str, Any]:
    """Coordinated's team plans: how many are its own search's, which baselines it kept, and how far its
    laps are above the fastest whole lap of their dwell counts (samples, and % of that lap)."""
    own, kept, padded, worst, locks = 0, {}, 0, 0.0, {}
    n = 0
    for _, pl in _team_plans(run, COORD):
        n += 1
        if pl.get("kept"):
            kept[pl["kept"]] = kept.get(pl["kept"], 0) + 1
            continue
        own += 1
        pad, laps = pl.get("padding") or [], pl.get("laps") or []
        if any(x > 0 for x in pad):
            padded += 1
            worst = max(worst, max(100.0 * x / (lap - x) for x, lap in zip(pad, laps, strict=True)))
        lock = ":".join(str(r) for r in pl.get("lock") or []) or "free"
        locks[lock] = locks.get(lock, 0) + 1
    return {"n": n, "own": own, "kept": kept, "padded": padded, "worst": worst, "locks": locks}


def _kept_text(kept: dict[str, int]) -> str:
    return ", ".join(f"{name} in {c}" for name, c in sorted(kept.items())) or "none"


def flown_text(team: TeamRun, loops: TeamRun) -> str:
    kp = knockdown_padding(team)
    per = "; ".join(f"K = {k}: median {fixed(m, 1)} %, at most {fixed(x, 1)} %" for k, (m, x) in kp["per_k"].items())
    ct, cl = coordinated_flown(team), coordinated_flown(loops)
    lk = knockdown_padding(loops)
    lines = [
        "- **Single-vehicle schedulers** (constant, first-order, periodic-riccati, and knockdown's own plans on "
        "different paths) fly each vehicle's plan as the fastest trajectory within its limits below it, unpadded: "
        "a lap is whatever the plan takes, and where it is not a whole number of sampling periods the team is not "
        "periodic; the exact evaluator pads every lap on the stretches outside every region to the next whole "
        "sampling period (less than one sampling period a lap) and reports the worst case of that team.",
        f"- **Team knockdown** flies its plan's time-optimal trajectory slowed outside every region to a lap of K "
        f"whole pass periods, K ceil(T_f rate / K) / rate for the time-optimal lap T_f: a padding of less than K "
        f"sampling periods a lap, here ({per}) of the time-optimal lap, over the {plural(len(kp['all']), 'plan')} it "
        f"kept of its own. It kept a baseline instead in {plural(sum(kp['kept'].values()), 'team plan')} of "
        f"{kp['n']} on team.yaml ({_kept_text(kp['kept'])}) and in {sum(lk['kept'].values())} of {lk['n']} on "
        f"two-loops.yaml ({_kept_text(lk['kept'])}); a kept baseline flies its laps padded to whole sampling "
        "periods, the laps the exact evaluator evaluates.",
        f"- **Coordinated** flies laps of whole sampling periods: the fastest lap of its dwell counts rounded up "
        f"to the next sampling period, or a longer one where its search found that better. Its own search's "
        f"schedule in {ct['own']} of {ct['n']} team plans on team.yaml and {cl['own']} of {cl['n']} on "
        f"two-loops.yaml; it kept a baseline in the others (team.yaml: {_kept_text(ct['kept'])}; two-loops.yaml: "
        f"{_kept_text(cl['kept'])}), its laps padded to whole sampling periods. Of its own schedules "
        f"{ct['padded'] + cl['padded']} fly a lap longer than the fastest whole one"
        + (f" (by at most {fixed(max(ct['worst'], cl['worst']), 1)} % of it)" if ct["padded"] + cl["padded"] else "")
        + ".",
    ]
    return "\n".join(lines)


def distribution(pairs: list[tuple[float, float]]) -> dict[str, Any]:
    """Coordinated (a) against knockdown (b) over trials: below / equal / above (1e-9 relative) and the
    gain 100 (b - a) / b, median over all trials and over the wins."""
    wins = [-pct(a, b) for a, b in pairs if lower(a, b)]
    return {"n": len(pairs), "below": len(wins), "above": sum(1 for a, b in pairs if lower(b, a)),
            "median": median(-pct(a, b) for a, b in pairs), "median_win": median(wins) if wins else None,
            "best": max(wins) if wins else None}


def distribution_rows(team: TeamRun, loops: TeamRun, field_run: TeamRun) -> list[tuple[str, dict[str, Any]]]:
    rows = []
    for name, run in (("team.yaml", team), (FIELD_ROWS, field_run)):
        for sweep, k in ks(run):
            if k == 1:
                continue
            c, kd = run.per_trial(sweep, COORD), run.per_trial(sweep, "knockdown")
            rows.append((f"{name}, K = {k}", distribution([(c[t], kd[t]) for t in c if t in kd])))
    sweep = next(iter(loops.sweep))
    c, kd = loops.per_trial(sweep, COORD), loops.per_trial(sweep, "knockdown")
    rows.append(("two-loops.yaml", distribution([(c[t], kd[t]) for t in c if t in kd])))
    return rows


def field_text(rows: list[tuple[str, dict[str, Any]]]) -> str:
    """What the field-team rows of the distribution table say: where coordinated is below knockdown, and why
    it is not at K = 1 (a single vehicle: coordinated flies knockdown's plan or constant speed)."""
    mine = [r for name, r in rows if name.startswith(FIELD_ROWS)]
    below, total = sum(r["below"] for r in mine), sum(r["n"] for r in mine)
    return (f"With K > 1 coordinated is strictly below team knockdown in {below} of {total} trials; with one "
            "drone there is nothing to coordinate (coordinated flies knockdown's plan, or constant speed where "
            "that is lower), so K = 1 is left out of the table.")


def distribution_table(rows: list[tuple[str, dict[str, Any]]]) -> str:
    return table(["experiment", "trials", "coordinated below / equal / above knockdown",
                  "median gain (%)", "median gain where below (%)", "largest gain (%)"],
                 [[name, str(r["n"]), f"{r['below']} / {r['n'] - r['below'] - r['above']} / {r['above']}",
                   fixed(r["median"], 2), fixed(r["median_win"], 2) if r["median_win"] is not None else "-",
                   fixed(r["best"], 2) if r["best"] is not None else "-"] for name, r in rows])


# --- figures -------------------------------------------------------------------------------------------------
def fig_k(run: Run) -> Figure:
    def draw(path: Path) -> None:
        plt = pyplot()
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4.0))
        pts = ks(run)
        x = np.array([k for _, k in pts], dtype=float)
        labels = run.labels()
        for i, lb in enumerate(labels):
            off = (i - (len(labels) - 1) / 2) * 0.06
            vals = [np.asarray(list(run.per_trial(s, lb).values()), dtype=float) for s, _ in pts]
            med = np.array([np.median(v) for v in vals])
            lo = med - np.array([np.percentile(v, 25) for v in vals])
            hi = np.array([np.percentile(v, 75) for v in vals]) - med
            st = style(lb)
            ax1.errorbar(x + off, med, yerr=[lo, hi], capsize=3, **st)
            ratio = []
            for s, _ in pts:
                c, v = run.per_trial(s, "constant"), run.per_trial(s, lb)
                ratio.append(median(v[t] / c[t] for t in v if t in c))
            ax2.plot(x, ratio, **st)
        ax1.set_ylabel("exact spectral radius (state units$^2$)")
        ax1.set_title("Median and interquartile range over trials")
        ax2.set_ylabel("median of value / constant speed's value (1)")
        ax2.set_title("Relative to constant speed with the same K")
        for ax in (ax1, ax2):
            ax.set_xticks(x)
            ax.set_xlabel("vehicles in the team K")
        ax1.legend(loc="upper right")
        fig.tight_layout()
        save(fig, path)

    return draw


def fig_loops(run: Run, d: dict[str, Any]) -> Figure:
    def draw(path: Path) -> None:
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        trials = d["trials"]
        labels = d["labels"] + [COORD]
        x = np.arange(len(trials))
        for i, lb in enumerate(labels):
            y = [r["coordinated"] if lb == COORD else r["values"][lb] for r in trials]
            st = style(lb)
            ax.plot(x + (i - (len(labels) - 1) / 2) * 0.12, y, linestyle="none", marker=st["marker"],
                    color=st["color"], markersize=8, markerfacecolor=st.get("markerfacecolor", st["color"]),
                    label=lb if lb == COORD else f"{lb} (independent)")
        ax.set_xticks(x, [str(r["trial"]) for r in trials])
        ax.set_xlabel("trial")
        ax.set_ylabel("exact spectral radius (state units$^2$)")
        lo = min(min(r["coordinated"], *r["values"].values()) for r in trials)
        hi = max(max(r["coordinated"], *r["values"].values()) for r in trials)
        ax.set_ylim(lo - 0.1 * (hi - lo), hi + 0.45 * (hi - lo))
        ax.set_title("two-loops.yaml: every trial (lower is better)")
        ax.legend(loc="upper left", ncol=2, fontsize=8)
        save(fig, path)

    return draw


def render(runs: dict[str, Run], meta: dict[str, Any]) -> tuple[str, dict[str, Figure]]:
    team, loops, field_run = runs["team"], runs["two-loops"], runs["field-team"]
    assert isinstance(team, TeamRun) and isinstance(loops, TeamRun) and isinstance(field_run, TeamRun)
    sc = team.spec["scenario"]
    co = coordination_team(team)
    d = loops_data(loops)
    vs_knockdown = distribution_rows(team, loops, field_run)
    ev = team.spec["evaluation"]
    k_values = ", ".join(str(k) for _, k in ks(team))
    text = f"""# Teams{reduced(meta['trials'])}

A team is several vehicles with one sampling clock (every vehicle samples at t_k = k / rate) and one
estimate: at each sample every vehicle's observations update the one shared Kalman filter
(`scenario.team: {{count: K}}` for K identical vehicles on the scenario's path, `scenario.vehicles` for
vehicles with their own paths and limits; see the user guide). The schedulers plan a team in three ways:

- a single-vehicle scheduler (constant, first-order, periodic-riccati) plans for one vehicle and, on a
  shared path, the team flies that plan with starts spaced by equal travel time, T / K apart; on different
  paths each vehicle is planned on the points its own path sees and flown independently. The bound such a
  plan claims is one vehicle's; the team records its own instead, the exact worst case over the team's
  common sampling phase, or none where the exact evaluator cannot give it (a cycle that is not a whole
  number of sampling periods, where the team's runs are not periodic);
- team knockdown plans K identical, evenly spaced vehicles itself: each point is seen K times per cycle,
  with gaps T / K, so the greedy and its tight bound carry over with the pass period T / K (on different
  paths, one knockdown plan per vehicle); it then compares its plan with constant speed and its
  single-vehicle plan flown by the team, on the exact objective, and keeps the lowest;
- coordinated searches every vehicle's dwell counts, laps (whole sampling periods, locked at a ratio or
  free) and starts together against the team's exact objective: a local search from every single-vehicle
  plan (knockdown's, team knockdown's, constant speed) that stops at a local optimum or after
  `max_evaluations` candidates, and it keeps the lowest of its result and those plans.

Three experiments: `specs/examples/team.yaml` (the paper's {sc['path']['perimeter']:g} m circle with
{sc['points']['count']} random points, V = {sc['sensor']['V']:g}, W_i ~ U[{sc['process']['low']:g},
{sc['process']['high']:g}], v_max = {sc['vehicle']['v_max']:g} m/s; K = {k_values};
{plural(team.trials, 'trial')} per K, seed {team.spec['seed']}) and `specs/examples/two-loops.yaml` (a circle and a
rectangle that cross, one vehicle each, {len(loops.trial_info[0].W) if loops.trial_info else 0} points;
{plural(loops.trials, 'trial')}, seed {loops.spec['seed']}), and `specs/examples/field-team.yaml` (a drone
team's experiment: K = {", ".join(str(k) for _, k in ks(field_run))}; {plural(field_run.trials, 'trial')} per K, seed
{field_run.spec['seed']}). {failures_text([team, loops, field_run])}

{regenerate(PAGE, meta['command'], SOURCES)}

All values are the spectral radius of the steady-state covariance (the largest point variance, W
diagonal), in the units of the state squared; lower is better. "Exact" is the team's worst case over
the common sampling phase (the relative starts are the schedule's); "simulate" the maximum over the last
{ev['window']:g} s of a {ev['duration']:g} s time-domain run
({plural(len(ev['initial_positions']), 'initial position')}). A run from theta0 puts the lead vehicle at
theta0 and every other vehicle where the plan puts it relative to the lead in time (`evaluation.team_start:
formation`, the default), so each run is the plan at one sampling phase and stays within the exact worst
case; `team_start: arc-offset` (vehicle v at theta0 + start_v, how teams started before the key) mis-times
the team wherever the speed varies, and its runs may exceed the plan's bound.

## What each scheduler flies

{flown_text(team, loops)}

## Coordinated against knockdown

Per experiment, over trials: how often coordinated's exact value is below, equal to (within 1e-9) or
above knockdown's (team knockdown on team.yaml; knockdown's plans per vehicle on two-loops.yaml), and
the gain 100 (knockdown - coordinated) / knockdown, %.

{distribution_table(vs_knockdown)}

On field-team.yaml (a lawnmower route read from GeoJSON with its ground sensors, drones with a_max,
Ornstein-Uhlenbeck points; every scheduler plans for the trace, and the table compares the exact
trace, fault-free) team knockdown is the greedy for the pass period T / K on one route and coordinated's
search starts from it. {field_text(vs_knockdown)}

## Value against K (team.yaml)

Median over trials of the exact value; in brackets the median of the time-domain values.

{value_table(team)}

![Median exact spectral radius against the number of vehicles, per scheduler](figures/{FIG_K})

### What each added vehicle buys

Median over trials of the change of the exact value when the K-th vehicle is added (in brackets, in % of
the value with K - 1 vehicles; negative is a gain), and the median ratio of the value with the largest
team to the value with one vehicle.

{marginal_table(team)}

### Coordinated against the team plans of the others

Median over trials of 100 (coordinated - other) / other, %, per K.

{coordination_table(co)}

### What the team tables show

{team_findings(team, co)}

## Coordination on two different paths (two-loops.yaml)

Exact values per trial: each single-vehicle scheduler plans each vehicle on the points its own path sees
and the vehicles fly independently; coordinated plans them together. "Coordination wins": 100 (best
independent - coordinated) / best independent, %.

{loops_table(loops, d)}

![Exact value per trial of the independent plans and of coordinated on two-loops.yaml](figures/{FIG_LOOPS})

Per trial, each vehicle's flown cycle time (s; vehicle 0 on the circle / vehicle 1 on the rectangle) and
in brackets the period (s) over which the exact evaluator takes the team's worst case (a common multiple
of the padded cycles).

{loops_cycles(loops, d)}

{loops_findings(loops, d)}

The specs' notes: {' '.join(dict.fromkeys(notes(team.spec) + notes(loops.spec)))}
"""
    return text, {FIG_K: fig_k(team), FIG_LOOPS: fig_loops(loops, d)}


if __name__ == "__main__":
    sys.exit(main(__doc__ or "", PAGE, SOURCES, render, sys.argv[1:]))
