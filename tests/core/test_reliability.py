"""Executors give identical tables; runs survive SIGKILL and resume; verify catches edited results."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sensorsched._internal.cli import main
from sensorsched._internal.experiment import run
from sensorsched._internal.results import stored_trials
from sensorsched._internal.spec import load_spec

ROOT = Path(__file__).resolve().parents[2]
CONST = ROOT / "specs/examples/constant.yaml"
FAST = ["evaluation.duration=200", "evaluation.window=60", "evaluation.initial_positions=[0.0, 9.0]"]


def _table(d: Path) -> str:
    return (d / "results.csv").read_text() + (d / "trials.jsonl").read_text()


def test_serial_processes_and_dask_give_identical_tables(tmp_path):
    pytest.importorskip("dask.distributed")
    spec = load_spec(CONST, trials=6, overrides=FAST + ["sweep={points.count: [3, 5]}"])
    for ex in ("serial", "processes", "dask"):
        run(spec, out=tmp_path / ex, executor=ex, workers=2, progress=False)
    assert _table(tmp_path / "serial") == _table(tmp_path / "processes") == _table(tmp_path / "dask")


# Python >= 3.12 warns when forking a process with native (BLAS) threads: expected when fork is forced
@pytest.mark.filterwarnings("ignore:This process .* is multi-threaded:DeprecationWarning")
@pytest.mark.parametrize("method", ["fork", "forkserver", "spawn"])
def test_every_start_method_gives_the_serial_table(tmp_path, monkeypatch, method):
    import multiprocessing as mp

    from sensorsched._internal import experiment

    if method not in mp.get_all_start_methods():
        pytest.skip(f"no {method} on this platform")
    spec = load_spec(CONST, trials=8, overrides=FAST)
    run(spec, out=tmp_path / "serial", executor="serial", progress=False)
    monkeypatch.setenv(experiment.START_METHOD_ENV, method)
    experiment._drop_pool()
    try:
        run(spec, out=tmp_path / method, executor="processes", workers=2, progress=False)
        assert experiment._POOL is not None
        assert experiment.pool_start_method() == method
    finally:
        experiment._drop_pool()
    assert _table(tmp_path / "serial") == _table(tmp_path / method)


def test_start_method_is_fork_only_without_threads(monkeypatch):
    import threading

    from sensorsched import SensorschedError
    from sensorsched._internal import experiment

    monkeypatch.delenv(experiment.START_METHOD_ENV, raising=False)
    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        assert experiment.start_method() != "fork"  # another Python thread: never fork
    finally:
        stop.set()
        t.join()
    if sys.platform.startswith("linux") and sys.version_info < (3, 12) and threading.active_count() == 1:
        assert experiment.start_method() == "fork"
    monkeypatch.setenv(experiment.START_METHOD_ENV, "teleport")
    with pytest.raises(SensorschedError, match="SENSORSCHED_START_METHOD: unknown start method 'teleport'"):
        experiment.start_method()


def test_sigkill_mid_sweep_then_resume_equals_uninterrupted(tmp_path):
    over = FAST + ["sweep={points.count: [2, 4]}"]
    trials = 150
    args = ["run", str(CONST), "--trials", str(trials), "--no-progress"] + sum((["--set", o] for o in over), [])
    killed = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "sensorsched", *args, "--out", str(killed), "--workers", "2"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.time() + 120
    while stored_trials(killed) < trials // 2 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert proc.poll() is None, "the run finished before it could be killed; make it longer"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = stored_trials(killed)
    assert 0 < partial < 2 * trials
    assert not (killed / "results.csv").exists()  # the export only happens at the end
    assert main([*args, "--out", str(killed), "--executor", "serial"]) == 0
    assert main([*args, "--out", str(tmp_path / "whole"), "--executor", "serial"]) == 0
    assert _table(killed) == _table(tmp_path / "whole")
    assert not list(killed.glob(".*.tmp*")), "a temporary export file was left behind"


def test_verify_passes_and_catches_a_hand_edit(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["run", str(CONST), "--out", str(out), "--trials", "2", "--executor", "serial", "--no-progress"]) == 0
    assert main(["verify", str(out)]) == 0
    assert "0 differ" in capsys.readouterr().out
    lines = (out / "results.csv").read_text().splitlines()
    cells = lines[3].split(",")
    cells[7] = repr(float(cells[7]) * 1.01)
    lines[3] = ",".join(cells)
    (out / "results.csv").write_text("\n".join(lines) + "\n")
    assert main(["verify", str(out)]) == 1
    text = capsys.readouterr().out
    assert "results.csv:4:" in text and "1 differ" in text
