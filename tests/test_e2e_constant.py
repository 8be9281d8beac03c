"""End to end: the README's example spec through the CLI writes the results contract."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHECKER = ROOT.parent / "shared" / "tools" / "check_contract.py"


def test_constant_spec_writes_the_contract(tmp_path):
    from sensorsched._internal.cli import main

    out = tmp_path / "out"
    assert main(["run", str(ROOT / "specs/examples/constant.yaml"), "--out", str(out), "--executor", "serial",
                 "--trials", "3", "--no-progress"]) == 0
    assert (out / "results.csv").exists() and (out / "trials.jsonl").exists()
    assert (out / "spec.resolved.yaml").exists()
    checker = CHECKER if CHECKER.exists() else None
    if checker is None:  # the shared tools live beside the checkout; CI has them
        import pytest

        pytest.skip("shared/tools/check_contract.py not found beside the checkout")
    r = subprocess.run([sys.executable, str(checker), str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.strip().endswith("contract: ok")
