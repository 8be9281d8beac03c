"""The ``sensorsched`` command: a thin layer over :mod:`sensorsched.experiment`."""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

from ..errors import SensorschedError

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sensorsched", description="Sensor scheduling for persistent monitoring.")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a spec and write the results table")
    r.add_argument("spec", help="spec file (YAML or TOML)")
    r.add_argument("--out", help="results directory (resumed when it holds a partial run of the same spec)")
    r.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a spec value, e.g. --set vehicle.v_max=50 (repeatable)")
    r.add_argument("--trials", type=int, help="override the number of trials")
    r.add_argument("--executor", choices=["serial", "processes", "dask"], help="override the spec's executor")
    r.add_argument("--workers", type=int, help="number of worker processes")
    r.add_argument("--no-progress", action="store_true", help="never show a progress bar")
    r.add_argument("--report", action="store_true", help="also write the report (tables and figures)")
    v = sub.add_parser("validate", help="check a spec without running it")
    v.add_argument("spec")
    v.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    sub.add_parser("plugins", help="list every registered component and the package it came from")
    rp = sub.add_parser("report", help="write summary tables (Markdown, CSV) and figures of a results directory")
    rp.add_argument("directory")
    rp.add_argument("--normalise-by", help="scheduler label whose bound normalises the figures (default: knockdown)")
    ve = sub.add_parser("verify", help="re-simulate every schedule of a results directory and compare")
    ve.add_argument("directory")
    ve.add_argument("--rtol", type=float, default=1e-9, help="relative tolerance (default 1e-9)")
    ex = sub.add_parser("export", help="write each schedule as speed_profile.csv and waypoints.csv")
    ex.add_argument("results_dir", help="a results directory written by `sensorsched run`")
    ex.add_argument("--out", help="where to write (default RESULTS_DIR/export)")
    ex.add_argument("--spacing", type=float, help="largest distance between waypoints in m (default: the path's "
                    "resolution)")
    ex.add_argument("--parquet", action="store_true", help="also write RESULTS_DIR/results.parquet (needs pyarrow)")
    sc = sub.add_parser("schema", help="print the JSON Schema of trials.jsonl records or of spec files")
    sc.add_argument("what", choices=["record", "spec"], help="record: a line of trials.jsonl; spec: a spec file")
    return p


def _cmd_schema(a: argparse.Namespace) -> int:
    import json

    if a.what == "record":
        from ..record import schema_text

        sys.stdout.write(schema_text())
    else:
        from .spec import Spec

        doc = Spec.model_json_schema()
        doc["$schema"] = "https://json-schema.org/draft/2020-12/schema"
        doc["title"] = "sensorsched spec file"
        sys.stdout.write(json.dumps(doc, indent=2) + "\n")
    return 0


def _cmd_run(a: argparse.Namespace) -> int:
    from .experiment import run
    from .spec import load_spec

    if a.trials is not None and a.trials < 1:
        raise SensorschedError("--trials: must be >= 1")
    spec = load_spec(a.spec, overrides=a.overrides, trials=a.trials)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = run(spec, out=a.out, executor=a.executor, workers=a.workers,
                  progress=False if a.no_progress else None, source=a.spec)
    print(res.summary())
    for w in caught:
        if issubclass(w.category, UserWarning):
            print(f"warning: {w.message}", file=sys.stderr)
    if a.report:
        if res.directory is None:
            raise SensorschedError("--report needs --out DIR")
        _print_report(res.directory, None)
    if res.directory is not None:
        print(f"\nwrote {res.directory}/results.csv ({len(res.rows)} rows) and trials.jsonl "
              f"({len(res.records)} trials)")
    return 0


def _cmd_validate(a: argparse.Namespace) -> int:
    from .resolve import resolve
    from .spec import load_spec

    spec = load_spec(a.spec, overrides=a.overrides)
    points = resolve(spec).points
    print(f"{a.spec}: ok ({len(points)} sweep point(s) x {spec.trials} trial(s), {len(spec.schedulers)} scheduler(s))")
    return 0


def _cmd_plugins(a: argparse.Namespace) -> int:
    from .registry import get_registry

    regs = get_registry().all()
    w = max((len(r.name) for r in regs), default=4)
    for r in regs:
        doc = (r.cls.__doc__ or "").strip().splitlines()
        print(f"{r.kind:10s} {r.name:{w}s}  {r.package:40s} {doc[0] if doc else ''}")
    return 0


def _print_report(directory: str | Path, normalise_by: str | None) -> None:
    from .report import write_report

    rep = write_report(directory, normalise_by=normalise_by)
    print(f"\nreport: {rep['directory']}/summary.md", *(str(f) for f in rep["figures"] if f.suffix == ".png"),
          sep="\n  ")


def _cmd_report(a: argparse.Namespace) -> int:
    from .report import summary_text, write_report

    rep = write_report(a.directory, normalise_by=a.normalise_by)
    print(summary_text(rep["rows"], rep["references"]))
    print(f"\nwrote {rep['directory']}/summary.md, summary.csv and {len(rep['figures'])} figure file(s)")
    return 0


def _cmd_verify(a: argparse.Namespace) -> int:
    from .verify import verify_directory

    checked, bad = verify_directory(a.directory, rtol=a.rtol)
    for m in bad[:50]:
        print(m)
    if len(bad) > 50:
        print(f"... and {len(bad) - 50} more")
    print(f"verify: {checked} result(s) re-computed from the records, {len(bad)} differ")
    return 1 if bad or checked == 0 else 0


def _cmd_export(a: argparse.Namespace) -> int:
    from .export import export_results

    done = export_results(a.results_dir, out=a.out, spacing=a.spacing)
    print(f"exported {len(done)} schedule(s) to {a.out or f'{a.results_dir}/export'} (listed in index.csv there)")
    if a.parquet:
        from .results import write_parquet

        print(f"wrote {write_parquet(a.results_dir)}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    cmd = {"run": _cmd_run, "validate": _cmd_validate, "plugins": _cmd_plugins, "verify": _cmd_verify,
           "report": _cmd_report,
           "export": _cmd_export, "schema": _cmd_schema}[args.command]
    try:
        return cmd(args)
    except SensorschedError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted: finished trials are stored; run the same command again to resume", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
