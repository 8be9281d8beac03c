"""docs/reliability.md lists every bad input tried and the message it gives, and is current."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_reliability_table_is_current_and_every_case_fails_cleanly():
    r = subprocess.run([sys.executable, str(ROOT / "docs/scripts/reliability_table.py"), "--check"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    rows = [ln for ln in (ROOT / "docs/reliability.md").read_text().splitlines() if ln.startswith("| ")][1:]
    assert len(rows) >= 30
    for ln in rows:
        assert "`error: " in ln and "Traceback" not in ln, ln
        assert "| 2 |" in ln, ln
