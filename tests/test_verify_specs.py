"""`sensorsched verify` reproduces every result of every spec in specs/ (reduced to 2 trials), and every
time-domain row agrees to 1e-9 with an independent dense loop that reads nothing but trials.jsonl
(tests/_dense_loop.py: each vehicle flown from its alpha or trajectory knots, stacked observations, Van
Loan's Phi and Q)."""

from __future__ import annotations

from pathlib import Path

import pytest

from _dense_loop import check_run
from sensorsched._internal.cli import main

ROOT = Path(__file__).resolve().parents[1]
SPECS = sorted((ROOT / "specs").rglob("*.yaml"))
# the paper specs are verified in tests/test_paper_specs.py; the rest here
OTHERS = [p for p in SPECS if "paper" not in p.parts]
# teams, drift and acceleration limits: these must have time-domain rows to re-compute
MUST_SIMULATE = {"team", "two-loops", "ornstein-uhlenbeck", "gaussian-field", "acceleration", "nominal", "faults",
                 "coupled-drift"}
# fewer Monte-Carlo draws where a spec asks for many: the code paths are the same
REDUCE = {"faults": ["--set", "evaluation.repeats=2"]}


@pytest.mark.slow  # every example spec end to end: the slow set (tox -e slow)
@pytest.mark.parametrize("spec", OTHERS, ids=[p.stem for p in OTHERS])
def test_verify_passes_on_every_example_spec(tmp_path, capsys, spec):
    out = tmp_path / "out"
    assert main(["run", str(spec), "--out", str(out), "--trials", "2", "--executor", "serial", "--no-progress",
                 *REDUCE.get(spec.stem, [])]) == 0
    capsys.readouterr()
    assert main(["verify", str(out)]) == 0
    text = capsys.readouterr().out
    assert text.strip().endswith("0 differ") and "verify: 0 result" not in text
    checked = check_run(out)
    assert checked > 0 or spec.stem not in MUST_SIMULATE
