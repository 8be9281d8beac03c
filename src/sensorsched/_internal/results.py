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
import os
import re
import zlib
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import orjson

from ..errors import ResultsError, SensorschedError
from ..record import RECORD_FILES, pack, unpack
from . import store
from .rows import COLUMNS, FLOAT_COLUMNS, TEXT_COLUMNS, format_cell, row_from_cells

__all__ = ["COLUMNS", "MARKER", "ResultStore", "DamagedTrials", "stored_trials", "write_atomic", "format_cell",
           "Exported", "RECORDS", "check_out_directory", "clean_temporaries", "read_results_csv", "read_resolved",
           "write_parquet", "iter_results_csv"]

#: how the export keeps the trial records: ``jsonl`` (trials.jsonl, the default), ``gz`` (trials.jsonl.gz)
#: or ``store`` (only in store.sqlite)
RECORDS = ("jsonl", "gz", "store")
#: trials per read of the store's keys while planning what to run
_WINDOW = 4096


def _tmp(path: Path) -> Path:
    return path.with_name(f".{path.name}.tmp{os.getpid()}")


@contextlib.contextmanager
def _atomic(path: Path, mode: str = "w") -> Iterator[IO[Any]]:
    """A file that appears at ``path`` complete or not at all: written to a temporary file, fsynced and
    renamed; whatever stops the writing (an error, an interrupt) removes the temporary file, and a
    file-system error (full, read-only, not a folder) is a :class:`ResultsError` naming ``path``."""
    tmp = _tmp(path)
    try:
        with open(tmp, mode, newline=None if "b" in mode else "", encoding=None if "b" in mode else "utf-8") as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as e:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if isinstance(e, OSError):
            raise ResultsError(f"{path}: cannot write ({e.strerror or e}); the previous {path.name}, if any, is "
                               "left as it was") from None
        raise


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file, fsync and rename (readers never see half); on a
    file-system error (disk full, read-only) the previous file stays as it was and the temporary is removed."""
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


#: what a results folder of ``sensorsched run`` records about itself, in store.sqlite and spec.resolved.yaml
MARKER = "sensorsched results"
#: files a results folder may hold besides its temporaries
_OWN = {"store.sqlite", "store.sqlite-wal", "store.sqlite-shm", "store.sqlite-journal", "results.csv",
        "trials.jsonl", "trials.jsonl.gz", "spec.resolved.yaml", "errors.log", "results.parquet", "report",
        "export"}
_STALE = re.compile(r"^\.(?P<name>.+)\.tmp(?P<pid>\d+)$")


def clean_temporaries(directory: Path) -> list[Path]:
    """Remove the temporary files (``.NAME.tmpPID``) an interrupted writer left in ``directory``: those of
    processes that no longer run. Returns the files removed."""
    out: list[Path] = []
    try:
        entries = list(directory.iterdir())
    except OSError:
        return out
    for f in entries:
        m = _STALE.match(f.name)
        if m is None or not f.is_file():
            continue
        pid = int(m["pid"])
        if pid != os.getpid() and _alive(pid):
            continue
        with contextlib.suppress(OSError):
            f.unlink()
            out.append(f)
    return out


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def read_resolved(directory: str | os.PathLike[str]) -> dict[str, Any]:
    """``DIR/spec.resolved.yaml`` as written by a run ({} when there is none); a file that is not such a
    document (not UTF-8, not YAML, not a mapping) is a :class:`ResultsError` naming it."""
    f = Path(directory) / "spec.resolved.yaml"
    if not f.exists():
        return {}
    from .loader import decode, load_yaml

    try:
        doc = load_yaml(decode(f.read_bytes(), str(f)), str(f))
    except OSError as e:
        raise ResultsError(f"{f}: cannot read ({e.strerror or e})") from None
    except SensorschedError as e:
        raise ResultsError(f"{e} (a damaged spec.resolved.yaml?)") from None
    if not isinstance(doc, dict):
        raise ResultsError(f"{f}: holds no resolved spec (a damaged file?)")
    return doc


def _resolved_digest(directory: Path) -> tuple[bool, str | None]:
    """(whether ``DIR/spec.resolved.yaml`` is one this package wrote, the digest it records)."""
    try:
        doc = read_resolved(directory)
    except ResultsError:
        return False, None
    if not isinstance(doc.get("spec"), dict) or "digest" not in doc:
        return False, None
    return doc.get("kind", MARKER) == MARKER, str(doc["digest"])


def _store_digest(db: Path) -> tuple[bool, str | None]:
    """(whether ``db`` is a results store, the digest it records), read-only."""
    try:
        rows = store.meta_of(db)
    except store.Error:
        return False, None
    if "digest" not in rows or rows.get("kind", MARKER) != MARKER:
        return False, None
    return True, str(rows["digest"])


_STORE_FILES = {"store.sqlite", "store.sqlite-wal", "store.sqlite-shm", "store.sqlite-journal"}


def _empty_store(db: Path) -> bool:
    """Whether ``db`` is missing, of 0 bytes, or an SQLite database without a single table."""
    if not db.is_file() or db.stat().st_size == 0:
        return True
    try:
        return not store.has_tables(db)
    except store.Error:
        return False


def changed_inputs(doc: dict[str, Any]) -> list[str]:
    """The files a run read (``inputs`` of its ``spec.resolved.yaml`` document ``doc``) whose content is no
    longer what the run read, or that cannot be read any more: one line each."""
    from ..inputs import input_digest

    recorded = doc.get("inputs")
    out: list[str] = []
    for name, digest in (recorded.items() if isinstance(recorded, dict) else ()):
        try:
            now = input_digest(str(name))
        except ValueError as e:
            out.append(f"{e} (the run read it)")
            continue
        if now != digest:
            out.append(f"{str(name)!r} has changed since the run read it (SHA-256 {str(digest)[:12]}..., now "
                       f"{now[:12]}...)")
    return out


def _changed_inputs(directory: Path, inputs: dict[str, str] | None) -> str:
    """``'FILE' has changed since ...`` for the files the spec reads whose content differs from what
    ``DIR/spec.resolved.yaml`` records, else ''."""
    try:
        recorded = read_resolved(directory).get("inputs")
    except ResultsError:
        return ""
    if not isinstance(recorded, dict) or not inputs:
        return ""
    changed = [f for f, d in inputs.items() if f in recorded and recorded[f] != d]
    if not changed:
        return ""
    return ", ".join(repr(f) for f in changed) + (" has" if len(changed) == 1 else " have") + \
        " changed since these results were computed"


def check_out_directory(directory: Path, digest: str, inputs: dict[str, str] | None = None) -> None:
    """Refuse a folder ``sensorsched run`` must not write into: a file; a folder that is not empty and holds
    no results of this package (nothing there is ever replaced); a results folder of another spec, by its
    store or, when the store was deleted, by its ``spec.resolved.yaml``. An empty or new folder is fine."""
    d = directory
    if d.exists() and not d.is_dir():
        raise ResultsError(f"{d}: is a file, not a folder; choose another --out folder")
    if not d.exists():
        return
    try:
        entries = sorted(p.name for p in d.iterdir() if not _STALE.match(p.name))
    except OSError as e:
        raise ResultsError(f"{d}: cannot read the folder ({e.strerror or e})") from None
    if not entries:
        return
    db = d / "store.sqlite"
    ours_db, db_digest = _store_digest(db) if db.is_file() else (False, None)
    ours_spec, spec_digest = _resolved_digest(d)
    if not (ours_db or ours_spec) and set(entries) <= _STORE_FILES and _empty_store(db):
        return  # a run stopped before it set its store up: nothing to lose, it starts again
    if not (ours_db or ours_spec):
        others = [e for e in entries if e not in _STORE_FILES] if db.exists() else entries
        shown = ", ".join(others[:3]) + (f" and {len(others) - 3} more" if len(others) > 3 else "")
        what = ("a store.sqlite that is not a results store" + (", and " if others else "")) if db.exists() else ""
        raise ResultsError(f"{d}: is not empty and is not a sensorsched results folder (it holds {what}{shown}); "
                           "choose an empty or new --out folder")
    if not db.exists() and spec_digest is not None and spec_digest != digest:
        changed = _changed_inputs(d, inputs)
        why = changed or f"spec.resolved.yaml records digest {spec_digest}, this spec {digest}"
        raise ResultsError(f"{d}: holds results of a different spec ({why}; its store.sqlite is gone); choose "
                           "another --out directory or "
                           "delete it")
    strangers = [e for e in entries if e not in _OWN]
    if strangers and not ours_db:
        raise ResultsError(f"{d}: holds files a results folder does not ({', '.join(strangers[:3])}); choose an "
                           "empty or new --out folder")


class ResultStore:
    """SQLite store of finished trials in ``DIR/store.sqlite``, keyed by (sweep index, trial).

    Opening it checks the folder first (:func:`check_out_directory`) and removes the temporaries of
    interrupted exports; the store records :data:`MARKER` and the spec's digest in its ``meta`` table."""

    def __init__(self, directory: str | os.PathLike[str], digest: str, spec_name: str = "",
                 inputs: dict[str, str] | None = None):
        self.dir = Path(directory)
        check_out_directory(self.dir, digest, inputs)
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise ResultsError(f"{self.dir}: cannot create the results folder ({e.strerror or e})") from None
        clean_temporaries(self.dir)
        self.path = self.dir / "store.sqlite"
        try:
            self.db = store.Database(self.path)
            stored = self.db.meta("digest")
        except store.DatabaseError as e:
            raise ResultsError(store.problem(self.path, e)) from None
        if stored is None:
            with self._writing("set up"):
                self.db.set_meta([("digest", digest), ("name", spec_name), ("kind", MARKER)])
        elif stored != digest:
            changed = _changed_inputs(self.dir, inputs)
            raise ResultsError(
                f"{self.dir}: holds results of a different spec "
                + (f"({changed})" if changed else f"(digest {stored}, this spec {digest})")
                + "; choose another --out directory or delete it"
            )
        self.digest = digest

    def done(self) -> set[tuple[int, int]]:
        """Every stored (sweep index, trial); :meth:`missing` plans a large run without holding them."""
        try:
            return self.db.keys()
        except store.DatabaseError as e:
            raise ResultsError(store.problem(self.path, e, "read the stored trials")) from None

    def count(self, points: int | None = None, trials: int | None = None) -> int:
        """How many trials are stored with sweep index < ``points`` and trial < ``trials`` (None: any)."""
        return self.db.count(points, trials)

    def missing(self, points: int, trials: int, only: int | None = None) -> Iterator[tuple[int, int]]:
        """The (sweep index, trial) pairs below ``points`` x ``trials`` that are not stored, in order,
        read from the store a window of trials at a time (memory does not grow with the trial count);
        ``only``: those of that sweep index."""
        for s in range(points) if only is None else (only,):
            for lo in range(0, trials, _WINDOW):
                hi = min(trials, lo + _WINDOW)
                have = self.db.trials_of(s, lo, hi)
                for t in range(lo, hi):
                    if t not in have:
                        yield s, t

    def add_encoded(self, items: Sequence[tuple[int, int, str, str | bytes]]) -> None:
        """Commit finished trials, already encoded, in one transaction (all of them are stored, or none): (sweep
        index, trial, rows JSON, record), the record packed by :func:`sensorsched.record.pack` (or its JSON text;
        empty: the trial has no record)."""
        with self._writing("store finished trials"):
            self.db.put(items)

    def iter_trials(self, points: int | None = None,
                    trials: int | None = None) -> Iterator[tuple[int, int, str, str | bytes]]:
        """(sweep index, trial, rows JSON, stored record) in (sweep index, trial) order, streamed (a cursor:
        nothing is left to clean up when its reader stops early)."""
        return self.db.trials(points, trials)

    def _remove_damaged(self, damaged: list[tuple[int, int, str]]) -> None:
        """Remove stored trials that do not read back and raise :class:`DamagedTrials` (nothing exported)."""
        with self._writing("remove the damaged trials"):
            self.db.delete((s, t) for s, t, _ in damaged)
        s, t, why = damaged[0]
        raise DamagedTrials(f"{self.path}: {len(damaged)} stored trial(s) are damaged (first: sweep point {s} trial "
                            f"{t}, {why}); they are removed from the store and nothing was exported: results.csv and "
                            "trials.jsonl are left as they were; run the same command again to compute them anew",
                            [(s, t) for s, t, _ in damaged])

    @contextlib.contextmanager
    def _writing(self, what: str) -> Iterator[None]:
        """One transaction; a file-system or database error (full, read-only, damaged) is one line, and
        every trial committed before stays stored."""
        try:
            with self.db.transaction():
                yield
        except store.DatabaseError as e:
            raise ResultsError(f"{store.problem(self.path, e, what)}; the trials stored before are kept: fix "
                               "that and run the same command again to resume") from None

    def close(self) -> None:
        self.db.close()

    def export(self, columns: Sequence[str] | None = None, *, points: int | None = None,
               trials: int | None = None, records: str = "jsonl", collect: bool = True,
               observe: Callable[[dict[str, Any]], None] | None = None) -> Exported:
        """Write results.csv and the records (``records``: trials.jsonl, trials.jsonl.gz or only the store)
        atomically, streaming from the store in two passes (the columns, then the files).

        ``points`` and ``trials``: export the sweep points below ``points`` and the trials below
        ``trials`` (default all stored); a run of fewer trials than the store holds exports only its own.
        Every trial is read back before it is written: a damaged one is removed from the store and
        nothing is written (:class:`DamagedTrials`), and a file-system error is one line; the previous
        files stay as they were either way.
        ``collect``: also return the rows and the records' texts (small runs; a large one reads them from
        the directory instead); ``observe`` is called with every row. The other form of the records,
        left by an earlier export, is removed.
        """
        if records not in RECORDS:
            raise ResultsError(f"records: unknown form {records!r} ({', '.join(RECORDS)})")
        cols = list(columns) if columns else _columns(r for _, _, r, _ in self.iter_trials(points, trials))
        out = Exported(row_list=[] if collect else None, texts=[] if collect else None)
        name = RECORD_FILES.get(records)
        damaged: list[tuple[int, int, str]] = []
        try:
            with contextlib.ExitStack() as stack:
                csv_file = stack.enter_context(_atomic(self.dir / "results.csv"))
                rec_file = stack.enter_context(_atomic(self.dir / name, "wb")) if name else None
                w = csv.writer(csv_file, lineterminator="\n")
                w.writerow(cols)
                for s, t, r, rec in self.iter_trials(points, trials):
                    # every trial is read back before it is written; after a damaged one nothing more is
                    # written, but the others are still read, to name every damaged one
                    text = None
                    try:
                        rows = json.loads(r)
                        if not isinstance(rows, list):
                            raise ValueError("its rows are not a list")
                        if rec and (out.texts is not None or records == "jsonl"):
                            text = unpack(rec)
                            if not isinstance(orjson.loads(text), dict):
                                raise ValueError("its record is not a JSON object")
                    except (ValueError, TypeError, OSError, EOFError, zlib.error) as e:
                        damaged.append((s, t, f"not valid JSON: {e}"))
                        continue
                    if damaged:
                        continue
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
                    if out.texts is not None:
                        out.texts.append(text)  # type: ignore[arg-type]
                    if rec_file is not None:
                        # the stored text is the record's JSON as committed: written as it is, not encoded again
                        rec_file.write((f"{text}\n").encode() if records == "jsonl" else
                                       rec if isinstance(rec, bytes) else pack(rec))
                if damaged:
                    raise _Damaged
        except _Damaged:
            self._remove_damaged(damaged)
        except store.DatabaseError as e:
            raise ResultsError(store.problem(self.path, e, "read the stored trials")) from None
        out.files = [self.dir / "results.csv"] + ([self.dir / name] if name else [])
        for form, other in RECORD_FILES.items():
            if form != records:
                with contextlib.suppress(FileNotFoundError):
                    (self.dir / other).unlink()
        with self._writing("note what the export holds"):  # for readers of records kept only here
            self.db.set_meta([("export_points", "" if points is None else str(points)),
                              ("export_trials", "" if trials is None else str(trials)),
                              ("export_records", records)])
        return out


def _columns(rows_texts: Iterable[str]) -> list[str]:
    """:func:`all_columns` of the rows of every trial, read one trial at a time (a damaged trial's rows are
    passed over: the export names it)."""
    return all_columns(r for text in rows_texts for r in _rows_or_none(text))


def _rows_or_none(text: str) -> list[dict[str, Any]]:
    try:
        rows = json.loads(text)
    except (ValueError, TypeError):
        return []
    return rows if isinstance(rows, list) else []


class _Damaged(Exception):
    """Stops an export (its files are not written) once every trial was read: some are damaged."""


class DamagedTrials(ResultsError):
    """Stored trials that do not read back (``removed``: their (sweep index, trial)); they were removed
    from the store, so that a run computes them again, and nothing was exported."""

    def __init__(self, message: str, removed: list[tuple[int, int]]):
        super().__init__(message)
        self.removed = removed


def stored_trials(directory: str | os.PathLike[str]) -> int:
    """How many finished trials ``DIR/store.sqlite`` holds, read-only (safe while a run writes); 0 when none."""
    db = Path(directory) / "store.sqlite"
    if not db.exists():
        return 0
    try:
        return store.trial_count(db)
    except store.Error:
        return 0


def all_columns(rows: Iterable[dict[str, Any]]) -> list[str]:
    """:data:`COLUMNS`, then every other key of ``rows`` in the order it first appears."""
    extra = dict.fromkeys(k for r in rows for k in r if k not in COLUMNS)
    return COLUMNS + list(extra)


def rows_to_csv(rows: list[dict[str, Any]], columns: Sequence[str] | None = None) -> str:
    cols = list(columns) if columns else all_columns(rows)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([format_cell(r.get(c)) for c in cols])
    return buf.getvalue()


#: rows per Parquet row group (and per batch held in memory while writing)
PARQUET_BATCH = 65_536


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
    kinds: dict[str, set[type]] = {}
    for text in store.stored_rows(db):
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
            for text in store.stored_rows(db):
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
    if column in FLOAT_COLUMNS:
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


def iter_results_csv(path: str | os.PathLike[str]) -> Iterator[dict[str, Any]]:
    """The rows of results.csv one at a time, streamed: ``trial`` an int, the number columns of
    :data:`COLUMNS` floats (``inf`` included), empty cells None; the columns a plugin adds stay text.

    A file that is not such a table (not UTF-8, a header without the columns of :data:`COLUMNS`, a row of
    another number of cells than the header, a cell of a number column that is not one: a damaged or
    truncated file) is a :class:`ResultsError` naming the line."""
    p = Path(path)
    try:
        with open(p, newline="", encoding="utf-8") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            lacking = [c for c in COLUMNS if c not in (header or [])]
            if header is None or lacking:
                raise ResultsError(f"{p}: is not a results table (its header lacks {', '.join(lacking)}); a "
                                   "damaged file? `sensorsched run` with the same spec and --out writes it again")
            for cells in reader:
                n = reader.line_num
                if len(cells) != len(header):
                    raise ResultsError(f"{p}:{n}: has {len(cells)} cells for the header's {len(header)} (a damaged "
                                       "or truncated file?)")
                try:
                    row = row_from_cells(header, cells)
                except ValueError as e:
                    raise ResultsError(f"{p}:{n}: {e} (a damaged file?)") from None
                yield row
    except UnicodeDecodeError as e:
        raise ResultsError(f"{p}: not UTF-8 text ({e.reason} at byte {e.start}): a damaged file?") from None


def read_results_csv(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Read results.csv back (:func:`iter_results_csv`), and the columns a plugin adds as booleans or
    numbers where every cell of the column is one."""
    out = list(iter_results_csv(path))
    for col in (c for c in (out[0] if out else {}) if c not in COLUMNS and c not in TEXT_COLUMNS):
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



