"""Make a plugin visible through the ``sensorsched`` entry-point group without installing anything.

Writes ``MODULE.py`` and a ``.dist-info`` with its entry point into a folder, and returns an environment
for subprocesses with that folder on PYTHONPATH and the entry point allowed by SENSORSCHED_PLUGINS.
"""

from __future__ import annotations

import os
from pathlib import Path


def entry_point_env(folder: Path, module: str, source: str, entry: str, dist: str,
                    **extra: str) -> dict[str, str]:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{module}.py").write_text(source)
    info = folder / f"{module}-0.1.dist-info"
    info.mkdir(exist_ok=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[sensorsched]\n{entry} = {module}\n")
    env = dict(os.environ, PYTHONPATH=str(folder) + os.pathsep + os.environ.get("PYTHONPATH", ""), **extra)
    env["SENSORSCHED_PLUGINS"] = env["SENSORSCHED_PLUGINS"] + f",{entry}"
    return env
