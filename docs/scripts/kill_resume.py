"""Kill a 2,000-trial sweep with SIGKILL halfway, resume it, and compare with an uninterrupted run.

usage: python docs/scripts/kill_resume.py [--trials 1000] [--spec specs/examples/nominal.yaml]

The sweep has two points (N = 4 and 6), so --trials 1000 gives 2,000 trials. Prints how many trials the
store held when the process group was killed, and whether the resumed results.csv and trials.jsonl equal
the uninterrupted run's byte for byte. Exit 0 only when they do.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sensorsched._internal.results import stored_trials

ROOT = Path(__file__).resolve().parents[2]


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=1000)
    ap.add_argument("--spec", default=str(ROOT / "specs/examples/nominal.yaml"))
    a = ap.parse_args(argv)
    base = [sys.executable, "-m", "sensorsched", "run", a.spec, "--trials", str(a.trials), "--no-progress",
            "--set", "sweep={points.count: [4, 6]}"]
    total = 2 * a.trials
    with tempfile.TemporaryDirectory() as tmp:
        killed, whole = Path(tmp) / "killed", Path(tmp) / "whole"
        t0 = time.perf_counter()
        proc = subprocess.Popen([*base, "--out", str(killed)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)
        while stored_trials(killed) < total // 2 and proc.poll() is None:
            time.sleep(0.02)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        at_kill = stored_trials(killed)
        print(f"killed after {time.perf_counter() - t0:.1f} s with {at_kill} of {total} trials stored; "
              f"results.csv present: {(killed / 'results.csv').exists()}")
        t1 = time.perf_counter()
        subprocess.run([*base, "--out", str(killed)], check=True, stdout=subprocess.DEVNULL)
        print(f"resumed the missing {total - at_kill} trials in {time.perf_counter() - t1:.1f} s")
        t2 = time.perf_counter()
        subprocess.run([*base, "--out", str(whole)], check=True, stdout=subprocess.DEVNULL)
        print(f"uninterrupted run of {total} trials: {time.perf_counter() - t2:.1f} s")
        same = all((killed / f).read_bytes() == (whole / f).read_bytes() for f in ("results.csv", "trials.jsonl"))
        print(f"resumed == uninterrupted (results.csv and trials.jsonl, byte for byte): {same}")
        return 0 if same and 0 < at_kill < total else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
