"""Speed and memory of sensorsched, measured on this machine; writes benchmarks/results.md.

usage: python benchmarks/bench.py [--quick] [--only CASE ...] [--no-reference]

Every case runs in its own subprocess (so its peak resident memory is its own), repeated, and reports
the median wall time (time.perf_counter). The paper cases run the six specs of specs/paper/ cold (a new
empty output directory each repeat) through the Python API in one process; the reference
implementation (benchmarks/reference.py: one CBC model per LP, a per-sample Python loop over a dense
covariance) runs the same experiments, and the harness asserts that both give the same numbers to 1e-9.
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from importlib import metadata
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
PAPER = ["fig4c-points", "fig4c-noise", "fig4c-speed", "fig4b-timeseries", "robustness", "table1"]


def _spec(path: str, overrides: list[str] | None = None, trials: int | None = None) -> Any:
    import sensorsched

    return sensorsched.load_spec(ROOT / path, overrides=overrides or [], trials=trials)


def _scenario(n: int, J: int, full_w: bool = False, seed_trial: int = 0) -> Any:
    """A scenario of n points: the paper's 500 m circle for n <= 8, else a 50 km circle (sequential)."""
    from sensorsched.build import build_scenario, world_of

    big = n > 8
    over = [f"points.count={n}", f"schedulers[0].segments={J}"]
    if big:
        over += ["scenario.path.perimeter=50000.0", "points.sampler=sequential"]
    if full_w:
        over += ["scenario.process={type: wiener, correlation_length: 80.0, distance: arc, nugget: 0.01}"]
    spec = _spec("specs/examples/constant.yaml", over)
    return build_scenario(spec, seed_trial, world_of(spec))


def _timed(fn: Any) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


# --- cases: each returns a dict with "seconds" (and may add facts) -----------------------------------
def case_paper(executor: str) -> dict[str, Any]:
    import sensorsched

    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        n = 0
        for name in PAPER:
            res = sensorsched.run(_spec(f"specs/paper/{name}.yaml"), out=Path(d) / name, executor=executor,
                                  progress=False)
            n += len(res.records)
        return {"seconds": time.perf_counter() - t, "trials": n}


def case_reference_paper(fraction: float) -> dict[str, Any]:
    """The reference on every paper spec (``fraction`` of each spec's trials), checked against the
    framework on the same trials; the time is scaled to the full set."""
    from reference import run_reference

    import sensorsched

    total, worst, checked, n_trials, n_full = 0.0, 0.0, 0, 0, 0
    for name in PAPER:
        full = _spec(f"specs/paper/{name}.yaml")
        k = max(1, int(round(full.trials * fraction)))
        spec = _spec(f"specs/paper/{name}.yaml", trials=k)
        t = time.perf_counter()
        ref = run_reference(spec)
        dt = time.perf_counter() - t
        total += dt * full.trials / k
        n_trials += k * len(sensorsched.spec.expand_sweep(spec))
        n_full += full.trials * len(sensorsched.spec.expand_sweep(full))
        res = sensorsched.run(spec, executor="serial", progress=False)
        for r in res.rows:
            if r["objective"] != "spectral-radius" or r["evaluator"] != "simulate":
                continue
            v = ref[(r["sweep"], r["trial"], r["scheduler"], r["initial_position"])]
            checked += 1
            if v != r["value"]:
                worst = max(worst, abs(v - r["value"]) / max(abs(r["value"]), 1e-300))
    assert worst <= 1e-9, f"reference and framework differ by {worst:.3g} (relative)"
    return {"seconds": total, "measured_trials": n_trials, "trials": n_full, "checked_rows": checked,
            "worst_relative_difference": worst}


def case_plan(scheduler: str, n: int, J: int) -> dict[str, Any]:
    from sensorsched.registry import get_registry

    reg = get_registry()
    sc = _scenario(n, J)
    cls = reg.get("scheduler", scheduler)
    s = cls(segments=J)  # type: ignore[call-arg]
    obj = reg.get("objective", "spectral-radius")()
    s.plan(sc, obj)  # warm caches that belong to the scenario, as a second plan of a trial would find
    sc2 = _scenario(n, J, seed_trial=1)
    return {"seconds": _timed(lambda: s.plan(sc2, obj))}


def case_simulate_many(trials: int, inits: int) -> dict[str, Any]:
    import numpy as np

    from sensorsched.build import build_scenario, world_of
    from sensorsched.evaluate.simulate import simulate_many
    from sensorsched.profile import VelocityProfile
    from sensorsched.registry import get_registry

    spec = _spec("specs/examples/constant.yaml")
    world = world_of(spec)
    scs = [build_scenario(spec, t, world) for t in range(trials)]
    cases = [(sc, VelocityProfile(np.full(200, 1 / 30.0), sc.length), None) for sc in scs]
    obj = [get_registry().get("objective", "spectral-radius")()]
    th = np.linspace(0, 54, inits)
    return {"seconds": _timed(lambda: simulate_many(cases, initial_positions=th, duration=600, window=150,
                                                    objectives=obj))}


def case_simulate_big(n: int, cycles: int) -> dict[str, Any]:
    import numpy as np

    from sensorsched.evaluate.simulate import simulate
    from sensorsched.profile import VelocityProfile
    from sensorsched.registry import get_registry

    sc = _scenario(n, 10000)
    prof = VelocityProfile(np.full(10000, 1 / 30.0), sc.length)
    dur = cycles * prof.cycle_time
    obj = [get_registry().get("objective", "spectral-radius")()]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sec = _timed(lambda: simulate(sc, prof, initial_positions=[0.0], duration=dur, window=prof.cycle_time,
                                      objectives=obj))
    return {"seconds": sec, "samples": int(dur * sc.rate)}


def case_exact(n: int) -> dict[str, Any]:
    from sensorsched.evaluate.periodic import steady_state
    from sensorsched.registry import get_registry

    reg = get_registry()
    J = 200 if n <= 8 else 2000
    sc = _scenario(n, J, full_w=True)
    sched = reg.get("scheduler", "knockdown")(segments=J).plan(sc, reg.get("objective", "spectral-radius")())
    obj = [reg.get("objective", "spectral-radius")()]
    return {"seconds": _timed(lambda: steady_state(sc, sched.profile, obj))}


CASES: dict[str, tuple[str, Any, int]] = {
    # name: (description, thunk, repeats)
    "paper-processes": ("all of specs/paper, cold, default executor (processes)", lambda: case_paper("processes"), 3),
    "paper-serial": ("all of specs/paper, cold, serial", lambda: case_paper("serial"), 1),
    "reference-paper": ("reference implementation of specs/paper (10 % of trials, scaled)",
                        lambda: case_reference_paper(0.1), 1),
    **{f"plan-{s}-N{n}": (f"one {s} plan, N = {n}, J = {J}", (lambda s=s, n=n, J=J: case_plan(s, n, J)), 3)
       for s in ("constant", "first-order", "knockdown") for n, J in ((6, 200), (50, 2000), (1000, 10000))},
    **{f"plan-periodic-riccati-N{n}": (f"one periodic-riccati plan, N = {n}, J = {J}",
                                       (lambda n=n, J=J: case_plan("periodic-riccati", n, J)), 1)
       for n, J in ((6, 200), (50, 2000), (200, 4000))},
    "simulate-1000x10-N6": ("time-domain evaluator, 1000 trials x 10 initial positions, N = 6, 600 s",
                            lambda: case_simulate_many(1000, 10), 3),
    "simulate-N1000-3cycles": ("time-domain evaluator, N = 1000, three cycles (50 km at 30 m/s)",
                               lambda: case_simulate_big(1000, 3), 3),
    **{f"exact-fullW-N{n}": (f"exact evaluator, full W, N = {n}", (lambda n=n: case_exact(n)), 3)
       for n in (6, 50, 200)},
}
GOALS = {"paper-processes": 5.0, "plan-knockdown-N1000": 1.0, "simulate-N1000-3cycles": 1.0,
         "exact-fullW-N200": 2.0}


def _child(name: str, repeats: int) -> dict[str, Any]:
    import os

    os.environ.setdefault("SENSORSCHED_PLUGINS", "paths,footprints,processes,objectives,constant,knockdown,"
                                                  "first-order,periodic-riccati")
    warnings.simplefilter("ignore")
    runs = [CASES[name][1]() for _ in range(repeats)]
    out = dict(runs[-1])
    out["seconds"] = statistics.median(r["seconds"] for r in runs)
    out["repeats"] = repeats
    out["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    out["peak_rss_workers_mib"] = kids
    return out


def _machine() -> str:
    cpu = "unknown CPU"
    try:
        for ln in Path("/proc/cpuinfo").read_text().splitlines():
            if ln.startswith("model name"):
                cpu = ln.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os

    vers = ", ".join(f"{p} {metadata.version(p)}" for p in ("sensorsched", "numpy", "scipy", "control", "pulp",
                                                            "highspy"))
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}; {vers}"


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--case", help=argparse.SUPPRESS)
    ap.add_argument("--repeats", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--only", nargs="*", help="run only these cases")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per case")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results.md"))
    a = ap.parse_args(argv)
    if a.case:
        print(json.dumps(_child(a.case, a.repeats or CASES[a.case][2])))
        return 0
    names = a.only or list(CASES)
    results: dict[str, Any] = {}
    for name in names:
        try:
            r = subprocess.run([sys.executable, __file__, "--case", name], capture_output=True, text=True,
                               timeout=a.timeout, cwd=ROOT)
            results[name] = json.loads(r.stdout.strip().splitlines()[-1]) if r.returncode == 0 else \
                {"error": (r.stderr.strip().splitlines() or ["failed"])[-1]}
        except subprocess.TimeoutExpired:
            results[name] = {"error": f"did not finish within {a.timeout:.0f} s"}
        print(name, results[name], file=sys.stderr, flush=True)
    lines = ["# Benchmarks", "", f"Machine: {_machine()}.", "",
             f"Written by `python benchmarks/bench.py` on {time.strftime('%Y-%m-%d')}. Median wall time over the "
             "repeats; peak resident memory of the case's process (and, separately, of its worker processes).", "",
             "| case | what | median (s) | repeats | peak RSS (MiB) | workers' peak RSS (MiB) | goal | notes |",
             "|---|---|---|---|---|---|---|---|"]
    for name in names:
        r = results[name]
        goal = GOALS.get(name)
        if "error" in r:
            lines.append(f"| {name} | {CASES[name][0]} | - | - | - | - | {goal or ''} | {r['error']} |")
            continue
        ok = "" if goal is None else (f"< {goal:g} s: {'met' if r['seconds'] < goal else 'not met'}")
        extra = ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in r.items()
                          if k not in ("seconds", "repeats", "peak_rss_mib", "peak_rss_workers_mib"))
        lines.append(f"| {name} | {CASES[name][0]} | {r['seconds']:.3f} | {r['repeats']} | {r['peak_rss_mib']:.0f} | "
                     f"{r['peak_rss_workers_mib']:.0f} | {ok} | {extra} |")
    if "reference-paper" in results and "paper-processes" in results and "error" not in results["reference-paper"] \
            and "error" not in results["paper-processes"]:
        for fw in ("paper-processes", "paper-serial"):
            if fw in results and "error" not in results[fw]:
                ratio = results["reference-paper"]["seconds"] / results[fw]["seconds"]
                lines.append("")
                lines.append(f"Ratio reference / framework ({fw}): {ratio:.1f} (goal >= 30 for processes).")
    Path(a.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
