"""Re-compute every result of a run directory from its trial records alone.

``verify`` reads ``trials.jsonl`` (intervals, W, V, rate, the schedules' inverse speeds, the run's
duration, window, initial positions and covariance), re-simulates each schedule from scratch, and
compares with every ``simulate`` row of ``results.csv``; ``exact`` rows are re-solved by the exact
periodic evaluator from the same records. It never reads the spec, so it checks that the
records are complete and that the table follows from them.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ResultsError
from .evaluate.simulate import run_kernel, sample_instants, window_start
from .intervals import SensingInterval, observation_mask
from .profile import VelocityProfile
from .registry import get_registry
from .results import read_results_csv

__all__ = ["Mismatch", "verify_directory"]


@dataclass(frozen=True)
class Mismatch:
    """A results row that the records do not reproduce."""

    line: int
    key: tuple
    recorded: float | None
    recomputed: float | None

    def __str__(self) -> str:
        sw, tr, sched, po, obj, th = self.key
        return (f"results.csv:{self.line}: sweep {sw!r} trial {tr} {sched!r} (planned for {po}) {obj} at "
                f"theta0={th}: recorded {self.recorded!r}, re-simulated {self.recomputed!r}")


def _same(a: float, b: float, rtol: float) -> bool:
    if math.isinf(a) or math.isinf(b) or math.isnan(a) or math.isnan(b):
        return a == b or (math.isnan(a) and math.isnan(b))
    return abs(a - b) <= rtol * max(abs(a), abs(b), 1e-300)


def _resimulate(rec: dict[str, Any], sched: dict[str, Any], objectives: list[str]) -> np.ndarray:
    reg = get_registry()
    L = float(rec["path_length"])
    rate = float(rec["rate"])
    intervals = [tuple(SensingInterval(float(a), float(b)) for a, b in p["intervals"]) for p in rec["points"]]
    V = np.array([p["V"] for p in rec["points"]], dtype=float)
    W = np.array(rec["W"], dtype=float)
    P0 = np.array(rec["initial_covariance"], dtype=float)
    prof = VelocityProfile(np.array(sched["alpha"], dtype=float), L)
    th0 = np.array(rec["initial_positions"], dtype=float)
    times = sample_instants(float(rec["duration"]), rate)
    k0 = window_start(float(rec["duration"]), float(rec["window"]), rate)
    observed = observation_mask(intervals, L, prof.positions(th0, times))
    B, N = th0.size, V.size
    full = W.ndim == 2 and bool(np.any(W - np.diag(np.diag(W)))) or P0.ndim == 2
    if full:
        Wm = W if W.ndim == 2 else np.diag(W)
        Wb = np.broadcast_to(Wm, (B, N, N))
        Pb = np.broadcast_to(P0 if P0.ndim == 2 else np.diag(P0), (B, N, N))
    else:
        Wb = np.broadcast_to(W if W.ndim == 1 else np.diag(W), (B, N))
        Pb = np.broadcast_to(P0, (B, N))
    objs = [reg.get("objective", o)() for o in objectives]
    return run_kernel(Wb, np.broadcast_to(V, (B, N)), Pb, observed, rate, k0, objs).values  # type: ignore[arg-type]


def _problem_of(rec: dict[str, Any]) -> Any:
    from .problem import Point, Problem

    pts = tuple(Point(tuple(p.get("xy") or (0.0, 0.0)), p["position"] if p["position"] is not None else math.nan,
                      tuple(SensingInterval(float(a), float(b)) for a, b in p["intervals"]), float(p["V"]))
                for p in rec["points"])
    return Problem.of(pts, np.array(rec["W"], dtype=float), rate=float(rec["rate"]),
                      length=float(rec["path_length"]), v_min=float(rec["v_min"]), v_max=float(rec["v_max"]))


def _re_exact(rec: dict[str, Any], sched: dict[str, Any], objectives: list[str]) -> np.ndarray:
    from .evaluate.periodic import steady_state

    reg = get_registry()
    sc = _problem_of(rec)
    prof = VelocityProfile(np.array(sched["alpha"], dtype=float), sc.length)
    objs = [reg.get("objective", o)() for o in objectives]
    res = steady_state(sc, prof, objs,  # type: ignore[arg-type]
                       initial_covariance=np.array(rec["initial_covariance"], dtype=float))
    return np.asarray(res.values, dtype=float)


def verify_directory(directory: str | Path, *, rtol: float = 1e-9) -> tuple[int, list[Mismatch]]:
    """Re-simulate every ``simulate`` row of ``directory``; returns (rows checked, mismatches)."""
    d = Path(directory)
    try:
        rows = read_results_csv(d / "results.csv")
        records = [json.loads(ln) for ln in (d / "trials.jsonl").read_text().splitlines() if ln.strip()]
    except (OSError, ValueError, KeyError) as e:
        raise ResultsError(f"{d}: cannot read results.csv and trials.jsonl ({e})") from None
    by_trial = {(str(r["sweep"]), int(r["trial"])): r for r in records}
    wanted: dict[tuple, list[tuple[int, dict[str, Any]]]] = defaultdict(list)
    exact: dict[tuple, list[tuple[int, dict[str, Any]]]] = defaultdict(list)
    for n, row in enumerate(rows, 2):
        key = (row["sweep"], row["trial"], row["scheduler"], row["plan_objective"])
        if row["evaluator"] == "simulate":
            wanted[key].append((n, row))
        elif row["evaluator"] == "exact":
            exact[key].append((n, row))
    bad: list[Mismatch] = []
    checked = 0
    for (sw, tr, sched_label, po), items in wanted.items():
        rec = by_trial.get((sw, tr))
        sched = None if rec is None else next(
            (s for s in rec["schedules"] if s["scheduler"] == sched_label and s["plan_objective"] == po), None)
        if rec is None or sched is None:
            bad += [Mismatch(n, (sw, tr, sched_label, po, r["objective"], r["initial_position"]), r["value"], None)
                    for n, r in items]
            continue
        objectives = sorted({r["objective"] for _, r in items})
        values = _resimulate(rec, sched, objectives)
        thetas = [float(t) for t in rec["initial_positions"]]
        for n, r in items:
            checked += 1
            row_key = (sw, tr, sched_label, po, r["objective"], r["initial_position"])
            try:
                b = thetas.index(float(r["initial_position"]))
            except (ValueError, TypeError):
                bad.append(Mismatch(n, row_key, r["value"], None))
                continue
            v = float(values[b, objectives.index(r["objective"])])
            if not _same(float(r["value"]), v, rtol):
                bad.append(Mismatch(n, row_key, r["value"], v))
    for (sw, tr, sched_label, po), items in exact.items():
        rec = by_trial.get((sw, tr))
        sched = None if rec is None else next(
            (s for s in rec["schedules"] if s["scheduler"] == sched_label and s["plan_objective"] == po), None)
        if rec is None or sched is None:
            bad += [Mismatch(n, (sw, tr, sched_label, po, r["objective"], None), r["value"], None) for n, r in items]
            continue
        objectives = sorted({r["objective"] for _, r in items})
        values = _re_exact(rec, sched, objectives)
        for n, r in items:
            checked += 1
            v = float(values[objectives.index(r["objective"])])
            if not _same(float(r["value"]), v, rtol):
                bad.append(Mismatch(n, (sw, tr, sched_label, po, r["objective"], "exact"), r["value"], v))
    return checked, bad
