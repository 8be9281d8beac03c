"""A worker process that dies mid-sweep is reported; its trials are left for the next run to resume."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

from entry_point_plugin import entry_point_env

ROOT = Path(__file__).resolve().parents[2]

PLUGIN = textwrap.dedent('''
    import os
    from dataclasses import dataclass
    from typing import ClassVar
    import numpy as np
    from sensorsched import Scheduler, Schedule, hookimpl

    @dataclass(frozen=True, kw_only=True)
    class Fragile(Scheduler):
        """Constant speed; the worker process dies on the scenario with the largest W_0 > 0.9
        while the marker file named by FRAGILE_MARKER exists."""
        name: ClassVar[str] = "fragile"
        def plan(self, scenario, objective):
            marker = os.environ.get("FRAGILE_MARKER", "")
            if marker and os.path.exists(marker) and scenario.W_diag[0] > 0.9:
                os._exit(3)
            return Schedule.from_alpha(np.full(self.segments, 1.0 / scenario.v_max), scenario.length)

    @hookimpl
    def sensorsched_register(registry):
        registry.add_scheduler(Fragile)
''')


def test_dead_worker_is_reported_and_the_rest_resumes(tmp_path):
    marker = tmp_path / "marker"
    marker.write_text("crash")
    env = entry_point_env(tmp_path / "site", "fragile_plugin", PLUGIN, "fragile", "fragile-plugin",
                          FRAGILE_MARKER=str(marker))
    spec = (ROOT / "specs/examples/constant.yaml").read_text().replace("type: constant, segments: 200",
                                                                        "type: fragile, segments: 50")
    (tmp_path / "s.yaml").write_text(spec)
    args = [sys.executable, "-m", "sensorsched", "run", str(tmp_path / "s.yaml"), "--trials", "40",
            "--set", "evaluation.duration=120", "--set", "evaluation.window=40", "--no-progress"]
    out = tmp_path / "out"
    r = subprocess.run([*args, "--out", str(out), "--workers", "2"], env=env, capture_output=True, text=True)
    assert r.returncode == 2, r.stderr
    err = r.stderr.strip().splitlines()[-1]
    assert "a worker process died" in err and "run the same command again to resume" in err, err
    assert not (out / "results.csv").exists()
    marker.unlink()
    r = subprocess.run([*args, "--out", str(out), "--workers", "2"], env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([*args, "--out", str(tmp_path / "whole"), "--executor", "serial"], env=env,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (out / "results.csv").read_text() == (tmp_path / "whole" / "results.csv").read_text()
    assert len((out / "trials.jsonl").read_text().splitlines()) == 40
