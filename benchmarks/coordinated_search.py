"""Candidates a second of the coordinated search, now against 9e46ddd's (benchmarks/coordinated_reference.py).

usage: python benchmarks/coordinated_search.py [--repeat R] [--evaluations E]

Each case plans one trial of a repository spec with both schedulers at the same budget of E candidates
(``max_evaluations``) and prints the plan's time (median of R repeats, each on a new scheduler: nothing
kept between repeats), the candidates scored and their rate, and the exact value each plan reaches (the
planning objective's worst case over the team's common sampling phase, ``steady_state``). The reference
scores a candidate by re-planning every vehicle's LP, re-flying and re-slowing every trajectory and
running the exact evaluator; the search of now keeps every vehicle's flight per dwell vector and lap
and scores candidates with ``team_worst_case``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

CASES = [
    ("team.yaml K=2, spectral radius", "specs/examples/team.yaml", [], 1, 0, "spectral-radius"),
    ("team.yaml K=3, trace", "specs/examples/team.yaml", [], 2, 0, "trace"),
    ("two-loops.yaml, spectral radius", "specs/examples/two-loops.yaml", [], 0, 0, "spectral-radius"),
    ("acceleration.yaml a_max 2, K=2, spectral radius", "specs/examples/acceleration.yaml",
     ["scenario.team.count=2"], 1, 0, "spectral-radius"),
]


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--evaluations", type=int, default=40)
    args = ap.parse_args(argv)
    from coordinated_reference import Coordinated as Reference

    from sensorsched import api
    from sensorsched._internal.resolve import resolve
    from sensorsched._internal.spec import load_spec
    from sensorsched.evaluate import steady_state
    from sensorsched_coordinated import Coordinated

    print("| case | scheduler | plan (s) | candidates | candidates / s | exact value |")
    print("|---|---|---|---|---|---|")
    for label, spec, sets, point, trial, objective in CASES:
        exp = resolve(load_spec(ROOT / spec, overrides=sets), source=str(ROOT / spec))
        problem = exp.points[point].problem(trial)
        obj = api.objective(objective)
        for name, cls in (("9e46ddd", Reference), ("now", Coordinated)):
            times, n, value = [], 0, float("nan")
            for _ in range(args.repeat):
                sched = cls(segments=200, max_evaluations=args.evaluations)
                t0 = time.perf_counter()
                s = sched.plan(problem, obj)
                times.append(time.perf_counter() - t0)
                n = int(s.diagnostics.get("evaluations", 0))
                value = float(steady_state(problem, s, [obj]).values[0])
            t = statistics.median(times)
            print(f"| {label} | {name} | {t:.2f} | {n} | {n / t:.1f} | {value:.10g} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
