"""Try every bad input in CASES and write the table of docs/reliability.md (the message each gives).

usage: python docs/scripts/reliability_table.py [--check]

Each case mutates specs/examples/constant.yaml (1 trial), writes it as ``bad.yaml`` in a temporary
directory and runs ``sensorsched run bad.yaml`` there (or the command the case names). With --check the
script exits 1 when the doc is out of date (the tests run it so).
"""

from __future__ import annotations

import contextlib
import copy
import io
import os
import sys
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs/reliability.md"
BASE = yaml.safe_load((ROOT / "specs/examples/constant.yaml").read_text())
BASE["trials"] = 1


def at(path, value):
    def m(raw):
        node = raw
        for k in path[:-1]:
            node = node[k]
        if value is DELETE:
            del node[path[-1]]
        else:
            node[path[-1]] = value
    return m


DELETE = object()
KD = {"type": "knockdown", "segments": 200}
CASES = [
    ("unknown scheduler name", at(["schedulers", 0, "type"], "konstant")),
    ("unknown path name", at(["scenario", "path", "type"], "cirlce")),
    ("unknown objective", at(["objectives"], ["spectral-radios"])),
    ("unknown component parameter", at(["schedulers", 0, "segmnts"], 100)),
    ("unknown top-level key", at(["trails"], 3)),
    ("missing scenario", at(["scenario"], DELETE)),
    ("wrong type (trials: many)", at(["trials"], "many")),
    ("trials = 0", at(["trials"], 0)),
    ("sampling rate <= 0", at(["scenario", "sensor", "rate"], 0.0)),
    ("observation noise V <= 0", at(["scenario", "sensor", "V"], -1.0)),
    ("V list of the wrong length", at(["scenario", "sensor", "V"], [1.0, 2.0])),
    ("v_min >= v_max", at(["scenario", "vehicle", "v_min"], 40.0)),
    ("J < 1", at(["schedulers", 0, "segments"], 0)),
    ("W not symmetric", at(["scenario", "process"], {"type": "wiener", "variance": [[1, 0.5], [0.4, 1]]})),
    ("W not positive semi-definite", at(["scenario", "process"], {"type": "wiener", "variance": [[1, 2], [2, 1]]})),
    ("W negative variance", at(["scenario", "process"], {"type": "wiener", "variance": -0.5})),
    ("W range low > high", at(["scenario", "process"], {"type": "wiener", "low": 2.0, "high": 1.0})),
    ("empty sweep", at(["sweep"], {"points.count": []})),
    ("sweep value invalid", at(["sweep"], {"vehicle.v_max": [30.0, -1.0]})),
    ("duplicate explicit points", at(["scenario", "points"], {"explicit": [{"position": 5.0}, {"position": 5.0}]})),
    ("point no footprint position covers", at(["scenario", "points"],
                                              {"explicit": [{"position": 5.0}, {"xy": [0.0, 0.0]}]})),
    ("overlapping sensing regions", at(["scenario", "points"], {"explicit": [{"position": 5.0}, {"position": 20.0}]})),
    ("too many points for the path", at(["scenario", "points", "count"], 40)),
    ("point given both position and xy", at(["scenario", "points"],
                                            {"explicit": [{"position": 5.0, "xy": [1.0, 1.0]}]})),
    ("window longer than the run", at(["evaluation", "window"], 900.0)),
    ("footprint with a non-positive size", at(["scenario", "footprint", "along"], 0.0)),
    ("half-angle field of view of 90 degrees", at(["scenario", "footprint"],
                                                  {"type": "camera-rectangle", "altitude": 15.0,
                                                   "half_fov_along_deg": 90.0, "half_fov_across_deg": 30.0})),
    ("infeasible robust LP (v_min too fast to dwell)", lambda r: (
        r["schedulers"].__setitem__(0, dict(KD)), r["scenario"]["vehicle"].update(v_min=29.0),
        r["scenario"]["sensor"].update(rate=0.1))),
    ("same, with on_error: stop", lambda r: (
        r["schedulers"].__setitem__(0, dict(KD)), r["scenario"]["vehicle"].update(v_min=29.0),
        r["scenario"]["sensor"].update(rate=0.1), r.update(on_error="stop"))),
    ("unknown executor", at(["executor"], "threads")),
    ("origin latitude out of range", at(["scenario", "path", "origin"], {"lat": 95.0, "lon": 5.0})),
    ("points from a path that has none", at(["scenario", "points"], {"from_path": True})),
    ("unknown on_error", at(["on_error"], "ignore")),
    ("a value of none of a union's kinds", at(["evaluation", "initial_covariance"], "X")),
    ("objective listed twice (an alias)", at(["objectives"], ["log-det", "logdet"])),
    ("initial position off the path", at(["evaluation", "initial_positions"], [0.0, 4000.0])),
    ("extends a file that does not exist", at(["extends"], "nothere.yaml")),
]
RAW_CASES = [
    ("YAML syntax error", "name: x\nscenario: [unclosed\n"),
    ("YAML that tries to run code", "name: !!python/object/apply:os.system ['echo hacked']\n"),
    ("spec that is a list", "- 1\n- 2\n"),
]
ARG_CASES = [
    ("--set without '='", ["run", "SPEC", "--set", "vehicle.v_max"]),
    ("--set of an out-of-range index", ["run", "SPEC", "--set", "schedulers[3].segments=5"]),
    ("--trials 0", ["run", "SPEC", "--trials", "0"]),
    ("--workers -1", ["run", "SPEC", "--workers", "-1"]),
    ("spec file that does not exist", ["run", "missing.yaml"]),
    ("results directory of another spec", ["run", "SPEC", "--out", "out", "--set", "seed=99"]),
    ("--set value out of range (blamed on --set)", ["run", "SPEC", "--set", "vehicle.v_max=-1"]),
    ("--set of a sweep with a bad value", ["run", "SPEC", "--set", "sweep.vehicle.v_max=[10, -1]"]),
    ("show with a bad --set", ["show", "SPEC", "--set", "trials=0"]),
    ("verify on a directory without results", ["verify", "nowhere"]),
    ("report on a directory that does not exist", ["report", "nowhere"]),
    ("report on an interrupted run", ["report", "interrupted"]),
    ("export of an interrupted run", ["export", "interrupted"]),
    ("report --normalise-by an unknown label", ["report", "out", "--normalise-by", "konstant"]),
    ("report --series-window without a colon", ["report", "out", "--series-window", "600"]),
]


def _cli(args: list[str]) -> tuple[int, str]:
    from sensorsched._internal.cli import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(args)
        except SystemExit as e:  # argparse usage errors
            code = int(e.code or 0)
    lines = [ln for ln in err.getvalue().strip().splitlines() if ln.strip()]
    return code, lines[-1] if lines else ""


def collect() -> list[tuple[str, int, str]]:
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            base = copy.deepcopy(BASE)
            Path("SPEC").write_text(yaml.safe_dump(base))
            _cli(["run", "SPEC", "--out", "out", "--executor", "serial", "--no-progress"])
            Path("interrupted").mkdir()
            Path("interrupted/store.sqlite").write_bytes(b"")  # a run killed before its first export
            for k, (name, mutate) in enumerate(CASES):
                raw = copy.deepcopy(BASE)
                mutate(raw)
                Path("bad.yaml").write_text(yaml.safe_dump(raw))
                res = _cli(["run", "bad.yaml", "--out", f"o{k}", "--executor", "serial", "--no-progress"])
                assert not Path(f"o{k}/results.csv").exists(), name
                out.append((name, *res))
            for name, text in RAW_CASES:
                Path("bad.yaml").write_text(text)
                out.append((name, *_cli(["validate", "bad.yaml"])))
            for name, args in ARG_CASES:
                extra = ["--executor", "serial", "--no-progress", "--out", "o-args"] if args[0] == "run" and \
                    "--out" not in args else (["--executor", "serial", "--no-progress"] if args[0] == "run" else [])
                out.append((name, *_cli(args + extra)))
        finally:
            os.chdir(cwd)
    return out


def render(results: list[tuple[str, int, str]]) -> str:
    lines = [
        "# Reliability: bad inputs and the messages they give",
        "",
        "Every user-facing input is validated at the boundary. Each row below was produced by",
        "`python docs/scripts/reliability_table.py` (the tests check the table is current): the input, the",
        "exit code of `sensorsched` and the one line it prints on standard error. No case prints a",
        "traceback, and none writes a results file. A scheduler that refuses one trial of many is not an",
        "error: it leaves a failure row and the run goes on (docs/user-guide.md, Failure rows); the rows",
        "below whose every trial fails end with the first failure, as a run with no results at all.",
        "",
        "| bad input | exit | message |",
        "|---|---|---|",
    ]
    for name, code, msg in results:
        text = msg.replace("|", "/")
        lines.append(f"| {name} | {code} | `` {text} `` |" if "`" in text else f"| {name} | {code} | `{text}` |")
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    os.environ.setdefault("SENSORSCHED_PLUGINS", "builtin")
    text = render(collect())
    table_start = "| bad input |"
    if "--check" in argv:
        current = DOC.read_text() if DOC.exists() else ""
        ok = current.split(table_start, 1)[-1] == text.split(table_start, 1)[-1]
        if not ok:
            print("docs/reliability.md is out of date: run python docs/scripts/reliability_table.py", file=sys.stderr)
        return 0 if ok else 1
    DOC.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
