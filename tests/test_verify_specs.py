"""`sensorsched verify` reproduces every result of every spec in specs/ (reduced to 2 trials)."""

from __future__ import annotations

from pathlib import Path

import pytest

from sensorsched._internal.cli import main

ROOT = Path(__file__).resolve().parents[1]
SPECS = sorted((ROOT / "specs").rglob("*.yaml"))
# the paper specs are verified in tests/test_paper_specs.py; the rest here
OTHERS = [p for p in SPECS if "paper" not in p.parts]


@pytest.mark.parametrize("spec", OTHERS, ids=[p.stem for p in OTHERS])
def test_verify_passes_on_every_example_spec(tmp_path, capsys, spec):
    out = tmp_path / "out"
    assert main(["run", str(spec), "--out", str(out), "--trials", "2", "--executor", "serial", "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["verify", str(out)]) == 0
    text = capsys.readouterr().out
    assert text.strip().endswith("0 differ") and "verify: 0 result" not in text
