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
    if mine < other:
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
    rows, _ = load_run(directory)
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
           + (f"; not under {'; '.join(x for x in losses if x)}" if losses else "") + ". Without faults it gives up "
           f"{_fault_free_cost(table)} against knockdown's value, the price of its rule (it flies the knockdown "
           "plan and adds dwell only where the estimate in flight asks for it; see "
           "`plugins/sensorsched_closed_loop`). It carries no bound.", "",
           "## Margins", "", margin_sentence(table), "",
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


def _policy_best(table: Sequence[Mapping[str, Any]], fault: str) -> bool:
    cells = {t["scheduler"]: t["p95"] for t in table if t["fault"] == fault}
    return POLICY in cells and all(cells[POLICY] < v for k, v in cells.items() if k != POLICY)


def _loss(table: Sequence[Mapping[str, Any]], fault: str) -> str:
    cells = {t["scheduler"]: t["p95"] for t in table if t["fault"] == fault}
    if POLICY not in cells:
        return ""
    best = min((k for k in cells if k != POLICY), key=lambda k: cells[k])
    return f"{fault} (`{best}` {_num(cells[best])}, the policy {_num(cells[POLICY])})"


def _fault_free_cost(table: Sequence[Mapping[str, Any]]) -> str:
    cells = {t["scheduler"]: t for t in table if t["fault"] == NO_FAULT}
    if POLICY not in cells or "knockdown" not in cells:
        return "-"
    a, b = cells[POLICY]["mean"], cells["knockdown"]["mean"]
    return f"{100 * (a - b) / b:.1f} % on the mean ({_num(a)} against {_num(b)})"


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
