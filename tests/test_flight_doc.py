"""docs/flight.md is what its digest renders (docs/scripts/flight.py --from-data --check), names the command
that regenerates it, shows its figure, and its digest holds what the page says: the calm flights are the
run's rotorpy rows, each beside the plan's simulate row and the schedule's bound."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "docs" / "scripts" / "flight.py"


def test_the_page_is_what_its_digest_renders():
    r = subprocess.run([sys.executable, str(SCRIPT), "--from-data", "--check"], capture_output=True, text=True,
                       cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    page = (ROOT / "docs" / "flight.md").read_text()
    assert "python docs/scripts/flight.py" in page
    assert "figures/flight-speed.png" in page and (ROOT / "docs" / "figures" / "flight-speed.png").is_file()


def test_the_digest_has_every_schedule_flown_calm_and_in_gusts():
    data = json.loads((ROOT / "docs" / "scripts" / "data" / "flight.json").read_text())
    entries = data["entries"]
    labels = {s["type"] for s in data["spec"]["schedulers"]}
    trials = data["spec"]["trials"]
    assert {e["scheduler"] for e in entries} == labels and len(entries) == trials * len(labels)
    for e in entries:
        assert e["calm_lag"] > 0 and e["gusts_cross"] > e["calm_cross"]  # gusts push the vehicle off its path
        assert (e["bound"] is None) == (e["scheduler"] == "constant")


def test_an_edited_page_fails_the_check(tmp_path):
    page = ROOT / "docs" / "flight.md"
    text = page.read_text()
    try:
        page.write_text(text.replace("How much of the guarantee survives", "How much survives"))
        r = subprocess.run([sys.executable, str(SCRIPT), "--from-data", "--check"], capture_output=True,
                           text=True, cwd=ROOT)
        assert r.returncode == 1 and "out of date" in r.stderr
    finally:
        page.write_text(text)
