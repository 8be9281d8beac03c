"""Run the paper's experiments under both readings and write docs/paper-reproduction.md.

usage: python docs/scripts/paper_reproduction.py [--out out/paper] [--trials N] [--doc docs/paper-reproduction.md]

Each spec of specs/paper/ (the corrected model) and specs/paper/published/ (the authors' published
conventions) runs into OUT/corrected/NAME and OUT/published/NAME (an interrupted run resumes; a finished
one is only re-exported), then every headline figure is computed from the results tables alone and
written next to the paper's number. With --trials N the runs are reduced (and the doc says so).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

import sensorsched
from sensorsched._internal.report import load_run, normalise, reference_label, robustness

ROOT = Path(__file__).resolve().parents[2]
NAMES = ["fig4c-points", "fig4c-noise", "fig4c-speed", "fig4b-timeseries", "robustness", "table1"]
READINGS = {"corrected": ROOT / "specs/paper", "published": ROOT / "specs/paper/published"}


def run_all(out: Path, trials: int | None) -> dict[str, dict[str, tuple[list, list]]]:
    data: dict[str, dict[str, tuple[list, list]]] = {}
    for reading, folder in READINGS.items():
        data[reading] = {}
        for name in NAMES:
            spec = sensorsched.load_spec(folder / f"{name}.yaml", trials=trials)
            d = out / reading / name
            sensorsched.run(spec, out=d, progress=False, source=str(folder / f"{name}.yaml"))
            rows, records = load_run(d)
            normalise(rows, records, reference_label(records))
            data[reading][name] = (rows, records)
            print(f"{reading}/{name}: {len(records)} trials", file=sys.stderr)
    return data


def _fig4c(data: dict[str, tuple[list, list]]) -> list[dict]:
    """Normalised spectral radius rows of the three Fig. 4(c) sweeps (one initial position)."""
    return [r for n in ("fig4c-points", "fig4c-noise", "fig4c-speed") for r in data[n][0]
            if r["objective"] == "spectral-radius" and r.get("normalised") is not None]


def _finite(v):
    a = np.asarray(v, dtype=float)
    return a[np.isfinite(a)]


def headline(data: dict[str, tuple[list, list]]) -> dict[str, str]:
    rows = _fig4c(data)
    out: dict[str, str] = {}
    kd = [r["normalised"] for r in rows if r["scheduler"] == "knockdown"]
    fo = [r["normalised"] for r in rows if r["scheduler"] == "first-order"]
    kdf = _finite(kd)
    out["kd_above"] = f"{int(np.sum(kdf > 1e-7))} of {len(kd)} runs above (max {kdf.max():+.3g} %)"
    out["kd_mean"] = f"{kdf.mean():+.2f} % (range {kdf.min():+.2f} to {kdf.max():+.2f})"
    fof = _finite(fo)
    per = defaultdict(list)
    for r in rows:
        if r["scheduler"] == "first-order":
            per[(r["sweep"])].append(r["normalised"])
    means = {k: float(np.mean(_finite(v))) for k, v in per.items() if _finite(v).size}
    best = min(means, key=means.get)
    worst = max(means, key=means.get)
    unb = len(fo) - fof.size
    out["fo_mean"] = (f"{fof.mean():+.2f} % on average; per configuration {means[best]:+.2f} % ({best}) to "
                      f"{means[worst]:+.2f} % ({worst})" + (f"; {unb} unbounded runs not averaged" if unb else ""))
    cper = defaultdict(list)
    for r in rows:
        if r["scheduler"] == "constant":
            cper[r["sweep"]].append(r["normalised"])
    def one(k: str, v: list) -> str:
        f = _finite(v)
        return f"{k}: {np.mean(f):+.1f} %" + (f" ({len(v) - f.size} unbounded)" if len(v) > f.size else "")

    out["constant"] = "; ".join(one(k, v) for k, v in cper.items())
    # nominal bound: the N = 6, V = 10, v_max = 30 point of the points sweep
    recs = [r for r in data["fig4c-points"][1] if r["sweep"] == "points.count=6"]
    b = np.array([s["bound"] for r in recs for s in r["schedules"] if s["plugin"] == "knockdown"], dtype=float)
    out["nominal_bound"] = f"{b.mean():.1f} (range {b.min():.1f} to {b.max():.1f}; {b.size} trials)"
    rob = {r["scheduler"]: r for r in robustness(data["robustness"][0])}
    for key in ("mean_range", "worst_range", "share_over_1"):
        kdv = rob.get("knockdown", {}).get(key, math.nan)
        fov = rob.get("first-order", {}).get(key, math.nan)
        out[f"rob_{key}"] = f"{kdv:.2f} vs {fov:.2f}"
    t1 = defaultdict(list)
    for r in data["table1"][0]:
        if r["objective"] == "spectral-radius":
            t1[r["scheduler"]].append((r["initial_position"], r["value"]))
    out["table1"] = "; ".join(
        f"{k}: " + " ".join(f"{v:.1f}" for _, v in sorted(vals)) + f" ({len({round(v, 6) for _, v in vals})} distinct)"
        for k, vals in t1.items())
    return out


PAPER = {
    "kd_above": "never above the bound",
    "kd_mean": "-4.0 % (range -15.1 to 0.0)",
    "fo_mean": "+6.0 % on average; -3.0 % (N = 6, V = 10, v_max = 10) to +13.0 % (N = 2)",
    "constant": "poor except at v_max = 10 m/s",
    "nominal_bound": "23.6 (range 13.4 to 52.5; 100 trials)",
    "rob_mean_range": "0.07 vs 0.39",
    "rob_worst_range": "2.5 vs 7.1",
    "rob_share_over_1": "0.8 vs 8.8",
    "table1": "first-order: 22.9 23.9 23.9 22.9 22.9 (2 distinct); proposed: 22.3 x 5 (1 distinct)",
}
LABELS = {
    "kd_above": "Knockdown above its own bound (Fig. 4(c) runs)",
    "kd_mean": "Knockdown, normalised (Eq. 21), all Fig. 4(c) runs",
    "fo_mean": "First-order, normalised",
    "constant": "Constant speed, normalised mean per configuration",
    "nominal_bound": "Knockdown bound, nominal N = 6, V = 10, v_max = 30",
    "rob_mean_range": "Robustness: average range across 10 initial positions, knockdown vs first-order (%)",
    "rob_worst_range": "Robustness: worst range (%)",
    "rob_share_over_1": "Robustness: share of trials with a range over 1 % (%)",
    "table1": "Table I: max eigenvalue at initial positions 0, 6, 12, 18, 24 m (trial 0)",
}


def per_config(data: dict[str, tuple[list, list]]) -> str:
    rows = _fig4c(data)
    groups = defaultdict(list)
    for r in rows:
        groups[(r["sweep"], r["scheduler"])].append(r["normalised"])
    scheds = list(dict.fromkeys(r["scheduler"] for r in rows))
    sweeps = list(dict.fromkeys(r["sweep"] for r in rows))
    lines = ["| sweep point | " + " | ".join(f"{s} median (IQR)" for s in scheds) + " |",
             "|---|" + "---|" * len(scheds)]
    for sw in sweeps:
        cells = []
        for s in scheds:
            v = _finite(groups[(sw, s)])
            n_inf = len(groups[(sw, s)]) - v.size
            if v.size:
                q1, m, q3 = np.percentile(v, [25, 50, 75])
                cells.append(f"{m:+.2f} ({q1:+.2f}, {q3:+.2f})" + (f", {n_inf} unbounded" if n_inf else ""))
            else:
                cells.append(f"all {n_inf} unbounded")
        lines.append(f"| {sw} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


# One convention switched at a time, on the nominal configuration of the robustness spec (N = 6, V = 10,
# v_max = 30 m/s, 10 initial positions): which convention moves which figure.
ABLATIONS = {
    "corrected": [
        ("corrected model (all defaults)", []),
        ("+ 2019 gap and depth-6 stop", ["schedulers[1].gap=published-2019", "schedulers[1].max_depth=6"]),
        ("+ axis-aligned footprint", ["scenario.footprint.orientation=axes"]),
        ("+ first-order in the authors' LP form (CBC)", ["schedulers[0].form=published", "schedulers[0].solver=cbc"]),
        ("+ initial covariance 100 W", ["evaluation.initial_covariance={W: 100.0}"]),
    ],
    "published": [
        ("published conventions (all)", []),
        ("- corrected gap, safe end", ["schedulers[1].gap=corrected", "schedulers[1].max_depth=null"]),
        ("- travel-aligned footprint", ["scenario.footprint.orientation=travel"]),
        ("- corrected first-order LP", ["schedulers[0].form=corrected", "schedulers[0].solver=null"]),
        ("- initial covariance diag(V)", ["evaluation.initial_covariance=V"]),
    ],
}


def ablations(out: Path, trials: int) -> str:
    lines = ["| reading | change | knockdown normalised mean (%) | first-order normalised mean (%) | "
             "knockdown mean range (%) | first-order mean range (%) | knockdown share > 1 % | "
             "first-order share > 1 % |", "|---|---|---|---|---|---|---|---|"]
    for reading, cases in ABLATIONS.items():
        for k, (label, sets) in enumerate(cases):
            spec = sensorsched.load_spec(READINGS[reading] / "robustness.yaml", overrides=sets, trials=trials)
            d = out / "ablations" / f"{reading}-{k}"
            sensorsched.run(spec, out=d, progress=False)
            rows, records = load_run(d)
            normalise(rows, records, "knockdown")
            mean = {s: np.mean(_finite([r["normalised"] for r in rows if r["scheduler"] == s]))
                    for s in ("knockdown", "first-order")}
            rob = {r["scheduler"]: r for r in robustness(rows)}
            lines.append(f"| {reading} | {label} | {mean['knockdown']:+.2f} | {mean['first-order']:+.2f} | "
                         f"{rob['knockdown']['mean_range']:.2f} | {rob['first-order']['mean_range']:.2f} | "
                         f"{rob['knockdown']['share_over_1']:.1f} | {rob['first-order']['share_over_1']:.1f} |")
            print(f"ablation {reading}/{label}", file=sys.stderr)
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(ROOT / "out/paper"))
    ap.add_argument("--trials", type=int)
    ap.add_argument("--doc", default=str(ROOT / "docs/paper-reproduction.md"))
    ap.add_argument("--prose", default=str(ROOT / "docs/scripts/paper_reproduction_prose.md"))
    ap.add_argument("--ablation-trials", type=int, default=200)
    a = ap.parse_args(argv)
    data = run_all(Path(a.out), a.trials)
    heads = {k: headline(v) for k, v in data.items()}
    table = ["| figure | paper | ours, corrected model | ours, published conventions |", "|---|---|---|---|"]
    for key, label in LABELS.items():
        table.append(f"| {label} | {PAPER[key]} | {heads['corrected'][key]} | {heads['published'][key]} |")
    reduced = f" (reduced: {a.trials} trials per spec)" if a.trials else ""
    prose = Path(a.prose).read_text()
    doc = prose.replace("{{TABLE}}", "\n".join(table)).replace("{{REDUCED}}", reduced)
    doc = doc.replace("{{CONFIG_CORRECTED}}", per_config(data["corrected"]))
    doc = doc.replace("{{CONFIG_PUBLISHED}}", per_config(data["published"]))
    doc = doc.replace("{{ABLATIONS}}", ablations(Path(a.out), a.ablation_trials if a.trials is None else a.trials))
    doc = doc.replace("{{ABLATION_TRIALS}}", str(a.ablation_trials if a.trials is None else a.trials))
    Path(a.doc).write_text(doc)
    print("\n".join(table))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
