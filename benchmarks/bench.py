"""Superseded by ``benchmarks/run.py`` (the same case names); kept so that ``python benchmarks/bench.py
--only CASE ...`` still works. See run.py for what is measured and how."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from run import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
