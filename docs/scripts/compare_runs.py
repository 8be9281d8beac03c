"""Run every spec in specs/ and compare the outputs with a reference set of run directories.

usage: python docs/scripts/compare_runs.py OUT [--reference DIR] [--only NAME ...] [--no-run] [--no-verify]
       [--trials N] [--executor serial|processes]

Each spec ``specs/<group>/<name>.yaml`` runs (full trials and the spec's own executor, unless ``--trials`` or
``--executor`` says otherwise: a refactor is checked on a few trials of every spec) into
``OUT/<group>_<name>`` (``paper/published`` specs as ``paper_published_<name>``). With ``--reference``, the
run directories of the same names there are the "before" side:

- ``results.csv`` must be byte-identical;
- ``trials.jsonl``: byte-identical, or else every record equal key by key, numbers to 1e-12 relative,
  where the only differences allowed are keys the newer record adds (``ADDED``, documented in
  docs/record.md); a key that is missing, renamed or holds another value is a difference.

Every run is then checked with ``sensorsched verify``. Prints one line per spec and exits 1 on any
difference or failed verification.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
#: record keys a later schema adds (top level, per point, per schedule): allowed to appear
ADDED = {
    "record": {"schema", "a_max", "a_lat", "j_max", "speed_caps", "A", "path_lengths", "runs", "failures",
               "team_start"},
    "limits": {"a_lat", "j_max", "speed_caps"},
    "point": {"intervals_by_vehicle"},
    "schedule": {"bounds", "trajectory", "scurve", "vehicles", "bound_planned"},
}
RTOL = 1e-12


def spec_files() -> list[Path]:
    return sorted((ROOT / "specs").rglob("*.yaml"))


def run_name(spec: Path) -> str:
    rel = spec.relative_to(ROOT / "specs").with_suffix("")
    return "_".join(rel.parts)


def _close(a: Any, b: Any, where: str, out: list[str], level: str = "record") -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        added = ADDED.get(level, set()) if level in ADDED else set()
        for k in a:
            if k not in b:
                out.append(f"{where}.{k}: missing in the new record")
        for k in b:
            if k not in a and k not in added:
                out.append(f"{where}.{k}: new key not listed as an addition")
        for k in a:
            if k in b:
                sub = {"points": "point", "schedules": "schedule", "vehicle_limits": "limits"}.get(k, "")
                _close(a[k], b[k], f"{where}.{k}", out, sub)
        return
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{where}: length {len(a)} -> {len(b)}")
            return
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _close(x, y, f"{where}[{i}]", out, level)
        return
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        if a != b and not (math.isfinite(a) and math.isfinite(b)
                           and abs(a - b) <= RTOL * max(abs(a), abs(b))):
            out.append(f"{where}: {a!r} -> {b!r}")
        return
    if a != b:
        out.append(f"{where}: {a!r} -> {b!r}")


def compare(before: Path, after: Path) -> list[str]:
    """Differences between two run directories (empty when they agree)."""
    diffs: list[str] = []
    if (before / "results.csv").read_bytes() != (after / "results.csv").read_bytes():
        diffs.append("results.csv differs")
    ta, tb = (before / "trials.jsonl").read_bytes(), (after / "trials.jsonl").read_bytes()
    if ta != tb:
        la, lb = ta.decode().splitlines(), tb.decode().splitlines()
        if len(la) != len(lb):
            diffs.append(f"trials.jsonl: {len(la)} -> {len(lb)} records")
        for n, (x, y) in enumerate(zip(la, lb, strict=False), 1):
            _close(json.loads(x), json.loads(y), f"trials.jsonl:{n}", diffs)
    return diffs


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("out", type=Path)
    ap.add_argument("--reference", type=Path)
    ap.add_argument("--only", nargs="*")
    ap.add_argument("--no-run", action="store_true", help="compare existing directories only")
    ap.add_argument("--no-verify", action="store_true")
    ap.add_argument("--trials", type=int, help="run this many trials of each spec (default: the spec's)")
    ap.add_argument("--executor", choices=["serial", "processes"], help="override the specs' executor")
    a = ap.parse_args(argv)
    bad = 0
    for spec in spec_files():
        name = run_name(spec)
        if a.only and name not in a.only:
            continue
        d = a.out / name
        if not a.no_run:
            extra = ([f"--trials={a.trials}"] if a.trials else []) + ([f"--executor={a.executor}"] if a.executor
                                                                        else [])
            r = subprocess.run([sys.executable, "-m", "sensorsched", "run", str(spec), "--out", str(d),
                                "--no-progress", *extra],
                               capture_output=True, text=True)
            if r.returncode != 0:
                print(f"{name}: run failed: {(r.stderr or r.stdout).strip().splitlines()[-1:]}")
                bad += 1
                continue
        notes = []
        if a.reference is not None and not (a.reference / name / "results.csv").exists():
            notes.append("new spec: no reference run to compare with")
        elif a.reference is not None:
            diffs = compare(a.reference / name, d)
            notes.append("identical" if not diffs else f"{len(diffs)} difference(s): " + "; ".join(diffs[:3]))
            bad += bool(diffs)
            if (not diffs and (a.reference / name / "trials.jsonl").read_bytes()
                    != (d / "trials.jsonl").read_bytes()):
                notes[-1] = "results.csv identical, trials.jsonl equal up to added keys"
        if not a.no_verify:
            v = subprocess.run([sys.executable, "-m", "sensorsched", "verify", str(d)], capture_output=True, text=True)
            last = v.stdout.strip().splitlines()[-1] if v.stdout.strip() else v.stderr.strip()
            notes.append(last)
            bad += v.returncode != 0
        print(f"{name}: " + "; ".join(notes))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
