"""The results store (durable, resumable) and its tidy export, streamed in bounded memory.

``DIR/store.sqlite`` commits each finished trial (its rows and its record) in one transaction, so a run
killed at any moment leaves every finished trial and nothing half-written. The export reads the store in
(sweep index, trial) order and streams ``results.csv`` and the records (``trials.jsonl``, or
``trials.jsonl.gz``, or none beside the store) into temporary files that are renamed into place, so
readers never see a partial file and memory does not grow with the number of trials.
``results.parquet`` (the same table, typed) is written on request by :func:`write_parquet`
(``sensorsched export DIR --parquet``, ``sensorsched run --parquet``; needs pyarrow), also streamed.

The store keeps each record as a gzip member of its trials.jsonl line (:func:`sensorsched.record.pack`),
compressed by the worker that ran the trial; ``trials.jsonl.gz`` is these members one after the other (a
multi-member gzip file, which gzip and every gzip reader read as one stream). Stores written before kept
the record as text; both are read.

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
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from ..errors import ResultsError
from ..record import RECORD_FILES, encode, pack, unpack

__all__ = ["COLUMNS", "ResultStore", "stored_trials", "write_atomic", "format_cell", "Exported", "RECORDS",
           "read_results_csv", "write_parquet", "export_extent"]

COLUMNS = ["sweep", "trial", "scheduler", "plan_objective", "evaluator", "objective", "initial_position",
           "value", "bound", "cycle_time"]
#: how the export keeps the trial records: ``jsonl`` (trials.jsonl, the default), ``gz`` (trials.jsonl.gz)
#: or ``store`` (only in store.sqlite)
RECORDS = ("jsonl", "gz", "store")
#: trials per read of the store's keys while planning what to run
_WINDOW = 4096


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


def _tmp(path: Path) -> Path:
    return path.with_name(f".{path.name}.tmp{os.getpid()}")


@contextlib.contextmanager
def _atomic(path: Path, mode: str = "w") -> Iterator[IO[Any]]:
    """A file that appears at ``path`` complete or not at all: written to a temporary file, fsynced and
    renamed; whatever stops the writing (an error, an interrupt) removes the temporary file."""
    tmp = _tmp(path)
    try:
        with open(tmp, mode, newline=None if "b" in mode else "") as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file, fsync and rename (readers never see half)."""
    with _atomic(path) as f:
        f.write(text)


@dataclass
class Exported:
    """What an export wrote: the number of rows, failure rows and records, the files, and (when asked
    for) the rows and the records' JSON texts themselves."""

    rows: int = 0
    failures: int = 0
    records: int = 0
    files: list[Path] = field(default_factory=list)
    row_list: list[dict[str, Any]] | None = None
    texts: list[str] | None = None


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
        """Every stored (sweep index, trial); :meth:`missing` plans a large run without holding them."""
        return {(s, t) for s, t in self.db.execute("SELECT sweep_index, trial FROM trials")}

    def count(self, points: int | None = None, trials: int | None = None) -> int:
        """How many trials are stored with sweep index < ``points`` and trial < ``trials`` (None: any)."""
        where, args = _extent(points, trials)
        return int(self.db.execute(f"SELECT COUNT(*) FROM trials{where}", args).fetchone()[0])

    def missing(self, points: int, trials: int) -> Iterator[tuple[int, int]]:
        """The (sweep index, trial) pairs below ``points`` x ``trials`` that are not stored, in order,
        read from the store a window of trials at a time (memory does not grow with the trial count)."""
        for s in range(points):
            for lo in range(0, trials, _WINDOW):
                hi = min(trials, lo + _WINDOW)
                have = {t for (t,) in self.db.execute(
                    "SELECT trial FROM trials WHERE sweep_index=? AND trial>=? AND trial<?", (s, lo, hi))}
                for t in range(lo, hi):
                    if t not in have:
                        yield s, t

    def add(self, sweep_index: int, trial: int, rows: list[dict[str, Any]], record: dict[str, Any]) -> None:
        """Commit one finished trial (idempotent)."""
        self.add_many([(sweep_index, trial, rows, record)])

    def add_many(self, items: list[tuple[int, int, list[dict[str, Any]], dict[str, Any]]]) -> None:
        """Commit finished trials in one transaction: all of them are stored, or none."""
        self.add_encoded([(s, t, json.dumps(rows), pack(encode(rec))) for s, t, rows, rec in items])

    def add_encoded(self, items: Sequence[tuple[int, int, str, str | bytes]]) -> None:
        """:meth:`add_many` for trials already encoded: (sweep index, trial, rows JSON, record), the record
        packed by :func:`sensorsched.record.pack` (or its JSON text; empty: the trial has no record)."""
        with self.db:
            self.db.executemany("INSERT OR REPLACE INTO trials VALUES (?, ?, ?, ?)", items)

    def iter_trials(self, points: int | None = None,
                    trials: int | None = None) -> Iterator[tuple[int, int, str, str | bytes]]:
        """(sweep index, trial, rows JSON, stored record) in (sweep index, trial) order, streamed (a cursor:
        nothing is left to clean up when its reader stops early)."""
        where, args = _extent(points, trials)
        return self.db.execute(
            f"SELECT sweep_index, trial, rows, record FROM trials{where} ORDER BY sweep_index, trial", args)

    def load(self) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
        """All rows and records, in (sweep index, trial) order (a trial without a scenario has no record)."""
        rows: list[dict[str, Any]] = []
        records: list[dict[str, Any]] = []
        for _, _, r, rec in self.iter_trials():
            rows.extend(json.loads(r))
            if rec:
                records.append(json.loads(unpack(rec)))
        return rows, records

    def close(self) -> None:
        self.db.close()

    def export(self, columns: Sequence[str] | None = None, *, points: int | None = None,
               trials: int | None = None, records: str = "jsonl", collect: bool = True,
               observe: Callable[[dict[str, Any]], None] | None = None) -> Exported:
        """Write results.csv and the records (``records``: trials.jsonl, trials.jsonl.gz or only the store)
        atomically, streaming from the store in two passes (the columns, then the files).

        ``points`` and ``trials``: export the sweep points below ``points`` and the trials below
        ``trials`` (default all stored); a run of fewer trials than the store holds exports only its own.
        ``collect``: also return the rows and the records' texts (small runs; a large one reads them from
        the directory instead); ``observe`` is called with every row. The other form of the records,
        left by an earlier export, is removed.
        """
        if records not in RECORDS:
            raise ResultsError(f"records: unknown form {records!r} ({', '.join(RECORDS)})")
        cols = list(columns) if columns else _columns(r for _, _, r, _ in self.iter_trials(points, trials))
        out = Exported(row_list=[] if collect else None, texts=[] if collect else None)
        name = RECORD_FILES.get(records)
        with contextlib.ExitStack() as stack:
            csv_file = stack.enter_context(_atomic(self.dir / "results.csv"))
            rec_file = stack.enter_context(_atomic(self.dir / name, "wb")) if name else None
            w = csv.writer(csv_file, lineterminator="\n")
            w.writerow(cols)
            for _, _, r, rec in self.iter_trials(points, trials):
                rows = json.loads(r)
                for row in rows:
                    w.writerow([format_cell(row.get(c)) for c in cols])
                    out.failures += bool(row.get("error"))
                    if observe is not None:
                        observe(row)
                out.rows += len(rows)
                if out.row_list is not None:
                    out.row_list.extend(rows)
                if not rec:  # a trial whose scenario could not be built has a failure row and no record
                    continue
                out.records += 1
                if out.texts is not None or records == "jsonl":
                    text = unpack(rec)
                    if out.texts is not None:
                        out.texts.append(text)
                if rec_file is not None:
                    # the stored text is the record's JSON as committed: written as it is, not encoded again
                    rec_file.write((text + "\n").encode() if records == "jsonl" else
                                   rec if isinstance(rec, bytes) else pack(rec))
        out.files = [self.dir / "results.csv"] + ([self.dir / name] if name else [])
        for form, other in RECORD_FILES.items():
            if form != records:
                with contextlib.suppress(FileNotFoundError):
                    (self.dir / other).unlink()
        with self.db:  # what the export holds, for readers of a directory whose records are only here
            self.db.executemany("INSERT OR REPLACE INTO meta VALUES (?, ?)",
                                [("export_points", "" if points is None else str(points)),
                                 ("export_trials", "" if trials is None else str(trials)),
                                 ("export_records", records)])
        return out


def _extent(points: int | None, trials: int | None) -> tuple[str, tuple[int, ...]]:
    conds, args = [], []
    if points is not None:
        conds.append("sweep_index < ?")
        args.append(points)
    if trials is not None:
        conds.append("trial < ?")
        args.append(trials)
    return (" WHERE " + " AND ".join(conds) if conds else ""), tuple(args)


def _columns(rows_texts: Iterable[str]) -> list[str]:
    """:func:`all_columns` of the rows of every trial, read one trial at a time."""
    extra: dict[str, None] = {}
    known = set(COLUMNS)
    for text in rows_texts:
        for r in json.loads(text):
            for k in r:
                if k not in known and k not in extra:
                    extra[k] = None
    return COLUMNS + list(extra)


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


def export_extent(con: sqlite3.Connection) -> tuple[int | None, int | None]:
    """The (sweep points, trials) the last export of a store held (None: every stored one)."""
    meta = dict(con.execute("SELECT key, value FROM meta WHERE key IN ('export_points', 'export_trials')"))
    return (int(meta["export_points"]) if meta.get("export_points") else None,
            int(meta["export_trials"]) if meta.get("export_trials") else None)


#: rows per Parquet row group (and per batch held in memory while writing)
PARQUET_BATCH = 65_536
_FLOAT_COLUMNS = ("initial_position", "value", "bound", "cycle_time")


def write_parquet(directory: str | os.PathLike[str]) -> Path:
    """Write ``DIR/results.parquet``: the rows of results.csv (all columns, typed) from ``DIR/store.sqlite``,
    streamed in row groups of :data:`PARQUET_BATCH` rows.

    Atomic like the other exports. Raises :class:`ResultsError` when the store is missing or pyarrow is
    not installed (``pip install sensorsched[parquet]``). Column types: text for ``sweep``, ``scheduler``
    and the other names, int64 ``trial``, float64 ``initial_position``, ``value``, ``bound`` and
    ``cycle_time`` (null where results.csv has an empty cell); an added column is boolean, int64 or
    float64 when all its values are, else text.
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
    path = d / "results.parquet"
    with _read_only(db, timeout=30) as con:
        where, args = _extent(*export_extent(con))
        query = f"SELECT rows FROM trials{where} ORDER BY sweep_index, trial"
        kinds: dict[str, set[type]] = {}
        for (text,) in con.execute(query, args):
            for r in json.loads(text):
                for k, v in r.items():
                    kinds.setdefault(k, set())
                    if v is not None:
                        kinds[k].add(type(v))
        cols = COLUMNS + [k for k in kinds if k not in COLUMNS]
        schema = pa.schema([(c, _arrow_type(pa, c, kinds.get(c, set()))) for c in cols])
        as_text = {c for c in cols if schema.field(c).type == pa.string()}

        def batch(rows: list[dict[str, Any]]) -> Any:
            data = {c: [(None if r.get(c) is None else str(r[c])) if c in as_text else r.get(c) for r in rows]
                    for c in cols}
            return pa.RecordBatch.from_pydict(data, schema=schema)

        with _atomic(path, "wb") as f:
            writer = pq.ParquetWriter(f, schema)
            try:
                pending: list[dict[str, Any]] = []
                wrote = False
                for (text,) in con.execute(query, args):
                    pending.extend(json.loads(text))
                    if len(pending) >= PARQUET_BATCH:
                        writer.write_batch(batch(pending))
                        pending, wrote = [], True
                if pending or not wrote:
                    writer.write_batch(batch(pending))
            finally:
                writer.close()
    return path


def _arrow_type(pa: Any, column: str, kinds: set[type]) -> Any:
    if column == "trial":
        return pa.int64()
    if column in _FLOAT_COLUMNS:
        return pa.float64()
    if column in COLUMNS:
        return pa.string()
    if kinds == {bool}:
        return pa.bool_()
    if kinds == {int}:
        return pa.int64()
    if kinds and kinds <= {int, float}:
        return pa.float64()
    return pa.string()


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
