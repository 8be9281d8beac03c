"""The shape of the house: no import circle among core modules, the core never names a plugin, the
built-in plugins use the public API only, and a resolved spec is parsed once and built once per point."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src" / "sensorsched"
PLUGINS = ROOT / "plugins"
#: the public modules a plugin (built-in or third party) may import
PUBLIC = {"sensorsched", "sensorsched.interfaces", "sensorsched.problem", "sensorsched.schedule",
          "sensorsched.scenario", "sensorsched.intervals", "sensorsched.mobius", "sensorsched.profile",
          "sensorsched.kalman", "sensorsched.lp", "sensorsched.evaluate", "sensorsched.evaluation",
          "sensorsched.errors", "sensorsched.hookspecs", "sensorsched.testing", "sensorsched.record",
          "sensorsched.geometry", "sensorsched.trajectory", "sensorsched.team", "sensorsched.discretise",
          "sensorsched.geo", "sensorsched.api", "sensorsched.faults", "sensorsched.policy", "sensorsched.inputs",
          "sensorsched.flying", "sensorsched.scurve"}


def _module_name(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _runtime_imports(path: Path, package: str) -> set[str]:
    """Modules ``path`` imports when it runs (module level and inside functions; not under TYPE_CHECKING)."""
    tree = ast.parse(path.read_text())
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip |= {id(n) for b in node.body for n in ast.walk(b)}
    out: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            out |= {f"{mod}.{a.name}" for a in node.names}  # `from pkg import module`
    return out


def _core_graph() -> dict[str, set[str]]:
    files = sorted(SRC.rglob("*.py"))
    names = {_module_name(f): f for f in files}
    graph = {}
    for name, f in names.items():
        package = name if f.name == "__init__.py" else name.rsplit(".", 1)[0]
        graph[name] = {m for m in _runtime_imports(f, package) if m in names and m != name}
    return graph


def test_no_import_circle_among_core_modules():
    graph = _core_graph()
    # a package's __init__ re-exports its modules: edges into a package from its own modules are fine
    state: dict[str, int] = {}
    cycle: list[str] = []

    def visit(n: str, stack: list[str]) -> bool:
        state[n] = 1
        for m in sorted(graph[n]):
            if n.startswith(m + "."):  # a module importing its own package's __init__
                continue
            if state.get(m) == 1:
                cycle.extend(stack[stack.index(m):] + [m])
                return True
            if state.get(m) is None and visit(m, stack + [m]):
                return True
        state[n] = 2
        return False

    for n in sorted(graph):
        if state.get(n) is None and visit(n, [n]):
            break
    assert not cycle, " -> ".join(cycle)


def test_the_core_never_imports_or_names_a_plugin():
    plugin_packages = {p.name for p in PLUGINS.iterdir() if p.is_dir() and p.name.startswith("sensorsched_")}
    schedulers = {"constant", "knockdown", "first-order", "periodic-riccati"}
    for f in SRC.rglob("*.py"):
        tree = ast.parse(f.read_text())
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                mods = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                assert not any(m.split(".")[0] in plugin_packages for m in mods), f"{f} imports a plugin"
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                assert node.value not in schedulers, f"{f}:{node.lineno} names the scheduler {node.value!r}"


@pytest.mark.parametrize("plugin", sorted(p.name for p in PLUGINS.iterdir() if p.name.startswith("sensorsched_")))
def test_built_in_plugins_import_only_the_public_api(plugin):
    for f in sorted((PLUGINS / plugin).rglob("*.py")):
        for mod in _runtime_imports(f, plugin) | _all_imports(f):
            if not mod.startswith("sensorsched.") and mod != "sensorsched":
                continue
            top = mod if mod in PUBLIC else mod.rsplit(".", 1)[0]
            assert top in PUBLIC or mod in PUBLIC, f"{f.relative_to(ROOT)} imports {mod}, not a public module"
            assert "._" not in mod and not mod.split(".")[-1].startswith("_"), f"{f} imports private {mod}"


def _all_imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and not node.level and node.module:
            out |= {f"{node.module}.{a.name}" if a.name.startswith("_") else node.module for a in node.names}
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
    return out


def test_the_core_asks_an_evaluator_what_it_is_rather_than_comparing_its_name():
    evaluators = {"simulate", "exact", "rotorpy"}
    for f in SRC.rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Compare):
                named = [c.value for c in [node.left, *node.comparators] if isinstance(c, ast.Constant)]
                assert not set(named) & evaluators, f"{f}:{node.lineno} compares with an evaluator's name"
