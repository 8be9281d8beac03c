"""The example external plugin (examples/sensorsched-proportional), installed as a user would.

The package is copied out of the tree (so its build leaves nothing behind), installed with pip into a
throw-away virtual environment layered over this interpreter (see plugin_venv.py), and then used only
through the ``sensorsched`` command: listed by ``sensorsched plugins``, its own tests run, and a spec
that uses it run end to end.
"""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from plugin_venv import PluginVenv

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "sensorsched-proportional"


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    base = tmp_path_factory.mktemp("external-plugin")
    src = base / "sensorsched-proportional"
    skip = shutil.ignore_patterns("__pycache__", "*.egg-info", "build", ".pytest_cache")
    shutil.copytree(EXAMPLE, src, ignore=skip)
    env = PluginVenv(base / "venv")
    r = env.run(f"pip install {src}", base, "proportional")
    assert r.returncode == 0, r.stdout + r.stderr
    return env, src


def test_it_is_registered_through_the_entry_point_only():
    text = (EXAMPLE / "pyproject.toml").read_text()
    assert '[project.entry-points.sensorsched]\nproportional = "sensorsched_proportional"' in text
    assert "sensorsched_proportional" not in (ROOT / "pyproject.toml").read_text()


@pytest.mark.slow  # a throw-away virtual environment and a pip install
def test_sensorsched_plugins_lists_it(installed):
    env, src = installed
    r = env.run("sensorsched plugins", src, "proportional")
    assert r.returncode == 0, r.stderr
    line = next((ln for ln in r.stdout.splitlines() if " proportional " in ln), None)
    assert line is not None, r.stdout
    assert line.split()[0] == "scheduler" and "sensorsched-proportional:proportional" in line
    # without the entry point enabled it is not there: nothing else registers it
    r = env.run("SENSORSCHED_DISABLE_PLUGINS=proportional sensorsched plugins", src, "proportional")
    assert r.returncode == 0 and " proportional " not in r.stdout


@pytest.mark.slow  # a throw-away virtual environment and a pip install
def test_its_own_tests_pass(installed):
    env, src = installed
    r = env.run("python -m pytest -q -p no:cacheprovider tests", src, "proportional")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "4 passed" in r.stdout


@pytest.mark.slow  # a throw-away virtual environment and a pip install
def test_a_spec_that_uses_it_runs(installed):
    env, src = installed
    r = env.run("sensorsched run proportional.yaml --out results --trials 2", src, "proportional")
    assert r.returncode == 0, r.stdout + r.stderr
    with open(src / "results" / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert {r["scheduler"] for r in rows} >= {"proportional", "constant"}
    prop = [float(r["value"]) for r in rows if r["scheduler"] == "proportional"]
    assert len(prop) == 2 * 5 and all(np.isfinite(prop)), "every point is observed from every start"
    from sensorsched.intervals import segment_overlaps
    from sensorsched.lp import region_times
    from sensorsched.problem import SensingInterval

    for line in (src / "results" / "trials.jsonl").read_text().splitlines():
        rec = json.loads(line)
        s = next(s for s in rec["schedules"] if s["scheduler"] == "proportional")
        W = np.array(rec["W"])
        need = np.array(s["diagnostics"]["required_time"])
        assert np.all(need >= 20.0 * W / W.sum() - 1e-12) and np.all(need >= 1.0 - 1e-12)
        ivs = [[SensingInterval(a, b) for a, b in p["intervals"]] for p in rec["points"]]
        ov = segment_overlaps(ivs, rec["path_length"], len(s["alpha"]))
        assert np.all(region_times(ov, np.array(s["alpha"])) >= need), "each region holds its share"
        assert s["cycle_time"] > rec["path_length"] / rec["v_max"]
