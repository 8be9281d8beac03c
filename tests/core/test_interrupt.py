"""SIGINT or SIGTERM to the main process alone, during planning, while workers run and during the export: the
run stops at once with exit 130 or 143 and one line saying what is stored and how to resume, leaves no process
and no temporary file behind, and the same command run again gives the uninterrupted run's results."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sensorsched._internal.results import stored_trials

psutil = pytest.importorskip("psutil")

ROOT = Path(__file__).resolve().parents[2]
CONST = ROOT / "specs/examples/constant.yaml"
FAST = ["--set", "evaluation.duration=200", "--set", "evaluation.window=60", "--set",
        "evaluation.initial_positions=[0.0, 9.0]"]
#: trials of the "while workers run" case: chunks of 2 x 30 / 8 = 7 trials of 12000 s of simulation each
#: (a second or so each)
SLOW = ["--set", "evaluation.duration=12000", "--set", "evaluation.window=300", "--set",
        "sweep={points.count: [4, 6]}"]
BIG_SWEEP = ["--set", "sweep.vehicle.v_max=[" + ", ".join(f"{10 + 0.001 * i:.3f}" for i in range(6000)) + "]"]


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "sensorsched", "run", str(CONST), "--no-progress", *args]


class Run:
    """A `sensorsched run` in a session of its own, its stderr in a file; killed with its session at the end."""

    def __init__(self, args: list[str], tmp: Path) -> None:
        self.err = tmp / f"stderr-{time.monotonic_ns()}.txt"
        self._fh = open(self.err, "w")  # noqa: SIM115 - closed in close()
        self.proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=self._fh, start_new_session=True)
        self.sid = self.proc.pid

    def stderr(self) -> str:
        return self.err.read_text()

    def wait_for(self, text: str, timeout: float = 180) -> None:
        deadline = time.time() + timeout
        while text not in self.stderr():
            assert self.proc.poll() is None, f"the run ended before {text!r}:\n{self.stderr()}"
            assert time.time() < deadline, f"no {text!r} within {timeout} s:\n{self.stderr()}"
            time.sleep(0.002)

    def session(self) -> list[int]:
        """Every live process of the run's session (its workers included, wherever they were reparented)."""
        out = []
        for p in psutil.process_iter(["pid", "status"]):
            try:
                if os.getsid(p.pid) == self.sid and p.info["status"] != psutil.STATUS_ZOMBIE:
                    out.append(p.pid)
            except (ProcessLookupError, PermissionError):
                pass
        return out

    def interrupt(self, sig: int, timeout: float = 30) -> None:
        """Send ``sig`` to the main process only and wait for it to exit (``timeout``: a guard against a hang,
        not a measurement)."""
        os.kill(self.proc.pid, sig)
        self.proc.wait(timeout=timeout)

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        for pid in self.session():
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        self.proc.wait(timeout=30)
        self._fh.close()


@pytest.fixture
def runs(tmp_path):
    started: list[Run] = []

    def start(*args: str) -> Run:
        r = Run(list(args), tmp_path)
        started.append(r)
        return r

    try:
        yield start
    finally:
        for r in started:
            r.close()


def _check_stopped(r: Run, sig: int, out: Path) -> str:
    """The common properties of an interrupted run; returns its last line."""
    assert r.proc.returncode == 128 + sig, r.stderr()
    lines = [ln for ln in r.stderr().splitlines() if ln.strip()]
    last = lines[-1]
    assert last.startswith(f"interrupted by {signal.Signals(sig).name}"), r.stderr()
    assert "run the same command again" in last, last
    assert "Traceback" not in r.stderr(), r.stderr()
    deadline = time.time() + 5
    while r.session() and time.time() < deadline:  # reaped by now, or killed by the kernel with the parent
        time.sleep(0.05)
    assert r.session() == [], "processes of the run are left behind"
    if out.exists():
        assert not [p.name for p in out.iterdir() if ".tmp" in p.name], "a temporary file is left behind"
    return last


def _uninterrupted(tmp_path: Path, name: str, *args: str) -> Path:
    out = tmp_path / name
    r = subprocess.run(_cli(*args, "--executor", "serial", "--out", str(out), "-q"), capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_planning_stops_before_anything_runs(tmp_path, runs, sig):
    out = tmp_path / "planning"
    r = runs(*_cli("--trials", "1", *FAST, *BIG_SWEEP, "--out", str(out), "-v"))
    r.wait_for("planning: loading")
    r.interrupt(sig)
    last = _check_stopped(r, sig, out)
    assert "running:" not in r.stderr(), "the signal came too late to test planning; make the sweep larger"
    assert "nothing new is stored" in last, last


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_workers_run_stops_at_once_and_the_rerun_resumes(tmp_path, runs, sig):
    out = tmp_path / "workers"
    args = ("--trials", "30", *FAST, *SLOW)
    r = runs(*_cli(*args, "--executor", "processes", "--workers", "2", "--out", str(out), "-v"))
    deadline = time.time() + 240
    while stored_trials(out) < 1 and time.time() < deadline:
        assert r.proc.poll() is None, r.stderr()
        time.sleep(0.01)
    workers = psutil.Process(r.proc.pid).children()
    assert len(workers) == 2, workers
    at_signal = stored_trials(out)
    r.interrupt(sig)
    last = _check_stopped(r, sig, out)
    stored = stored_trials(out)
    # the chunks in flight (7 slow trials each) are dropped, not waited for: at most one that was finishing
    # as the signal came is stored
    assert stored < 60 and stored - at_signal <= 7, (at_signal, stored)
    assert f"{stored} of 60 trials are stored in {out}" in last, last
    assert not (out / "results.csv").exists()
    assert not any(psutil.pid_exists(w.pid) and w.status() != psutil.STATUS_ZOMBIE for w in workers)
    resumed = subprocess.run(_cli(*args, "--out", str(out), "-q"), capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    whole = _uninterrupted(tmp_path, "whole", *args)
    assert (out / "results.csv").read_bytes() == (whole / "results.csv").read_bytes()
    assert (out / "trials.jsonl").read_bytes() == (whole / "trials.jsonl").read_bytes()


EXPORT = ("--trials", "2000", *FAST[:4], "--set", "evaluation.initial_positions=[0.0]")


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """A finished run of 2000 trials: a rerun into a copy of its store only exports."""
    d = tmp_path_factory.mktemp("export")
    r = subprocess.run(_cli(*EXPORT, "--out", str(d / "whole"), "-q"), capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return d / "whole"


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_the_export_leaves_no_half_file_and_the_rerun_exports(tmp_path, runs, sig, exported):
    args = EXPORT
    whole = exported
    out = tmp_path / "export"
    shutil.copytree(whole, out)
    for name in ("results.csv", "trials.jsonl"):
        (out / name).unlink()
    r = runs(*_cli(*args, "--out", str(out), "-v"))
    r.wait_for("exporting:")
    r.interrupt(sig)
    last = _check_stopped(r, sig, out)
    assert "2000 of 2000 trials are stored" in last, last
    assert not (out / "results.csv").exists() and not (out / "trials.jsonl").exists(), "a half export appeared"
    resumed = subprocess.run(_cli(*args, "--out", str(out), "-q"), capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    assert (out / "results.csv").read_bytes() == (whole / "results.csv").read_bytes()
    assert (out / "trials.jsonl").read_bytes() == (whole / "trials.jsonl").read_bytes()
