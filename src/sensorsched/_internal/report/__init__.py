"""Reports of a results directory: tables (Markdown, CSV, text, HTML) and figures (PNG, SVG, PDF).

``write_report(DIR)`` writes ``DIR/report/``:

- ``summary.md`` and ``index.html`` (every table and figure; the page is self-contained);
- ``summary.csv`` (raw values, with the lower bound, the gap to it and the count of rows worse than constant
  speed: :mod:`.gaps`), ``normalised.csv``, ``robustness.csv``, ``failures.csv``: keyed by every group
  key (sweep point, scheduler label, planning objective, evaluator, objective, and fault when the run has
  faults); ``faults.csv``: per fault model, mean, 95th percentile and share of runs above the bound;
- figures: ``boxplot-OBJECTIVE``, ``sweep-KEY-OBJECTIVE``, ``faults-OBJECTIVE``, ``timeseries``,
  ``scenario[-SWEEP]``.

See :mod:`.tables` for the normalisation and :mod:`.figures` for the figures.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ...errors import ResultsError
from ...record import TrialRecord
from ..results import clean_temporaries, rows_to_csv, write_atomic
from ..rundir import RunDirectory
from .faults import FAULT_COLUMNS, fault_axes, fault_figures, fault_table
from .figures import boxplots, scenario_drawings, sweep_figures, timeseries
from .gaps import add_gaps, compare_with_constant, constant_note
from .tables import (
    FAILURE_COLUMNS,
    GAP_NOTE,
    GROUP,
    ROBUSTNESS_COLUMNS,
    STATS,
    Reference,
    failures,
    normalise,
    normalised_columns,
    normalised_table,
    reference_label,
    references,
    robustness,
    summarise,
    summary_text,
    table_md,
    value_columns,
)

FAULTS_NOTE = ("Per fault model (none: the fault-free runs): runs, unbounded runs, the mean of the finite values, "
               "the 95th percentile (inf when more than 5 % of the runs are unbounded) and, for schedules with a "
               "bound, its mean and the share of runs above it.")

__all__ = ["summarise", "summary_text", "normalise", "references", "reference_label", "robustness", "failures",
           "write_report", "load_run", "sweep_values", "Reference", "GROUP", "STATS", "check_run_directory"]


def check_run_directory(directory: str | Path) -> Path:
    """``directory`` as a finished results directory, or a :class:`ResultsError` saying what is missing."""
    return RunDirectory.open(directory).path


def load_run(directory: str | Path) -> tuple[list[dict[str, Any]], list[TrialRecord]]:
    """The rows of ``DIR/results.csv`` (numbers as floats) and the records of ``DIR/trials.jsonl``."""
    d = RunDirectory.open(directory)
    return d.rows, d.records


def sweep_values(spec_json: dict[str, Any] | None) -> dict[str, dict[str, Any]]:
    """The value of every swept key at every sweep point, by sweep label (``{}`` without a sweep)."""
    if not spec_json or not spec_json.get("sweep"):
        return {}
    from ..spec import Spec
    from ..spec import sweep_values as values_of

    return values_of(Spec.model_validate(spec_json))


def write_report(directory: str | Path | RunDirectory, *, normalise_by: str | None = None,
                 series_window: tuple[float, float] | None = None, figures: bool = True) -> dict[str, Any]:
    """Write ``DIR/report/`` (see the module docstring). Returns what was written and the tables.

    ``normalise_by`` names the reference schedule (its bound where it has one, else its values);
    ``series_window`` the time range (s) of the time series. ``directory`` may be a
    :class:`~..rundir.RunDirectory` that holds what a run has just made (its experiment, rows and records).
    """
    run = directory if isinstance(directory, RunDirectory) else RunDirectory.open(directory)
    d, records, doc = run.path, run.records, run.document
    rows = [dict(r) for r in run.rows]  # the report adds columns (normalised values, gaps) to its own copy
    spec_json = doc.get("spec")
    refs = normalise(rows, records, references(rows, normalise_by))
    add_gaps(rows, records)
    constant = compare_with_constant(rows, records)
    out = d / "report"
    try:
        out.mkdir(exist_ok=True)
    except OSError as e:
        raise ResultsError(f"{out}: cannot create the report folder ({e.strerror or e})") from None
    clean_temporaries(out)
    summary = summarise(rows)
    norm = normalised_table(rows, refs)
    rob = robustness(rows)
    fails = failures(rows)
    faulty = fault_table(rows)
    vcols, ncols = value_columns(rows), normalised_columns(rows)
    notes = []
    objectives = list(dict.fromkeys(r["objective"] for r in rows if r.get("objective")))
    missing = [o for o in objectives if o not in refs]
    if missing:
        notes.append(f"no reference for {', '.join(missing)}: no schedule planned for it carries a bound; "
                     "raw values only (name a reference schedule with --normalise-by LABEL)")
    if fails:
        n = sum(1 for r in rows if r.get("error"))
        notes.append(f"{n} schedule(s) could not be planned or evaluated: see the failures table and the "
                     "error column of results.csv")
    notes.append(constant_note(rows, constant))
    from ..trial import bound_notes

    notes += bound_notes(rows)  # claims below the schedule's own steady state (bound_exceeded rows)
    figs: list[Path] = []
    if figures:
        figs += boxplots(rows, refs, out)
        figs += sweep_figures(rows, run.sweep_values(), out, refs)
        figs += fault_figures(faulty, fault_axes(spec_json), out)
        figs += timeseries(records, out, series_window)
        changed = run.changed_inputs()
        if changed:  # the drawing rebuilds the path from the file: it would show another route than was flown
            why = [f"scenario drawing skipped: {changed[0]}"]
        else:
            drawn, why = scenario_drawings(records, run, out)
            figs += drawn
        notes += why
    ref_text = "; ".join(r.describe() for r in refs.values())
    md = [f"# Report of `{d}`", ""]
    md += [f"> {n}" for n in notes] + ([""] if notes else [])
    md += ["## Values", "", GAP_NOTE, "", table_md(summary, vcols)]
    if norm:
        md += ["", "## Normalised (%)", "", f"References: {ref_text}.", "", table_md(norm, ncols)]
    if faulty:
        md += ["", "## Under faults", "", FAULTS_NOTE, "", table_md(faulty, FAULT_COLUMNS)]
    if rob:
        md += ["", "## Range across initial positions (normalised, percentage points)", "",
               table_md(rob, ROBUSTNESS_COLUMNS)]
    if fails:
        md += ["", "## Failures", "", table_md(fails, FAILURE_COLUMNS)]
    if figs:
        md += ["", "## Figures", ""] + [f"![{f.stem}]({f.name})" for f in figs if f.suffix == ".png"]
    write_atomic(out / "summary.md", "\n".join(md) + "\n")
    write_atomic(out / "summary.csv", rows_to_csv(summary, vcols))
    tables = {"normalised.csv": (norm, ncols), "robustness.csv": (rob, ROBUSTNESS_COLUMNS),
              "failures.csv": (fails, FAILURE_COLUMNS), "faults.csv": (faulty, FAULT_COLUMNS)}
    for name, (table, cols) in tables.items():
        if table:
            write_atomic(out / name, rows_to_csv(table, cols))
        elif (out / name).exists():
            (out / name).unlink()  # a table of an earlier report that this one no longer has
    from .html import page

    prov = doc.get("provenance") or {}
    meta = [f"directory {d}", f"spec {spec_json.get('name', '') if spec_json else ''}, digest {doc.get('digest', '')}",
            f"commit {prov.get('git_commit')}, created {prov.get('created')}, sensorsched "
            f"{(prov.get('versions') or {}).get('sensorsched')}"]
    html_tables = [
        ("summary", "Values", "Median, quartiles, mean, min and max of the finite values per group; unbounded "
         "(+inf) values are counted apart; a log-det of -inf (a point known exactly) is a value. " + GAP_NOTE
         + " worse_than_constant: rows planned for their objective that constant speed beats (marked).", summary,
         vcols),
        ("normalised", "Normalised (%)", f"References: {ref_text}." if refs else "", norm, ncols),
        ("faults", "Under faults", FAULTS_NOTE, faulty, FAULT_COLUMNS),
        ("robustness", "Range across initial positions", "Per trial, the range of the normalised value across "
         "the initial positions (percentage points), summarised per schedule.", rob, ROBUSTNESS_COLUMNS),
        ("failures", "Failures", "Schedules that could not be planned or evaluated, with the first reason.", fails,
         FAILURE_COLUMNS),
    ]
    title = f"Report: {spec_json.get('name', d.name) if spec_json else d.name}"
    write_atomic(out / "index.html", page(title=title, meta=meta, notes=notes, tables=html_tables,
                                          figures=[f for f in figs if f.suffix == ".svg"]))
    first = refs.get("spectral-radius") or next(iter(refs.values()), None)
    return {"directory": out, "summary": summary, "normalised": norm, "robustness": rob, "failures": fails,
            "faults": faulty,
            "figures": figs, "reference": first.label if first else None, "references": refs, "rows": rows,
            "records": records, "notes": notes}
