"""docs/knockdown.md, "The greedy against its whole family": the section is what its committed data renders,
and the exhaustive search it reports keeps working (the best of the family is never worse than knockdown's
own schedule, and never below the certified lower bound)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "docs" / "scripts" / "knockdown_family.py"


def test_the_section_is_what_its_data_renders():
    r = subprocess.run([sys.executable, str(SCRIPT), "--from-data", "--check"], capture_output=True, text=True,
                       cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "python docs/scripts/knockdown_family.py" in (ROOT / "docs" / "knockdown.md").read_text()


def test_the_committed_data_holds_what_the_section_claims():
    data = json.loads((ROOT / "docs" / "scripts" / "data" / "knockdown-family.json").read_text())
    assert {p["N"] for p in data["problems"]} == {1, 2, 3, 4}
    for p in data["problems"]:
        for e in p["objectives"].values():
            assert e["lower_bound"] <= e["best"] <= e["knockdown"]
    assert data["tightness"]["knockdown/exact"]["min"] >= 1.0


def test_the_exhaustive_search_runs():
    r = subprocess.run([sys.executable, str(SCRIPT), "--quick"], capture_output=True, text=True, cwd=ROOT,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.count("knockdown") == 12
