"""docs/faults.md is generated from the committed faults spec, and its script computes what it says."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from sensorsched._internal.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "faults.md"


def test_the_page_was_made_from_the_committed_spec():
    digest = load_spec(ROOT / "specs" / "examples" / "faults.yaml").store_digest()
    text = PAGE.read_text()
    assert f"spec digest `{digest}`" in text, "docs/faults.md is stale: run python docs/scripts/faults.py"
    assert "reduced" not in text.split("\n\n")[1]  # the committed page is the full run
    assert (ROOT / "docs" / "figures" / "faults-spectral-radius.png").stat().st_size > 10_000


@pytest.mark.slow
def test_the_script_writes_verdicts_that_follow_from_its_tables(tmp_path):
    doc = tmp_path / "faults.md"
    r = subprocess.run([sys.executable, str(ROOT / "docs/scripts/faults.py"), "--trials", "1", "--repeats", "2",
                        "--out", str(tmp_path / "run"), "--doc", str(doc)], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    text = doc.read_text()
    assert "reduced to 1 trial(s), 2 draw(s) per fault" in text
    for fault in ("dropout p=0.2", "gust 10%"):
        section = text.split(f"### {fault}")[1].split("###")[0]
        p95 = {m[0]: float(m[1]) for m in re.findall(r"^\| (\S+) \| \d+ \| \S+ \| (\S+) \|", section, re.M)}
        fixed = {k: v for k, v in p95.items() if k != "threshold-policy"}
        verdict = re.search(rf"- \*\*{re.escape(fault)}\*\*: (yes|no)\.", text)
        assert verdict is not None
        assert (verdict[1] == "yes") == (p95["threshold-policy"] < min(fixed.values()))
