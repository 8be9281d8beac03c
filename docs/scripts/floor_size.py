"""The size of the orchestration floor (``src/sensorsched/_internal``) at one or more commits.

usage: python docs/scripts/floor_size.py [REV ...]      (default: HEAD)

For each commit: the lines of its Python files and every function (or method) longer than 80 lines, from
the committed files (git show), so that any two commits of the history compare the same way.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FLOOR = "src/sensorsched/_internal"
LONG = 80


def committed(rev: str) -> dict[str, str]:
    """Path -> text of every Python file under the floor at ``rev``."""
    names = subprocess.run(["git", "-C", str(ROOT), "ls-tree", "-r", "--name-only", rev, FLOOR], check=True,
                           capture_output=True, text=True).stdout.split()
    return {f: subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:{f}"], check=True, capture_output=True,
                              text=True).stdout for f in names if f.endswith(".py")}


def measure(files: dict[str, str]) -> tuple[int, list[tuple[str, str, int]]]:
    """(lines, [(file, function, lines) for every function over LONG lines, longest first])."""
    lines = sum(len(text.splitlines()) for text in files.values())
    long = []
    for name, text in files.items():
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = (node.end_lineno or node.lineno) - node.lineno + 1
                if n > LONG:
                    long.append((name.removeprefix(FLOOR + "/"), node.name, n))
    return lines, sorted(long, key=lambda x: -x[2])


def main(argv: list[str]) -> int:
    for rev in argv or ["HEAD"]:
        lines, long = measure(committed(rev))
        what = ", ".join(f"{f}:{fn} ({n})" for f, fn, n in long) or "none"
        print(f"{rev}: {lines} lines in {FLOOR}; functions over {LONG} lines: {len(long)} ({what})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
