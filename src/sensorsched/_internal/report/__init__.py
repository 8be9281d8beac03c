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

from dataclasses import dataclass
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


@dataclass(frozen=True)
class _Tables:
    """The report's tables (rows of dicts) and the columns of the two that have variable ones."""

    summary: list[dict[str, Any]]
    normalised: list[dict[str, Any]]
    robustness: list[dict[str, Any]]
    failures: list[dict[str, Any]]
    faults: list[dict[str, Any]]
    value_columns: list[str]
    normalised_columns: list[str]

    @classmethod
    def of(cls, rows: list[dict[str, Any]], refs: dict[str, Reference]) -> _Tables:
        return cls(summarise(rows), normalised_table(rows, refs), robustness(rows), failures(rows),
                   fault_table(rows), value_columns(rows), normalised_columns(rows))

    def csv_files(self) -> dict[str, tuple[list[dict[str, Any]], list[str]]]:
        """The CSV files besides ``summary.csv``: name -> (rows, columns)."""
        return {"normalised.csv": (self.normalised, self.normalised_columns),
                "robustness.csv": (self.robustness, ROBUSTNESS_COLUMNS),
                "failures.csv": (self.failures, FAILURE_COLUMNS), "faults.csv": (self.faults, FAULT_COLUMNS)}


def _report_folder(d: Path) -> Path:
    """``d/report``, made if need be and cleared of temporary files of an interrupted report."""
    out = d / "report"
    try:
        out.mkdir(exist_ok=True)
    except OSError as e:
        raise ResultsError(f"{out}: cannot create the report folder ({e.strerror or e})") from None
    clean_temporaries(out)
    return out


def _notes(rows: list[dict[str, Any]], refs: dict[str, Reference], tables: _Tables,
           constant: dict[str, int]) -> list[str]:
    """What the reader must know before the tables: objectives without a reference, failures, the
    comparison with constant speed, and claimed bounds below a schedule's own steady state."""
    from ..trial import bound_notes

    notes = []
    objectives = list(dict.fromkeys(r["objective"] for r in rows if r.get("objective")))
    missing = [o for o in objectives if o not in refs]
    if missing:
        notes.append(f"no reference for {', '.join(missing)}: no schedule planned for it carries a bound; "
                     "raw values only (name a reference schedule with --normalise-by LABEL)")
    if tables.failures:
        n = sum(1 for r in rows if r.get("error"))
        notes.append(f"{n} schedule(s) could not be planned or evaluated: see the failures table and the "
                     "error column of results.csv")
    notes.append(constant_note(rows, constant))
    return notes + bound_notes(rows)  # claims below the schedule's own steady state (bound_exceeded rows)


def _figures(run: RunDirectory, rows: list[dict[str, Any]], refs: dict[str, Reference], tables: _Tables,
             out: Path, series_window: tuple[float, float] | None) -> tuple[list[Path], list[str]]:
    """Draw every figure into ``out``; returns the files and notes on what could not be drawn."""
    records = run.records
    figs = boxplots(rows, refs, out)
    figs += sweep_figures(rows, run.sweep_values(), out, refs)
    figs += fault_figures(tables.faults, fault_axes(run.document.get("spec")), out)
    figs += timeseries(records, out, series_window)
    changed = run.changed_inputs()
    if changed:  # the drawing rebuilds the path from the file: it would show another route than was flown
        return figs, [f"scenario drawing skipped: {changed[0]}"]
    drawn, why = scenario_drawings(records, run, out)
    return figs + drawn, why


def _summary_md(d: Path, notes: list[str], t: _Tables, ref_note: str, figs: list[Path]) -> str:
    """The text of ``summary.md``: the notes, every table that has rows (``ref_note`` above the normalised
    one), the PNG figures."""
    md = [f"# Report of `{d}`", ""]
    md += [f"> {n}" for n in notes] + ([""] if notes else [])
    md += ["## Values", "", GAP_NOTE, "", table_md(t.summary, t.value_columns)]
    if t.normalised:
        md += ["", "## Normalised (%)", "", ref_note, "", table_md(t.normalised, t.normalised_columns)]
    if t.faults:
        md += ["", "## Under faults", "", FAULTS_NOTE, "", table_md(t.faults, FAULT_COLUMNS)]
    if t.robustness:
        md += ["", "## Range across initial positions (normalised, percentage points)", "",
               table_md(t.robustness, ROBUSTNESS_COLUMNS)]
    if t.failures:
        md += ["", "## Failures", "", table_md(t.failures, FAILURE_COLUMNS)]
    if figs:
        md += ["", "## Figures", ""] + [f"![{f.stem}]({f.name})" for f in figs if f.suffix == ".png"]
    return "\n".join(md) + "\n"


def _write_csvs(out: Path, t: _Tables) -> None:
    """``summary.csv`` and every other table that has rows; a table this report no longer has is removed."""
    write_atomic(out / "summary.csv", rows_to_csv(t.summary, t.value_columns))
    for name, (table, cols) in t.csv_files().items():
        if table:
            write_atomic(out / name, rows_to_csv(table, cols))
        elif (out / name).exists():
            (out / name).unlink()  # a table of an earlier report that this one no longer has


def _index_html(run: RunDirectory, notes: list[str], t: _Tables, ref_note: str, figs: list[Path]) -> str:
    """The self-contained page ``index.html``: provenance, notes, every table (``ref_note`` explains the
    normalised one) and the SVG figures."""
    from .html import page

    d, doc = run.path, run.document
    spec_json = doc.get("spec")
    prov = doc.get("provenance") or {}
    meta = [f"directory {d}", f"spec {spec_json.get('name', '') if spec_json else ''}, digest {doc.get('digest', '')}",
            f"commit {prov.get('git_commit')}, created {prov.get('created')}, sensorsched "
            f"{(prov.get('versions') or {}).get('sensorsched')}"]
    html_tables = [
        ("summary", "Values", "Median, quartiles, mean, min and max of the finite values per group; unbounded "
         "(+inf) values are counted apart; a log-det of -inf (a point known exactly) is a value. " + GAP_NOTE
         + " worse_than_constant: rows planned for their objective that constant speed beats (marked).", t.summary,
         t.value_columns),
        ("normalised", "Normalised (%)", ref_note, t.normalised, t.normalised_columns),
        ("faults", "Under faults", FAULTS_NOTE, t.faults, FAULT_COLUMNS),
        ("robustness", "Range across initial positions", "Per trial, the range of the normalised value across "
         "the initial positions (percentage points), summarised per schedule.", t.robustness, ROBUSTNESS_COLUMNS),
        ("failures", "Failures", "Schedules that could not be planned or evaluated, with the first reason.",
         t.failures, FAILURE_COLUMNS),
    ]
    title = f"Report: {spec_json.get('name', d.name) if spec_json else d.name}"
    svgs = [f for f in figs if f.suffix == ".svg"]
    return page(title=title, meta=meta, notes=notes, tables=html_tables, figures=svgs)


def write_report(directory: str | Path | RunDirectory, *, normalise_by: str | None = None,
                 series_window: tuple[float, float] | None = None, figures: bool = True) -> dict[str, Any]:
    """Write ``DIR/report/`` (see the module docstring). Returns what was written and the tables.

    ``normalise_by`` names the reference schedule (its bound where it has one, else its values);
    ``series_window`` the time range (s) of the time series. ``directory`` may be a
    :class:`~..rundir.RunDirectory` that holds what a run has just made (its experiment, rows and records).
    """
    run = directory if isinstance(directory, RunDirectory) else RunDirectory.open(directory)
    records, _ = run.records, run.document  # both read (a damaged file said) before anything is written
    rows = [dict(r) for r in run.rows]  # the report adds columns (normalised values, gaps) to its own copy
    refs = normalise(rows, records, references(rows, normalise_by))
    add_gaps(rows, records)
    constant = compare_with_constant(rows, records)
    out = _report_folder(run.path)
    t = _Tables.of(rows, refs)
    notes = _notes(rows, refs, t, constant)
    figs: list[Path] = []
    if figures:
        figs, why = _figures(run, rows, refs, t, out, series_window)
        notes += why
    ref_note = f"References: {'; '.join(r.describe() for r in refs.values())}."
    write_atomic(out / "summary.md", _summary_md(run.path, notes, t, ref_note, figs))
    _write_csvs(out, t)
    write_atomic(out / "index.html", _index_html(run, notes, t, ref_note if refs else "", figs))
    first = refs.get("spectral-radius") or next(iter(refs.values()), None)
    return {"directory": out, "summary": t.summary, "normalised": t.normalised, "robustness": t.robustness,
            "failures": t.failures, "faults": t.faults, "figures": figs, "reference": first.label if first else None,
            "references": refs, "rows": rows, "records": records, "notes": notes}
