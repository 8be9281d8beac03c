"""The results store (durable, resumable) and its tidy export.

``DIR/store.sqlite`` commits each finished trial (its rows and its record) in one transaction, so a run
killed at any moment leaves every finished trial and nothing half-written. The export writes
``results.csv`` and ``trials.jsonl`` to temporary files and renames them into place, so readers never
see a partial file. ``results.parquet`` (the same table, typed) is written on request by
:func:`write_parquet` (``sensorsched export DIR --parquet``; needs pyarrow).

results.csv columns (the contract; later work may add columns, never rename or drop these):
sweep, trial, scheduler, plan_objective, evaluator, objective, initial_position, value, bound,
cycle_time. Floats are written with ``repr`` so they read back exactly; infinity is ``inf``; an empty
cell is "none" (no initial position for exact rows, no bound).

trials.jsonl records are written by :mod:`sensorsched.record` (its schema, reader and writer).
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import sqlite3
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

from ..errors import ResultsError
from ..record import encode

__all__ = ["COLUMNS", "ResultStore", "stored_trials", "write_atomic", "format_cell",
           "read_results_csv", "write_parquet"]

COLUMNS = ["sweep", "trial", "scheduler", "plan_objective", "evaluator", "objective", "initial_position",
           "value", "bound", "cycle_time"]


def format_cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    return str(v)


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file, fsync and rename (readers never see half)."""
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "w", newline="") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


class ResultStore:
    """SQLite store of finished trials in ``DIR/store.sqlite``, keyed by (sweep index, trial)."""

    def __init__(self, directory: str | os.PathLike[str], digest: str, spec_name: str = ""):
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.path = self.dir / "store.sqlite"
        try:
            self.db = sqlite3.connect(self.path, timeout=30)
            self.db.execute("PRAGMA journal_mode=WAL")
            # WAL with synchronous=NORMAL: a committed trial survives the process being killed at any
            # moment (SIGINT, SIGKILL); only a power cut could lose the last commits, never corrupt
            self.db.execute("PRAGMA synchronous=NORMAL")
            self.db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            self.db.execute(
                "CREATE TABLE IF NOT EXISTS trials (sweep_index INTEGER, trial INTEGER, rows TEXT, record TEXT,"
                " PRIMARY KEY (sweep_index, trial))"
            )
            self.db.commit()
            row = self.db.execute("SELECT value FROM meta WHERE key='digest'").fetchone()
        except sqlite3.DatabaseError as e:
            raise ResultsError(f"{self.path}: not a usable results store ({e})") from None
        if row is None:
            with self.db:
                self.db.execute("INSERT INTO meta VALUES ('digest', ?)", (digest,))
                self.db.execute("INSERT OR REPLACE INTO meta VALUES ('name', ?)", (spec_name,))
        elif row[0] != digest:
            raise ResultsError(
                f"{self.dir}: holds results of a different spec (digest {row[0]}, this spec {digest}); "
                "choose another --out directory or delete it"
            )
        self.digest = digest

    def done(self) -> set[tuple[int, int]]:
        return {(s, t) for s, t in self.db.execute("SELECT sweep_index, trial FROM trials")}

    def add(self, sweep_index: int, trial: int, rows: list[dict[str, Any]], record: dict[str, Any]) -> None:
        """Commit one finished trial (idempotent)."""
        self.add_many([(sweep_index, trial, rows, record)])

    def add_many(self, items: list[tuple[int, int, list[dict[str, Any]], dict[str, Any]]]) -> None:
        """Commit finished trials in one transaction: all of them are stored, or none."""
        self.add_encoded([(s, t, json.dumps(rows), encode(rec)) for s, t, rows, rec in items])

    def add_encoded(self, items: Sequence[tuple[int, int, str, str]]) -> None:
        """:meth:`add_many` for trials already encoded: (sweep index, trial, rows JSON, record JSON)."""
        with self.db:
            self.db.executemany("INSERT OR REPLACE INTO trials VALUES (?, ?, ?, ?)", items)

    def load(self) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
        """All rows and records, in (sweep index, trial) order (a trial without a scenario has no record)."""
        rows: list[dict[str, Any]] = []
        records: list[dict[str, Any]] = []
        for r, rec in self.db.execute("SELECT rows, record FROM trials ORDER BY sweep_index, trial"):
            rows.extend(json.loads(r))
            if rec:
                records.append(json.loads(rec))
        return rows, records

    def close(self) -> None:
        self.db.close()

    def export(self, columns: Sequence[str] | None = None,
               keep: set[tuple[int, int]] | None = None) -> tuple[list[dict[str, Any]], list[str]]:
        """Write results.csv and trials.jsonl atomically; returns the rows and the records' JSON texts.

        ``keep``: the (sweep index, trial) pairs to export (default all stored); a run of fewer trials
        than the store holds exports only its own.
        """
        rows: list[dict[str, Any]] = []
        texts: list[str] = []
        query = "SELECT sweep_index, trial, rows, record FROM trials ORDER BY sweep_index, trial"
        for s, t, r, rec in self.db.execute(query):
            if keep is not None and (s, t) not in keep:
                continue
            rows.extend(json.loads(r))
            if rec:  # a trial whose scenario could not be built has a failure row and no record
                texts.append(rec)
        write_atomic(self.dir / "results.csv", rows_to_csv(rows, columns))
        # the stored text is the record's JSON as committed: written as it is, not encoded again
        write_atomic(self.dir / "trials.jsonl", "".join(t + "\n" for t in texts))
        return rows, texts


def stored_trials(directory: str | os.PathLike[str]) -> int:
    """How many finished trials ``DIR/store.sqlite`` holds, read-only (safe while a run writes); 0 when none."""
    db = Path(directory) / "store.sqlite"
    if not db.exists():
        return 0
    try:
        with _read_only(db, timeout=5) as con:
            return int(con.execute("SELECT COUNT(*) FROM trials").fetchone()[0])
    except sqlite3.Error:
        return 0


@contextlib.contextmanager
def _read_only(db: Path, timeout: float) -> Iterator[sqlite3.Connection]:
    """A read-only connection to a results store (readers never block or alter a run that writes)."""
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=timeout)
    try:
        yield con
    finally:
        con.close()


def all_columns(rows: Iterable[dict[str, Any]]) -> list[str]:
    extra: list[str] = []
    for r in rows:
        for k in r:
            if k not in COLUMNS and k not in extra:
                extra.append(k)
    return COLUMNS + extra


def rows_to_csv(rows: list[dict[str, Any]], columns: Sequence[str] | None = None) -> str:
    cols = list(columns) if columns else all_columns(rows)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([format_cell(r.get(c)) for c in cols])
    return buf.getvalue()


def write_parquet(directory: str | os.PathLike[str]) -> Path:
    """Write ``DIR/results.parquet``: the rows of results.csv (all columns, typed) from ``DIR/store.sqlite``.

    Atomic like the other exports. Raises :class:`ResultsError` when the store is missing or pyarrow is
    not installed (``pip install sensorsched[parquet]``).
    """
    d = Path(directory)
    db = d / "store.sqlite"
    if not db.exists():
        raise ResultsError(f"{d}: no store.sqlite (not a results directory of `sensorsched run`)")
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ResultsError("export --parquet: needs pyarrow ('pip install sensorsched[parquet]')") from None
    with _read_only(db, timeout=30) as con:
        rows = [r for (text,) in con.execute("SELECT rows FROM trials ORDER BY sweep_index, trial")
                for r in json.loads(text)]
    cols = all_columns(rows)
    table = pa.table({c: [r.get(c) for r in rows] for c in cols})
    path = d / "results.parquet"
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path


def read_results_csv(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Read results.csv back with numbers as floats (``inf`` included) and empty cells as None."""
    out = []
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            row: dict[str, Any] = dict(r)
            for k in ("trial",):
                row[k] = int(row[k])
            for k in ("initial_position", "value", "bound", "cycle_time"):
                row[k] = None if row.get(k, "") == "" else float(row[k])
            if "error" in row and row["error"] == "":
                row["error"] = None
            out.append(row)
    for col in (c for c in (out[0] if out else {}) if c not in COLUMNS and c not in _TEXT_COLUMNS):
        cells = [r[col] for r in out]
        if all(c in ("", "true", "false") for c in cells):
            for r in out:
                r[col] = None if r[col] == "" else r[col] == "true"
            continue
        try:
            nums = [None if c == "" else float(c) for c in cells]
        except ValueError:
            continue  # a text column of a plugin's
        for r, v in zip(out, nums, strict=True):
            r[col] = v
    return out


#: extra columns that hold text (the others are read back as numbers or booleans where they parse)
_TEXT_COLUMNS = ("plugin", "error")
