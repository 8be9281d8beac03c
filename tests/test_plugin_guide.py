"""docs/plugin-guide.md cannot drift: its files are docs/examples/, its commands run, its hooks are exact.

The walkthrough test is what a new user does with the guide alone: in an empty directory it writes
every file block (``<!-- file: PATH -->`` before the fence) and runs every ``console`` block's ``$``
commands in order, in a fresh virtual environment layered over this interpreter; each output line the
guide shows (other than ``...``) must appear in the command's output, and a command whose shown output
starts with ``error:`` must fail while every other command must succeed.
"""

from __future__ import annotations

import inspect
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

from plugin_venv import PluginVenv

ROOT = Path(__file__).resolve().parents[1]
GUIDE = ROOT / "docs" / "plugin-guide.md"
EXAMPLES = ROOT / "docs" / "examples"
_MARK = re.compile(r"^<!-- file: (\S+) -->$")


@dataclass(frozen=True)
class Block:
    lang: str
    file: str | None
    text: str
    line: int


def blocks(text: str) -> list[Block]:
    """The fenced code blocks of a markdown text, with the file marker that precedes each, if any."""
    out: list[Block] = []
    lines = text.splitlines()
    k = 0
    while k < len(lines):
        m = re.match(r"^```(\S*)\s*$", lines[k])
        if not m:
            k += 1
            continue
        prev = next((ln for ln in reversed(lines[:k]) if ln.strip()), "")
        mark = _MARK.match(prev.strip())
        end = next(j for j in range(k + 1, len(lines)) if lines[j].startswith("```"))
        body = "\n".join(lines[k + 1:end]) + "\n"
        out.append(Block(m.group(1), mark.group(1) if mark else None, body, k + 1))
        k = end + 1
    return out


def commands(block: Block) -> list[tuple[str, list[str]]]:
    """The ``$`` commands of a console block, each with the output lines shown after it."""
    out: list[tuple[str, list[str]]] = []
    for ln in block.text.splitlines():
        if ln.startswith("$ "):
            out.append((ln[2:], []))
        elif out and ln.strip() and ln.strip() != "...":
            out[-1][1].append(ln)
    return out


def _norm(s: str) -> str:
    return re.sub(r"\s+", " ", s).strip()


GUIDE_BLOCKS = blocks(GUIDE.read_text())


def test_every_block_is_a_file_or_commands():
    assert GUIDE_BLOCKS, "the guide has no code blocks"
    for b in GUIDE_BLOCKS:
        assert b.file is not None or b.lang == "console", (
            f"plugin-guide.md:{b.line}: a ```{b.lang} block must be a file (<!-- file: PATH --> before it) "
            "or a console block, so that the walkthrough test runs it")


def test_file_blocks_are_the_files_under_docs_examples():
    shown = {b.file: b for b in GUIDE_BLOCKS if b.file is not None}
    for name, b in shown.items():
        f = EXAMPLES / name
        assert f.is_file(), f"plugin-guide.md:{b.line}: docs/examples/{name} does not exist"
        assert f.read_text() == b.text, f"plugin-guide.md:{b.line}: differs from docs/examples/{name}"
    on_disk = {p.relative_to(EXAMPLES).as_posix() for p in EXAMPLES.rglob("*")
               if p.is_file() and not any(part.startswith((".", "__pycache__")) for part in p.parts)}
    missing = sorted(on_disk - set(shown))
    assert not missing, f"files under docs/examples/ missing from the guide: {missing}"


def _hookspecs():
    from sensorsched import hookspecs

    return [(n, f) for n, f in vars(hookspecs).items() if callable(f) and hasattr(f, "sensorsched_spec")]


def test_every_hook_is_documented_with_its_exact_signature():
    text = GUIDE.read_text()
    specs = _hookspecs()
    assert {n for n, _ in specs} >= {"sensorsched_register", "sensorsched_trial_done"}
    for name, fn in specs:
        sig = str(inspect.signature(fn)).replace("'", "")  # annotations are strings (postponed evaluation)
        assert f"#### `{name}{sig}`" in text, f"the guide does not document `{name}{sig}` as a heading"


@pytest.fixture(scope="module")
def plugin_venv(tmp_path_factory):
    return PluginVenv(tmp_path_factory.mktemp("guide-venv") / "venv")


@pytest.mark.slow
def test_a_new_user_following_the_guide_gets_a_scheduler_listed_and_running(plugin_venv, tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    ran = []
    for b in GUIDE_BLOCKS:
        if b.file is not None:
            dest = work / b.file
            dest.parent.mkdir(parents=True, exist_ok=True)
            dest.write_text(b.text)
            continue
        for cmd, expected in commands(b):
            r = plugin_venv.run(cmd, work, "hello")
            output = _norm(r.stdout + "\n" + r.stderr)
            where = f"plugin-guide.md:{b.line}: `{cmd}`"
            if any(e.startswith("error:") for e in expected):
                assert r.returncode != 0, f"{where} should fail\n{r.stdout}\n{r.stderr}"
            else:
                assert r.returncode == 0, f"{where} failed ({r.returncode})\n{r.stdout}\n{r.stderr}"
            for e in expected:
                assert _norm(e) in output, (
                    f"{where}: output lacks {e!r}\n--- stdout\n{r.stdout}\n--- stderr\n{r.stderr}")
            ran.append(cmd)
    assert any(c.startswith("sensorsched plugins") for c in ran)
    assert any(c.startswith("sensorsched run") for c in ran)
    rows = (work / "results" / "results.csv").read_text().splitlines()
    assert len(rows) == 1 + 16 and any(",slow-in-regions," in r for r in rows)
    assert (work / "results" / "export" / "index.csv").exists()


def test_every_conformance_check_and_interface_member_is_documented():
    import sensorsched.testing
    from sensorsched import interfaces

    text = GUIDE.read_text()
    for name in sensorsched.testing.__all__:
        assert f"`{name}(" in text, f"the guide does not document sensorsched.testing.{name}"
    for cls in (interfaces.Path, interfaces.Footprint, interfaces.ProcessModel, interfaces.Objective,
                interfaces.Scheduler):
        for member in sorted(cls.__abstractmethods__):
            assert f"`{member}" in text, f"the guide does not document {cls.__name__}.{member}"
