"""No import circle in src/ or in any plugin: every import a module can run counts, the lazy ones inside
functions, ``importlib.import_module`` of a constant and the package's lazy names (``sensorsched._LAZY``)
included; only ``if TYPE_CHECKING:`` blocks (never run) are left out."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TREES = (ROOT / "src", ROOT / "plugins")


def _modules() -> dict[str, Path]:
    out = {}
    for tree in TREES:
        for f in tree.rglob("*.py"):
            parts = list(f.relative_to(tree).with_suffix("").parts)
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = f
    return out


def _graph(mods: dict[str, Path]) -> dict[str, set[str]]:
    def known(name: str) -> str:
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name

    def absolute(mod: str, level: int, name: str | None) -> str:
        if not level:
            return name or ""
        base = mod.split(".") if mods[mod].name == "__init__.py" else mod.split(".")[:-1]
        return ".".join(base[: len(base) - level + 1] + ([name] if name else []))

    edges: dict[str, set[str]] = {m: set() for m in mods}
    for mod, f in mods.items():
        tree = ast.parse(f.read_text())
        never = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(
            node.test) for n in ast.walk(node)}
        for node in ast.walk(tree):
            targets: list[str] = []
            if id(node) in never:
                continue
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = absolute(mod, node.level, node.module)
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base for a in node.names]
            elif (isinstance(node, ast.Call) and ast.unparse(node.func).endswith("import_module") and node.args
                  and isinstance(node.args[0], ast.Constant)):
                targets = [absolute(mod, len(node.args[0].value) - len(node.args[0].value.lstrip(".")),
                                    node.args[0].value.lstrip(".") or None)]
            elif isinstance(node, ast.Assign) and any(ast.unparse(t) == "_LAZY" for t in node.targets):
                targets = [absolute(mod, 1, v.value.lstrip(".")) for v in node.value.values]  # type: ignore[attr-defined]
            edges[mod] |= {t for t in map(known, targets) if t and t != mod}
    return edges


def _circles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out = []
    for root in edges:
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on.add(root)
        while work:
            v, children = work[-1]
            w = next(children, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(edges[w]))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def test_no_import_circle_in_the_core_or_any_plugin():
    edges = _graph(_modules())
    assert "sensorsched_knockdown.greedy" in edges and "sensorsched._internal.experiment" in edges["sensorsched"]
    assert _circles(edges) == []


def test_the_circle_finder_finds_a_lazy_import_back():
    edges = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _circles(edges) == [["a", "b", "c"]]
    edges = _graph(_modules())
    edges["sensorsched_knockdown.greedy"].add("sensorsched_knockdown.accel")  # what greedy.py once did lazily
    assert ["sensorsched_knockdown.accel", "sensorsched_knockdown.greedy"] in [
        [m for m in c if m in ("sensorsched_knockdown.accel", "sensorsched_knockdown.greedy")] for c in _circles(edges)]
