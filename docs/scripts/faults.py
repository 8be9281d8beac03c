"""docs/faults.md: every schedule of specs/examples/faults.yaml under each fault model, and whether the
closed-loop policy beats the fixed schedules in the tail.

    python docs/scripts/faults.py                 # runs the spec into out/docs/faults (about a minute)
    python docs/scripts/faults.py --trials 1 --repeats 2 --out /tmp/f --doc /tmp/faults.md   # a quick look

An interrupted run resumes; a finished one is only re-read. Every number of the page is computed here
from the run's results.csv (the report's fault table: mean of the finite values, 95th percentile, share
of runs above the bound), and every comparison in the prose is computed, so the page stays true when it
is regenerated. The page names the spec digest it was made from (tests/test_faults_doc.py checks it is
the digest of the committed spec).
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "specs" / "examples" / "faults.yaml"
os.environ.setdefault("SENSORSCHED_PLUGINS", "builtin")

from sensorsched._internal.cli import main as cli  # noqa: E402  (after the plugin selection above)
from sensorsched._internal.report import load_run  # noqa: E402
from sensorsched._internal.report.faults import NO_FAULT, fault_axes, fault_figures, fault_table  # noqa: E402

POLICY = "threshold-policy"
#: the two faults the issue asks about: the policy against every fixed schedule on the 95th percentile
TAIL_FAULTS = ("dropout p=0.2", "gust 10%")


def _num(x: Any, digits: int = 2) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    return f"{x:.{digits}f}"


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.0f} %"


def run(out: Path, trials: int | None, repeats: int | None) -> Path:
    args = ["run", str(SPEC), "--out", str(out), "--no-progress", "--quiet"]
    if trials:
        args += ["--trials", str(trials)]
    if repeats:
        args += ["--set", f"evaluation.repeats={repeats}"]
    code = cli(args)
    if code != 0:
        raise SystemExit(f"faults.py: the run of {SPEC.name} failed (exit {code})")
    return out


def tail_verdict(table: Sequence[Mapping[str, Any]], fault: str) -> str:
    """One sentence: does the policy's 95th percentile under ``fault`` beat every fixed schedule's?"""
    cells = {t["scheduler"]: t for t in table if t["fault"] == fault}
    if POLICY not in cells:
        return f"- **{fault}**: the run has no `{POLICY}` rows under this fault."
    mine = cells[POLICY]["p95"]
    fixed = {k: t["p95"] for k, t in cells.items() if k != POLICY}
    best = min(fixed, key=lambda k: fixed[k])
    other = fixed[best]
    if _shown(mine) < _shown(other):  # as the tables show them: a tie at their precision is no win
        return (f"- **{fault}**: yes. The policy's 95th percentile is {_num(mine)}, against {_num(other)} for the "
                f"best fixed schedule (`{best}`): {100 * (other - mine) / other:.0f} % lower; the worst fixed "
                f"schedule (`{max(fixed, key=lambda k: fixed[k])}`) has {_num(max(fixed.values()))}.")
    return (f"- **{fault}**: no. The policy's 95th percentile is {_num(mine)}, the best fixed schedule's "
            f"(`{best}`) {_num(other)}: {100 * (mine - other) / other:.0f} % higher.")


def margin_sentence(table: Sequence[Mapping[str, Any]]) -> str:
    """What knockdown's margin of one sample per pass costs (its bound) and buys (fewer runs above it)."""
    cells = {(t["scheduler"], t["fault"]): t for t in table}
    k0, k1 = cells.get(("knockdown", NO_FAULT)), cells.get(("knockdown-m1", NO_FAULT))
    if not (k0 and k1):
        return ""
    lines = [f"Knockdown's margin of one sample per pass raises its bound from {_num(k0['bound'])} to "
             f"{_num(k1['bound'])} ({100 * (k1['bound'] - k0['bound']) / k0['bound']:.0f} %, mean over the trials); "
             "the share of runs above the bound becomes:", "",
             "| fault | knockdown | knockdown-m1 |", "|---|---|---|"]
    for f in dict.fromkeys(t["fault"] for t in table):
        a, b = cells.get(("knockdown", f)), cells.get(("knockdown-m1", f))
        if a and b:
            lines.append(f"| {f} | {_pct(a['above_bound'])} | {_pct(b['above_bound'])} |")
    return "\n".join(lines)


def page(directory: Path, figure: str, *, reduced: str) -> str:
    rows, records = load_run(directory)
    plans = nominal_plans(records)
    import yaml

    resolved = yaml.safe_load((directory / "spec.resolved.yaml").read_text())
    spec_json, digest = resolved["spec"], resolved["digest"]
    table = fault_table(rows)
    axes = fault_axes(spec_json)
    ev = spec_json["evaluation"]
    trials = len({(r["sweep"], r["trial"]) for r in rows})
    schedulers = list(dict.fromkeys(t["scheduler"] for t in table))
    faults = list(dict.fromkeys(t["fault"] for t in table))
    md = ["# Faults and feedback", "",
          f"Generated by `python docs/scripts/faults.py` from `specs/examples/faults.yaml` (spec digest "
          f"`{digest}`{reduced}): the paper's nominal scenario, {trials} trials, every schedule flown in the "
          f"time domain ({ev['duration']:g} s, steady-state window the last {ev['window']:g} s) under each "
          f"fault model {ev['repeats']} times, every draw seeded from the trial (all schedules of a trial meet "
          "the same lost frames and gusts). The value is the spectral radius of the error covariance, the "
          "maximum over the window's pre-update instants, as everywhere in the project. Every faulty row is "
          "re-computed by `sensorsched verify` from the lost instants and realised trajectories stored in "
          "`trials.jsonl`.", "",
          "Per fault: **mean** of the finite values over trials and draws, **p95** the 95th percentile (the "
          "smallest value at least 95 % of the runs do not exceed), **above bound** the share of runs whose "
          "value exceeds the schedule's bound (knockdown, knockdown-m1 and periodic-riccati carry one; each "
          "assumes the plan is flown: no lost sample for knockdown and periodic-riccati, at most one per "
          "pass for knockdown-m1, the planned speed for all three), **unbounded** runs that left a point "
          "unobserved in the window. `none` is the fault-free evaluation.", "",
          "## Does the closed-loop policy beat every fixed schedule in the tail?", ""]
    md += [tail_verdict(table, f) for f in TAIL_FAULTS]
    wins = [f for f in faults if f != NO_FAULT and _policy_best(table, f)]
    losses = [_loss(table, f) for f in faults if f != NO_FAULT and f not in wins]
    md += ["", f"Over all {len(faults) - 1} fault models the policy has the lowest 95th percentile under "
           f"{len(wins)}: {', '.join(wins) if wins else 'none'}"
           + (f"; not under {'; '.join(x for x in losses if x)}" if losses else "") + ". It carries no bound "
           "(see `plugins/sensorsched_closed_loop`).", ""]
    md += plan_section(against_plan(rows, plans), plans)
    md += ["", "## Margins", "", margin_sentence(table), "",
           f"![{figure}](figures/{figure})", "",
           "The figure: mean (filled markers) and 95th percentile (open markers) per schedule against the fault "
           "level (dropout: the share of samples lost; outages and speed errors as categories), and below, "
           "the share of runs above the bound of the schedules that have one.", "",
           "## Per fault model", ""]
    for f in faults:
        level = axes.get(f)
        head = f"### {f}"
        if level is not None and not math.isnan(level.level):
            head += f" ({level.level_name}: {level.level:g})"
        md += [head, "", "| schedule | runs | mean | p95 | bound | above bound | unbounded |",
               "|---|---|---|---|---|---|---|"]
        for s in schedulers:
            t = next((t for t in table if t["scheduler"] == s and t["fault"] == f), None)
            if t is not None:
                md.append(f"| {s} | {t['runs']} | {_num(t['mean'])} | {_num(t['p95'])} | {_num(t['bound'])} | "
                          f"{_pct(t['above_bound'])} | {t['unbounded']} |")
        md.append("")
    return "\n".join(md).rstrip() + "\n"


def _shown(x: float) -> float:
    """``x`` at the precision the tables show (two decimals)."""
    return round(x, 2) if math.isfinite(x) else x


def _policy_best(table: Sequence[Mapping[str, Any]], fault: str) -> bool:
    cells = {t["scheduler"]: t["p95"] for t in table if t["fault"] == fault}
    return POLICY in cells and all(_shown(cells[POLICY]) < _shown(v) for k, v in cells.items() if k != POLICY)


def _loss(table: Sequence[Mapping[str, Any]], fault: str) -> str:
    cells = {t["scheduler"]: t["p95"] for t in table if t["fault"] == fault}
    if POLICY not in cells:
        return ""
    best = min((k for k in cells if k != POLICY), key=lambda k: cells[k])
    return f"{fault} (`{best}` {_num(cells[best])}, the policy {_num(cells[POLICY])})"


def nominal_plans(records: Sequence[Any]) -> dict[tuple[str, int], str]:
    """The fixed schedule each trial's policy flies as its plan (the ``nominal`` of its diagnostics)."""
    out = {}
    for rec in records:
        for s in rec.schedules:
            if s.scheduler == POLICY and s.diagnostics.get("nominal"):
                out[(rec.sweep, int(rec.trial))] = str(s.diagnostics["nominal"])
    return out


def against_plan(rows: Sequence[Mapping[str, Any]], plans: Mapping[tuple[str, int], str]) -> list[dict[str, Any]]:
    """Per fault: the policy's runs against the same runs (trial, fault, draw, initial position) of the fixed
    schedule it flies as its plan: both means, both 95th percentiles, the share of runs the policy is
    lower, equal (1e-9) or higher, and the largest relative difference."""
    key = lambda r: (r["sweep"], int(r["trial"]), r["fault"] or NO_FAULT, r.get("repeat"), r["initial_position"])  # noqa: E731
    mine = {key(r): float(r["value"]) for r in rows if r["scheduler"] == POLICY and r.get("value") is not None}
    theirs = {key(r): float(r["value"]) for r in rows if r.get("value") is not None
              and plans.get((r["sweep"], int(r["trial"]))) == r["scheduler"]}
    out = []
    for fault in dict.fromkeys(k[2] for k in mine):
        ks = [k for k in mine if k[2] == fault and k in theirs]
        a = [mine[k] for k in ks]
        b = [theirs[k] for k in ks]
        if not ks:
            continue
        fa = [x for x in a if math.isfinite(x)]
        fb = [x for x in b if math.isfinite(x)]
        rel = [abs(x - y) / abs(y) for x, y in zip(a, b, strict=True) if math.isfinite(x) and math.isfinite(y) and y]
        lower = sum(1 for x, y in zip(a, b, strict=True) if x < y * (1 - 1e-9))
        higher = sum(1 for x, y in zip(a, b, strict=True) if x > y * (1 + 1e-9))
        out.append({"fault": fault, "runs": len(ks), "mean": sum(fa) / len(fa) if fa else math.nan,
                    "plan_mean": sum(fb) / len(fb) if fb else math.nan, "p95": _p95(a), "plan_p95": _p95(b),
                    "lower": lower, "higher": higher, "equal": len(ks) - lower - higher,
                    "max_rel": max(rel) if rel else math.nan})
    return out


def _p95(values: Sequence[float]) -> float:
    v = sorted(values)
    return v[max(math.ceil(0.95 * len(v)) - 1, 0)] if v else math.nan


def plan_section(cmp: Sequence[Mapping[str, Any]], plans: Mapping[tuple[str, int], str]) -> list[str]:
    """The policy against its own plan: the sentence without faults, and the table per fault."""
    names = sorted(set(plans.values()))
    which = (f"`{names[0]}` in every trial" if len(names) == 1 else
             ", ".join(f"`{n}` in {sum(1 for v in plans.values() if v == n)}" for n in names) + " trials")
    free = [c for c in cmp if c["fault"] == NO_FAULT]
    lines = ["## The closed loop against its own plan", "",
             f"The policy's plan is the better of constant speed and knockdown on the exact worst case ({which}); "
             "the policy tracks it in time and adds dwell only where samples were lost. Each of its runs is "
             "compared with the same run (trial, fault draw, initial position) of that plan flown open loop."]
    if free:
        c = free[0]
        same = c["higher"] == 0 and c["lower"] == 0
        lines.append("")
        lines.append(f"Without faults it {'equals' if same else 'does not equal'} its plan: mean {_num(c['mean'], 4)} "
                     f"against {_num(c['plan_mean'], 4)}, largest relative difference of a run "
                     f"{c['max_rel']:.1e} ({c['runs']} runs)." if math.isfinite(c["max_rel"]) else "")
    lines += ["", "| fault | runs | policy mean | plan mean | policy p95 | plan p95 | runs lower / equal / higher |",
              "|---|---|---|---|---|---|---|"]
    for c in cmp:
        lines.append(f"| {c['fault']} | {c['runs']} | {_num(c['mean'])} | {_num(c['plan_mean'])} | {_num(c['p95'])} | "
                     f"{_num(c['plan_p95'])} | {c['lower']} / {c['equal']} / {c['higher']} |")
    idle = [c["fault"] for c in cmp if c["fault"] != NO_FAULT and c["equal"] == c["runs"]]
    faulty = [c for c in cmp if c["fault"] != NO_FAULT and c["fault"] not in idle]
    better = [c["fault"] for c in faulty if c["mean"] < c["plan_mean"] and c["p95"] <= c["plan_p95"]]
    worse = [c["fault"] for c in faulty if c["fault"] not in better]
    if idle:
        lines += ["", f"Under {', '.join(idle)} nothing goes wrong and every run equals its plan's."]
    lines += ["", f"Under {len(better)} of the {len(faulty)} other fault models the policy "
              "has both the lower mean and a 95th percentile no higher than its plan's"
              + (f": {', '.join(better)}" if better else "")
              + (f"; not under {', '.join(worse)}." if worse else ".")]
    return lines


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "out/docs/faults"))
    ap.add_argument("--doc", default=str(ROOT / "docs/faults.md"))
    ap.add_argument("--trials", type=int, help="reduce the spec to N trials (the page says so)")
    ap.add_argument("--repeats", type=int, help="reduce the Monte-Carlo draws per fault (the page says so)")
    a = ap.parse_args(argv)
    out = run(Path(a.out), a.trials, a.repeats)
    doc = Path(a.doc)
    figures = doc.parent / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    rows, _ = load_run(out)
    import yaml

    spec_json = yaml.safe_load((out / "spec.resolved.yaml").read_text())["spec"]
    drawn = fault_figures(fault_table(rows), fault_axes(spec_json), out)
    png = next(p for p in drawn if p.suffix == ".png" and p.stem == "faults-spectral-radius")
    shutil.copyfile(png, figures / png.name)
    reduced = "".join([f", reduced to {a.trials} trial(s)" if a.trials else "",
                       f", {a.repeats} draw(s) per fault" if a.repeats else ""])
    doc.write_text(page(out, png.name, reduced=reduced))
    print(f"wrote {doc} and {figures / png.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
