"""A real cluster: `dask scheduler` and `dask worker` as separate processes, one worker SIGKILLed mid-run; and
the processes executor with one of its children SIGKILLed. Both runs complete with the serial run's table."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sensorsched._internal.results import stored_trials

ROOT = Path(__file__).resolve().parents[2]
CONST = ROOT / "specs/examples/constant.yaml"
SLOW = ["--set", "evaluation.duration=1500", "--set", "evaluation.window=300", "--set",
        "evaluation.initial_positions=[0.0, 9.0]", "--set", "sweep={points.count: [4, 6]}", "--no-progress"]
TRIALS = 60


def _dask(*args: str) -> list[str]:
    """dask's own command (the `dask` script beside this Python, else `python -m dask`, which is the same)."""
    exe = Path(sys.executable).with_name("dask")
    return [str(exe), *args] if exe.exists() else [sys.executable, "-m", "dask", *args]


class _Processes:
    """Processes started in their own sessions, killed with their whole group whatever the test does."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen] = []

    def start(self, args: list[str], log: Path, **kw) -> subprocess.Popen:
        fh = open(log, "w")  # noqa: SIM115 - closed with the process
        p = subprocess.Popen(args, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True, **kw)
        p._log = fh  # type: ignore[attr-defined]
        self.procs.append(p)
        return p

    def close(self) -> None:
        for p in reversed(self.procs):
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            p.wait(timeout=30)
            p._log.close()  # type: ignore[attr-defined]


@pytest.fixture
def procs():
    ps = _Processes()
    try:
        yield ps
    finally:
        ps.close()


def _serial(tmp_path: Path, trials: int = TRIALS) -> Path:
    out = tmp_path / "serial"
    r = subprocess.run([sys.executable, "-m", "sensorsched", "run", str(CONST), "--trials", str(trials), *SLOW,
                        "--executor", "serial", "--out", str(out), "-q"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out


def _same(a: Path, b: Path) -> None:
    assert (a / "results.csv").read_bytes() == (b / "results.csv").read_bytes()
    assert (a / "trials.jsonl").read_bytes() == (b / "trials.jsonl").read_bytes()


def _wait_stored(out: Path, n: int, proc: subprocess.Popen, timeout: float = 240) -> None:
    deadline = time.time() + timeout
    while stored_trials(out) < n and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the run finished before a worker could be killed; make it longer"
    assert stored_trials(out) >= n


@pytest.mark.slow
def test_a_real_dask_cluster_survives_a_killed_worker(tmp_path, procs):
    pytest.importorskip("dask.distributed")
    psutil = pytest.importorskip("psutil")
    sched_file = tmp_path / "scheduler.json"
    procs.start(_dask("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file",
                      str(sched_file)), tmp_path / "scheduler.log")
    deadline = time.time() + 60
    while not sched_file.exists() and time.time() < deadline:
        time.sleep(0.1)
    assert sched_file.exists(), (tmp_path / "scheduler.log").read_text()
    address = json.loads(sched_file.read_text())["address"]
    assert address.startswith("tcp://127.0.0.1:")
    worker = procs.start(_dask("worker", address, "--nworkers", "2", "--nthreads", "1", "--no-dashboard",
                               "--memory-limit", "0", "--death-timeout", "60"), tmp_path / "worker.log")
    out = tmp_path / "cluster"
    run = procs.start([sys.executable, "-m", "sensorsched", "run", str(CONST), "--trials", str(TRIALS), *SLOW,
                       "--dask-address", address, "--workers", "2", "--out", str(out)], tmp_path / "run.log")
    _wait_stored(out, 10, run)
    # `dask worker --nworkers 2` runs two nannies, each with its worker in a process of its own
    kids = psutil.Process(worker.pid).children()
    workers = [c for c in kids if "resource_tracker" not in " ".join(c.cmdline())]
    assert len(workers) == 2, [c.cmdline() for c in kids]
    victim = workers[0]
    victim.send_signal(signal.SIGKILL)
    victim.wait(timeout=30)
    assert run.wait(timeout=300) == 0, (tmp_path / "run.log").read_text()
    assert stored_trials(out) == 2 * TRIALS
    assert worker.poll() is None, "the cluster outlives the run: it is not the run's to stop"
    _same(out, _serial(tmp_path))


@pytest.mark.slow
def test_the_processes_executor_survives_a_killed_worker(tmp_path, procs):
    psutil = pytest.importorskip("psutil")
    out = tmp_path / "processes"
    trials = 3 * TRIALS
    run = procs.start([sys.executable, "-m", "sensorsched", "run", str(CONST), "--trials", str(trials), *SLOW,
                       "--executor", "processes", "--workers", "2", "--out", str(out)], tmp_path / "run.log")
    _wait_stored(out, 10, run)
    children = psutil.Process(run.pid).children()
    assert len(children) == 2, children
    for c in children:  # both: a worker is idle only between handing in a chunk and getting the next
        c.send_signal(signal.SIGKILL)
    assert run.wait(timeout=300) == 0, (tmp_path / "run.log").read_text()
    assert "a worker process died (killed by SIGKILL); its" in (tmp_path / "run.log").read_text()
    _same(out, _serial(tmp_path, trials))

