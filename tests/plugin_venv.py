"""A throw-away virtual environment layered over the test interpreter, for installing plugin packages.

The venv has no packages of its own but sees every package of the interpreter running the tests
(sensorsched included, editable or not) through a ``.pth`` file that calls ``site.addsitedir`` on the
parent's site directories. Its ``bin/`` has ``python``, a ``pip`` shim (the parent's pip, installing
into the venv) and a ``sensorsched`` shim, so shell commands written for a user run there unchanged,
and whatever they install disappears with the temporary directory: the test interpreter's own
environment is never touched.
"""

from __future__ import annotations

import os
import site
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

__all__ = ["PluginVenv"]


class PluginVenv:
    """A venv at ``root`` over the current interpreter's site packages."""

    def __init__(self, root: Path):
        self.root = Path(root)
        venv.EnvBuilder(with_pip=False, symlinks=os.name != "nt").create(self.root)
        self.bin = self.root / ("Scripts" if os.name == "nt" else "bin")
        self.python = self.bin / "python"
        ask = "import sysconfig; print(sysconfig.get_paths()['purelib'])"
        purelib = subprocess.run([str(self.python), "-c", ask], capture_output=True, text=True,
                                 check=True).stdout.strip()
        parents = [p for p in dict.fromkeys([*site.getsitepackages(), sysconfig.get_paths()["purelib"]])
                   if Path(p).is_dir()]
        lines = "".join(f"import site; site.addsitedir({p!r})\n" for p in parents)
        (Path(purelib) / "_sensorsched_tests_parent.pth").write_text(lines)
        for name, call in (("pip", "from pip._internal.cli.main import main"),
                           ("sensorsched", "from sensorsched._internal.cli import main")):
            shim = self.bin / name
            shim.write_text(f"#!{self.python}\nimport sys\n{call}\nsys.exit(main())\n")
            shim.chmod(0o755)

    def env(self, *plugins: str) -> dict[str, str]:
        """The environment for commands in the venv, loading the built-in plugins and ``plugins``."""
        env = dict(os.environ)
        env["PATH"] = f"{self.bin}{os.pathsep}{env.get('PATH', '')}"
        env["VIRTUAL_ENV"] = str(self.root)
        env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
        env.pop("PYTHONHOME", None)
        base = os.environ.get("SENSORSCHED_PLUGINS")
        if base is not None:  # the test suite restricts plugins: let the new ones through too
            env["SENSORSCHED_PLUGINS"] = ",".join([base, *plugins])
        return env

    def run(self, command: str, cwd: Path, *plugins: str,
            timeout: float = 300) -> subprocess.CompletedProcess[str]:
        """Run a shell command in the venv; stdout and stderr are captured as text."""
        return subprocess.run(["bash", "-c", command], cwd=cwd, env=self.env(*plugins), capture_output=True,
                              text=True, timeout=timeout)

    def __repr__(self) -> str:
        return f"PluginVenv({self.root}, parent={sys.executable})"
