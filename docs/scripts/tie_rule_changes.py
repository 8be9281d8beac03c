"""Which rows of which specs the tie rule changes (sensorsched.intervals.TIE_TOL), and by how much.

usage: python docs/scripts/tie_rule_changes.py [SPEC ...] [--trials N]

For every spec (default: every spec in specs/), every sweep point and trial, every fixed schedule as the
trial plans it: the observations of each fault-free time-domain run (the spec's initial positions, its
team_start) with the tie rule and without it (samples decided at t_k, the [start, end) test on the
rounded position). Where the two differ, both are simulated and every row's change is reported. One JSON
line per spec: runs, runs with a sample decided differently, such samples, rows whose value changed, the
largest relative change, and the changed rows. Faulty runs are not covered (a dropout run's positions are
the fault-free run's; a speed error's are random); closed-loop runs neither.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from sensorsched._internal.resolve import initial_covariance, resolve
from sensorsched._internal.spec import load_spec
from sensorsched._internal.trial import plan_each
from sensorsched.evaluate.simulate import _inputs, _kind, observations, run_kernel, sample_instants, window_start
from sensorsched.intervals import tie_shift

ROOT = Path(__file__).resolve().parents[2]
SIMULATE = sys.modules["sensorsched.evaluate.simulate"]


def _without_rule(problem, schedule, theta0, times, team_start):  # type: ignore[no-untyped-def]
    SIMULATE.tie_shift = lambda rate: 0.0  # type: ignore[attr-defined]
    try:
        return observations(problem, schedule, theta0, times, team_start)
    finally:
        SIMULATE.tie_shift = tie_shift  # type: ignore[attr-defined]


def measure(spec_path: Path, trials: int | None) -> dict:
    spec = load_spec(spec_path)
    ev = spec.evaluation
    name = str(spec_path.relative_to(ROOT)) if spec_path.is_relative_to(ROOT) else str(spec_path)
    if "simulate" not in ev.methods:
        return {"spec": name, "simulate": False}
    exp = resolve(spec)
    theta0 = np.array(ev.initial_positions, dtype=float)
    t0 = time.time()
    runs = tie_runs = tie_samples = 0
    changes = []
    n_trials = spec.trials if trials is None else min(trials, spec.trials)
    for point in exp.points:
        times = sample_instants(ev.duration, point.settings.scenario.sensor.rate)
        for t in range(n_trials):
            try:
                problem = point.problem(t)
            except Exception:  # a trial whose scenario cannot be built has no rows
                continue
            P0 = initial_covariance(point.settings, problem)
            plans, _ = plan_each(point, problem)
            for p in plans:
                if p.schedule.policy is not None:
                    continue
                new = observations(problem, p.schedule, theta0, times, ev.team_start)
                old = _without_rule(problem, p.schedule, theta0, times, ev.team_start)
                runs += theta0.size
                diff = (new != old).any(axis=(1, 2))
                if not diff.any():
                    continue
                tie_runs += int(diff.sum())
                tie_samples += int((new != old).any(axis=2).sum())
                k0 = window_start(ev.duration, ev.window, problem.rate)
                W, V, P, A = _inputs(problem, P0, _kind(problem, P0), theta0.size)
                vals = [run_kernel(W, V, P, obs, problem.rate, k0, point.objectives,
                                   span=(ev.duration - ev.window, ev.duration), A=A).values for obs in (old, new)]
                for b in np.flatnonzero(diff):
                    for m, o in enumerate(point.objectives):
                        a, c = float(vals[0][b, m]), float(vals[1][b, m])
                        if a == c:
                            continue
                        rel = abs(c - a) / abs(a) if a != 0 and np.isfinite(a) else float("inf")
                        changes.append({"sweep": point.label, "trial": t, "scheduler": p.entry.label,
                                        "plan_objective": p.objective, "initial_position": float(theta0[b]),
                                        "objective": o.name, "without_rule": a, "with_rule": c, "relative": rel})
    return {"spec": name, "trials": n_trials, "sweep_points": len(exp.points), "runs": runs,
            "runs_with_ties": tie_runs, "samples_decided_differently": tie_samples, "rows_changed": len(changes),
            "largest_relative_change": max((c["relative"] for c in changes), default=0.0),
            "seconds": round(time.time() - t0, 1), "changes": changes}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("specs", nargs="*", type=Path)
    ap.add_argument("--trials", type=int, default=None, help="at most this many trials per sweep point")
    args = ap.parse_args()
    specs = args.specs or sorted((ROOT / "specs").rglob("*.yaml"))
    warnings.simplefilter("ignore")
    for s in specs:
        print(json.dumps(measure(s.resolve(), args.trials)), flush=True)


if __name__ == "__main__":
    main()
