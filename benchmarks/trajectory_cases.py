"""The trajectory cases of ``benchmarks/run.py``: the closed-form trajectory arithmetic against the loops of
9e46ddd (``trajectory_reference.py``) and against toppra, and what acceleration limits cost a whole run.

Inputs are the calls the framework itself makes: a spec runs serially in this process with every call of
``limit``, ``slow_to`` and ``pad_trajectory`` recorded where its caller imported it (or, with
``replace``, sent to the reference's functions instead), so a case times exactly the plans and
trajectories of that spec.
"""

from __future__ import annotations

import contextlib
import cProfile
import importlib
import io
import os
import pstats
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ACCEL = ROOT / "specs/examples/acceleration.yaml"
GEO = ROOT / "specs/examples/geo-route.yaml"
#: where the framework calls the trajectory functions (module: names it imported)
CALLERS = {"sensorsched.flying": ["limit"], "sensorsched_knockdown.scheduler": ["slow_to"],
           "sensorsched_coordinated.scheduler": ["slow_to"], "sensorsched.evaluate.periodic.phases": ["pad_trajectory"]}
TIGHT = 1e-12


def _timed(fn: Callable[[], Any]) -> tuple[float, Any]:
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


@contextlib.contextmanager
def recording(replace: ModuleType | None = None) -> Iterator[dict[str, list[tuple[tuple[Any, ...], dict[str, Any]]]]]:
    """Record every call of the trajectory functions made by the framework; with ``replace`` (a module
    with the same functions) the calls go to it instead."""
    calls: dict[str, list[tuple[tuple[Any, ...], dict[str, Any]]]] = {"limit": [], "slow_to": [], "pad_trajectory": []}
    patched = []

    def spy(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def wrapped(*a: Any, **k: Any) -> Any:
            calls[name].append((a, k))
            return fn(*a, **k)
        return wrapped

    for mod_name, names in CALLERS.items():
        mod = importlib.import_module(mod_name)
        for n in names:
            orig = getattr(mod, n)
            patched.append((mod, n, orig))
            setattr(mod, n, spy(n, getattr(replace, n) if replace is not None else orig))
    try:
        yield calls
    finally:
        for mod, n, orig in patched:
            setattr(mod, n, orig)


def run_spec(path: Path, out: Path, *, trials: int | None = None, replace: ModuleType | None = None
             ) -> tuple[float, dict[str, list[tuple[tuple[Any, ...], dict[str, Any]]]]]:
    """Run a spec serially in this process into ``out``; its wall time and the recorded calls."""
    import sensorsched

    spec = sensorsched.load_spec(path, trials=trials) if trials else sensorsched.load_spec(path)
    with recording(replace) as calls, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        dt, _ = _timed(lambda: sensorsched.run(spec, out=out, executor="serial", progress=False))
    return dt, calls


def difference(a: Any, b: Any) -> float:
    """Largest relative difference of two trajectories as functions of theta: speed and time at every knot
    of either and midway between (v^2 is linear between those points), and the cycle time."""
    x = np.unique(np.concatenate([a.theta, b.theta]))
    x = np.unique(np.concatenate([x, 0.5 * (x[1:] + x[:-1])]))[:-1]
    va, vb = a.speed_at(x), b.speed_at(x)
    dv = np.max(np.abs(va - vb) / va)
    dt = np.max(np.abs(a.time_at(x) - b.time_at(x))) / a.cycle_time
    return float(max(dv, dt, abs(a.cycle_time - b.cycle_time) / a.cycle_time))


def _check(value: float, limit: float, what: str) -> None:
    if not value <= limit:
        raise AssertionError(f"{what}: {value:.3g} > {limit:g}")


# --- trajectory-pad ---------------------------------------------------------------------------------------
def case_pad(repeats: int) -> dict[str, Any]:
    """Every pad the acceleration spec makes (all 100 trial-points: the exact evaluator on every schedule and
    periodic-riccati's candidates), the new code on all of them, the reference on every k-th (time scaled
    per pad); and every limit call of the same run, new against reference."""
    import trajectory_reference as ref

    from sensorsched.trajectory import limit, pad_cap, pad_trajectory

    with tempfile.TemporaryDirectory(prefix="bench-traj-") as d:
        run_s, calls = run_spec(ACCEL, Path(d) / "run")
    pads = [a for a, _ in calls["pad_trajectory"]]
    limits = [a for a, _ in calls["limit"]]
    times = [_timed(lambda: [pad_trajectory(*a) for a in pads])[0] for _ in range(repeats)]
    new = [pad_trajectory(*a)[0] for a in pads]
    resid = max(abs(t.cycle_time * a[1] - round(t.cycle_time * a[1])) / (t.cycle_time * a[1])
                for t, a in zip(new, pads, strict=True))
    step = max(1, len(pads) // 40)
    sub = list(range(0, len(pads), step))
    ref_s, old = _timed(lambda: [ref.pad_trajectory(*pads[i])[0] for i in sub])
    worst_T = max(abs(o.cycle_time - new[i].cycle_time) / new[i].cycle_time for o, i in zip(old, sub, strict=True))
    resid_ref = max(abs(o.cycle_time * pads[i][1] - round(o.cycle_time * pads[i][1])) / (o.cycle_time * pads[i][1])
                    for o, i in zip(old, sub, strict=True))
    worst_root = 0.0
    for i in sub:  # the new pad is the reference's own cap_speed at the cap the new code solved for
        traj, rate, free, v_min, a_max = pads[i]
        c = pad_cap(traj, round(new[i].cycle_time * rate) / rate, free, v_min, a_max)
        worst_root = max(worst_root, difference(new[i], ref.cap_speed(traj, free, c, a_max)))
    lim_s = statistics.median(_timed(lambda: [limit(*a) for a in limits])[0] for _ in range(repeats))
    lim_ref_s, lim_old = _timed(lambda: [ref.limit(*a) for a in limits])
    lim_worst = max(difference(limit(*a), o) for a, o in zip(limits, lim_old, strict=True))
    _check(resid, 1e-13, "new pads: T rate whole")
    _check(worst_root, TIGHT, "new pads against the reference's cap_speed at the same cap")
    _check(worst_T, 2e-9, "new pads against the reference's bisection")
    _check(lim_worst, TIGHT, "limit against the reference")
    knots = [a[0].theta.size for a in pads]
    secs = statistics.median(times)
    return {"seconds": secs, "times": times, "reference_seconds": ref_s * len(pads) / len(sub),
            "pads": len(pads), "pads_reference": len(sub), "knots_median": statistics.median(knots),
            "knots_max": max(knots), "per_pad_ms": 1e3 * secs / len(pads),
            "reference_per_pad_ms": 1e3 * ref_s / len(sub),
            "worst_cycle_time_difference": worst_T, "worst_residual_new": resid,
            "worst_residual_reference": resid_ref, "worst_root_difference": worst_root,
            "limit_calls": len(limits), "limit_seconds": lim_s, "limit_reference_seconds": lim_ref_s,
            "limit_worst_difference": lim_worst, "spec_run_s": run_s}


# --- trajectory-vs-toppra ---------------------------------------------------------------------------------
def toppra_limit(profile: Any, a_max: float) -> tuple[np.ndarray, np.ndarray, float, float]:
    """toppra's time-optimal parameterisation of the plan on the loop unrolled three times (a constraint from
    more than half a lap away never binds, so the middle lap is the loop's): the 1-D path theta(s) = s, the
    plan's speed as a varying velocity limit (at a segment end the slower side's), a_max as the
    acceleration limit, the gridpoints the segment ends. Returns the middle lap's gridpoints (m, in [0, L])
    and speeds, the time to build the problem and the time to solve it (s)."""
    import toppra as ta
    from toppra import algorithm, constraint

    ta.setup_logging("WARNING")
    t0 = time.perf_counter()
    J, L, speed = profile.segments, profile.length, 1.0 / profile.alpha
    b = np.arange(3 * J + 1) * profile.segment_length
    b[-1] = 3 * L
    caps = np.tile(speed, 3)

    def vlim(s: float) -> np.ndarray:
        lo = min(max(int(np.searchsorted(b, s, side="right")) - 1, 0), 3 * J - 1)
        hi = min(max(int(np.searchsorted(b, s, side="left")) - 1, 0), 3 * J - 1)
        c = min(caps[lo], caps[hi])
        return np.array([[-c, c]])

    path = ta.SplineInterpolator(np.array([0.0, 3 * L]), np.array([[0.0], [3 * L]]))
    inst = algorithm.TOPPRA([constraint.JointVelocityConstraintVarying(vlim),
                             constraint.JointAccelerationConstraint(np.array([[-a_max, a_max]]))],
                            path, gridpoints=b, solver_wrapper="seidel")
    t1 = time.perf_counter()
    v0 = float(speed.min())
    sd = inst.compute_parameterization(v0, v0)[1]
    t2 = time.perf_counter()
    mid = (b >= L) & (b <= 2 * L)
    return b[mid] - L, sd[mid], t1 - t0, t2 - t1


def case_toppra(repeats: int) -> dict[str, Any]:
    """The limiter on every plan it is called on in the first two trials of each acceleration sweep point
    and the first trial of geo-route, against toppra on the same plans and limits."""
    import toppra  # noqa: F401  (fail early, with its name, where it is not installed)

    from sensorsched.trajectory import limit

    plans: dict[tuple[bytes, float, float], tuple[Any, float]] = {}
    with tempfile.TemporaryDirectory(prefix="bench-traj-") as d:
        for path, trials in ((ACCEL, 2), (GEO, 1)):
            _, calls = run_spec(path, Path(d) / path.stem, trials=trials)
            for (prof, a_max), _ in calls["limit"]:
                plans.setdefault((prof.alpha.tobytes(), prof.length, a_max), (prof, a_max))
    todo = list(plans.values())
    ours = statistics.median(_timed(lambda: [limit(p, a) for p, a in todo])[0] for _ in range(repeats))
    build = solve = 0.0
    worst = 0.0
    grid = 0
    for p, a in todo:
        x, sd, tb, ts = toppra_limit(p, a)
        build, solve, grid = build + tb, solve + ts, grid + x.size
        v = limit(p, a).speed_at(np.minimum(x, p.length * (1 - 1e-16)))
        worst = max(worst, float(np.max(np.abs(sd - v) / v)))
    _check(worst, 1e-6, "limit against toppra")
    return {"seconds": ours, "reference_seconds": build + solve, "toppra_solve_seconds": solve,
            "toppra_build_seconds": build, "plans": len(todo), "gridpoints": grid,
            "worst_relative_difference": worst, "per_plan_ms": 1e3 * ours / len(todo),
            "toppra_per_plan_ms": 1e3 * (build + solve) / len(todo)}


# --- acceleration-cost --------------------------------------------------------------------------------------
def _null_spec(d: Path) -> Path:
    """acceleration.yaml with every sweep point unlimited: the same 100 trial-points with ``a_max: null``."""
    import yaml

    raw = yaml.safe_load(ACCEL.read_text())
    raw["sweep"] = {"vehicle.a_max": [None] * len(raw["sweep"]["vehicle.a_max"])}
    raw["name"] = "acceleration-null"
    out = d / "acceleration-null.yaml"
    out.write_text(yaml.safe_dump(raw, sort_keys=False))
    return out


def _cli_run(spec: Path, out: Path) -> float:
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "sensorsched", "run", str(spec), "--out", str(out), "-q", "--no-progress"],
                   check=True, env=env)
    return time.perf_counter() - t


def case_cost(repeats: int) -> dict[str, Any]:
    """``sensorsched run specs/examples/acceleration.yaml`` (default executor) against the same command on
    the same 100 trial-points with ``a_max: null``, alternating, ``repeats`` times each."""
    lim, null, load = [], [], []
    with tempfile.TemporaryDirectory(prefix="bench-accel-") as d:
        spec_null = _null_spec(Path(d))
        for r in range(repeats):
            load.append(os.getloadavg()[0])
            null.append(_cli_run(spec_null, Path(d) / f"null-{r}"))
            lim.append(_cli_run(ACCEL, Path(d) / f"lim-{r}"))
        load.append(os.getloadavg()[0])
    a, b = statistics.median(lim), statistics.median(null)
    return {"seconds": a, "times": lim, "unlimited_seconds": b, "unlimited_times": null, "ratio": a / b,
            "load": load}


# --- acceleration-growth: per-trial time against N, and the profile -----------------------------------------
def _circle_spec(d: Path, n: int, a_max: float | None) -> Path:
    """One trial of constant speed and knockdown (200 segments, simulate and exact, serial) on a circle of
    61 n + 7 m with n points, the acceleration spec's evaluation."""
    import yaml

    raw = yaml.safe_load(ACCEL.read_text())
    raw.pop("sweep")
    raw.update(name=f"circle-N{n}", trials=1, executor="serial",
               schedulers=[{"type": "constant", "segments": 200}, {"type": "knockdown", "segments": 200}])
    raw["scenario"]["path"]["perimeter"] = 61.0 * n + 7.0
    raw["scenario"]["points"] = {"count": n, "sampler": "sequential"}
    raw["scenario"]["vehicle"]["a_max"] = a_max
    out = d / f"circle-N{n}-{a_max}.yaml"
    out.write_text(yaml.safe_dump(raw, sort_keys=False))
    return out


def _in_process(spec: Path, out: Path) -> float:
    import sensorsched

    s = sensorsched.load_spec(spec)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return _timed(lambda: sensorsched.run(s, out=out, executor="serial", progress=False))[0]


def _profile(spec: Path, out: Path, top: int = 12) -> dict[str, Any]:
    """cProfile of one in-process run (warm): the functions with the most own time, and the own time by
    area (trajectory code, knockdown's acceleration kernel, lp.py, everything else)."""
    import sensorsched

    s = sensorsched.load_spec(spec)
    prof = cProfile.Profile()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prof.enable()
        sensorsched.run(s, out=out, executor="serial", progress=False)
        prof.disable()
    st = pstats.Stats(prof, stream=io.StringIO())
    rows = []
    areas = {"trajectory.py": 0.0, "knockdown accel/": 0.0, "lp.py": 0.0, "other": 0.0}
    total = 0.0
    for (file, line, fn), (_cc, _nc, tt, ct, _callers) in st.stats.items():  # type: ignore[attr-defined]
        total += tt
        short = file.replace(str(ROOT) + "/", "")
        rows.append((tt, ct, f"{short}:{line}({fn})"))
        if short.endswith("src/sensorsched/trajectory.py"):
            areas["trajectory.py"] += tt
        elif "sensorsched_knockdown/accel/" in short:
            areas["knockdown accel/"] += tt
        elif short.endswith("src/sensorsched/lp.py"):
            areas["lp.py"] += tt
        else:
            areas["other"] += tt
    rows.sort(reverse=True)
    return {"total_s": total, "areas": areas, "top": [{"own_s": a, "cumulative_s": b, "function": c}
                                                      for a, b, c in rows[:top]]}


def case_growth(repeats: int) -> dict[str, Any]:
    """Per-trial time (warm, in this process; the median of ``repeats``) of one trial of constant speed and
    knockdown on circles of N = 10, 40, 160 points, with a_max = 2 and without; a cold command
    (``sensorsched run``, start-up included) for each as well; and the profile of N = 40 and 160 at a_max = 2."""
    out: dict[str, Any] = {"warm": {}, "cold": {}, "profile": {}}
    with tempfile.TemporaryDirectory(prefix="bench-growth-") as d:
        dd = Path(d)
        specs = {(n, a): _circle_spec(dd, n, a) for n in (10, 40, 160) for a in (2.0, None)}
        _in_process(specs[(10, 2.0)], dd / "warm-up")
        k = 0
        for (n, a), spec in specs.items():
            ts = []
            for _ in range(repeats):
                k += 1
                ts.append(_in_process(spec, dd / f"r{k}"))
            out["warm"][f"N{n}-{'a2' if a else 'null'}"] = statistics.median(ts)
            k += 1
            out["cold"][f"N{n}-{'a2' if a else 'null'}"] = _cli_run(spec, dd / f"r{k}")
        for n in (40, 160):
            k += 1
            out["profile"][f"N{n}"] = _profile(specs[(n, 2.0)], dd / f"r{k}")
    w = out["warm"]
    out["seconds"] = w["N160-a2"]
    out["ratio_N160"] = w["N160-a2"] / w["N160-null"]
    out["exponent_a2"] = float(np.log(w["N160-a2"] / w["N40-a2"]) / np.log(4.0))
    out["exponent_null"] = float(np.log(w["N160-null"] / w["N40-null"]) / np.log(4.0))
    return out


# --- trajectory-results: whole specs with the reference's trajectory code against the new -----------------------
def _rows(path: Path) -> list[dict[str, str]]:
    import csv

    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def case_results(repeats: int) -> dict[str, Any]:
    """acceleration.yaml and geo-route.yaml run serially twice in this process, once with the reference's
    trajectory functions in place of the new ones; results.csv compared row by row (every numeric column,
    relative difference) and the run times."""
    import trajectory_reference as ref

    per: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="bench-results-") as d:
        for path in (ACCEL, GEO):
            t_old, _ = run_spec(path, Path(d) / f"{path.stem}-old", replace=ref)
            t_new, _ = run_spec(path, Path(d) / f"{path.stem}-new")
            old, new = _rows(Path(d) / f"{path.stem}-old/results.csv"), _rows(Path(d) / f"{path.stem}-new/results.csv")
            assert len(old) == len(new), (len(old), len(new))
            worst: dict[str, float] = {}
            where: dict[str, str] = {}
            same = 0
            for a, b in zip(old, new, strict=True):
                same += a == b
                for k, x in a.items():
                    y = b[k]
                    if x == y:
                        continue
                    try:
                        fx, fy = float(x), float(y)
                    except ValueError:
                        raise AssertionError(f"{path.stem}: {k} differs: {x!r} / {y!r}") from None
                    r = abs(fx - fy) / max(abs(fx), abs(fy))
                    if r > worst.get(k, -1.0):
                        worst[k] = r
                        where[k] = f"{a['sweep']} trial {a['trial']} {a['scheduler']} {a['evaluator']}"
            per[path.stem] = {"rows": len(old), "rows_identical": same, "worst": worst, "where": where,
                              "reference_run_s": t_old, "new_run_s": t_new}
    return {"seconds": sum(p["new_run_s"] for p in per.values()),
            "reference_seconds": sum(p["reference_run_s"] for p in per.values()), "per_spec": per}
