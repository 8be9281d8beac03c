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
import json
import math
import os
import shutil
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
    # numbers: one layer for every numeric field
    ("infinity where it means nothing (v_max: .inf)", at(["scenario", "vehicle", "v_max"], math.inf)),
    ("NaN (evaluation.window: .nan)", at(["evaluation", "window"], math.nan)),
    ("number beyond 1e100 (V = 1e308)", at(["scenario", "sensor", "V"], 1e308)),
    ("boolean as a number (points.count: true)", at(["scenario", "points", "count"], True)),
    ("initial position NaN", at(["evaluation", "initial_positions"], [math.nan])),
    ("point coordinates of 1e300", at(["scenario", "points"], {"explicit": [{"xy": [1e300, 0.0]}]})),
    ("disk radius of 1e300", at(["scenario", "footprint"], {"type": "disk", "radius": 1e300})),
    ("3 variances for 4 points", lambda r: (r["scenario"]["points"].update(count=4), r["scenario"].update(
        process={"type": "wiener", "variance": [1.0, 1.0, 1.0]}))),
    ("W matrix with a NaN", lambda r: (r["scenario"]["points"].update(count=2), r["scenario"].update(
        process={"type": "wiener", "variance": [[1.0, math.nan], [math.nan, 1.0]]}))),
    ("initial covariance with a NaN", at(["evaluation", "initial_covariance"], [1.0, math.nan, 1, 1, 1, 1])),
    # sweeps
    ("sweep over a whole-run key (trials)", at(["sweep"], {"trials": [1, 3]})),
    ("two sweep keys naming one field", at(["sweep"], {"points.count": [2, 3], "scenario.points.count": [4, 5]})),
    # sizes estimated before the run
    ("rate so low that no sample falls in the window", at(["scenario", "sensor", "rate"], 0.001)),
    ("simulation too large (rate 1e9 Hz)", at(["scenario", "sensor", "rate"], 1e9)),
    ("simulation too large (duration 1e12 s)", at(["evaluation", "duration"], 1e12)),
    ("10^8 segments", at(["schedulers", 0, "segments"], 100_000_000)),
    # executors
    ("dask address without a port", lambda r: r.update(executor="dask", dask_address="10.0.0.5")),
    ("dask address with an http scheme", lambda r: r.update(executor="dask", dask_address="http://10.0.0.5:8786")),
    # faults and repeats
    ("fault probability NaN", at(["evaluation", "faults"], [{"type": "dropout", "p": math.nan}])),
    ("fault probability true", at(["evaluation", "faults"], [{"type": "dropout", "p": True}])),
    ("speed error with bias + gust >= 1", at(["evaluation", "faults"],
                                                  [{"type": "speed-error", "bias": 0.5, "gust": 0.5}])),
    ("outage interval with a NaN", at(["evaluation", "faults"], [{"type": "outage", "intervals": [[math.nan, 3.0]]}])),
    ("outage interval ending before it starts", at(["evaluation", "faults"],
                                                   [{"type": "outage", "intervals": [[5.0, 3.0]]}])),
    ("unknown fault", at(["evaluation", "faults"], [{"type": "dropot"}])),
    ("two faults of one label", at(["evaluation", "faults"], [{"type": "dropout", "p": 0.1}] * 2)),
    ("faults under an evaluator that runs none", lambda r: r["evaluation"].update(
        method="exact", faults=[{"type": "dropout", "p": 0.1}])),
    ("repeats: true", lambda r: r["evaluation"].update(repeats=True, faults=[{"type": "dropout"}])),
    ("repeats: 0", lambda r: r["evaluation"].update(repeats=0, faults=[{"type": "dropout"}])),
    # work that cannot fit, refused before it starts
    ("a team of 10^9 vehicles", at(["scenario", "team"], {"count": 1_000_000_000})),
    ("outages at 10^6 per second of 1 ns each", at(["evaluation", "faults"],
                                                   [{"type": "outage", "rate": 1e6, "mean": 1e-9}])),
    ("a dense Gaussian field of 100,000 points", lambda r: r["scenario"].update(
        path={"type": "circle", "perimeter": 5e6}, points={"count": 100_000, "sampler": "sequential"},
        process={"type": "gaussian-field", "variance": 1.0, "time_constant": 120.0, "length_scale": 80.0,
                 "nugget": 0.01})),
    # turns and jerk
    ("lateral-acceleration limit NaN", at(["scenario", "vehicle", "a_lat"], math.nan)),
    ("jerk limit without an acceleration limit", at(["scenario", "vehicle", "j_max"], 0.5)),
    ("jerk limit of 1e300", lambda r: r["scenario"]["vehicle"].update(a_max=1.0, j_max=1e300)),
    ("corner fillets that do not fit the polygon's edges", at(["scenario", "path"], {
        "type": "polygon", "waypoints": [[0.0, 0.0], [200.0, 0.0], [200.0, 50.0], [0.0, 50.0]], "turn_radius": 30.0})),
    # files a spec reads: regular files of bounded size only
    ("a route file that is a FIFO nobody writes", at(["scenario", "path"], {"type": "geojson", "file": "route.fifo"})),
    ("a route file that is a link to /dev/zero", at(["scenario", "path"], {"type": "geojson", "file": "zero.geojson"})),
    ("a route file that is a folder", at(["scenario", "path"], {"type": "geojson", "file": "foreign"})),
]
RAW_CASES = [
    ("YAML syntax error", "name: x\nscenario: [unclosed\n"),
    ("YAML that tries to run code", "name: !!python/object/apply:os.system ['echo hacked']\n"),
    ("spec that is a list", "- 1\n- 2\n"),
    ("key given twice", "name: a\nname: b\n"),
    ("YAML nested 2,000 deep", "a: " + "[" * 2000 + "]" * 2000 + "\n"),
    ("YAML nested 5,000 deep", "a: " + "{b: " * 5000 + "1" + "}" * 5000 + "\n"),
    ("YAML alias bomb", "a: &a [x,x,x,x,x,x,x,x,x,x]\n" + "".join(
        f"{n}: &{n} [{', '.join([f'*{p}'] * 10)}]\n" for p, n in zip("abcdef", "bcdefg", strict=True))
     + "sweep: {seed: *g}\n"),
    ("YAML that is not UTF-8 (Latin-1)", "name: caf\xe9\n".encode("latin-1")),
    ("TOML that is not UTF-8 (Latin-1)", ("bad.toml", "name = 'caf\xe9'\n".encode("latin-1"))),
    # numbers written so that YAML 1.1 reads them as text, which pydantic would turn into numbers
    ("a_max: 1e300 (no decimal point: text in YAML 1.1)",
     yaml.safe_dump({**BASE, "scenario": {**BASE["scenario"], "vehicle": {**BASE["scenario"]["vehicle"],
                                                                          "a_max": 12345.5}}}).replace("12345.5",
                                                                                                       "1e300")),
    ("v_max: '1e300' (a number as quoted text)",
     yaml.safe_dump({**BASE, "scenario": {**BASE["scenario"], "vehicle": {**BASE["scenario"]["vehicle"],
                                                                          "v_max": 12345.5}}}).replace("12345.5",
                                                                                                       "'1e300'")),
]
# environment variables that choose plugins: (name, variable, value)
ENV_CASES = [
    ("SENSORSCHED_PLUGINS naming an entry point that does not exist", "SENSORSCHED_PLUGINS", "builtin,circle"),
    ("SENSORSCHED_DISABLE_PLUGINS naming an entry point that does not exist", "SENSORSCHED_DISABLE_PLUGINS",
     "knockdwn"),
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
    ("--trials 1000000000", ["run", "SPEC", "--trials", "1000000000"]),
    ("--out ''", ["run", "SPEC", "--out", ""]),
    ("--out an existing file", ["run", "SPEC", "--out", "afile"]),
    ("--out a folder that is not a results folder", ["run", "SPEC", "--out", "foreign"]),
    ("--out a results folder of another spec whose store was deleted", ["run", "SPEC", "--out", "nostore", "--set",
                                                                        "seed=99"]),
    ("verify --rtol nan", ["verify", "out", "--rtol", "nan"]),
    ("verify a record that is a JSON list", ["verify", "badrecord"]),
    ("verify a record with a negative inverse speed", ["verify", "negative"]),
    ("export --spacing 1e-9", ["export", "out", "--spacing", "1e-9"]),
    ("export --out a file", ["export", "out", "--out", "afile"]),
    ("export --altitude 1e300", ["export", "out", "--altitude", "1e300"]),
    ("export --tolerance nan", ["export", "out", "--tolerance", "nan"]),
    ("verify --rtol 1e300 (accepts anything)", ["verify", "out", "--rtol", "1e300"]),
    ("report of a truncated results.csv", ["report", "truncated"]),
    ("export with a spec.resolved.yaml that is not UTF-8", ["export", "latin1"]),
    ("run again after the route file changed (--trials 2)", ["run", "geo.yaml", "--out", "geo-out", "--trials", "2"]),
    ("export after the route file changed", ["export", "geo-out"]),
    ("verify a record with a trajectory knot of negative speed", ["verify", "geo-negative"]),
    ("report of a record whose trajectory knots are out of order", ["report", "geo-order"]),
    ("verify a record whose drift A has the wrong shape", ["verify", "geo-drift"]),
    ("verify a record whose S-curve knot has a negative speed", ["verify", "geo-scurve"]),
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


def _with_env(var: str, value: str, args: list[str]) -> tuple[int, str]:
    """``_cli(args)`` with the environment variable set and the plugins loaded anew under it."""
    from sensorsched._internal.registry import reset_registry

    before = os.environ.get(var)
    os.environ[var] = value
    reset_registry()
    try:
        return _cli(args)
    finally:
        if before is None:
            del os.environ[var]
        else:
            os.environ[var] = before
        reset_registry()


def _damaged_folders() -> None:
    """What the file cases need beside the finished run ``out``: a file, a folder of someone else's, a
    results folder without its store, and copies of ``out`` with a damaged record."""
    Path("afile").write_text("not a folder\n")
    Path("foreign").mkdir()
    Path("foreign/results.csv").write_text("someone else's table\n")
    shutil.copytree("out", "nostore")
    Path("nostore/store.sqlite").unlink()
    for name, damage in (("badrecord", lambda r: [1, 2]),
                         ("negative", lambda r: {**r, "schedules": [{**r["schedules"][0], "alpha": [-0.1]}]})):
        shutil.copytree("out", name)
        first = json.loads(Path(name, "trials.jsonl").read_text().splitlines()[0])
        Path(name, "trials.jsonl").write_text(json.dumps(damage(first)) + "\n")
    shutil.copytree("out", "truncated")
    Path("truncated/results.csv").write_text(Path("out/results.csv").read_text()[:300])
    shutil.copytree("out", "latin1")
    Path("latin1/spec.resolved.yaml").write_bytes(b"name: caf\xe9\n")
    os.mkfifo("route.fifo")
    os.symlink("/dev/zero", "zero.geojson")
    # a run on a route read from a file, which then changes
    shutil.copy(ROOT / "specs/examples/data/field.geojson", "field.geojson")
    geo = yaml.safe_load((ROOT / "specs/examples/geo-route.yaml").read_text())
    geo.update(trials=1, schedulers=[{"type": "constant", "segments": 272}])
    geo["scenario"]["path"]["file"] = "field.geojson"
    geo["evaluation"].update(duration=300.0, window=100.0, initial_positions=[0.0])
    Path("geo.yaml").write_text(yaml.safe_dump(geo))
    _cli(["run", "geo.yaml", "--out", "geo-out", "--executor", "serial", "--no-progress"])
    knots = json.loads(Path("geo-out/trials.jsonl").read_text().splitlines()[0])

    def knot(k: int, value: list[float]):
        def damage(r):
            traj = [list(x) for x in r["schedules"][0]["trajectory"]]
            traj[k] = value
            return {**r, "schedules": [{**r["schedules"][0], "trajectory": traj}, *r["schedules"][1:]]}
        return damage

    traj0 = knots["schedules"][0]["trajectory"]
    for name, damage in (("geo-negative", knot(3, [traj0[3][0], -2.0])),
                         ("geo-order", knot(3, [traj0[5][0], traj0[3][1]])),
                         ("geo-drift", lambda r: {**r, "A": [[0.1, 0.2]]})):
        shutil.copytree("geo-out", name)
        Path(name, "trials.jsonl").write_text(json.dumps(damage(knots)) + "\n")
    # the same run under a jerk limit: its S-curve knots damaged
    geo["scenario"]["vehicle"]["j_max"] = 0.5
    Path("geo-jerk.yaml").write_text(yaml.safe_dump(geo))
    _cli(["run", "geo-jerk.yaml", "--out", "geo-scurve", "--executor", "serial", "--no-progress"])
    jerk = json.loads(Path("geo-scurve/trials.jsonl").read_text().splitlines()[0])
    jerk["schedules"][0]["scurve"]["knots"][0][2] = -2.0
    Path("geo-scurve/trials.jsonl").write_text(json.dumps(jerk) + "\n")
    text = Path("field.geojson").read_text()
    Path("field.geojson").write_text(text.replace("5.5317739", "5.5337739", 1))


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
            _damaged_folders()
            for k, (name, mutate) in enumerate(CASES):
                raw = copy.deepcopy(BASE)
                mutate(raw)
                Path("bad.yaml").write_text(yaml.safe_dump(raw))
                res = _cli(["run", "bad.yaml", "--out", f"o{k}", "--executor", "serial", "--no-progress"])
                assert not Path(f"o{k}/results.csv").exists(), name
                out.append((name, *res))
            for name, text in RAW_CASES:
                file, content = text if isinstance(text, tuple) else ("bad.yaml", text)
                Path(file).write_bytes(content if isinstance(content, bytes) else content.encode())
                out.append((name, *_cli(["validate", file])))
            for name, var, value in ENV_CASES:
                out.append((name, *_with_env(var, value, ["validate", "SPEC"])))
            for name, args in ARG_CASES:
                extra = ["--executor", "serial", "--no-progress", "--out", "o-args"] if args[0] == "run" and \
                    "--out" not in args else (["--executor", "serial", "--no-progress"] if args[0] == "run" else [])
                out.append((name, *_cli(args + extra)))
        finally:
            os.chdir(cwd)
        # messages that name a file of the temporary folder name it relative to the folder the case ran in
        here = {os.path.realpath(tmp) + os.sep, tmp + os.sep}
        out = [(name, code, _relative(msg, here)) for name, code, msg in out]
    return out


def _relative(msg: str, prefixes: set[str]) -> str:
    for p in sorted(prefixes, key=len, reverse=True):
        msg = msg.replace(p, "")
    return msg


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
        "The cases come in classes, each handled by one mechanism rather than case by case:",
        "",
        "- numbers: one validation layer checks every numeric field of a spec before it is built: finite",
        "  (infinity only where a component lists the field in `infinite`, such as `correlation_length` and",
        "  `tau`, and then kept exactly through the resolved spec, the digest and the workers), within",
        "  +-1e100, never a boolean; sizes (trials, sweep points, workers, samples of a simulation,",
        "  segments, waypoints of an export) are estimated first and refused above the limits of",
        "  `sensorsched._internal.limits` with the estimate in the message;",
        "- parsers: keys given twice, nesting beyond 64 levels, alias expansion beyond a million values and",
        "  text that is not UTF-8 (UTF-16 and UTF-32 with a byte-order mark are read) are refused;",
        "- files: a run writes only into a new or empty folder or a results folder of its own spec (marked",
        "  in `store.sqlite` and in `spec.resolved.yaml`); `results.csv` and `trials.jsonl` are replaced",
        "  only once every stored trial reads back and both new files are written, so a damaged store, a",
        "  full disk or a read-only folder leaves them as they were; temporaries of dead processes are",
        "  removed; `verify` names the line of a bad record, and also reports a missing, duplicated or",
        "  doctored row (tests/core/test_hostile.py);",
        "- plugins: whatever a plugin raises (SystemExit included) or returns outside its interface (a",
        "  bound that is NaN or negative, point bounds of the wrong length, a schedule that is not one, a",
        "  NaN value, a path of non-positive length) is one line, `plugin X (package P) failed in HOOK for",
        "  sweep S trial T: reason`, and a failure row where the run goes on; a bound below the schedule's",
        "  own steady state marks its rows `bound_exceeded` (tests/core/test_hostile.py);",
        "- numerics: the Kalman updates stay finite and accurate from 1e-300 to 1e300; a log-det of -inf",
        "  (a point known exactly) is a value, not counted as unbounded.",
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
