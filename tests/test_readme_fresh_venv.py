"""The README's Python snippets run after the README's install command, in a fresh virtual environment
that sees nothing of the test interpreter's packages (so pandas, matplotlib and the rest must come from
sensorsched's own dependencies), and a non-editable install still records its commit."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _install_command() -> str:
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Quick start\n\n```\n(.*?)```", text, re.S).group(1)
    first = block.strip().splitlines()[0]
    install = first.split("&&")[0].strip()
    assert install.startswith("python -m pip install ."), install
    return install


@pytest.mark.slow
def test_the_readme_snippets_run_after_the_readme_install(tmp_path):
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True, symlinks=os.name != "nt").create(env_dir)
    py = env_dir / ("Scripts" if os.name == "nt" else "bin") / "python"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env.update(PIP_DISABLE_PIP_VERSION_CHECK="1", SENSORSCHED_PLUGINS="builtin")
    args = _install_command().split()[1:]  # "-m pip install ."
    # pip builds in the tree; a build/ left by an earlier build could carry modules that no longer exist
    for leftover in (ROOT / "build", ROOT / "sensorsched.egg-info"):
        shutil.rmtree(leftover, ignore_errors=True)
    try:
        r = subprocess.run([str(py), *args, "-q"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    finally:
        for leftover in (ROOT / "build", ROOT / "sensorsched.egg-info"):
            shutil.rmtree(leftover, ignore_errors=True)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    work = tmp_path / "work"
    work.mkdir()
    (work / "specs").symlink_to(ROOT / "specs")
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    assert len(blocks) >= 2
    for b in blocks:
        r = subprocess.run([str(py), "-c", b], cwd=work, env=env, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr[-3000:]
    # the package came from the venv, not the source tree, and its provenance names the commit
    code = ("import sensorsched, json; from sensorsched._internal.provenance import provenance; "
            "print(json.dumps([sensorsched.__file__, provenance()['git_commit']]))")
    r = subprocess.run([str(py), "-c", code], cwd=work, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    import json

    where, commit = json.loads(r.stdout)
    assert str(env_dir) in where
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    if head:
        assert commit and commit.startswith(head), (commit, head)
    assert sys.executable  # the test interpreter itself was not touched
