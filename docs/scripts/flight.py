"""Fly the paper's circle in RotorPy and write docs/flight.md: how much of the guarantee survives a real
controller's tracking error, per scheduler, and a figure of planned against flown speed.

usage: python docs/scripts/flight.py [--fresh] [--from-data] [--check]

Two sets of flights of the same schedules:

- **calm**: the spec below run by ``sensorsched run`` with ``evaluation.method: [simulate, rotorpy]``: every
  schedule evaluated on its plan (``simulate``) and flown in RotorPy without wind (``rotorpy``); the rows
  come from the run's ``results.csv``, the bounds and cycle times from its ``trials.jsonl``;
- **gusts**: each schedule of the run's records flown again by the ``rotorpy`` evaluator in a steady wind
  with RotorPy's sinusoidal gusts on it (phases drawn from the spec's seed and the trial).

The run goes to ``out/docs/flight`` (a finished run is reused; ``--fresh`` deletes it first), the digest
of every number to ``docs/scripts/data/flight.json``; the page and ``docs/figures/flight-speed.png`` are
rendered from the digest alone (``--from-data`` renders without flying; ``--check`` writes nothing and
exits 1 when the page differs from what would be written). Needs RotorPy (``pip install ".[flight]"``)
except with ``--from-data``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "docs" / "flight.md"
DATA = ROOT / "docs" / "scripts" / "data" / "flight.json"
FIGURE = ROOT / "docs" / "figures" / "flight-speed.png"
OUT = ROOT / "out" / "docs" / "flight"
COMMAND = "python docs/scripts/flight.py"
os.environ.setdefault("SENSORSCHED_PLUGINS", "builtin")

DURATION, WINDOW = 180.0, 90.0
#: a steady 3 m/s wind from the west with RotorPy's sinusoidal gusts on it (periods of 5 to 12 s)
GUSTS = {"wind": "sinusoid", "wind_mean": (3.0, 0.0, 0.0), "wind_sigma": (2.0, 2.0, 0.5),
         "wind_frequency": (0.083, 0.13, 0.2)}
SPEC: dict[str, Any] = {
    "name": "flight",
    "description": "The paper's circle (6 random points, V = 10, W_i ~ U[0, 1]) at v_max = 20 m/s with an "
                   "acceleration limit of 3 m/s^2, flown in RotorPy.",
    "seed": 2019,
    "trials": 2,
    "scenario": {
        "path": {"type": "circle", "perimeter": 500.0},
        "footprint": {"type": "camera-rectangle", "along": 30.0, "across": 17.32},
        "points": {"count": 6},
        "process": {"type": "wiener", "low": 0.0, "high": 1.0},
        "sensor": {"rate": 1.0, "V": 10.0},
        "vehicle": {"v_min": 0.5, "v_max": 20.0, "a_max": 3.0},
    },
    "schedulers": [{"type": "constant", "segments": 200}, {"type": "knockdown", "segments": 200},
                   {"type": "periodic-riccati", "segments": 200}],
    "objectives": ["spectral-radius"],
    "evaluation": {"method": ["simulate", "rotorpy"], "duration": DURATION, "window": WINDOW,
                   "initial_positions": [0.0]},
    "executor": "serial",
}
OBJECTIVE = "spectral-radius"


# --- flying and digesting ----------------------------------------------------------------------------------
def _rows(directory: Path) -> list[dict[str, str]]:
    with open(directory / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


def fly(fresh: bool) -> dict[str, Any]:
    """Run the calm flights (the spec), fly the gusts, and digest every number the page uses."""
    from sensorsched import Case, get_registry
    from sensorsched._internal.resolve import resolve
    from sensorsched._internal.spec import parse_spec
    from sensorsched.record import read_records
    from sensorsched.trajectory import Trajectory
    from sensorsched_flight import RotorPyFlight, rotorpy_missing

    why = rotorpy_missing()
    if why:
        sys.exit(f"flight.py: {why}")
    if fresh and OUT.exists():
        shutil.rmtree(OUT)
    OUT.mkdir(parents=True, exist_ok=True)
    spec_file = OUT / "spec.yaml"
    spec_file.write_text(yaml.safe_dump(SPEC, sort_keys=False))
    run_dir = OUT / "calm"
    if not (run_dir / "results.csv").exists():
        r = subprocess.run([sys.executable, "-m", "sensorsched", "run", str(spec_file), "--out", str(run_dir),
                            "--no-progress", "-q"], cwd=ROOT)
        if r.returncode != 0:
            sys.exit("flight.py: the calm run failed")
    rows = _rows(run_dir)
    records = list(read_records(run_dir))
    point = resolve(parse_spec(SPEC, source=str(spec_file))).points[0]
    paths = tuple(fv.path for fv in point.fleet)
    objective = get_registry().get("objective", OBJECTIVE)()
    entries = []
    figure: dict[str, Any] = {}
    for rec in records:
        problem = rec.problem()
        phase = tuple(float(x) for x in np.random.default_rng([SPEC["seed"], rec.trial]).uniform(0, 12, 3))
        gusts = RotorPyFlight(duration=rec.duration, window=rec.window, initial_positions=(0.0,), wind_phase=phase,
                              **GUSTS)  # type: ignore[arg-type]
        for s in rec.schedules:
            def cell(evaluator: str, column: str = "value", s: Any = s, rec: Any = rec) -> float:
                row = next(r for r in rows if r["trial"] == str(rec.trial) and r["scheduler"] == s.scheduler
                           and r["evaluator"] == evaluator and r["objective"] == OBJECTIVE)
                return float(row[column])

            schedule = s.schedule(problem.length)
            print(f"trial {rec.trial} {s.scheduler}: flying with gusts", file=sys.stderr, flush=True)
            ev = gusts.evaluate(Case(problem, schedule, rec.P0, paths=paths), [objective])
            v = ev.values[0]
            entries.append({
                "trial": rec.trial, "scheduler": s.scheduler, "bound": s.bound, "cycle_time": s.cycle_time,
                "planned": cell("simulate"), "calm": cell("rotorpy"),
                "calm_lag": cell("rotorpy", "along_track_max_m"), "calm_cross": cell("rotorpy", "cross_track_max_m"),
                "gusts": v.value, "gusts_lag": v.columns["along_track_max_m"],
                "gusts_cross": v.columns["cross_track_max_m"],
            })
            if rec.trial == records[0].trial and s.scheduler == "knockdown":
                flown = s.flown(problem.length)
                traj = flown if isinstance(flown, Trajectory) else Trajectory.from_profile(flown)
                t = np.arange(0.0, rec.duration + 1e-9, 0.1)
                planned = traj.speed_at(traj.positions(np.array([0.0]), t)[0])
                calm_run = next(u for u in rec.runs if u.scheduler == s.scheduler)
                figure = {"trial": rec.trial, "scheduler": s.scheduler, "t": t.tolist(), "planned": planned.tolist(),
                          "calm": _per_second(calm_run.trajectory), "gusts": _per_second(ev.runs[0]["trajectory"]),
                          "cycle_time": s.cycle_time}
    return {"spec": SPEC, "gusts": {k: list(v) if isinstance(v, tuple) else v for k, v in GUSTS.items()},
            "entries": entries, "figure": figure}


def _per_second(knots: Any) -> list[float]:
    """The realised mean speed over each sampling period of a run trajectory (constant per period)."""
    k = np.asarray(knots, dtype=float)
    return k[0::2, 1].tolist()


def _round(x: Any) -> Any:
    if isinstance(x, float):
        return float(f"{x:.10g}") if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _round(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_round(v) for v in x]
    return x


# --- the page ----------------------------------------------------------------------------------------------
def _median(xs: list[float]) -> float:
    return float(np.median(np.asarray(xs, dtype=float)))


def _pct(new: float, old: float) -> float:
    if not math.isfinite(new):
        return math.inf
    return 100.0 * (new - old) / old


def _f(x: float, d: int = 1, sign: bool = False) -> str:
    if not math.isfinite(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:+.{d}f}" if sign else f"{x:.{d}f}"


def _finite(e: dict[str, Any]) -> dict[str, Any]:
    """An entry with its unbounded values (null in the digest: a point unobserved in the window) as inf."""
    return {k: (math.inf if v is None and k in ("planned", "calm", "gusts") else v) for k, v in e.items()}


def render(data: dict[str, Any]) -> str:
    from sensorsched_flight import RotorPyFlight

    flown_by = RotorPyFlight(duration=1.0, window=0.0)  # the flights used the evaluator's defaults but for these
    spec, entries = data["spec"], [_finite(e) for e in data["entries"]]
    labels = list(dict.fromkeys(e["scheduler"] for e in entries))
    trials = sorted({e["trial"] for e in entries})
    veh, ev = spec["scenario"]["vehicle"], spec["evaluation"]
    g = data["gusts"]
    lines = [
        "# A flight in a multirotor simulator",
        "",
        "The bounds of knockdown and periodic-riccati hold for the motion the schedule plans: a vehicle that is",
        "exactly where the trajectory puts it at every sample instant. A real multirotor follows its reference",
        "through a controller and lags behind, cuts corners and drifts in the wind. The `rotorpy` evaluator",
        "(`plugins/sensorsched_flight`, `pip install \".[flight]\"`) flies every vehicle's schedule in RotorPy: the",
        "trajectory is the reference (position, velocity and acceleration along the path, yaw along the",
        "direction of travel) of RotorPy's SE(3) geometric controller driving its quadrotor dynamics (the",
        f"{flown_by.airframe} parameters, aerodynamic drag on, one control update every {flown_by.step:g} s), and the",
        "covariance is evaluated where the vehicle really was: at each sample instant its position is projected",
        "onto the path and that arc position decides which points it sees (the footprint is not moved by the",
        "cross-track error, which is reported).",
        "",
        f"The experiment: the paper's 500 m circle, {spec['scenario']['points']['count']} random points (V = "
        f"{spec['scenario']['sensor']['V']:g}, W_i ~ U[0, 1], rate {spec['scenario']['sensor']['rate']:g} Hz), a "
        f"30 m x 17.32 m camera footprint, v_max = {veh['v_max']:g} m/s, v_min = {veh['v_min']:g} m/s and an "
        f"acceleration limit a_max = {veh['a_max']:g} m/s^2 (every schedule is flown as a trajectory), "
        f"{len(trials)} trial{'s' if len(trials) != 1 else ''} (seed {spec['seed']}), runs of "
        f"{ev['duration']:g} s with the maximum over the last {ev['window']:g} s, from theta(0) = 0, at "
        f"{flown_by.altitude:g} m altitude. The schedules are flown twice: in calm air,",
        f"and in a steady {g['wind_mean'][0]:g} m/s wind from the west with RotorPy's sinusoidal gusts on it "
        f"(amplitudes {', '.join(f'{x:g}' for x in g['wind_sigma'])} m/s east, north and up, periods "
        f"{', '.join(f'{1 / x:.0f}' for x in g['wind_frequency'])} s, phases drawn per trial).",
        "",
        "This page is generated: every number and the figure come from the runs of",
        "",
        "```",
        COMMAND,
        "```",
        "",
        "(the calm flights are the `rotorpy` rows of a `sensorsched run` of the spec in the script; the digest",
        "is `docs/scripts/data/flight.json`).",
        "",
        "## How much of the guarantee survives",
        "",
        "Per scheduler, over the trials: the median spectral radius of the plan (the `simulate` row), of the calm",
        "and of the gusty flight, the median change of the flown value against the planned one, and, for a",
        "scheduler with a bound, how many flights stayed within it and the median margin (flown value against",
        "the bound; negative: below it).",
        "",
    ]
    head = ["scheduler", "planned", "calm", "gusts", "calm vs plan", "gusts vs plan", "within bound (calm)",
            "within bound (gusts)", "margin calm", "margin gusts"]
    rows = []
    for lab in labels:
        es = [e for e in entries if e["scheduler"] == lab]
        has_bound = all(e["bound"] is not None for e in es)
        within = [(sum(e[c] <= e["bound"] * (1 + 1e-9) for e in es), len(es)) if has_bound else None
                  for c in ("calm", "gusts")]
        rows.append([lab, _f(_median([e["planned"] for e in es]), 2), _f(_median([e["calm"] for e in es]), 2),
                     _f(_median([e["gusts"] for e in es]), 2),
                     _f(_median([_pct(e["calm"], e["planned"]) for e in es]), 1, True) + " %",
                     _f(_median([_pct(e["gusts"], e["planned"]) for e in es]), 1, True) + " %",
                     *(f"{w[0]} of {w[1]}" if w else "no bound" for w in within),
                     *((_f(_median([_pct(e[c], e["bound"]) for e in es]), 2, True) + " %") if has_bound else "-"
                       for c in ("calm", "gusts"))])
    lines += _table(head, rows) + [""]
    lines += ["The tracking error behind it: the largest along-track distance between the flown and the planned",
              "vehicle at a sample instant and the largest cross-track distance from the path (m), the worst over",
              "the trials.", ""]
    head = ["scheduler", "cycle T (s)", "along-track, calm", "along-track, gusts", "cross-track, calm",
            "cross-track, gusts"]
    rows = []
    for lab in labels:
        es = [e for e in entries if e["scheduler"] == lab]
        rows.append([lab, _f(_median([e["cycle_time"] for e in es]), 2),
                     *(_f(max(e[c] for e in es), 2) for c in ("calm_lag", "gusts_lag", "calm_cross", "gusts_cross"))])
    lines += _table(head, rows) + [""]
    lines += _findings(entries, labels, spec["scenario"]["sensor"]["rate"]) + [""]
    fig = data["figure"]
    if fig:
        lines += [
            "## Planned against flown speed",
            "",
            f"![planned and flown speed](figures/{FIGURE.name})",
            "",
            f"Trial {fig['trial']}, {fig['scheduler']}: the planned speed along the path (the flown trajectory of the",
            "schedule, within a_max) and the realised mean speed along the path over each sampling period, in calm",
            "air and in the gusts, over the last two cycles of the run.",
            "",
        ]
    lines += [
        "## What the flight does and does not model",
        "",
        "- The vehicle starts on its reference, level, at the reference velocity; the controller's gains are",
        "  RotorPy's defaults for the SE(3) controller. Jerk and snap feed-forward are zero; at a corner of a",
        "  polygon the reference turns on the spot (the tracking error there is part of the result).",
        "- Only the along-track position decides what is seen: a cross-track error of the order reported moves a",
        "  30 m x 17.32 m footprint little, and the problem's sensing intervals are used as planned.",
        "- Each flight is one realisation; the gusts' phases are drawn from the trial's seed. RotorPy's Dryden",
        "  turbulence model (`wind: dryden`) needs PyTorch and is not used here. The rows of a calm flight",
        "  re-compute from the run trajectory its record keeps (`runs` in `trials.jsonl`).",
        "",
    ]
    return "\n".join(lines)


def _findings(entries: list[dict[str, Any]], labels: list[str], data_rate: float) -> list[str]:
    out: list[str] = []
    bounded = [lab for lab in labels if all(e["bound"] is not None for e in entries if e["scheduler"] == lab)]
    for lab in bounded:
        es = [e for e in entries if e["scheduler"] == lab]
        over = [(e["trial"], c, _pct(e[c], e["bound"])) for e in es for c in ("calm", "gusts")
                if e[c] > e["bound"] * (1 + 1e-9)]
        if not over:
            worst = max(_pct(e[c], e["bound"]) for e in es for c in ("calm", "gusts"))
            out.append(f"- {lab}: every flight stayed within the plan's bound (closest: {_f(worst, 1, True)} %).")
        else:
            worst = max(over, key=lambda x: x[2])
            out.append(f"- {lab}: {len(over)} of {2 * len(es)} flights exceeded the plan's bound, by up to "
                       f"{worst[2]:.2g} % (trial {worst[0]}, {worst[1]}).")
    plan_over = [(e["scheduler"], e["trial"], _pct(e["planned"], e["bound"])) for e in entries
                 if e["bound"] is not None and e["planned"] > e["bound"] * (1 + 1e-9)]
    for lab, trial, excess in plan_over:
        out.append(f"- The plan itself, simulated from theta(0) = 0, exceeds {lab}'s bound in trial {trial} by "
                   f"{excess:.2g} %: that much of its flights' excess is the plan's own.")
    free = [lab for lab in labels if lab not in bounded]
    rate = float(data_rate)
    for lab in free:
        es = [e for e in entries if e["scheduler"] == lab]
        change = _median([_pct(e["calm"], e["planned"]) for e in es])
        whole = all(abs(e["cycle_time"] * rate - round(e["cycle_time"] * rate)) < 1e-6 for e in es)
        why = (": its cycle is a whole number of sampling periods, so every lap samples the same arc positions, "
               "and the lag behind the reference moves them all" if whole else "")
        out.append(f"- {lab} has no bound; its value flown in calm air against its plan: {_f(change, 1, True)} % "
                   f"(median){why}.")
    same = [lab for lab in labels if all(abs(e["calm"] - e["planned"]) <= 1e-9 * abs(e["planned"])
                                        for e in entries if e["scheduler"] == lab)]
    if same:
        out.append(f"- In calm air the flown value equals the planned one for {', '.join(same)}: the lag behind the "
                   "reference shifts the sample instants' positions by less than what changes an observation.")
    return out


def _table(head: list[str], rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)] + ["| " + " | ".join(r) + " |" for r in rows]


def figure(data: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = data["figure"]
    t = np.asarray(fig["t"], dtype=float)
    t0 = max(0.0, t[-1] - 2 * fig["cycle_time"])
    keep = t >= t0
    with plt.rc_context({"font.size": 8, "axes.spines.top": False, "axes.spines.right": False,
                         "svg.hashsalt": "sensorsched"}):
        f, ax = plt.subplots(figsize=(6.4, 2.6))
        ax.plot(t[keep], np.asarray(fig["planned"])[keep], color="black", lw=1.2, label="planned (trajectory)")
        for key, colour, ls in (("calm", "tab:blue", "-"), ("gusts", "tab:orange", (0, (4, 2)))):
            v = np.asarray(fig[key], dtype=float)
            edges = np.arange(v.size + 1, dtype=float)
            k = edges[:-1] >= t0
            ax.stairs(v[k], edges[np.append(k, True)][: k.sum() + 1], color=colour, lw=1.0, ls=ls, baseline=None,
                      label=f"flown, {key} (mean over each second)")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("speed along the path (m/s)")
        ax.set_xlim(t0, t[-1])
        ax.grid(alpha=0.3, lw=0.5)
        ax.legend(loc="lower left", frameon=False, fontsize=7)
        ax.set_title(f"trial {fig['trial']}, {fig['scheduler']}")
        f.tight_layout()
        path.parent.mkdir(parents=True, exist_ok=True)
        f.savefig(path, dpi=200, metadata={"Software": None})
        plt.close(f)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fresh", action="store_true", help="delete the run first")
    ap.add_argument("--from-data", action="store_true", help="render from the committed digest, fly nothing")
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 when the page is out of date")
    a = ap.parse_args(argv)
    if a.from_data:
        data = json.loads(DATA.read_text())
    else:
        data = _round(fly(a.fresh))
    text = render(data)
    if a.check:
        if not PAGE.exists() or PAGE.read_text() != text:
            print(f"{PAGE.relative_to(ROOT)} is out of date: run {COMMAND}", file=sys.stderr)
            return 1
        if not a.from_data and json.loads(DATA.read_text()) != data:
            print(f"{DATA.relative_to(ROOT)} is out of date: run {COMMAND}", file=sys.stderr)
            return 1
        return 0
    if not a.from_data:
        DATA.parent.mkdir(parents=True, exist_ok=True)
        DATA.write_text(json.dumps(data, indent=1) + "\n")
    figure(data, FIGURE)
    PAGE.write_text(text)
    print(f"wrote {PAGE.relative_to(ROOT)}, {FIGURE.relative_to(ROOT)} and {DATA.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
