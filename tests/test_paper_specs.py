"""Every paper spec (both readings) runs end to end with --trials 3; the report draws its figures."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from sensorsched._internal.cli import main
from sensorsched._internal.report import write_report

ROOT = Path(__file__).resolve().parents[1]
SPECS = sorted((ROOT / "specs/paper").glob("*.yaml")) + sorted((ROOT / "specs/paper/published").glob("*.yaml"))
CHECKER = ROOT.parent / "shared" / "tools" / "check_contract.py"


def test_both_readings_have_the_same_experiments():
    names = {p.name for p in (ROOT / "specs/paper").glob("*.yaml")}
    assert names == {p.name for p in (ROOT / "specs/paper/published").glob("*.yaml")}
    assert names == {"fig4c-points.yaml", "fig4c-noise.yaml", "fig4c-speed.yaml", "fig4b-timeseries.yaml",
                     "robustness.yaml", "table1.yaml"}


@pytest.mark.slow
@pytest.mark.parametrize("spec", SPECS, ids=[f"{p.parent.name}/{p.stem}" for p in SPECS])
def test_paper_spec_runs_reduced(tmp_path, spec):
    out = tmp_path / "out"
    assert main(["run", str(spec), "--out", str(out), "--trials", "3", "--executor", "serial", "--no-progress",
                 "--report"]) == 0
    rep = write_report(out, figures=False)  # the tables again; the figures are those --report wrote
    pngs = {f.name for f in (out / "report").glob("*.png")}
    assert "scenario.png" in pngs
    if "timeseries" in spec.name:
        assert "timeseries.png" in pngs
    else:
        assert "boxplot-spectral-radius.png" in pngs
    assert rep["reference"] == "knockdown" and rep["normalised"]
    assert {r["objective"] for r in rep["normalised"]} == {"spectral-radius"}
    if spec.parent.name == "paper":  # the corrected bound holds for knockdown in every row
        kd = [r for r in rep["rows"] if r["scheduler"] == "knockdown" and r["objective"] == "spectral-radius"]
        assert kd and all(r["normalised"] <= 1e-7 for r in kd)
    if CHECKER.exists():
        r = subprocess.run([sys.executable, str(CHECKER), str(out)], capture_output=True, text=True)
        assert r.returncode == 0, r.stdout
    assert main(["verify", str(out)]) == 0
