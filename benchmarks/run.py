"""Speed and memory of sensorsched against a reference implementation; writes benchmarks/results.md.

usage: python benchmarks/run.py [--only CASE ...] [--reference-fraction F] [--no-reference] [--out PATH]
       python benchmarks/run.py --list

Every case runs in its own subprocess, so its peak resident memory (``resource.getrusage``, plus the
worker processes it starts, sampled with psutil) is its own. Times are ``time.perf_counter`` medians:

* the paper cases run the six specs of ``specs/paper/`` through the Python API,
  ``sensorsched.run(spec, out=<new empty directory>, executor=...)``, one after the other in one
  process; each repeat is a new process (cold: nothing imported, cached or stored), and the time is
  that of the six ``run`` calls;
* the other cases build their inputs first (scenarios through the spec machinery, plans), warm up
  once, then time the call itself on each repeat (plans: a new trial's scenario per repeat).

The reference (``benchmarks/reference.py``: one CBC model per LP, a per-sample Python loop over a dense
covariance) runs the same paper experiments in the same harness run, and the harness asserts that it
gives the framework's numbers to 1e-9. Where the reference of a case would take too long it runs on a
documented subset and its time is extrapolated (per trial, per pattern or per sample; the table says
which).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
PAPER = ["fig4c-points", "fig4c-noise", "fig4c-speed", "fig4b-timeseries", "robustness", "table1"]
PLUGINS = "builtin"
TOL = 1e-9


# --- inputs ------------------------------------------------------------------------------------------
def scenario_spec(n: int, *, full_w: bool = False, length: float = 80.0) -> Any:
    """The paper's setting with n points: the 500 m circle (whole-set sampler) for n <= 8, else a 50 km
    circle with the sequential sampler (regions never overlap); full W: squared exponential over arc
    distance (correlation length ``length`` m) plus a 1 % nugget."""
    from sensorsched._internal.spec import parse_spec

    big = n > 8
    process: dict[str, Any] = {"type": "wiener", "low": 0.0, "high": 1.0}
    if full_w:
        process.update(correlation_length=length, distance="arc", nugget=0.01)
    raw = {
        "name": f"bench-N{n}", "seed": 2019, "trials": 8,
        "scenario": {"path": {"type": "circle", "perimeter": 50_000.0 if big else 500.0},
                     "footprint": {"type": "camera-rectangle", "along": 30.0, "across": 17.32},
                     "points": {"count": n, "sampler": "sequential" if big else "whole-set"},
                     "process": process, "sensor": {"rate": 1.0, "V": 10.0},
                     "vehicle": {"v_min": 0.1, "v_max": 30.0}},
        "schedulers": [{"type": "constant"}],
    }
    return parse_spec(raw)


def scenarios(n: int, trials: range, **kw: Any) -> list[Any]:
    from sensorsched._internal.resolve import resolve

    spec = scenario_spec(n, **kw)
    world = resolve(spec).points[0]
    return [world.problem(t) for t in trials]


def objective(name: str = "spectral-radius") -> Any:
    from sensorsched._internal.registry import get_registry

    return get_registry().get("objective", name)()


def scheduler(name: str, J: int) -> Any:
    from sensorsched._internal.registry import get_registry

    return get_registry().get("scheduler", name)(segments=J)


def timed(fn: Callable[[], Any]) -> tuple[float, Any]:
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def check(worst: float, what: str, tol: float = TOL) -> None:
    if not worst <= tol:
        raise AssertionError(f"{what}: reference and framework differ by {worst:.3g} (relative) > {tol:g}")


# --- cases -------------------------------------------------------------------------------------------
def case_paper(executor: str, repeats: int, start_method: str | None = None) -> dict[str, Any]:
    """One cold repeat (the parent starts a new process per repeat); ``start_method`` forces how the
    processes executor starts its workers."""
    if start_method:
        os.environ["SENSORSCHED_START_METHOD"] = start_method
    import sensorsched

    per: dict[str, float] = {}
    trials = 0
    specs = {n: sensorsched.load_spec(ROOT / f"specs/paper/{n}.yaml") for n in PAPER}
    with tempfile.TemporaryDirectory(prefix="bench-") as d:
        t0 = time.perf_counter()
        for name in PAPER:
            t = time.perf_counter()
            res = sensorsched.run(specs[name], out=Path(d) / name, executor=executor, progress=False,
                                  source=name)
            per[name] = time.perf_counter() - t
            trials += len(res.record_texts)
        total = time.perf_counter() - t0
    from sensorsched._internal import experiment

    method = experiment.pool_start_method() if experiment._POOL else "none (serial)"
    return {"seconds": total, "per_spec": per, "trials": trials, "start_method": method}


def case_reference_paper(fraction: float) -> dict[str, Any]:
    """The reference on every paper spec (``fraction`` of each spec's trials, at least one), checked
    against the framework (serial) on the same trials; the time is extrapolated per trial."""
    from reference import compare, run_reference

    import sensorsched

    per: dict[str, dict[str, float]] = {}
    total, rows, worst = 0.0, 0, 0.0
    for name in PAPER:
        full = sensorsched.load_spec(ROOT / f"specs/paper/{name}.yaml")
        k = max(1, int(round(full.trials * fraction)))
        spec = sensorsched.load_spec(ROOT / f"specs/paper/{name}.yaml", trials=k)
        dt, ref = timed(lambda spec=spec: run_reference(spec))
        with tempfile.TemporaryDirectory() as d:
            res = sensorsched.run(spec, out=Path(d), executor="serial", progress=False, source=name)
        n, w = compare(ref, res.rows)
        check(w, name)
        worst, rows = max(worst, w), rows + n
        est = dt * full.trials / k
        per[name] = {"measured_s": dt, "trials_measured": k, "trials": full.trials, "estimate_s": est}
        total += est
    return {"seconds": total, "per_spec": per, "rows_compared": rows, "worst_relative_difference": worst,
            "fraction": fraction}


def case_plan(kind: str, n: int, J: int, repeats: int, reference: bool) -> dict[str, Any]:
    import numpy as np

    full = kind == "periodic-riccati"
    scs = scenarios(n, range(repeats + 1), full_w=full)
    s, obj = scheduler(kind, J), objective()
    s.plan(scs[0], obj)  # warm up: imports, solver start-up
    times, plans = [], []
    for sc in scs[1:]:
        dt, sched = timed(lambda sc=sc: s.plan(sc, obj))
        times.append(dt)
        plans.append(sched)
    out: dict[str, Any] = {"seconds": statistics.median(times), "times": times}
    if full:
        d = plans[-1].diagnostics
        out.update(steps=d["steps"], exact_scores=d["evaluations"], improvement=d["improvement"])
    if reference and kind in ("knockdown", "first-order"):
        from reference import plan

        sc = scs[1]
        plan(sc, kind, J)
        dt, alpha = timed(lambda: plan(sc, kind, J))
        worst = float(np.max(np.abs(alpha - plans[0].alpha)) / np.max(plans[0].alpha))
        check(worst, f"plan {kind} N={n}")
        out.update(reference_seconds=dt, reference_note="CBC model over all J segments (one trial)",
                   worst_relative_difference=worst)
    return out


def case_paper_plans(kind: str, repeats: int) -> dict[str, Any]:
    """Plan every scenario of the specs/paper trials (the Fig. 4 sweeps and the robustness set: 1500
    scenarios, N = 2 to 8) with one scheduler; the scenarios are built and their overlaps computed first."""
    import sensorsched
    from sensorsched._internal.registry import get_registry
    from sensorsched._internal.resolve import resolve

    reg = get_registry()
    scs = []
    for name in ("fig4c-points", "fig4c-noise", "fig4c-speed", "robustness"):
        spec = sensorsched.load_spec(ROOT / f"specs/paper/{name}.yaml")
        for p in resolve(spec, reg, name).points:
            scs += [p.problem(t) for t in range(spec.trials)]
    s, obj = scheduler(kind, 200), objective()
    for sc in scs:
        sc.segment_overlaps(200)
    for sc in scs[:5]:
        s.plan(sc, obj)  # warm up: imports, solver start-up
    times = []
    for _ in range(repeats):
        dt, _plans = timed(lambda: [s.plan(sc, obj) for sc in scs])
        times.append(dt)
    return {"seconds": statistics.median(times), "times": times, "plans": len(scs),
            "per_plan_ms": 1e3 * statistics.median(times) / len(scs)}


def _paper_plans(trials: int) -> list[tuple[Any, Any]]:
    scs = scenarios(6, range(trials))
    kd, obj = scheduler("knockdown", 200), objective()
    return [(sc, kd.plan(sc, obj).profile) for sc in scs]


def case_simulate_many(trials: int, inits: int, repeats: int, reference: bool) -> dict[str, Any]:
    import numpy as np

    from sensorsched.evaluate.simulate import simulate_many

    cases = [(sc, prof, None) for sc, prof in _paper_plans(trials)]
    th = np.arange(inits) * 6.0
    obj = [objective()]

    def run() -> list:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return simulate_many(cases, initial_positions=th, duration=600.0, window=150.0, objectives=obj)

    run()
    times = []
    for _ in range(repeats):
        dt, res = timed(run)
        times.append(dt)
    out: dict[str, Any] = {"seconds": statistics.median(times), "runs": trials * inits}
    if reference:
        from reference import simulate_dense

        k = 20
        t0 = time.perf_counter()
        worst = 0.0
        for c in range(k):
            sc, prof, _ = cases[c]
            for b, theta in enumerate(th):
                v = simulate_dense(sc, np.asarray(prof.alpha), float(theta), 600.0, 150.0, sc.V)
                worst = max(worst, abs(v - res[c].values[b, 0]) / abs(res[c].values[b, 0]))
        dt = time.perf_counter() - t0
        check(worst, "simulate N=6")
        out.update(reference_seconds=dt * trials / k, worst_relative_difference=worst,
                   reference_note=f"dense per-sample loop on {k} of {trials} trials x {inits}, scaled")
    return out


def case_simulate_big(n: int, cycles: int, repeats: int, reference: bool) -> dict[str, Any]:
    import numpy as np

    from sensorsched.evaluate.simulate import simulate

    sc = scenarios(n, range(1))[0]
    prof = scheduler("knockdown", 10_000).plan(sc, objective()).profile
    T = prof.cycle_time
    obj = [objective()]

    def run(duration: float, window: float) -> Any:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return simulate(sc, prof, initial_positions=[0.0], duration=duration, window=window, objectives=obj)

    run(60.0, 30.0)
    times = []
    for _ in range(repeats):
        dt, _ = timed(lambda: run(cycles * T, T))
        times.append(dt)
    out: dict[str, Any] = {"seconds": statistics.median(times), "cycle_time": T,
                           "samples": int(math.floor(cycles * T * sc.rate)) + 1}
    if reference:
        from reference import simulate_dense

        alpha = np.asarray(prof.alpha)
        k = 40  # samples per timing run; the check compares every point's peak over the prefix
        t_out, _ = timed(lambda: simulate_dense(sc, alpha, 0.0, k - 1, 0.0, sc.V))
        t_in, (v, pk) = timed(lambda: simulate_dense(sc, alpha, 0.0, k - 1, k - 1, sc.V, peaks=True))
        fw = run(k - 1.0, k - 1.0)
        ref_pk = fw.point_peaks[0]
        same_inf = np.array_equal(np.isinf(pk), np.isinf(ref_pk)) and (v == fw.values[0, 0] or
                                                                          not np.isfinite(v))
        fin = np.isfinite(ref_pk)
        worst = float(np.max(np.abs(pk[fin] - ref_pk[fin]) / ref_pk[fin])) if fin.any() else 0.0
        check(worst if same_inf else math.inf, "simulate N=1000 (prefix)")
        n_in = int(math.floor(T * sc.rate)) + 1
        est = (out["samples"] - n_in) * t_out / k + n_in * t_in / k
        out.update(reference_seconds=est, worst_relative_difference=worst,
                   reference_note=f"dense per-sample loop timed on {k}-sample prefixes, scaled per sample")
    return out


def case_exact(n: int, repeats: int, reference: bool, length: float = 80.0, draws: int = 1) -> dict[str, Any]:
    """The exact evaluator on the knockdown plan; with ``draws`` > 1, one timing on each of that many
    scenarios (trials 0, 1, ...; the size of the largest block of correlated points varies by draw)."""
    import numpy as np

    from sensorsched.evaluate.periodic import pad_profile, phase_patterns, steady_state
    from sensorsched.evaluate.periodic.blocks import _blocks

    J = 200 if n <= 8 else 2000
    scs = scenarios(n, range(draws), full_w=True, length=length)
    kd, obj = scheduler("knockdown", J), [objective()]
    profs = [kd.plan(sc, obj[0]).profile for sc in scs]
    sc, prof = scs[0], profs[0]
    steady_state(sc, prof, obj)
    times, res = [], None
    if draws == 1:
        for _ in range(repeats):
            dt, res = timed(lambda: steady_state(sc, prof, obj))
            times.append(dt)
        blocks = [max(b.size for b in _blocks(sc.W_matrix, sc.W_diag > 0))]
    else:
        blocks = []
        for s, p in zip(scs, profs, strict=True):
            dt, r = timed(lambda s=s, p=p: steady_state(s, p, obj))
            times.append(dt)
            res = res or r
            blocks.append(max(b.size for b in _blocks(s.W_matrix, s.W_diag > 0)))
    assert res is not None
    out: dict[str, Any] = {"seconds": statistics.median(times), "times": times, "patterns": res.patterns,
                           "block_steady_states": res.solved, "largest_block": blocks if draws > 1 else blocks[0],
                           "slowest": max(times)}
    if reference:
        from sensorsched.evaluate.periodic import lifted_dare
        from sensorsched.kalman import riccati_update

        padded, _ = pad_profile(sc, prof)
        phases, observed = phase_patterns(sc, padded)
        every = steady_state(sc, prof, obj, patterns="all")
        take = observed.shape[0] if n <= 8 else (5 if n <= 50 else 1)
        W, V, N = sc.W_matrix, sc.V, sc.N
        t0 = time.perf_counter()
        worst = 0.0
        for q in range(take):
            o = observed[q]
            P = lifted_dare(o, W, V, 1.0 / sc.rate)
            best = -np.inf
            for k in range(o.shape[0]):
                best = max(best, float(np.linalg.eigvalsh(P)[-1]))
                idx = np.flatnonzero(o[k])
                P = riccati_update(P, np.eye(N)[idx], np.diag(V[idx])) + W / sc.rate
            worst = max(worst, abs(best - every.phase_values[q, 0]) / abs(every.phase_values[q, 0]))
        dt = time.perf_counter() - t0
        check(worst, f"exact N={n}", tol=1e-8)
        out.update(reference_seconds=dt * observed.shape[0] / take, worst_relative_difference=worst,
                   reference_note=(f"control.dare + dense per-sample cycle per pattern, {take} of "
                                   f"{observed.shape[0]} patterns, scaled"))
    return out


def _du(d: Path) -> dict[str, int]:
    return {f.name: f.stat().st_size for f in d.iterdir() if f.is_file()}


def case_scale(trials: int, records: str = "gz") -> dict[str, Any]:
    """``trials`` trials of benchmarks/scale.yaml through the Python API into a new directory (the records
    as ``records``), timed from the call to the returned lazy Results: trials per second, this process's
    CPU time and peak RSS (the parent of the workers), and the bytes each file takes per trial."""
    import sensorsched

    spec = sensorsched.load_spec(HERE / "scale.yaml", trials=trials)
    with tempfile.TemporaryDirectory(prefix="scale-", dir=os.environ.get("SCALE_DIR")) as d:
        out = Path(d) / "out"
        load0 = os.getloadavg()[0]
        r0 = resource.getrusage(resource.RUSAGE_SELF)
        t0 = time.perf_counter()
        c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        res = sensorsched.run(spec, out=out, progress=False, records=records, lazy=True)
        dt = time.perf_counter() - t0
        r1 = resource.getrusage(resource.RUSAGE_SELF)
        from sensorsched._internal import experiment

        experiment._drop_pool()  # the workers exit and are reaped: their CPU time is counted below
        c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        sizes = _du(out)
        n = res.n_records
        assert n == trials, (n, trials)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    workers_cpu = (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)
    return {"seconds": dt, "trials": trials, "trials_per_s": trials / dt, "parent_cpu_s": cpu,
            "workers_cpu_ms_per_trial": 1e3 * workers_cpu / trials,
            "parent_cpu_ms_per_trial": 1e3 * cpu / trials, "bytes": sizes,
            "bytes_per_trial": sum(sizes.values()) / trials, "rows": res.n_rows, "records": records,
            "load_before": load0, "load_after": os.getloadavg()[0]}


def _cli_env() -> dict[str, str]:
    """The environment of a command a user types: the built-in plugins, and Python's bytecode cache on (a
    sandbox's PYTHONDONTWRITEBYTECODE would make every cold start compile every module again)."""
    env = dict(os.environ, SENSORSCHED_PLUGINS=PLUGINS)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def case_cli_paper() -> dict[str, Any]:
    """The six specs of specs/paper through six ``sensorsched run`` commands one after the other, each a
    new process (cold), as a user types them; the time is the wall time of the six."""
    env = _cli_env()
    per: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="bench-cli-") as d:
        t0 = time.perf_counter()
        for name in PAPER:
            t = time.perf_counter()
            subprocess.run([sys.executable, "-m", "sensorsched", "run", str(ROOT / f"specs/paper/{name}.yaml"),
                            "--out", str(Path(d) / name), "-q", "--no-progress"], check=True, env=env)
            per[name] = time.perf_counter() - t
        total = time.perf_counter() - t0
    return {"seconds": total, "per_spec": per}


def case_cli_one_process() -> dict[str, Any]:
    """The six specs of specs/paper through the Python API in one new process, as ``cli-paper`` runs them
    (same environment, same order, default executor): what the six commands would cost without their six
    starts. The time is the wall time of the child process, its start and exit included."""
    code = ("import sys, time, json; t0 = time.perf_counter(); import sensorsched; per = {}\n"
            "for name, path, out in json.loads(sys.argv[1]):\n"
            "    t = time.perf_counter(); sensorsched.run(sensorsched.load_spec(path), out=out, progress=False)\n"
            "    per[name] = time.perf_counter() - t\n"
            "print(json.dumps({'per_spec': per}))")
    with tempfile.TemporaryDirectory(prefix="bench-cli-") as d:
        todo = [(n, str(ROOT / f"specs/paper/{n}.yaml"), str(Path(d) / n)) for n in PAPER]
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-c", code, json.dumps(todo)], check=True, env=_cli_env(),
                           capture_output=True, text=True)
        total = time.perf_counter() - t0
    return {"seconds": total, "per_spec": json.loads(p.stdout.strip().splitlines()[-1])["per_spec"]}


def case_cli_first_trial() -> dict[str, Any]:
    """One cold ``sensorsched run specs/examples/nominal.yaml -v``: the time from the command's start to
    its ``running:`` line (spec loaded and resolved, results directory made, the first trials handed
    out), and to its end."""
    with tempfile.TemporaryDirectory(prefix="bench-cli-") as d:
        t0 = time.perf_counter()
        p = subprocess.Popen([sys.executable, "-m", "sensorsched", "run", str(ROOT / "specs/examples/nominal.yaml"),
                              "--out", str(Path(d) / "out"), "-v", "--no-progress"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True, env=_cli_env())
        first = None
        assert p.stderr is not None
        for line in p.stderr:
            if first is None and line.startswith("running:"):
                first = time.perf_counter() - t0
        p.wait()
        total = time.perf_counter() - t0
    if p.returncode != 0 or first is None:
        raise RuntimeError(f"sensorsched run exited {p.returncode}" + ("" if first else " without a 'running:' line"))
    return {"seconds": first, "total_s": total}


def import_profile(args: list[str]) -> dict[str, float]:
    """Self import time (ms) by top-level package of one cold ``python -X importtime -m sensorsched ARGS``
    (the main process only: the command must run serially), plus ``total``: what the command imports."""
    with tempfile.TemporaryDirectory(prefix="bench-cli-") as d:
        args = [a.replace("{tmp}", d) for a in args]
        p = subprocess.run([sys.executable, "-X", "importtime", "-m", "sensorsched", *args], env=_cli_env(),
                           capture_output=True, text=True, check=True)
    by: dict[str, float] = {}
    for line in p.stderr.splitlines():
        parts = line.split("|")
        if not line.startswith("import time:") or len(parts) != 3 or not parts[0].split(":")[1].strip().isdigit():
            continue
        name = parts[2].strip()
        top = name.split(".")[0]
        if top == "sensorsched":
            top = "sensorsched._internal" if name.startswith("sensorsched._internal") else "sensorsched (public)"
        elif top.startswith("sensorsched_"):
            top = "plugins (sensorsched_*)"
        by[top] = by.get(top, 0.0) + int(parts[0].split(":")[1]) / 1e3
    by["total"] = sum(by.values())
    return by


def _profile_case(args: list[str]) -> dict[str, Any]:
    by = import_profile(args)
    return {"seconds": by["total"] / 1e3, "by_package": by}


def case_cli_start(command: str) -> dict[str, Any]:
    """One cold ``sensorsched`` command (a new process): ``validate`` or ``plugins``."""
    env = _cli_env()
    args = {"validate": ["validate", str(ROOT / "specs/examples/nominal.yaml")], "plugins": ["plugins"]}[command]
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "sensorsched", *args], check=True, env=env, stdout=subprocess.DEVNULL)
    return {"seconds": time.perf_counter() - t0}



# --- periodic-riccati's search and the dense process models (issue 23) -------------------------------------
def _field_problem(n: int, trial: int = 0) -> Any:
    """specs/examples/gaussian-field.yaml with n points on a circle of 50 n m (the spec's density: 20 points
    on 1000 m), trial ``trial``."""
    from sensorsched._internal.resolve import resolve
    from sensorsched._internal.spec import load_spec

    spec = load_spec(ROOT / "specs/examples/gaussian-field.yaml", trials=trial + 1,
                     overrides=[f"scenario.points.count={n}", f"scenario.path.perimeter={50.0 * n}"])
    return resolve(spec).points[0].problem(trial)


def _search_problems() -> list[tuple[str, Any, int]]:
    from sensorsched._internal.resolve import resolve
    from sensorsched._internal.spec import load_spec

    def trial0(path: str, *over: str) -> Any:
        return resolve(load_spec(ROOT / path, trials=1, overrides=list(over))).points[0].problem(0)

    return [("gaussian-field", trial0("specs/examples/gaussian-field.yaml"), 400),
            ("nominal N = 6", trial0("specs/examples/constant.yaml"), 200),
            ("acceleration a_max = 2", trial0("specs/examples/acceleration.yaml", "vehicle.a_max=2"), 200),
            ("paper-like N = 50", scenarios(50, range(1))[0], 2000)]


def case_periodic_search(repeats: int, reference: bool) -> dict[str, Any]:
    """periodic-riccati's local search alone (from the knockdown start, screen 24) on four problems; its
    evaluations per second with the per-region LPs and per-point peaks kept, and (reference) with every
    candidate scored by the whole LP and the whole exact evaluator."""
    import numpy as np

    from sensorsched_periodic.search import DwellScorer, MovePredictor, local_search

    obj = objective()
    rates: dict[str, list[float]] = {}
    total = {True: 0.0, False: 0.0}
    for name, p, J in _search_problems():
        pr = scheduler("periodic-riccati", J)
        kd, _ = pr.start(p, obj)
        cap, low = pr.capacity(p), pr.floor(p)
        low = np.minimum(low, cap)
        start = np.clip(np.asarray(kd.dwell, dtype=np.int64), low, None)
        rank = MovePredictor(p, obj, p.length - p.union_length)
        for reuse in ((True, False) if reference else (True,)):
            best = np.inf
            for _ in range(repeats):
                scorer = DwellScorer(p, obj, J, "auto", "highs", reuse=reuse)
                t0 = time.perf_counter()
                res = local_search(scorer, start, low, cap, 1000, screen=24, rank=rank)
                best = min(best, time.perf_counter() - t0)
            total[reuse] += best
            rates.setdefault(name, []).append(res.evaluations / best)
    note = "; ".join(f"{k}: {v[0]:.1f}" + (f" ({v[1]:.1f} without reuse)" if len(v) > 1 else "") + " evaluations/s"
                     for k, v in rates.items())
    out: dict[str, Any] = {"seconds": total[True], "reference_note": note}
    if reference:
        out["reference_seconds"] = total[False]
    return out


def case_field_trial(repeats: int, reference: bool) -> dict[str, Any]:
    """One trial of specs/examples/gaussian-field.yaml (4 schedulers, simulate and exact) through the Python
    API, serial, into a new directory."""
    import sensorsched
    from sensorsched._internal.spec import load_spec

    spec = load_spec(ROOT / "specs/examples/gaussian-field.yaml", trials=1, overrides=["executor=serial"])
    times = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as d:
            dt, _ = timed(lambda d=d: sensorsched.run(spec, out=Path(d) / "out", progress=False))
        times.append(dt)
    return {"seconds": statistics.median(times), "times": times}


def case_growth_field(repeats: int, reference: bool) -> dict[str, Any]:
    """The exact evaluator (knockdown's plan, spectral radius) on the Gaussian field at N = 20, 100, 400 (the
    spec's density), and periodic-riccati's cost per candidate at N = 20 and 100 (its limit is 200 points);
    the exponent is the least-squares slope of log time on log N."""
    import math

    from sensorsched.evaluate.periodic import steady_state

    obj = objective()
    ns = (20, 100, 400)
    ex: list[float] = []
    per_candidate: list[float] = []
    for n in ns:
        p = _field_problem(n)
        kd = scheduler("knockdown", 20 * n).plan(p, obj)
        runs = repeats if n < 400 else 1
        ex.append(min(timed(lambda p=p, kd=kd: steady_state(p, kd, [obj]))[0] for _ in range(runs)))
        if n <= 100:
            dt, s = timed(lambda p=p, n=n: scheduler("periodic-riccati", 20 * n).plan(p, obj))
            per_candidate.append(dt / s.diagnostics["evaluations"])

    def slope(x: list[int], y: list[float]) -> float:
        lx, ly = [math.log(v) for v in x], [math.log(v) for v in y]
        mx, my = sum(lx) / len(lx), sum(ly) / len(ly)
        return sum((a - mx) * (b - my) for a, b in zip(lx, ly, strict=True)) / sum((a - mx) ** 2 for a in lx)

    note = (f"exact at N = 20, 100, 400: {', '.join(f'{t:.3g}' for t in ex)} s, exponent {slope(list(ns), ex):.2f}; "
            f"periodic-riccati per candidate at N = 20, 100: {', '.join(f'{t:.3g}' for t in per_candidate)} s, "
            f"exponent {slope([20, 100], per_candidate):.2f}")
    return {"seconds": ex[-1], "times": ex, "reference_note": note}


def _periodic_cases(c: dict[str, Case]) -> None:
    """Register the issue-23 cases of periodic-riccati and the dense models."""
    c["periodic-search"] = Case("periodic-riccati's search alone on gaussian-field, nominal, acceleration (a_max 2) "
                                "and N = 50 (reference: no reuse between candidates)",
                                lambda r, ref: case_periodic_search(r, ref), 3, section="dense")
    c["field-trial"] = Case("one trial of specs/examples/gaussian-field.yaml, serial (4 schedulers, simulate and "
                            "exact)", lambda r, ref: case_field_trial(r, ref), 3, section="dense")
    c["growth-field"] = Case("the Gaussian field at N = 20, 100, 400: exact evaluator and periodic-riccati",
                             lambda r, ref: case_growth_field(r, ref), 1, timeout=3600.0, section="dense")


DENSE = ("periodic-search", "field-trial", "growth-field")


def _dense_section(kept: dict[str, dict[str, Any]]) -> list[str]:
    """The section of periodic-riccati's search and the Gaussian field (issue 23)."""
    L = ["", "## Searches and dense process models", "",
         f"`python benchmarks/run.py --only {' '.join(DENSE)}`. periodic-search: the local search alone "
         "(reference: the same search with every candidate scored by the whole LP and the whole exact "
         "evaluator, no reuse between candidates); growth-field: the exact evaluator on knockdown's plan and "
         "periodic-riccati's time per candidate on `specs/examples/gaussian-field.yaml` at the spec's density, "
         "the exponent the least-squares slope of log time on log N.", "",
         "| case | what | seconds | reference (s) | reference / new | notes | measured |",
         "|---|---|---|---|---|---|---|"]
    for name in DENSE:
        r = kept.get(name)
        what = CASES[name].what
        if r is None or "error" in r:
            L.append(f"| {name} | {what} | {'not measured yet' if r is None else 'error: ' + r['error']} | | | | |")
            continue
        ref = r.get("reference_seconds")
        ratio = "-" if ref is None else f"{ref / r['seconds']:.1f}"
        notes = r.get("reference_note", "") or ", ".join(f"{t:.3g}" for t in r.get("times", []))
        L.append(f"| {name} | {what} | {r['seconds']:.3f} | {'-' if ref is None else f'{ref:.3f}'} | "
                 f"{ratio} | {notes} | "
                 f"{r.get('measured', '')} at `{r.get('commit', '')}` |")
    return L

@dataclass(frozen=True)
class Case:
    what: str
    run: Callable[[int, bool], dict[str, Any]]
    repeats: int
    goal: float | None = None
    cold: bool = False  # each repeat is a new process
    section: str = ""  # "": the main table; "scale", "cli": a section of its own, kept between runs
    on_request: bool = False  # only with --only
    timeout: float | None = None


def _cases() -> dict[str, Case]:
    c: dict[str, Case] = {
        "paper-processes": Case("all of specs/paper cold, default executor (processes, 2 workers)",
                                lambda r, ref: case_paper("processes", r), 3, 5.0, cold=True),
        "paper-serial": Case("all of specs/paper cold, serial", lambda r, ref: case_paper("serial", r), 2, cold=True),
        "paper-forkserver": Case("all of specs/paper cold, processes started by the forkserver (the choice on "
                                 "Python >= 3.12 or with other threads alive)",
                                 lambda r, ref: case_paper("processes", r, "forkserver"), 2, cold=True),
    }
    for kind in ("constant", "first-order", "knockdown"):
        c[f"plans-paper-{kind}"] = Case(f"{kind} plans of all 1500 specs/paper trial scenarios (N = 2 to 8, J = 200)",
                                        (lambda r, ref, kind=kind: case_paper_plans(kind, r)), 3)
    for kind in ("constant", "first-order", "knockdown"):
        for n, J in ((6, 200), (50, 2000), (1000, 10_000)):
            goal = 1.0 if (kind, n) == ("knockdown", 1000) else None
            c[f"plan-{kind}-N{n}"] = Case(f"one {kind} plan, N = {n}, J = {J}",
                                          (lambda r, ref, kind=kind, n=n, J=J: case_plan(kind, n, J, r, ref)), 3, goal)
    for n, J in ((6, 200), (50, 2000), (200, 2000)):
        c[f"plan-periodic-riccati-N{n}"] = Case(
            f"one periodic-riccati plan, N = {n}, J = {J}, full W (80 m)",
            (lambda r, ref, n=n, J=J: case_plan("periodic-riccati", n, J, r, ref)), 3 if n < 200 else 1)
    c["simulate-1000x10-N6"] = Case("time domain, 1000 trials x 10 initial positions, N = 6, 600 s (simulate_many)",
                                    lambda r, ref: case_simulate_many(1000, 10, r, ref), 3)
    c["simulate-N1000-3cycles"] = Case("time domain, N = 1000, 50 km, three cycles of the knockdown plan",
                                       lambda r, ref: case_simulate_big(1000, 3, r, ref), 3, 1.0)
    for n in (6, 50):
        c[f"exact-fullW-N{n}"] = Case(f"exact evaluator, full W (80 m + 1 % nugget), N = {n}, knockdown plan",
                                      (lambda r, ref, n=n: case_exact(n, r, ref)), 3)
    c["exact-fullW-N200"] = Case("exact evaluator, full W (80 m + 1 % nugget), N = 200, knockdown plan; "
                                 "median over 5 scenarios (trials 0-4), one timing each",
                                 lambda r, ref: case_exact(200, r, ref, draws=5), 5, 2.0)
    c["exact-fullW-N200-dense"] = Case("exact evaluator, N = 200, W correlated over 3 km (one block; stress)",
                                       lambda r, ref: case_exact(200, r, False, length=3000.0), 1)
    for k in (3, 4, 5, 6):
        c[f"scale-1e{k}"] = Case(f"10^{k} trials of benchmarks/scale.yaml (constant and knockdown, simulate, one "
                                 "initial position), records in trials.jsonl.gz, lazy Results",
                                 (lambda r, ref, k=k: case_scale(10**k)), 1, section="scale",
                                 on_request=k == 6, timeout=6 * 3600.0 if k == 6 else None)
    c["cli-paper"] = Case("all of specs/paper through six `sensorsched run` commands, cold, one after the other",
                          lambda r, ref: case_cli_paper(), 5, 4.0, cold=True, section="cli")
    c["cli-paper-one-process"] = Case("the same six specs through the Python API in one new process (what the six "
                                      "commands cost without their starts)", lambda r, ref: case_cli_one_process(),
                                      3, cold=True, section="cli")
    for name, args in (("validate", ["validate", str(ROOT / "specs/examples/nominal.yaml")]),
                       ("run", ["run", str(ROOT / "specs/paper/table1.yaml"), "--out", "{tmp}/out", "-q"])):
        c[f"import-{name}"] = Case(f"import profile of a cold `sensorsched {name}`",
                                   (lambda r, ref, args=args: _profile_case(args)), 1, cold=True, section="cli")
    c["cli-first-trial"] = Case("`sensorsched run specs/examples/nominal.yaml -v`, cold: until its `running:` line",
                                lambda r, ref: case_cli_first_trial(), 5, 0.5, cold=True, section="cli")
    for cmd in ("validate", "plugins"):
        c[f"cli-{cmd}"] = Case(f"`sensorsched {cmd}`" + (" specs/examples/nominal.yaml" if cmd == "validate" else "")
                               + ", one cold command", (lambda r, ref, cmd=cmd: case_cli_start(cmd)), 7, 0.3,
                               cold=True, section="cli")
    import trajectory_cases as tc

    c["trajectory-pad"] = Case("pad every trajectory the acceleration spec pads (all 100 trial-points), new against "
                               "the 9e46ddd reference", lambda r, ref: tc.case_pad(r), 3, section="trajectory")
    c["trajectory-vs-toppra"] = Case("the limiter against toppra's time-optimal parameterisation on the same plans "
                                     "and limits", lambda r, ref: tc.case_toppra(r), 3, section="trajectory")
    c["acceleration-cost"] = Case("`sensorsched run specs/examples/acceleration.yaml` against the same 100 "
                                  "trial-points with a_max: null", lambda r, ref: tc.case_cost(r), 2,
                                  section="trajectory", on_request=True)
    c["acceleration-growth"] = Case("one trial (constant, knockdown; simulate, exact) on circles of N = 10, 40, "
                                    "160 points with a_max = 2 and without; the profile at N = 40, 160",
                                    lambda r, ref: tc.case_growth(r), 5, section="trajectory", on_request=True)
    c["trajectory-results"] = Case("acceleration.yaml and geo-route.yaml with the reference's trajectory code "
                                   "against the new: results.csv row by row", lambda r, ref: tc.case_results(r), 1,
                                   section="trajectory", on_request=True, timeout=7200.0)
    import field_team
    import growth

    c["field-team"] = Case("all 5 trials of specs/examples/field-team.yaml through `sensorsched run`, against "
                           "a_max: null", lambda r, ref: field_team.case_field_team(r), 2, section="field-team",
                           on_request=True, timeout=3600.0)
    c["growth"] = Case("per-trial time of every scheduler and evaluator with a_max against N = 10, 100, 1000 "
                       "points and K = 1, 4, 16 vehicles", lambda r, ref: growth.case_growth(r), 1,
                       section="growth", on_request=True, timeout=14400.0)
    c["growth-profile"] = Case("where the time of a team goes: cProfile of constant exact at K = 16 and team "
                               "knockdown exact at K = 4 (100 points)", lambda r, ref: growth.case_growth_profile(r),
                               1, section="growth", on_request=True, timeout=3600.0)
    _periodic_cases(c)
    return c


CASES = _cases()


# --- the child: one case ---------------------------------------------------------------------------------
def child(name: str, repeats: int, reference: bool, fraction: float) -> dict[str, Any]:
    """Run one case in this process. Memory is watched from the parent (:class:`_TreeWatch`), so this
    process runs no thread of its own, as a real run would (a second thread changes how the processes
    executor starts its workers)."""
    os.environ.setdefault("SENSORSCHED_PLUGINS", PLUGINS)
    warnings.simplefilter("ignore")
    if name == "reference-paper":
        out = case_reference_paper(fraction)
    else:
        out = CASES[name].run(repeats, reference)
    out["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    out["workers_peak_rss_mib"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    out["all_processes_peak_rss_mib"] = out["peak_rss_mib"]
    return out


# --- the parent: run, watch, collect, write ----------------------------------------------------------------
class _TreeWatch:
    """Peak RSS of a case process's descendants (the executor's workers) and of the whole tree, sampled
    every 20 ms from the parent."""

    def __init__(self, pid: int) -> None:
        self.pid = pid
        self.worker_max = 0.0
        self.total_max = 0.0
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._loop, daemon=True)

    def _loop(self) -> None:
        try:
            import psutil
        except ImportError:  # pragma: no cover
            return
        try:
            proc = psutil.Process(self.pid)
        except psutil.Error:
            return
        while not self._stop.is_set():
            try:
                kids = [k.memory_info().rss for k in proc.children(recursive=True)]
                own = proc.memory_info().rss
            except psutil.Error:
                kids, own = [], 0
            if kids:
                self.worker_max = max(self.worker_max, max(kids) / 2**20)
            self.total_max = max(self.total_max, (own + sum(kids)) / 2**20)
            self._stop.wait(0.02)

    def __enter__(self) -> _TreeWatch:
        self._t.start()
        return self

    def __exit__(self, *a: Any) -> None:
        self._stop.set()
        self._t.join()


def _spawn(args: list[str], timeout: float) -> dict[str, Any]:
    proc = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT)
    with _TreeWatch(proc.pid) as mem:
        try:
            stdout, stderr = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            return {"error": f"did not finish within {timeout:.0f} s"}
    lines = stdout.strip().splitlines()
    if proc.returncode != 0 or not lines:
        tail = (stderr.strip().splitlines() or ["failed"])[-1]
        return {"error": tail}
    out = json.loads(lines[-1])
    out["workers_peak_rss_mib"] = max(out["workers_peak_rss_mib"], mem.worker_max)
    out["all_processes_peak_rss_mib"] = max(out["all_processes_peak_rss_mib"], mem.total_max)
    return out


def run_case(name: str, reference: bool, fraction: float, timeout: float) -> dict[str, Any]:
    if name == "reference-paper":
        return _spawn(["--case", name, "--fraction", str(fraction)], timeout)
    case = CASES[name]
    ref = ["--reference"] if reference else []
    timeout = case.timeout or timeout
    if not case.cold:
        return _spawn(["--case", name, "--repeats", str(case.repeats), *ref], timeout)
    runs = [_spawn(["--case", name, "--repeats", "1", *ref], timeout) for _ in range(case.repeats)]
    bad = [r for r in runs if "error" in r]
    if bad:
        return bad[0]
    out = dict(runs[int(statistics.median_low(range(len(runs))))])
    secs = sorted(r["seconds"] for r in runs)
    out["seconds"] = statistics.median(secs)
    out["times"] = [r["seconds"] for r in runs]
    for key in ("peak_rss_mib", "workers_peak_rss_mib", "all_processes_peak_rss_mib"):
        out[key] = max(r[key] for r in runs)
    out["fastest"] = secs[0]
    if "per_spec" in runs[0]:
        out["per_spec"] = {s: statistics.median(r["per_spec"][s] for r in runs) for s in PAPER}
    return out


def machine() -> tuple[str, str]:
    cpu = "unknown CPU"
    try:
        for ln in Path("/proc/cpuinfo").read_text().splitlines():
            if ln.startswith("model name"):
                cpu = ln.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    pkgs = []
    for p in ("sensorsched", "numpy", "scipy", "pulp", "highspy", "control", "threadpoolctl", "psutil", "pydantic"):
        try:
            pkgs.append(f"{p} {metadata.version(p)}")
        except metadata.PackageNotFoundError:
            pass
    try:
        import numpy as np

        blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]["name"]  # type: ignore[index]
        pkgs.append(f"BLAS {blas}")
    except Exception:
        pass
    return (f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, "
            f"Python {platform.python_version()}"), ", ".join(pkgs)


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT,
                              timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _fmt(x: float | None, digits: int = 3) -> str:
    if x is None:
        return "-"
    return f"{x:.{digits}f}" if x < 100 else f"{x:.0f}"


def report(results: dict[str, dict[str, Any]], started: float, fraction: float) -> str:
    cpu, pkgs = machine()
    L = ["# Benchmarks", "",
         f"Written by `python benchmarks/run.py` on {time.strftime('%Y-%m-%d %H:%M')} at commit `{_commit()}`; "
         f"the whole run took {(time.time() - started) / 60:.1f} min.", "",
         f"- Machine: {cpu}.", f"- Packages: {pkgs}.", "",
         "Median wall time (s) over the repeats. Paper cases: the six specs of `specs/paper/` through the Python "
         "API (`sensorsched.run(spec, out=<empty directory>, executor=...)`) one after the other in one process, "
         "each repeat a new process (cold: nothing imported, cached or stored); the time is that of the six "
         "`run` calls. Other cases: inputs built first, one warm-up call, then the call itself timed per repeat. "
         "Peak RSS: `ru_maxrss` of the case's own process; workers: the largest worker process (psutil, "
         "sampled every 20 ms); all: the largest sum over the process and its workers.", "",
         "| case | what | framework (s) | repeats | reference (s) | reference / framework | peak RSS MiB "
         "(own / worker / all) | goal | notes |",
         "|---|---|---|---|---|---|---|---|---|"]
    ref_paper = results.get("reference-paper", {})
    for name, r in results.items():
        if name == "reference-paper" or CASES[name].section:
            continue
        case = CASES[name]
        goal = "" if case.goal is None else f"< {case.goal:g} s"
        if "error" in r:
            L.append(f"| {name} | {case.what} | - | - | - | - | - | {goal} | error: {r['error']} |")
            continue
        secs = r["seconds"]
        ref_s = r.get("reference_seconds")
        if name.startswith("paper-") and "error" not in ref_paper and ref_paper:
            ref_s = ref_paper["seconds"]
        ratio = f"{ref_s / secs:.1f}" if ref_s else "-"
        if goal:
            goal += ": **met**" if secs < case.goal else ": **not met**"  # type: ignore[operator]
        if name == "paper-processes" and ref_s:
            goal += f"; ratio >= 30: **{'met' if ref_s / secs >= 30 else 'not met'}**"
        mem = (f"{r['peak_rss_mib']:.0f} / {r['workers_peak_rss_mib']:.0f} / {r['all_processes_peak_rss_mib']:.0f}")
        notes = []
        for k in ("trials", "start_method", "plans", "per_plan_ms", "runs", "samples", "cycle_time", "patterns",
                  "block_steady_states", "largest_block", "slowest", "steps", "exact_scores",
                  "worst_relative_difference", "reference_note"):
            if k in r:
                v = r[k]
                notes.append(f"{k.replace('_', ' ')} {v:.3g}" if isinstance(v, float) else f"{k.replace('_', ' ')} {v}")
        if "times" in r and len(r["times"]) > 1:
            notes.append("times " + ", ".join(f"{t:.3f}" for t in r["times"]))
        reps = len(r["times"]) if "times" in r else case.repeats
        L.append(f"| {name} | {case.what} | {_fmt(secs)} | {reps} "
                 f"| {_fmt(ref_s, 2)} | {ratio} | {mem} | {goal} | {'; '.join(notes)} |")
    L += ["", "## Goals", "", "| goal | measured | status |", "|---|---|---|"]

    def sec(name: str) -> float | None:
        r = results.get(name, {})
        return None if "error" in r or "seconds" not in r else float(r["seconds"])

    pp, ref_total = sec("paper-processes"), (ref_paper.get("seconds") if "error" not in ref_paper else None)
    goals = [("specs/paper cold, default executor, < 5 s", pp, 5.0),
             ("knockdown plan N = 1000, J = 10000, < 1 s", sec("plan-knockdown-N1000"), 1.0),
             ("time domain N = 1000, three cycles, < 1 s", sec("simulate-N1000-3cycles"), 1.0),
             ("exact evaluator, full W, N = 200, < 2 s (median of five draws)", sec("exact-fullW-N200"), 2.0)]
    for what, v, lim in goals:
        L.append(f"| {what} | {'-' if v is None else f'{v:.3f} s'} | "
                 f"{'-' if v is None else ('met' if v < lim else 'not met')} |")
    slow = results.get("exact-fullW-N200", {}).get("slowest")
    if slow is not None:
        L.append(f"| ... slowest of the five draws < 2 s | {slow:.3f} s | {'met' if slow < 2 else 'not met'} |")
    if pp and ref_total:
        L.append(f"| reference / framework (paper set, processes) >= 30 | {ref_total / pp:.1f} | "
                 f"{'met' if ref_total / pp >= 30 else 'not met'} |")
    peaks = [(max(r.get("all_processes_peak_rss_mib", 0), r.get("peak_rss_mib", 0)), n) for n, r in results.items()
             if "error" not in r]
    if peaks:
        top, who = max(peaks)
        L.append(f"| peak RSS < 1 GiB in every case (own process plus workers) | {top:.0f} MiB ({who}) | "
                 f"{'met' if top < 1024 else 'not met'} |")
    if ref_paper:
        L += ["", "## Paper set by spec", ""]
        if "error" in ref_paper:
            L.append(f"Reference: error: {ref_paper['error']}")
        else:
            frac = ref_paper["fraction"]
            L += [f"Reference run on {frac:.0%} of each spec's trials (at least one) and extrapolated per trial"
                  f"{'' if frac < 1 else ' (here: all trials, no extrapolation)'}; it was checked against the "
                  f"framework on those trials: {ref_paper['rows_compared']} rows (spectral radius, every "
                  f"scheduler and initial position), worst relative difference "
                  f"{ref_paper['worst_relative_difference']:.2g} (asserted <= {TOL:g}). Reference peak RSS "
                  f"{ref_paper['peak_rss_mib']:.0f} MiB.", "",
                  "| spec | trials per sweep point | framework, processes (s) | framework, serial (s) | "
                  "reference (s) | ratio (processes) | ratio (serial) |", "|---|---|---|---|---|---|---|"]
            pp = results.get("paper-processes", {}).get("per_spec", {})
            ps = results.get("paper-serial", {}).get("per_spec", {})
            for s in PAPER:
                rr = ref_paper["per_spec"][s]
                a, b = pp.get(s), ps.get(s)
                L.append(f"| {s} | {rr['trials']} | {_fmt(a)} | {_fmt(b)} | {_fmt(rr['estimate_s'], 2)} | "
                         f"{rr['estimate_s'] / a if a else float('nan'):.1f} | "
                         f"{rr['estimate_s'] / b if b else float('nan'):.1f} |")
    return "\n".join(L) + "\n"


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", help=argparse.SUPPRESS)
    ap.add_argument("--repeats", type=int, default=1, help=argparse.SUPPRESS)
    ap.add_argument("--reference", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--fraction", type=float, default=1.0, help=argparse.SUPPRESS)
    ap.add_argument("--only", nargs="*", help="run only these cases (see --list)")
    ap.add_argument("--list", action="store_true", help="list the cases")
    ap.add_argument("--render", action="store_true",
                    help="run nothing: write results.md again from the kept sections (sections.json)")
    ap.add_argument("--no-reference", action="store_true", help="skip the reference implementation")
    ap.add_argument("--reference-fraction", type=float, default=1.0,
                    help="fraction of each paper spec's trials the reference runs (default: all)")
    ap.add_argument("--timeout", type=float, default=1500.0, help="seconds per case process")
    ap.add_argument("--out", default=str(HERE / "results.md"))
    a = ap.parse_args(argv)
    if a.case:
        print(json.dumps(child(a.case, a.repeats, a.reference, a.fraction), default=float))
        return 0
    if a.list:
        for name, c in CASES.items():
            print(f"{name}: {c.what}")
        print("reference-paper: the reference implementation on specs/paper")
        return 0
    started = time.time()
    names = [] if a.render else (a.only or [n for n, c in CASES.items() if not c.on_request])
    if not (a.render or a.no_reference) and (a.only is None or any(n.startswith("paper-") for n in names)):
        names = [n for n in names if n != "reference-paper"] + ["reference-paper"]
    results: dict[str, dict[str, Any]] = {}
    for name in names:
        t = time.perf_counter()
        results[name] = run_case(name, not a.no_reference, a.reference_fraction, a.timeout)
        results[name]["case_wall_s"] = time.perf_counter() - t
        results[name]["measured"] = time.strftime("%Y-%m-%d %H:%M")
        results[name]["commit"] = _commit()
        print(f"{name}: {time.perf_counter() - t:.1f} s {json.dumps(results[name], default=float)[:300]}",
              file=sys.stderr, flush=True)
    # cases with a section of their own keep their last measurement in SECTIONS, so that one of them
    # (the 10^6 trials) can be measured alone without the others being lost
    kept = json.loads(SECTIONS.read_text()) if SECTIONS.exists() else {}
    kept.update({n: r for n, r in results.items() if n in CASES and CASES[n].section})
    SECTIONS.write_text(json.dumps(kept, indent=1, default=float, sort_keys=True) + "\n")
    main_results = {n: r for n, r in results.items() if n not in CASES or not CASES[n].section}
    out = Path(a.out)
    if main_results or not out.exists():
        text = report(main_results, started, a.reference_fraction)
    else:  # only section cases ran: the main table stays as it was measured
        old = out.read_text()
        text = old[:old.index("\n## Scale")] + "\n" if "\n## Scale" in old else old
    text = text.rstrip("\n") + "\n" + sections(kept)
    out.write_text(text)
    print(text)
    return 0


SECTIONS = HERE / "sections.json"


def sections(kept: dict[str, dict[str, Any]]) -> str:
    """The scale and command-line sections of results.md, from the last measurement of each case."""
    L = ["", "## Scale", "",
         "`python benchmarks/run.py --only scale-1e3 scale-1e4 scale-1e5` (and `--only scale-1e6` alone, which "
         "takes long): the trials of `benchmarks/scale.yaml` through `sensorsched.run(spec, out=<new "
         "directory>, records=\"gz\", lazy=True)` with the default executor (processes, 2 workers), timed "
         "from the call to the returned Results (the export included). Parent: the process that calls `run` "
         "(it stores every trial and writes the export); its peak RSS is `ru_maxrss`. Bytes: every file of "
         "the directory after the run, per trial. Load: the 1-minute load average before and after (2 cores; "
         "above 2, other work shared the machine).", "",
         "| trials | wall (s) | trials / s | parent CPU ms / trial | workers' CPU ms / trial | parent peak RSS MiB "
         "| workers' peak RSS MiB | bytes / trial (all) | store.sqlite | results.csv | trials.jsonl.gz "
         "| load before / after | measured |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    rate: dict[int, float] = {}
    peak: dict[int, float] = {}
    for k in (3, 4, 5, 6):
        r = kept.get(f"scale-1e{k}")
        if r is None:
            L.append(f"| 10^{k} | not measured yet | | | | | | | | | | | |")
            continue
        if "error" in r:
            L.append(f"| 10^{k} | error: {r['error']} | | | | | | | | | | | |")
            continue
        n = r["trials"]
        b = r["bytes"]
        rate[k], peak[k] = r["trials_per_s"], r["peak_rss_mib"]
        L.append(f"| 10^{k} | {r['seconds']:.1f} | {r['trials_per_s']:.0f} | {r['parent_cpu_ms_per_trial']:.3f} | "
                 f"{r.get('workers_cpu_ms_per_trial', float('nan')):.2f} | "
                 f"{r['peak_rss_mib']:.0f} | {r['workers_peak_rss_mib']:.0f} | {r['bytes_per_trial']:.0f} | "
                 f"{b.get('store.sqlite', 0) / n:.0f} | {b.get('results.csv', 0) / n:.0f} | "
                 f"{b.get('trials.jsonl.gz', 0) / n:.0f} | {r['load_before']:.1f} / {r['load_after']:.1f} | "
                 f"{r.get('measured', '')} at `{r.get('commit', '')}`, case took "
                 f"{r.get('case_wall_s', 0) / 60:.1f} min |")
    L += ["", "| goal | measured | status |", "|---|---|---|"]
    if 4 in rate and 6 in rate:
        ratio = rate[6] / rate[4]
        L.append(f"| throughput at 10^6 within 10 % of that at 10^4 | {ratio:.3f} of it | "
                 f"{'met' if ratio >= 0.9 else 'not met'} |")
    else:
        L.append("| throughput at 10^6 within 10 % of that at 10^4 | - | not measured |")
    if 6 in peak:
        L.append(f"| parent peak RSS at 10^6 below 500 MiB | {peak[6]:.0f} MiB | "
                 f"{'met' if peak[6] < 500 else 'not met'} |")
    else:
        L.append("| parent peak RSS at 10^6 below 500 MiB | - | not measured |")
    L += ["", "## Command line", "",
          "`python benchmarks/run.py --only cli-paper cli-paper-one-process cli-first-trial cli-validate "
          "cli-plugins import-validate import-run`: each repeat a new process started by the harness, as a user "
          "runs the command (cold: nothing imported; the file system's cache and Python's bytecode cache are "
          "warm). `cli-paper` is the six `specs/paper` specs through six `sensorsched run SPEC --out <new "
          "directory> -q` commands one after the other; the time is the wall time of the six. "
          "`cli-first-trial` is the time until a small run says `running:` (the spec loaded and resolved, its "
          "directory made, the first trials handed out).", "",
          "| case | what | median (s) | fastest (s) | repeats | goal | times |", "|---|---|---|---|---|---|---|"]
    for name in ("cli-paper", "cli-paper-one-process", "cli-first-trial", "cli-validate", "cli-plugins"):
        r = kept.get(name)
        case = CASES[name]
        if r is None or "error" in r:
            L.append(f"| {name} | {case.what} | {'-' if r is None else 'error: ' + r['error']} | | | | |")
            continue
        goal = f"< {case.goal:g} s: **{'met' if r['seconds'] < (case.goal or 0) else 'not met'}**" if case.goal else ""
        L.append(f"| {name} | {case.what} | {r['seconds']:.3f} | {r.get('fastest', r['seconds']):.3f} | "
                 f"{len(r.get('times', [1]))} | {goal} | {', '.join(f'{t:.3f}' for t in r.get('times', []))} |")
    L += _cli_why(kept)
    L += _trajectory_section(kept)
    import growth

    L += growth.section(kept.get("growth"))
    L += growth.profile_section(kept.get("growth-profile"))
    import field_team

    L += field_team.section(kept.get("field-team"))
    L += _dense_section(kept)
    return "\n".join(L) + "\n"


def _cli_why(kept: dict[str, dict[str, Any]]) -> list[str]:
    """Where the six commands' time goes: each spec as a command against the same spec in one process, and
    what a cold command imports (the profile behind a goal not met)."""
    cli, one = kept.get("cli-paper"), kept.get("cli-paper-one-process")
    L: list[str] = []
    if cli and one and "per_spec" in cli and "per_spec" in one:
        L += ["", "Per spec (median of the repeats): the command against the same run in one process; the "
              "difference is what each command pays to start (interpreter, imports, plugins, worker processes) "
              "and to exit.", "", "| spec | command (s) | in one process (s) | start and exit (s) |",
              "|---|---|---|---|"]
        extra = []
        for s in PAPER:
            a, b = cli["per_spec"][s], one["per_spec"][s]
            extra.append(a - b)
            L.append(f"| {s} | {a:.3f} | {b:.3f} | {a - b:.3f} |")
        compute = sum(one["per_spec"].values())
        room = (4.0 - compute) / len(PAPER)
        v = kept.get("cli-validate", {}).get("seconds")
        L += ["", f"The six runs take {compute:.2f} s in one process (its first run pays the lazy imports and the "
              f"worker start, so fig4c-points shows little start); as six commands they add {sum(extra):.2f} s of "
              f"starts and exits ({statistics.median(extra):.2f} s median each). Under 4 s with this compute, "
              f"each command could spend {room:.2f} s starting and exiting"
              + (f", less than a cold `sensorsched validate` takes ({v:.3f} s)" if v is not None and v > room else "")
              + ": the goal needs less compute too, not only a faster start. What a cold command imports:"]
    for name, what in (("import-validate", "`sensorsched validate specs/examples/nominal.yaml`"),
                       ("import-run", "`sensorsched run specs/paper/table1.yaml` (serial: 1 trial)")):
        prof = kept.get(name)
        if not prof or "by_package" not in prof:
            continue
        by = prof["by_package"]
        top = sorted(((k, v) for k, v in by.items() if k != "total"), key=lambda kv: -kv[1])
        shown = top[:8]
        rest = sum(v for _, v in top[8:])
        L += ["", f"Import profile of {what}: self time by package, `python -X importtime` (which slows imports "
              f"somewhat), one cold run, {by['total']:.0f} ms in all: "
              + ", ".join(f"{k} {v:.0f}" for k, v in shown) + f", everything else {rest:.0f} ms."]
    return L


def _measured(r: dict[str, Any]) -> str:
    return f"{r.get('measured', '')} at `{r.get('commit', '')}`"


def _trajectory_section(kept: dict[str, dict[str, Any]]) -> list[str]:
    """The trajectory section of results.md: the closed-form trajectory arithmetic against the 9e46ddd loops
    (benchmarks/trajectory_reference.py) and toppra, and what acceleration limits cost a whole run."""
    L = ["", "## Trajectories", "",
         "`python benchmarks/run.py --only trajectory-pad trajectory-vs-toppra` (and, on request, `--only "
         "acceleration-cost`, `--only acceleration-growth`, `--only trajectory-results`; "
         "benchmarks/trajectory_cases.py). Inputs are the calls the framework makes: the spec runs serially "
         "in the case's process with every call of `limit`, `slow_to` and `pad_trajectory` recorded. The "
         "reference is the code of 9e46ddd (`benchmarks/trajectory_reference.py`: the J x J limiter, the "
         "per-knot `cap_speed`, the bisection in `slow_to`); toppra is `toppra.algorithm.TOPPRA` (seidel "
         "solver) on the loop unrolled three laps (the middle lap is the loop's), the 1-D path theta(s) = s, "
         "the plan's speeds as a varying velocity limit and a_max as the acceleration limit, gridpoints at the "
         "segment ends.", "",
         "| case | what | new (s) | reference (s) | reference / new | goal | notes | measured |",
         "|---|---|---|---|---|---|---|---|"]

    def row(name: str, goal: str, notes: list[str], new: float | None = None, other: float | None = None) -> None:
        r = kept.get(name)
        what = CASES[name].what
        if r is None or "error" in r:
            L.append(f"| {name} | {what} | {'not measured yet' if r is None else 'error: ' + r['error']} "
                     "| | | | | |")
            return
        a = r["seconds"] if new is None else new
        b = r.get("reference_seconds") if other is None else other
        L.append(f"| {name} | {what} | {_fmt(a)} | {_fmt(b, 2)} | {f'{b / a:.1f}' if b else '-'} | {goal} "
                 f"| {'; '.join(notes)} | {_measured(r)} |")

    r = kept.get("trajectory-pad", {})
    if "seconds" in r:
        ratio = r["reference_seconds"] / r["seconds"]
        row("trajectory-pad", f">= 100x: **{'met' if ratio >= 100 else 'not met'}**",
            [f"{r['pads']} pads (reference on {r['pads_reference']}, scaled per pad)",
             f"{r['per_pad_ms']:.3f} ms per pad against {r['reference_per_pad_ms']:.0f} ms",
             f"knots per trajectory median {r['knots_median']:.0f}, max {r['knots_max']}",
             f"T rate whole to {r['worst_residual_new']:.2g} (reference {r['worst_residual_reference']:.2g})",
             f"padded T new against reference {r['worst_cycle_time_difference']:.2g} (the bisection's stop)",
             f"new pad against the reference's cap_speed at the new cap {r['worst_root_difference']:.2g}",
             f"limit: {r['limit_calls']} calls {r['limit_seconds']:.3f} s against "
             f"{r['limit_reference_seconds']:.2f} s, difference {r['limit_worst_difference']:.2g}"])
    else:
        row("trajectory-pad", ">= 100x", [])
    r = kept.get("trajectory-vs-toppra", {})
    if "seconds" in r:
        ratio = r["reference_seconds"] / r["seconds"]
        row("trajectory-vs-toppra", f"faster than toppra: **{'met' if ratio > 1 else 'not met'}**",
            [f"{r['plans']} plans, {r['gridpoints']} gridpoints compared",
             f"worst relative difference {r['worst_relative_difference']:.2g} (asserted <= 1e-06)",
             f"{r['per_plan_ms']:.3f} ms per plan against {r['toppra_per_plan_ms']:.1f} ms "
             f"(toppra solve alone {r['toppra_solve_seconds']:.2f} s, building {r['toppra_build_seconds']:.2f} s)"])
    else:
        row("trajectory-vs-toppra", "faster than toppra", [])
    r = kept.get("acceleration-cost", {})
    if "seconds" in r:
        L.append(f"| acceleration-cost | {CASES['acceleration-cost'].what} | {_fmt(r['seconds'])} "
                 f"| {_fmt(r['unlimited_seconds'])} (a_max: null) | {r['ratio']:.2f} (limited / unlimited) "
                 f"| <= 2x: **{'met' if r['ratio'] <= 2 else 'not met'}** "
                 f"| times {', '.join(f'{t:.1f}' for t in r['times'])}; unlimited "
                 f"{', '.join(f'{t:.1f}' for t in r['unlimited_times'])}; 1-min load "
                 f"{', '.join(f'{x:.1f}' for x in r['load'])} | {_measured(r)} |")
    else:
        row("acceleration-cost", "<= 2x", [])
    g = kept.get("acceleration-growth")
    if g and "warm" in g:
        L += ["", "Growth (`--only acceleration-growth`): one trial of constant speed and knockdown (200 segments, "
              "simulate and exact, serial, the acceleration spec's evaluation) on circles with N points and "
              "61 N + 7 m of path. Warm: in one process after a warm-up, median of the repeats; cold: one "
              f"`sensorsched run` command, start-up included. {_measured(g)}.", "",
              "| N | warm, a_max = 2 (s) | warm, unlimited (s) | ratio | cold, a_max = 2 (s) | cold, unlimited (s) |",
              "|---|---|---|---|---|---|"]
        for n in (10, 40, 160):
            a, b = g["warm"][f"N{n}-a2"], g["warm"][f"N{n}-null"]
            L.append(f"| {n} | {a:.3f} | {b:.3f} | {a / b:.2f} | {g['cold'][f'N{n}-a2']:.2f} "
                     f"| {g['cold'][f'N{n}-null']:.2f} |")
        L += ["", f"Fitted exponent of the warm trial time from N = 40 to 160: {g['exponent_a2']:.2f} with a_max = 2, "
              f"{g['exponent_null']:.2f} without."]
        for n, p in g["profile"].items():
            ar = p["areas"]
            tot = p["total_s"]
            L += ["", f"Profile at {n}, a_max = 2 (cProfile, own time, {tot:.2f} s in all): trajectory.py "
                  f"{ar['trajectory.py']:.3f} s, knockdown's acceleration kernel {ar['knockdown accel/']:.3f} s, "
                  f"lp.py {ar['lp.py']:.3f} s, everything else {ar['other']:.3f} s. Most own time: "
                  + "; ".join(f"`{t['function']}` {t['own_s']:.3f} s" for t in p["top"][:8]) + "."]
    r = kept.get("trajectory-results")
    if r and "per_spec" in r:
        L += ["", "Whole specs (`--only trajectory-results`): each spec run serially twice in one process, once "
              "with the reference's trajectory functions in place of the new ones; results.csv compared row by "
              f"row. {_measured(r)}.", "",
              "| spec | rows | rows identical | run with the reference (s) | run with the new code (s) "
              "| worst relative difference by column (where) |", "|---|---|---|---|---|---|"]
        for name, p in r["per_spec"].items():
            worst = "; ".join(f"{k} {v:.2g} ({p['where'][k]})" for k, v in sorted(p["worst"].items())) or "none"
            L.append(f"| {name} | {p['rows']} | {p['rows_identical']} | {p['reference_run_s']:.1f} "
                     f"| {p['new_run_s']:.1f} | {worst} |")
    return L

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
