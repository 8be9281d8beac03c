"""The ``sensorsched`` command: a thin layer over :mod:`sensorsched.experiment`."""

from __future__ import annotations

import argparse
import contextlib
import logging
import math
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import SensorschedError
from .interrupt import Interrupted, signal_name, stop_on_signals

if TYPE_CHECKING:
    from .rundir import RunDirectory

__all__ = ["main", "entry"]


def _version() -> str:
    from .. import __version__

    return f"sensorsched {__version__}"


def _parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("-q", "--quiet", action="store_const", const=-1, dest="verbosity", default=argparse.SUPPRESS,
                        help="print errors only (no summary, no failure lines, no progress bar)")
    common.add_argument("-v", "--verbose", action="store_const", const=1, dest="verbosity",
                        default=argparse.SUPPRESS, help="print more: the tracebacks of plugin errors, progress notes")
    p = argparse.ArgumentParser(prog="sensorsched", description="Sensor scheduling for persistent monitoring.",
                                parents=[common])
    p.add_argument("--version", action="version", version=_version())
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a spec and write the results table", parents=[common])
    r.add_argument("spec", help="spec file (YAML or TOML)")
    r.add_argument("--out", help="results directory (default runs/NAME/TIMESTAMP; a directory of the same spec is "
                   "resumed, with more trials too)")
    r.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a spec value, e.g. --set vehicle.v_max=50 (repeatable)")
    r.add_argument("--trials", type=int, help="override the number of trials")
    r.add_argument("--executor", choices=["serial", "processes", "dask"], help="override the spec's executor")
    r.add_argument("--workers", type=int, help="number of worker processes")
    r.add_argument("--dask-address", metavar="tcp://HOST:PORT",
                   help="the dask scheduler to run on (implies --executor dask; default: a LocalCluster)")
    r.add_argument("--records", choices=["jsonl", "gz", "store"], default="jsonl",
                   help="keep the trial records in trials.jsonl (default), trials.jsonl.gz, or only in "
                   "store.sqlite (huge sweeps); verify, report and export read any of them")
    r.add_argument("--parquet", action="store_true", help="also write results.parquet (needs pyarrow)")
    r.add_argument("--no-progress", action="store_true", help="never show a progress bar")
    r.add_argument("--report", action="store_true", help="also write the report (tables and figures)")
    r.add_argument("--allow-large", action="store_true", help="go on past the run's soft budget (the memory of one "
                   "trial's evaluation, random fault events per run): the spec's allow_large: true")
    v = sub.add_parser("validate", help="check a spec without running it", parents=[common])
    v.add_argument("spec")
    v.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    sh = sub.add_parser("show", help="print the resolved spec (extends, --set and defaults applied) as YAML",
                        parents=[common])
    sh.add_argument("spec")
    sh.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    sh.add_argument("--trials", type=int, help="override the number of trials")
    sub.add_parser("plugins", help="list every registered component and the package it came from", parents=[common])
    rp = sub.add_parser("report", help="write the report (tables, figures, index.html) of a results directory",
                        parents=[common])
    rp.add_argument("directory")
    rp.add_argument("--normalise-by", metavar="LABEL",
                    help="reference schedule: its bound where it has one for an objective, else its values "
                    "(default: the first label whose schedules carry a bound on the objective)")
    rp.add_argument("--series-window", metavar="T0:T1", help="time range of the time series in s (default: the "
                    "steady-state window and as much before)")
    ve = sub.add_parser("verify", help="re-simulate every schedule of a results directory and compare",
                        parents=[common])
    ve.add_argument("directory")
    ve.add_argument("--rtol", type=float, default=1e-9, help="relative tolerance (default 1e-9)")
    ex = sub.add_parser("export", help="write each schedule as CSV files, GeoJSON and a QGroundControl plan",
                        parents=[common])
    ex.add_argument("results_dir", help="a results directory written by `sensorsched run`")
    ex.add_argument("--out", help="where to write (default RESULTS_DIR/export)")
    ex.add_argument("--spacing", type=float, help="largest distance between waypoints in m (default: the path's "
                    "resolution in waypoints.csv, none in the mission)")
    ex.add_argument("--altitude", type=float, default=15.0, help="mission altitude above home in m (default 15)")
    ex.add_argument("--tolerance", type=float, default=0.5, help="largest distance in m of the mission from the path "
                    "and from the schedule (default 0.5)")
    ex.add_argument("--start-time", help="a team's start, ISO 8601 (e.g. 2025-06-01T09:30:00Z; no zone: UTC): each "
                    "vehicle's mission holds at its first waypoint until this time plus its delay (default: a "
                    "delay counted from its arrival there)")
    ex.add_argument("--parquet", action="store_true", help="also write RESULTS_DIR/results.parquet (needs pyarrow)")
    sc = sub.add_parser("schema", help="print the JSON Schema of trials.jsonl records or of spec files",
                        parents=[common])
    sc.add_argument("what", choices=["record", "spec"], help="record: a line of trials.jsonl; spec: a spec file")
    return p


def _cmd_schema(a: argparse.Namespace) -> int:
    import json

    if a.what == "record":
        from ..record import schema_text

        sys.stdout.write(schema_text())
    else:
        from .spec import json_schema

        sys.stdout.write(json.dumps(json_schema(), indent=2) + "\n")
    return 0


def _cmd_run(a: argparse.Namespace) -> int:
    from .experiment import default_out, run
    from .spec import load_spec

    if a.trials is not None and a.trials < 1:
        raise SensorschedError("--trials: must be >= 1")
    if a.workers is not None and a.workers < 1:
        raise SensorschedError("--workers: must be >= 1")
    from .limits import check_workers

    check_workers(a.workers, "--workers")
    if a.out is not None and not a.out.strip():
        raise SensorschedError("--out: the folder name is empty; give a folder, e.g. --out results/run1")
    from .resolve import resolve

    logging.getLogger("sensorsched").info("planning: loading %s and resolving its sweep", a.spec)
    overrides = [*a.overrides, *(["allow_large=true"] if a.allow_large else [])]
    spec = load_spec(a.spec, overrides=overrides, trials=a.trials)
    experiment = resolve(spec, source=a.spec)  # a bad spec fails here, before any directory is made
    out = a.out or default_out(spec.name)
    if not a.out and a.verbosity >= 0:
        print(f"results go to {out} (choose with --out DIR)", file=sys.stderr)
    executor = a.executor or ("dask" if a.dask_address else None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = run(experiment, out=out, executor=executor, workers=a.workers, dask_address=a.dask_address,
                  progress=False if a.no_progress or a.verbosity < 0 else None, source=a.spec,
                  records=a.records, parquet=a.parquet)
    if a.verbosity >= 0:
        if res.lazy:
            print(f"{res.n_records} trials: the summary of a sweep this large is left to `sensorsched report "
                  f"{res.directory}` (or a query of results.parquet: see the user guide)")
        else:
            print(res.summary())
    for w in caught:
        if issubclass(w.category, UserWarning) and a.verbosity >= 0:
            print(f"warning: {w.message}", file=sys.stderr)
    if a.report:  # the run's own spec, experiment, rows and records: nothing is read or built again
        _print_report(res.run_directory(), None, a.verbosity)
    fails = res.n_failures
    if a.verbosity >= 0:
        note = f"; {fails} failure row(s), see the error column" if fails else ""
        # the default form's line is the one printed before --records existed (scripts and guides quote it)
        where = {"jsonl": "trials.jsonl", "gz": "trials.jsonl.gz", "store": "the records in store.sqlite"}[a.records]
        print(f"\nwrote {res.directory}/results.csv ({res.n_rows} rows{note}) and {where} "
              f"({res.n_records} trials)" + (f" and {res.directory}/results.parquet" if a.parquet else ""))
    return 0


def _cmd_validate(a: argparse.Namespace) -> int:
    from .resolve import resolve
    from .spec import load_spec

    spec = load_spec(a.spec, overrides=a.overrides)
    points = resolve(spec).points
    print(f"{a.spec}: ok ({len(points)} sweep point(s) x {spec.trials} trial(s), {len(spec.schedulers)} scheduler(s))")
    return 0


def _cmd_show(a: argparse.Namespace) -> int:
    import yaml

    from .resolve import resolve
    from .spec import load_spec

    if a.trials is not None and a.trials < 1:
        raise SensorschedError("--trials: must be >= 1")
    spec = load_spec(a.spec, overrides=a.overrides, trials=a.trials)
    resolve(spec)  # the components are checked too
    sys.stdout.write(yaml.safe_dump(spec.model_dump(mode="json"), sort_keys=False))
    return 0


def _cmd_plugins(a: argparse.Namespace) -> int:
    from .registry import get_registry

    regs = get_registry().all()
    w = max((len(r.name) for r in regs), default=4)
    for r in regs:
        doc = (r.cls.__doc__ or "").strip().splitlines()
        print(f"{r.kind:10s} {r.name:{w}s}  {r.package:40s} {doc[0] if doc else ''}")
    return 0


def _print_report(directory: str | Path | RunDirectory, normalise_by: str | None, verbosity: int,
                  series_window: tuple[float, float] | None = None) -> dict:
    from .report import write_report

    rep = write_report(directory, normalise_by=normalise_by, series_window=series_window)
    if verbosity >= 0:
        for n in rep["notes"]:
            print(f"note: {n}", file=sys.stderr)
        print(f"\nreport: {rep['directory']}/index.html", f"{rep['directory']}/summary.md",
              *(str(f) for f in rep["figures"] if f.suffix == ".png"), sep="\n  ")
    return rep


def _window(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    try:
        a, b = (float(x) for x in text.split(":"))
    except ValueError:
        raise SensorschedError(f"--series-window: expected T0:T1 in s, e.g. 0:600, got {text!r}") from None
    if not a < b:
        raise SensorschedError(f"--series-window: T0 must be below T1, got {text!r}")
    return a, b


def _cmd_report(a: argparse.Namespace) -> int:
    from .report import summary_text

    window = _window(a.series_window)
    rep = _print_report(a.directory, a.normalise_by, -1, window)
    if a.verbosity >= 0:
        print(summary_text(rep["rows"], rep["references"]))
        for n in rep["notes"]:
            print(f"note: {n}", file=sys.stderr)
        print(f"\nwrote {rep['directory']}/index.html, summary.md, summary.csv and {len(rep['figures'])} figure "
              "file(s)")
    return 0


def _check_length(flag: str, value: float | None, unit: str, high: float) -> None:
    """Refuse a command-line length outside (0, high] (NaN and infinities included) in one line."""
    if value is not None and not (math.isfinite(value) and 0 < value <= high):
        raise SensorschedError(f"{flag}: must be a positive length of at most {high:g} m{unit}, got {value!r}")


def _cmd_verify(a: argparse.Namespace) -> int:
    from .rundir import RunDirectory
    from .verify import verify_directory

    if not (math.isfinite(a.rtol) and 0 <= a.rtol < 1):  # a relative tolerance of 1 or more accepts anything
        raise SensorschedError(f"--rtol: must be a finite number >= 0 and below 1, got {a.rtol!r}")
    checked, found = verify_directory(RunDirectory.open(a.directory), rtol=a.rtol)
    notes = [m for m in found if not getattr(m, "fails", True)]
    bad = [m for m in found if getattr(m, "fails", True)]
    for m in notes:
        print(f"note: {m}")
    for m in bad[:50]:
        print(m)
    if len(bad) > 50:
        print(f"... and {len(bad) - 50} more")
    print(f"verify: {checked} result(s) re-computed from the records, {len(bad)} differ")
    return 1 if bad or checked == 0 else 0


def _cmd_export(a: argparse.Namespace) -> int:
    import datetime as dt

    from .export import export_results

    # a multirotor's mission stays below 10 km; a tolerance beyond that would let the mission leave the path
    _check_length("--altitude", a.altitude, " above home", 1e4)
    _check_length("--tolerance", a.tolerance, "", 1e4)
    _check_length("--spacing", a.spacing, "", 1e100)  # numbers.MAX_MAGNITUDE, not imported at start-up
    start = None
    if a.start_time is not None:
        try:
            start = dt.datetime.fromisoformat(a.start_time)
        except ValueError:
            raise SensorschedError(f"--start-time: {a.start_time!r} is not an ISO 8601 date and time "
                                   "(e.g. 2025-06-01T09:30:00Z)") from None
    done = export_results(a.results_dir, out=a.out, spacing=a.spacing, altitude=a.altitude, tolerance=a.tolerance,
                          start_time=start)
    print(f"exported {len(done)} schedule(s) to {a.out or f'{a.results_dir}/export'} (listed in index.csv there)")
    for note in dict.fromkeys(e.note for e in done if e.note):
        print(f"note: {note} ({sum(e.note == note for e in done)} schedule(s))")
    if a.parquet:
        from .results import write_parquet

        print(f"wrote {write_parquet(a.results_dir)}")
    return 0


class _Console(logging.Handler):
    """The ``sensorsched`` logger on standard error: one line per message (``-v`` adds tracebacks)."""

    def emit(self, record: logging.LogRecord) -> None:
        # one write, the newline with the message: a signal handled between two writes (print writes the
        # end separately) would put the interruption's line on the end of this one
        sys.stderr.write(record.getMessage() + "\n")
        sys.stderr.flush()


def _logging(verbosity: int) -> None:
    log = logging.getLogger("sensorsched")
    for h in [h for h in log.handlers if isinstance(h, _Console)]:
        log.removeHandler(h)
    log.addHandler(_Console())
    log.setLevel(logging.ERROR if verbosity < 0 else logging.DEBUG if verbosity > 0 else logging.WARNING)


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if not hasattr(args, "verbosity"):
        args.verbosity = 0
    _logging(args.verbosity)
    cmd = {"run": _cmd_run, "validate": _cmd_validate, "show": _cmd_show, "plugins": _cmd_plugins,
           "verify": _cmd_verify, "report": _cmd_report, "export": _cmd_export, "schema": _cmd_schema}[args.command]
    try:
        with stop_on_signals():  # SIGINT and SIGTERM: one line, exit 130 or 143, nothing left behind
            try:
                return cmd(args)
            except SensorschedError as e:
                print(f"error: {e}", file=sys.stderr)
                return 2
            except Interrupted as e:
                if not e.message:
                    e.message = (f"interrupted by {signal_name(e.signum)} before any trial ran: nothing new is "
                                 "stored; run the same command again")
                print(e.message, file=sys.stderr)
                return e.exit_status
    except KeyboardInterrupt:
        print("interrupted: finished trials are stored; run the same command again to resume", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of the output left (`sensorsched plugins | head -1`): say nothing more
        import os

        with contextlib.suppress(OSError):  # later flushes (at exit) then write nowhere instead of failing
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, sys.stdout.fileno())
            os.close(null)
        return 141  # as a command killed by SIGPIPE
    except Exception as e:  # a bug, not bad input: one line, the traceback with -v
        if args.verbosity > 0:
            raise
        text = str(e).strip().splitlines()
        print(f"error: internal error: {type(e).__name__}: {text[0] if text else 'no message'} (run again with -v "
              "for the traceback, and please report it)", file=sys.stderr)
        return 1


def entry() -> None:
    """The ``sensorsched`` console script and ``python -m sensorsched``: :func:`main`, then a fast exit.

    The exit handlers run (pool workers are reaped, logs flushed) and the standard streams are flushed;
    then ``os._exit`` skips the interpreter's teardown of every loaded module, about 60 ms with numpy,
    scipy and the plugins loaded (a fifth of a cold ``sensorsched validate``). Every file the commands
    write is closed by then (they write through ``with`` blocks and atomic renames).
    """
    import atexit
    import os

    rc = main()
    try:
        atexit._run_exitfuncs()
    except KeyboardInterrupt:  # a second Ctrl-C while the workers are reaped
        rc = 130
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe (`sensorsched plugins | head -1`): nothing more to say
            pass
    os._exit(rc)


if __name__ == "__main__":
    entry()
