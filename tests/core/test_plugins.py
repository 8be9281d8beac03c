"""The plugin system: entry points, registration rules, the core/plugin boundary."""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest

from entry_point_plugin import entry_point_env
from sensorsched import PluginError, Schedule, Scheduler
from sensorsched._internal.registry import Registry

ROOT = Path(__file__).resolve().parents[2]


def test_core_never_imports_plugins():
    plugin_pkgs = {p.name for p in (ROOT / "plugins").iterdir() if p.is_dir() and p.name.startswith("sensorsched_")}
    assert plugin_pkgs, "no plugin packages found"
    offenders = []
    for f in (ROOT / "src/sensorsched").rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            offenders += [f"{f.name}: {n}" for n in names if n.split(".")[0] in plugin_pkgs]
    assert not offenders, offenders


def test_builtins_are_registered_through_entry_points(registry):
    regs = {(r.kind, r.name): r for r in registry.all()}
    for key in [("path", "circle"), ("path", "polygon"), ("footprint", "camera-rectangle"), ("footprint", "disk"),
                ("process", "wiener"), ("objective", "spectral-radius"), ("objective", "trace"),
                ("objective", "log-det"), ("scheduler", "constant")]:
        assert key in regs, key
        assert regs[key].package.startswith("sensorsched:"), regs[key].package


@dataclass(frozen=True, kw_only=True)
class _Dup(Scheduler):
    name: ClassVar[str] = "constant"

    def plan(self, scenario, objective):  # pragma: no cover - never planned
        return Schedule.from_alpha(np.ones(self.segments), scenario.length)


def test_duplicate_names_are_refused_naming_both_packages():
    from sensorsched._internal.registry import Registrar

    reg = Registry()
    reg.load_entry_points()
    with pytest.raises(PluginError, match=r"registered twice: by sensorsched:constant .* and by thirdparty"):
        Registrar(reg, "thirdparty").add_scheduler(_Dup)


def test_unknown_name_lists_available_and_close_matches(registry):
    with pytest.raises(PluginError) as e:
        registry.get("path", "circel")
    assert "did you mean 'circle'" in str(e.value) and "available: circle" in str(e.value)


def test_misspelled_hook_is_an_error():
    from sensorsched import hookimpl

    class Bad:
        @hookimpl
        def sensorsched_regster(self, registry):  # noqa: D401 - misspelled on purpose
            pass

    with pytest.raises(Exception, match="unknown hook"):
        Registry().register_plugin(Bad(), "bad")


PLUGIN = textwrap.dedent('''
    from dataclasses import dataclass
    from typing import ClassVar
    import numpy as np
    from sensorsched import Scheduler, Schedule, hookimpl

    @dataclass(frozen=True, kw_only=True)
    class HalfSpeed(Scheduler):
        """Fly at half of v_max everywhere."""
        name: ClassVar[str] = "half-speed"
        def plan(self, scenario, objective):
            return Schedule.from_alpha(np.full(self.segments, 2.0 / scenario.v_max), scenario.length)

    @hookimpl
    def sensorsched_register(registry):
        registry.add_scheduler(HalfSpeed)
''')


def test_external_entry_point_plugin_is_discovered_and_runs(tmp_path):
    env = entry_point_env(tmp_path / "site", "halfspeed_plugin", PLUGIN, "halfspeed", "halfspeed-plugin")
    listing = subprocess.run([sys.executable, "-m", "sensorsched", "plugins"], env=env, capture_output=True,
                             text=True, check=True).stdout
    assert any("half-speed" in ln and "halfspeed-plugin:halfspeed" in ln for ln in listing.splitlines()), listing
    spec = (ROOT / "specs/examples/constant.yaml").read_text().replace("type: constant, segments: 200",
                                                                        "type: half-speed, segments: 50")
    (tmp_path / "s.yaml").write_text(spec)
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "sensorsched", "run", str(tmp_path / "s.yaml"), "--out", str(out),
                        "--trials", "2", "--executor", "serial"], env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rows = (out / "results.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * 5 and all(",half-speed," in ln for ln in rows[1:])
    # at half speed a lap of 500 m at 15 m/s takes 33.3 s
    assert abs(float(rows[1].split(",")[9]) - 500 / 15) < 1e-9
