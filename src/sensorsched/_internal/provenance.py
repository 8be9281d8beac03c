"""Provenance of a run: package versions, git commit, platform; written beside the resolved spec."""

from __future__ import annotations

import datetime as _dt
import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

import yaml

from .results import write_atomic

__all__ = ["provenance", "write_resolved_spec"]

_PACKAGES = ("sensorsched", "numpy", "scipy", "control", "pulp", "highspy", "networkx", "pluggy", "pydantic",
             "pyproj")


def _git_commit() -> str | None:
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                           capture_output=True, text=True, timeout=5).stdout.strip()
    return out.stdout.strip() + ("+dirty" if dirty else "")


def provenance() -> dict[str, Any]:
    versions: dict[str, str | None] = {}
    for p in _PACKAGES:
        try:
            versions[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            versions[p] = None
    return {
        "versions": versions,
        "lp_solvers": _lp_solvers(),
        "git_commit": _git_commit(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }


def _lp_solvers() -> list[str]:
    try:
        import pulp

        return list(pulp.listSolvers(onlyAvailable=True))
    except Exception:  # pragma: no cover - provenance must never break a run
        return []


def write_resolved_spec(directory: Path, spec_json: dict[str, Any], digest: str) -> None:
    """Write DIR/spec.resolved.yaml: the fully resolved spec, its digest and the provenance."""
    doc = {"digest": digest, "spec": spec_json, "provenance": provenance()}
    write_atomic(directory / "spec.resolved.yaml", yaml.safe_dump(doc, sort_keys=False))
