"""The field-team benchmark (issue 23): a drone team's own experiment, specs/examples/field-team.yaml (a
GeoJSON lawnmower route of 1780 m, 20 ground sensors, K = 1, 2, 3 drones at a_max = 3 m/s^2,
Ornstein-Uhlenbeck points, dropout, constant / knockdown / coordinated / periodic-riccati, simulate and
exact, trace and log-det), all 5 trials through ``sensorsched run`` as a user types it (a new process,
the default executor: 2 worker processes here), against the same command with ``--set
vehicle.a_max=null``. Goals: within 3 minutes, and at most 2x the run without the limit."""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "specs" / "examples" / "field-team.yaml"


def _run(out: Path, *extra: str) -> float:
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "sensorsched", "run", str(SPEC), "--out", str(out), "-q", "--no-progress",
                    *extra], check=True, env=env)
    return time.perf_counter() - t


def case_field_team(repeats: int) -> dict[str, Any]:
    """``repeats`` alternating runs of the spec and of the same spec without a_max; medians."""
    limited, unlimited, load = [], [], []
    with tempfile.TemporaryDirectory(prefix="bench-field-") as d:
        for r in range(repeats):
            load.append(os.getloadavg()[0])
            unlimited.append(_run(Path(d) / f"null-{r}", "--set", "vehicle.a_max=null"))
            limited.append(_run(Path(d) / f"lim-{r}"))
        load.append(os.getloadavg()[0])
    a, b = statistics.median(limited), statistics.median(unlimited)
    return {"seconds": a, "times": limited, "unlimited_seconds": b, "unlimited_times": unlimited, "ratio": a / b,
            "load": load}


def section(r: dict[str, Any] | None) -> list[str]:
    L = ["", "## A drone team's experiment", "",
         "`python benchmarks/run.py --only field-team` (benchmarks/field_team.py): all 5 trials of "
         "`specs/examples/field-team.yaml` through `sensorsched run` (a new process, 2 workers), against the "
         "same command with `--set vehicle.a_max=null`; medians of the runs, alternating.", ""]
    if r is None:
        return L + ["not measured yet"]
    if "error" in r:
        return L + [f"error: {r['error']}"]
    ok_time = "met" if r["seconds"] <= 180 else "**not met**"
    ok_ratio = "met" if r["ratio"] <= 2 else "**not met**"
    L += ["| measure | value | goal |", "|---|---|---|",
          f"| field-team.yaml, 5 trials (s) | {r['seconds']:.1f} ({', '.join(f'{t:.1f}' for t in r['times'])}) | "
          f"<= 180 s: {ok_time} |",
          f"| the same with a_max: null (s) | {r['unlimited_seconds']:.1f} | |",
          f"| ratio | {r['ratio']:.2f} | <= 2: {ok_ratio} |",
          f"| 1-minute load before each pair and after | {', '.join(f'{x:.1f}' for x in r['load'])} | |",
          "", f"Measured {r.get('measured', '')} at `{r.get('commit', '')}`."]
    return L
