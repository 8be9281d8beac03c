"""Provenance of a run: package versions, git commit, plugins, platform; written beside the resolved spec.

The commit comes from git when sensorsched runs from a source checkout or an editable install, else from
``sensorsched/_build.json``, which the build writes (``setup.py``), else from the installer's record of a
VCS install (``direct_url.json``).
"""

from __future__ import annotations

import datetime as _dt
import functools
import json
import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

import yaml

from .results import MARKER, write_atomic

__all__ = ["provenance", "write_resolved_spec"]

_PACKAGES = ("sensorsched", "numpy", "scipy", "control", "pulp", "highspy", "networkx", "pluggy", "pydantic",
             "pyproj")


def _built_commit() -> str | None:
    """The commit recorded at build time, or by pip for a VCS install; None when neither knows."""
    built = Path(__file__).resolve().parents[1] / "_build.json"
    try:
        commit = json.loads(built.read_text()).get("git_commit")
        if commit:
            return str(commit)
    except (OSError, ValueError):
        pass
    try:
        text = metadata.distribution("sensorsched").read_text("direct_url.json")
        info = json.loads(text or "{}").get("vcs_info") or {}
        return info.get("commit_id")
    except (metadata.PackageNotFoundError, ValueError):
        return None


def _plugins() -> dict[str, str]:
    """Every plugin entry point of the ``sensorsched`` group with its distribution and version."""
    out = {}
    versions: dict[str, str] = {}  # a distribution's metadata is parsed anew at every .version
    for ep in sorted(metadata.entry_points(group="sensorsched"), key=lambda e: e.name):
        dist = ep.dist
        if dist is None:
            out[ep.name] = "unknown"
            continue
        if dist.name not in versions:
            versions[dist.name] = dist.version
        out[ep.name] = f"{dist.name} {versions[dist.name]}"
    return out


def _git_here() -> str | None:
    here = Path(__file__).resolve().parent
    if not (here.parents[2] / ".git").exists() and not (here.parents[1] / ".git").exists():
        return None  # installed into site-packages: git here would describe some other repository
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                           capture_output=True, text=True, timeout=5).stdout.strip()
    return out.stdout.strip() + ("+dirty" if dirty else "")


@functools.cache
def _installed() -> dict[str, Any]:
    """What cannot change while this process lives (its packages and plugins are imported): read once per
    process, not once per run (about 50 ms of metadata parsing)."""
    versions: dict[str, str | None] = {}
    for p in _PACKAGES:
        try:
            versions[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            versions[p] = None
    return {"versions": versions, "lp_solvers": _lp_solvers(), "plugins": _plugins(),
            "python": platform.python_version(), "platform": platform.platform()}


def provenance() -> dict[str, Any]:
    """The provenance of a run starting now: package versions, LP solvers, git commit (asked for each
    run: a notebook's session may outlive a commit), plugins, platform and the time."""
    fixed = _installed()
    return {
        "versions": dict(fixed["versions"]),
        "lp_solvers": list(fixed["lp_solvers"]),
        "git_commit": _git_here() or _built_commit(),
        "plugins": dict(fixed["plugins"]),
        "python": fixed["python"],
        "platform": fixed["platform"],
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }


def _lp_solvers() -> list[str]:
    try:
        import pulp

        return list(pulp.listSolvers(onlyAvailable=True))
    except Exception:  # pragma: no cover - provenance must never break a run
        return []


def write_resolved_spec(directory: Path, spec_json: dict[str, Any], digest: str,
                        inputs: dict[str, str] | None = None) -> None:
    """Write DIR/spec.resolved.yaml: the marker of a results folder (``kind``), the fully resolved spec, its
    digest, the SHA-256 of every file it reads (``inputs``, when it reads any) and the provenance."""
    doc: dict[str, Any] = {"kind": MARKER, "digest": digest, "spec": spec_json}
    if inputs:
        doc["inputs"] = dict(inputs)
    doc["provenance"] = provenance()
    write_atomic(directory / "spec.resolved.yaml", yaml.safe_dump(doc, sort_keys=False))
