"""The generated method pages (docs/acceleration.md, docs/teams.md, docs/process-models.md, docs/turns.md) are
current.

Each page script renders its page from a committed digest of its runs (docs/scripts/data/PAGE.json), so
the check is fast: the page must be exactly what the digest renders to, and trial 0 of a few sweep points,
re-run with the code as it is now, must give the digest's entries (``--spot``). Regenerate with
``python docs/scripts/SCRIPT.py`` (a few minutes per page).
"""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / "docs" / "scripts"
PAGES = {"acceleration": "acceleration", "teams": "teams", "process_models": "process-models", "turns": "turns"}


@pytest.mark.parametrize("script", [pytest.param(s, marks=pytest.mark.slow) if s == "process_models" else s
                                    for s in sorted(PAGES)])
def test_the_page_is_what_its_digest_renders_and_the_digest_is_what_the_code_gives(script):
    r = subprocess.run([sys.executable, str(SCRIPTS / f"{script}.py"), "--from-data", "--check", "--spot"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-3000:]
    page = (ROOT / "docs" / f"{PAGES[script]}.md").read_text()
    assert f"python docs/scripts/{script}.py" in page  # the page says what regenerates it
    for fig in (ROOT / "docs" / "figures").glob(f"{PAGES[script]}*.png"):
        assert f"figures/{fig.name}" in page


def test_a_page_edited_by_hand_fails_the_check(tmp_path):
    lines = (ROOT / "docs" / "teams.md").read_text().splitlines(keepends=True)
    i = next(i for i in range(1, len(lines)) if lines[i - 1].startswith("|---"))  # a table's first data row
    row = lines[i]
    k = next(j for j in range(row.index(" | ") + 3, len(row)) if row[j].isdigit())  # a digit of its 2nd cell
    lines[i] = row[:k] + str((int(row[k]) + 1) % 10) + row[k + 1:]
    edited = tmp_path / "teams.md"
    edited.write_text("".join(lines))
    r = subprocess.run([sys.executable, str(SCRIPTS / "teams.py"), "--from-data", "--check", "--doc", str(edited)],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 1 and "is out of date" in r.stderr, r.stderr[-2000:]


def test_the_spot_check_sees_a_digest_entry_the_code_does_not_give():
    sys.path.insert(0, str(SCRIPTS))
    try:
        import _docgen
    finally:
        sys.path.remove(str(SCRIPTS))
    committed = json.loads((_docgen.DATA / "process-models.json").read_text())["runs"]["ornstein-uhlenbeck"]
    assert _docgen.compare_entries(committed, committed) == []
    new = copy.deepcopy(committed)
    table = new["entries"]
    col = table["fields"].index("exact")
    row = next(r for r in table["rows"] if r[col] is not None)
    row[col] *= 1 + 1e-6  # what a code change that moves one value would give
    dwell = table["fields"].index("dwell")
    row2 = next(r for r in table["rows"] if r[dwell])
    row2[dwell] = [d + 1 for d in row2[dwell]]
    problems = _docgen.compare_entries(new, committed)
    assert len(problems) == 2 and " exact:" in problems[0] and " dwell:" in problems[1], problems
