"""How far Greedy Knockdown is from the best schedule of its family, and both from the lower bound.

Regenerates the section "The greedy against its whole family" of docs/knockdown.md:

    python docs/scripts/knockdown_family.py               # about 10 minutes: run, write the data and the section
    python docs/scripts/knockdown_family.py --from-data   # render the section from the committed data
    python docs/scripts/knockdown_family.py --check       # with --from-data: exit 1 when the page differs
    python docs/scripts/knockdown_family.py --quick       # a few small problems, printed only (for tests)

**Family.** Knockdown's schedules are the robust LP (Eq. 19, ``sensorsched.lp.min_time_profile``, J = 200)
of a dwell vector d, with every d_i between 1 and the point's v_min capacity. For N <= 4 points the
script solves the LP of every dwell vector of that box, scores each by the exact evaluator (the worst
case over every sampling phase of the periodic steady state, for spectral radius, trace and log-det at
once), and compares the best of the family with the schedule ``knockdown`` plans for each objective (the
greedy's d, whose LP is one of the family). The problems are the paper's: N random points on the 500 m
circle (whole-set sampler), a 30 m x 17.32 m footprint aligned with travel, W_i ~ U[0, 1], V = 10,
v_max = 30 m/s, 1 Hz, with v_min = 3.75 m/s so that every region (30.2 m) holds at most 8 samples at
v_min: 8^N dwell vectors. Excess = 100 (v_knockdown - v_best) / v_best % (log-det: the change of the
geometric-mean variance, 100 (exp((v_knockdown - v_best) / N) - 1) %).

**Lower bound.** Both are compared with :func:`sensorsched.lower_bound` (no schedule within v_max does
better), and the tightness of the bound is measured where the report uses it: the median of value /
bound over knockdown's rows on ``specs/examples/knockdown.yaml`` (its 10 trials, 5 initial positions,
simulated as the spec says, and exactly).
"""

from __future__ import annotations

import argparse
import copy
import itertools
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

os.environ.setdefault("SENSORSCHED_PLUGINS", "builtin")

import sensorsched  # noqa: E402
from sensorsched._internal.resolve import resolve  # noqa: E402
from sensorsched._internal.spec import parse_spec  # noqa: E402
from sensorsched.evaluate.periodic import steady_state  # noqa: E402
from sensorsched.lowerbound import lower_bounds  # noqa: E402
from sensorsched.lp import min_time_profile  # noqa: E402
from sensorsched.profile import VelocityProfile  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "knockdown.md"
DATA = ROOT / "docs" / "scripts" / "data" / "knockdown-family.json"
BEGIN, END = "<!-- knockdown_family.py: begin -->", "<!-- knockdown_family.py: end -->"
OBJECTIVES = ("spectral-radius", "trace", "log-det")
SEGMENTS = 200
V_MIN = 3.75
COUNTS = {1: 10, 2: 10, 3: 10, 4: 10}
SEED = 2024
PROBLEM = {
    "name": "knockdown-family",
    "seed": SEED,
    "trials": 1,
    "scenario": {
        "path": {"type": "circle", "perimeter": 500.0},
        "footprint": {"type": "camera-rectangle", "along": 30.0, "across": 17.32},
        "points": {"count": 1, "sampler": "whole-set"},
        "process": {"type": "wiener", "low": 0.0, "high": 1.0},
        "sensor": {"rate": 1.0, "V": 10.0},
        "vehicle": {"v_min": V_MIN, "v_max": 30.0},
    },
    "schedulers": [{"type": "knockdown", "segments": SEGMENTS}],
    "objectives": list(OBJECTIVES),
    "evaluation": {"method": "exact"},
    "executor": "serial",
}


def problems(n: int, count: int) -> list[Any]:
    raw = copy.deepcopy(PROBLEM)
    raw["scenario"]["points"]["count"] = n
    raw["seed"], raw["trials"] = SEED + n, count
    world = resolve(parse_spec(raw, source="knockdown_family.py")).points[0]
    return [world.problem(t) for t in range(count)]


def excess(v: float, best: float, log: bool, n: int) -> float:
    return 100.0 * math.expm1((v - best) / n) if log else 100.0 * (v - best) / best


def one_problem(pr: Any) -> dict[str, Any]:
    """Knockdown's exact values, the family's best and the lower bound, per objective."""
    objs = [sensorsched.objective(o) for o in OBJECTIVES]
    kd = sensorsched.component("scheduler", "knockdown", segments=SEGMENTS)
    cap = kd.capacity(pr)  # type: ignore[attr-defined]
    best = np.full(len(objs), np.inf)
    arg: list[list[int] | None] = [None] * len(objs)
    for d in itertools.product(*[range(1, int(c) + 1) for c in cap]):
        alpha, _ = min_time_profile(pr, np.array(d, dtype=float) / pr.rate, SEGMENTS, "auto", "highs")
        vals = steady_state(pr, VelocityProfile(alpha, pr.length), objs).values
        for j, v in enumerate(vals):
            if v < best[j]:
                best[j], arg[j] = float(v), list(d)
    out: dict[str, Any] = {"N": pr.N, "capacity": [int(c) for c in cap], "objectives": {}}
    lbs = lower_bounds(pr, objs)
    for j, o in enumerate(objs):
        sched = kd.plan(pr, o)
        v = float(steady_state(pr, sched, objs).values[j])
        diag = sched.diagnostics
        out["objectives"][o.name] = {
            "knockdown": v, "dwell": [int(x) for x in sched.dwell], "best": float(best[j]), "best_dwell": arg[j],
            "lower_bound": lbs[j], "cycle_time": diag.get("cycle_time"), "cycle_time_eq18": diag.get("cycle_time_eq18")}
    return out


def tightness() -> dict[str, Any]:
    """Median value / bound of knockdown's rows on specs/examples/knockdown.yaml (simulated and exact)."""
    from sensorsched._internal.cli import main
    from sensorsched._internal.report import load_run
    from sensorsched._internal.report.gaps import add_gaps

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        rc = main(["run", str(ROOT / "specs/examples/knockdown.yaml"), "--out", str(out), "--executor", "serial",
                   "--no-progress", "-q", "--set", "evaluation.method=[simulate, exact]"])
        assert rc == 0
        rows, records = load_run(out)
    add_gaps(rows, records)
    res: dict[str, Any] = {}
    for label in ("knockdown", "constant"):
        for ev in ("simulate", "exact"):
            r = [row["value"] / row["lower_bound"] for row in rows
                 if row["scheduler"] == label and row["evaluator"] == ev and row.get("lower_bound")]
            res[f"{label}/{ev}"] = {"rows": len(r), "median": float(np.median(r)), "min": float(np.min(r)),
                                    "max": float(np.max(r))}
    return res


def render(data: dict[str, Any]) -> str:
    lines = [BEGIN, "", "Regenerate with `python docs/scripts/knockdown_family.py` (about 10 minutes; "
             "`--from-data` renders this section from `docs/scripts/data/knockdown-family.json`). "
             f"Problems: the paper's circle, 30 m x 17.32 m footprint, W_i ~ U[0, 1], V = 10, v_max = 30 m/s, "
             f"1 Hz, v_min = {V_MIN:g} m/s (at most 8 samples a region: 8^N dwell vectors, every one solved by "
             f"the robust LP with J = {SEGMENTS} and scored by the exact evaluator), seed {SEED} + N.", ""]
    lines += ["| N | objective | problems | greedy the best of its family | median excess | worst excess | "
              "best of family / lower bound (median) | knockdown / lower bound (median) |",
              "|---|---|---|---|---|---|---|---|"]
    log = {"spectral-radius": False, "trace": False, "log-det": True}
    for n in sorted({p["N"] for p in data["problems"]}):
        ps = [p for p in data["problems"] if p["N"] == n]
        for o in OBJECTIVES:
            ex, rb, rk = [], [], []
            for p in ps:
                e = p["objectives"][o]
                ex.append(excess(e["knockdown"], e["best"], log[o], n))
                if log[o]:  # ratios of geometric-mean variances
                    rb.append(math.exp((e["best"] - e["lower_bound"]) / n))
                    rk.append(math.exp((e["knockdown"] - e["lower_bound"]) / n))
                else:
                    rb.append(e["best"] / e["lower_bound"])
                    rk.append(e["knockdown"] / e["lower_bound"])
            hits = sum(1 for x in ex if x <= 1e-9)
            lines.append(f"| {n} | {o} | {len(ps)} | {hits} | {np.median(ex):.3g} % | {max(ex):.3g} % | "
                         f"{np.median(rb):.3f} | {np.median(rk):.3f} |")
    lines += ["", "Excess: 100 (v_knockdown - v_best) / v_best (log-det: the change of the geometric-mean "
              "variance); the lower-bound ratios of log-det are ratios of geometric-mean variances, "
              "exp((v - LB) / N).", ""]
    lines += findings(data) + [""]
    t = data["tightness"]
    lines += ["How tight the lower bound is on `specs/examples/knockdown.yaml` (10 trials; simulate: 5 initial "
              "positions each), value / lower bound:", "",
              "| schedule | evaluator | rows | median | min | max |", "|---|---|---|---|---|---|"]
    for key, s in t.items():
        label, ev = key.split("/")
        lines.append(f"| {label} | {ev} | {s['rows']} | {s['median']:.3f} | {s['min']:.3f} | {s['max']:.3f} |")
    lines += ["", END]
    return "\n".join(lines)


def findings(data: dict[str, Any]) -> list[str]:
    """What the cases where the greedy is not the best of its family have in common, from the data."""
    log = {"spectral-radius": False, "trace": False, "log-det": True}
    miss: dict[str, list[tuple[dict[str, Any], dict[str, Any]]]] = {o: [] for o in OBJECTIVES}
    total = {o: 0 for o in OBJECTIVES}
    for p in data["problems"]:
        for o in OBJECTIVES:
            e = p["objectives"][o]
            total[o] += 1
            if excess(e["knockdown"], e["best"], log[o], p["N"]) > 1e-9:
                miss[o].append((p, e))
    out = []
    sr = miss["spectral-radius"]
    if sr:
        capped = [(p, e) for p, e in sr if any(d == c for d, c in zip(e["dwell"], p["capacity"], strict=True))]
        pairs = [(e["cycle_time"], e["cycle_time_eq18"]) for _, e in capped
                 if e.get("cycle_time_eq18") is not None and e["cycle_time"] > e["cycle_time_eq18"] + 1e-9]
        longer = [a - b for a, b in pairs]
        period = sum(1 for a, b in pairs if math.ceil(a - 1e-9) > math.ceil(b - 1e-9))  # at 1 Hz
        one_less = sum(1 for _, e in sr if e["best_dwell"] is not None
                       and sum(a - b for a, b in zip(e["dwell"], e["best_dwell"], strict=True)) == 1
                       and all(a >= b for a, b in zip(e["dwell"], e["best_dwell"], strict=True)))
        text = (f"* **Spectral radius:** the greedy is the best of its family in {total['spectral-radius'] - len(sr)} "
                f"of {total['spectral-radius']} problems. In {len(capped)} of the {len(sr)} others some d_i is at "
                "its v_min capacity")
        if longer:
            text += (f"; in {len(longer)} the LP realises a cycle {min(longer):.2f} to {max(longer):.2f} s longer "
                     "than Eq. 18 (the dwell needs the segments that straddle the region's ends at v_min too, which "
                     f"slows the vehicle outside the region), and in {period} of these that costs a whole sampling "
                     "period")
        text += (f"; in {one_less} of them the best dwell vector is the greedy's with one observation less. The "
                 "greedy plans with Eq. 18 and does not re-plan for the realised cycle (\"What is left\", below).")
        out.append(text)
    for o in ("trace", "log-det"):
        m = miss[o]
        if not m:
            out.append(f"* **{o}:** the greedy is the best of its family in every problem.")
            continue
        longer_dwell = sum(1 for _, e in m if e["best_dwell"] is not None and max(e["best_dwell"]) > max(e["dwell"]))
        out.append(f"* **{o}:** the greedy is the best of its family in {total[o] - len(m)} of {total[o]} problems; "
                   f"in {longer_dwell} of the {len(m)} others the best dwell vector dwells longer on some point "
                   "than the greedy's. The greedy minimises the objective of the points' own worst-case "
                   "peaks (Lemma 3), which fall at different instants of the cycle; the exact evaluator takes the "
                   "objective of the covariance at each instant, which rewards one long dwell more.")
    return out


def write_section(text: str, check: bool) -> int:
    doc = DOC.read_text()
    if BEGIN not in doc or END not in doc:
        print(f"{DOC}: has no section markers {BEGIN} ... {END}", file=sys.stderr)
        return 1
    head, rest = doc.split(BEGIN, 1)
    tail = rest.split(END, 1)[1]
    new = head + text + tail
    if check:
        if new != doc:
            print(f"{DOC} is out of date: run python docs/scripts/knockdown_family.py --from-data", file=sys.stderr)
            return 1
        return 0
    DOC.write_text(new)
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--from-data", action="store_true", help="render from the committed data, run nothing")
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 when the page differs")
    ap.add_argument("--quick", action="store_true", help="two problems of 1 and 2 points, printed only")
    a = ap.parse_args()
    if a.quick:
        for n in (1, 2):
            for pr in problems(n, 2):
                r = one_problem(pr)
                for o, e in r["objectives"].items():
                    assert e["best"] <= e["knockdown"] and e["lower_bound"] <= e["best"], (n, o, e)
                    print(f"N={n} {o}: knockdown {e['knockdown']:.6g} best {e['best']:.6g} "
                          f"lower bound {e['lower_bound']:.6g}")
        return 0
    if a.from_data:
        data = json.loads(DATA.read_text())
    else:
        t0 = time.time()
        data = {"problems": [], "tightness": tightness()}
        for n, count in COUNTS.items():
            for pr in problems(n, count):
                data["problems"].append(one_problem(pr))
            print(f"N = {n}: done after {time.time() - t0:.0f} s", file=sys.stderr)
        if not a.check:
            DATA.write_text(json.dumps(data, indent=1) + "\n")
    return write_section(render(data), a.check)


if __name__ == "__main__":
    sys.exit(main())
