"""The growth benchmark (issue 23): per-trial time of every scheduler and evaluator with a_max against the
number of points N and the team size K, with the fitted exponents.

Every measurement is one trial of one scheduler under one evaluator, run in this process through
``sensorsched.run`` (warm: the first run of each scheduler is a warm-up), serial. The scenario: a 50 km
circle (the path does not grow with N, so a cycle has the same number of samples at every size), a
30 m x 17.32 m footprint, points placed one at a time (``sequential``), W_i ~ U[0, 1] (diagonal), V = 10,
v_max = 30 m/s, v_min = 0.1 m/s, a_max = 2 m/s^2, 1 Hz; the time domain runs three cycles of the
fastest lap (5,000 s) from one initial position and takes the last 1,700 s as its window. N = 10, 100,
1000 points with one vehicle; K = 1, 4, 16 identical vehicles on 100 points. The exponent is the slope
of log time against log size, least squares over the three sizes. Each measurement runs in a child
process of its own (after a warm-up run at N = 10 there) and is stopped at :data:`BUDGET` seconds: it is
then recorded as over the budget, and that scheduler's larger sizes are not run (both marked in the table).

``python benchmarks/growth.py --profile SCHEDULER EVALUATOR N K`` profiles one measurement (cProfile, the
functions with the most cumulative time), to show where a size that grows too fast spends it.
"""

from __future__ import annotations

import json
import math
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

SCHEDULERS = ("constant", "first-order", "knockdown", "periodic-riccati", "coordinated")
EVALUATORS = ("simulate", "exact")
NS = (10, 100, 1000)
KS = (1, 4, 16)
#: seconds after which a scheduler's larger sizes are not run
BUDGET = 180.0


def _raw(n: int, k: int, scheduler: str, evaluator: str) -> dict[str, Any]:
    return {
        "name": f"growth-{scheduler}-{evaluator}-N{n}-K{k}", "seed": 2023, "trials": 1, "executor": "serial",
        "scenario": {"path": {"type": "circle", "perimeter": 50_000.0},
                     "footprint": {"type": "camera-rectangle", "along": 30.0, "across": 17.32},
                     "points": {"count": n, "sampler": "sequential"},
                     "process": {"type": "wiener", "low": 0.0, "high": 1.0},
                     "sensor": {"rate": 1.0, "V": 10.0},
                     "vehicle": {"v_min": 0.1, "v_max": 30.0, "a_max": 2.0},
                     **({"team": {"count": k}} if k > 1 else {})},
        "schedulers": [{"type": scheduler, "segments": 400}],
        "objectives": ["spectral-radius"],
        "evaluation": {"method": evaluator, "duration": 5000.0, "window": 1700.0, "initial_positions": [0.0],
                       "initial_covariance": "V"},
    }


def _trial_seconds(raw: dict[str, Any], out: Path) -> float:
    import sensorsched
    from sensorsched._internal.spec import parse_spec

    spec = parse_spec(raw)
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sensorsched.run(spec, out=out, executor="serial", progress=False)
    return time.perf_counter() - t


def _child(n: int, k: int, s: str, e: str, out: Path) -> float:
    """In the child: a warm-up run (imports and caches), then the measurement; its seconds."""
    _trial_seconds(_raw(10, 1, s, "simulate"), out / "warm")
    return _trial_seconds(_raw(n, k, s, e), out / "run")


def _measure_capped(n: int, k: int, s: str, e: str, out: Path, cap: float) -> float:
    """Seconds of one measurement in a child process; inf when it passes ``cap`` s (the child is stopped).
    Raises RuntimeError with the child's last line when it fails (a refusal)."""
    try:
        r = subprocess.run([sys.executable, __file__, "--one", str(n), str(k), s, e, str(out)], capture_output=True,
                           text=True, timeout=cap)
    except subprocess.TimeoutExpired:
        return math.inf
    if r.returncode != 0:
        lines = (r.stderr or r.stdout).strip().splitlines()
        raise RuntimeError(lines[-1] if lines else f"exit {r.returncode}")
    return float(json.loads(r.stdout.strip().splitlines()[-1]))


def exponent(sizes: tuple[int, ...], seconds: list[float]) -> float:
    """Least-squares slope of log(seconds) against log(size); NaN with fewer than two finite times."""
    pts = [(math.log(s), math.log(t)) for s, t in zip(sizes, seconds, strict=False) if t and math.isfinite(t)]
    if len(pts) < 2:
        return math.nan
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def case_growth(repeats: int) -> dict[str, Any]:
    """The table of the module docstring: {"N": {scheduler: {evaluator: [s, ...]}}, "K": ..., exponents}."""
    out: dict[str, Any] = {"N": {}, "K": {}, "exponent_N": {}, "exponent_K": {}, "sizes_N": list(NS),
                           "sizes_K": list(KS)}
    with tempfile.TemporaryDirectory(prefix="bench-growth-team-") as d:
        dd = Path(d)
        runs = 0

        def measure(n: int, k: int, s: str, e: str) -> float:
            nonlocal runs
            times = []
            for _ in range(repeats):
                runs += 1
                times.append(_measure_capped(n, k, s, e, dd / f"r{runs}", BUDGET))
            return statistics.median(times)

        for s in SCHEDULERS:
            for axis, sizes in (("N", NS), ("K", KS)):
                out[axis].setdefault(s, {})
                out[f"exponent_{axis}"].setdefault(s, {})
                for e in EVALUATORS:
                    got: list[float] = []
                    for size in sizes:
                        key = f"{s}-{e}-{axis}{size}"
                        if got and got[-1] > BUDGET:
                            got.append(math.inf)  # not run: the smaller size passed the budget
                            out.setdefault("not_run", []).append(key)
                            continue
                        n, k = (size, 1) if axis == "N" else (100, size)
                        try:
                            t = measure(n, k, s, e)
                        except Exception as ex:  # a refusal (e.g. a team the scheduler cannot plan) is a row
                            out.setdefault("refused", {})[key] = str(ex).splitlines()[0][:200]
                            t = math.nan
                        if t == math.inf:
                            out.setdefault("over", []).append(key)
                        got.append(t)
                        print(f"growth: {key}: {t:.2f} s", file=sys.stderr, flush=True)
                    out[axis][s][e] = got
                    out[f"exponent_{axis}"][s][e] = exponent(sizes, got)
    finite = [t for axis in ("N", "K") for s in out[axis].values() for ts in s.values() for t in ts
              if math.isfinite(t)]
    out["seconds"] = max(finite) if finite else math.nan
    return out


def section(r: dict[str, Any] | None) -> list[str]:
    """The growth section of results.md from the last measurement."""
    L = ["", "## Growth with points and vehicles", "",
         "`python benchmarks/run.py --only growth` (benchmarks/growth.py says what it runs): seconds per trial "
         "of one scheduler under one evaluator, with a_max = 2 m/s^2 on a 50 km circle, against N points (one "
         "vehicle) and K identical vehicles (100 points); the exponent is the least-squares slope of log time "
         "against log size. Goal (issue 23): no worse than N^1.3 and K^1.3 for this diagonal model.", ""]
    if r is None:
        return L + ["not measured yet"]
    if "error" in r:
        return L + [f"error: {r['error']}"]

    over = set(r.get("over") or [])

    def cell(t: float, key: str) -> str:
        if key in over:
            return f"> {BUDGET:.0f} (stopped)"
        return "not run (budget)" if t == math.inf else "refused" if math.isnan(t) else f"{t:.2f}"

    for axis, sizes in (("N", r["sizes_N"]), ("K", r["sizes_K"])):
        head = " | ".join(f"{axis} = {x}" for x in sizes)
        L += [f"| scheduler | evaluator | {head} | exponent | goal <= 1.3 |",
              "|---|---|" + "---|" * len(sizes) + "---|---|"]
        for s, by in r[axis].items():
            for e, ts in by.items():
                x = r[f"exponent_{axis}"][s][e]
                ok = "-" if not math.isfinite(x) else ("met" if x <= 1.3 else "**not met**")
                cells = [cell(t, f"{s}-{e}-{axis}{size}") for t, size in zip(ts, sizes, strict=False)]
                L.append(f"| {s} | {e} | " + " | ".join(cells) + f" | {x:.2f} | {ok} |")
        L.append("")
    for key, why in sorted((r.get("refused") or {}).items()):
        L.append(f"- refused: {key}: {why}")
    L.append(f"\nMeasured {r.get('measured', '')} at `{r.get('commit', '')}`.")
    return L


def _profiled(s: str, e: str, n: int, k: int) -> Any:
    """pstats.Stats of one measurement (after a warm-up run)."""
    import cProfile
    import pstats

    with tempfile.TemporaryDirectory(prefix="bench-growth-profile-") as d:
        _trial_seconds(_raw(10, 1, s, "simulate"), Path(d) / "warm")
        prof = cProfile.Profile()
        prof.enable()
        _trial_seconds(_raw(n, k, s, e), Path(d) / "run")
        prof.disable()
    return pstats.Stats(prof)


def profile(s: str, e: str, n: int, k: int, top: int = 18) -> str:
    """cProfile of one measurement (after a warm-up run): the ``top`` functions by cumulative time."""
    import io

    buf = io.StringIO()
    stats = _profiled(s, e, n, k)
    stats.stream = buf
    stats.sort_stats("cumulative").print_stats(top)
    return buf.getvalue()


#: the measurements whose growth in K the profile section explains: the exact evaluator alone (constant
#: speed plans nothing), team knockdown (which compares its plan with its baselines by that evaluator) and
#: coordinated (which scores every candidate of its search by its own team evaluator)
PROFILED = (("constant", "exact", 100, 16), ("knockdown", "exact", 100, 16), ("coordinated", "exact", 100, 4))
#: the sensorsched functions the profile section lists (by name), where the time of a team goes
WATCHED = ("_team_pattern_set", "_mobius_values", "steady_state", "_plan_team", "_exact", "bound_team",
           "simulate_many", "team_worst_case", "descend")


def case_growth_profile(repeats: int) -> dict[str, Any]:
    """Cumulative seconds of the :data:`WATCHED` functions in each :data:`PROFILED` measurement."""
    out = []
    for s, e, n, k in PROFILED:
        stats = _profiled(s, e, n, k)
        total = max(ct for (_, _, _, ct, _) in stats.stats.values())  # type: ignore[attr-defined]
        rows = {}
        for (file, line, fn), (_, calls, _, ct, _) in stats.stats.items():  # type: ignore[attr-defined]
            if fn in WATCHED and "sensorsched" in file and (fn not in rows or ct > rows[fn][2]):
                rows[fn] = (f"{Path(file).parent.name}/{Path(file).name}:{line}", calls, ct)
        out.append({"what": f"{s} {e} N = {n} K = {k}", "seconds": total,
                    "functions": sorted(([fn, *v] for fn, v in rows.items()), key=lambda r: -r[3])})
    return {"profiles": out, "seconds": sum(p["seconds"] for p in out)}


def profile_section(r: dict[str, Any] | None) -> list[str]:
    """Where the time of a team goes, from the last ``growth-profile`` measurement."""
    L = ["", "Why K grows faster than the goal (`python benchmarks/run.py --only growth-profile`: cProfile of one "
         "measurement each, cumulative seconds of the functions that take it; `python benchmarks/growth.py "
         "--profile SCHEDULER EVALUATOR N K` prints the whole profile):", ""]
    if r is None:
        return L + ["not measured yet"]
    if "error" in r:
        return L + [f"error: {r['error']}"]
    for p in r["profiles"]:
        L += [f"- {p['what']}: {p['seconds']:.1f} s in all; "
              + "; ".join(f"`{fn}` ({where}) {calls} call(s), {ct:.1f} s" for fn, where, calls, ct in p["functions"])]
    L += ["", "The exact evaluator's team pattern set (`_team_pattern_set`) is found in closed form from each "
          "vehicle's region windows, O(P (W + O)) for P phases, W windows and O observations per phase, and "
          "each distinct pattern is solved once (`_mobius_values`); for K identical vehicles on one path both "
          "P and O grow with K. Team knockdown (K > 1) scores its plan and each of its baselines with the "
          "exact evaluator (`_exact` in `_plan_team`), so it pays that growth several times a trial, and "
          "solving the patterns (`_mobius_values`), not finding them, is now most of it. Coordinated at "
          "K = 1 is knockdown's plan (no search), and at K > 1 it scores "
          "up to `max_evaluations` candidates with `team_worst_case`, O(P O log(P O)) each: its time per "
          "trial jumps from K = 1 to K = 4 by the search itself, and each candidate then costs more as P and O "
          "grow with K, so its exponent over K = 1, 4, 16 measures the search starting as much as the "
          "evaluator growing.",
          f"\nMeasured {r.get('measured', '')} at `{r.get('commit', '')}`."]
    return L


if __name__ == "__main__":
    if sys.argv[1:2] == ["--one"]:
        n_, k_, s_, e_, out_ = sys.argv[2:7]
        print(json.dumps(_child(int(n_), int(k_), s_, e_, Path(out_))))
    elif sys.argv[1:2] == ["--profile"]:
        s_, e_, n_, k_ = sys.argv[2:6]
        print(profile(s_, e_, int(n_), int(k_)))
    else:
        sys.exit(__doc__)
