"""The results store's SQL, all of it: ``DIR/store.sqlite`` with a ``meta`` table (key, value) and a ``trials``
table (sweep index, trial, rows JSON, record), the record as :func:`sensorsched.record.pack` left it.

:class:`Database` is the store open for writing (:class:`~.results.ResultStore` keeps one); the functions
below read a store read-only (safe while a run writes it). Nothing here knows what the rows or the records
hold: :mod:`.results` exports them and :mod:`sensorsched.record` reads the records. SQLite's errors pass
through as :data:`Error` (:func:`problem` says one in a line).
"""

from __future__ import annotations

import contextlib
import sqlite3
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

__all__ = ["Database", "Error", "DatabaseError", "read_only", "meta_of", "has_tables", "trial_count",
           "extent_of", "stored_rows", "stored_records", "records_form", "problem", "where"]

Error = sqlite3.Error
DatabaseError = sqlite3.DatabaseError
#: one stored trial: (sweep index, trial, rows JSON, stored record; empty when the trial has none)
Stored = tuple[int, int, str, str | bytes]


def where(points: int | None, trials: int | None) -> tuple[str, tuple[int, ...]]:
    """The WHERE clause (and its arguments) of the trials with sweep index < ``points`` and trial < ``trials``
    (None: any)."""
    conds, args = [], []
    if points is not None:
        conds.append("sweep_index < ?")
        args.append(points)
    if trials is not None:
        conds.append("trial < ?")
        args.append(trials)
    return (" WHERE " + " AND ".join(conds) if conds else ""), tuple(args)


class Database:
    """``store.sqlite`` open for writing, its tables made when missing. WAL with synchronous=NORMAL: a
    committed trial survives the process being killed at any moment (SIGINT, SIGKILL); only a power cut
    could lose the last commits, never corrupt the store."""

    def __init__(self, path: Path, timeout: float = 30) -> None:
        self.db = sqlite3.connect(path, timeout=timeout)
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=NORMAL")
        self.db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
        self.db.execute("CREATE TABLE IF NOT EXISTS trials (sweep_index INTEGER, trial INTEGER, rows TEXT, "
                        "record TEXT, PRIMARY KEY (sweep_index, trial))")
        self.db.commit()

    def meta(self, key: str) -> str | None:
        """The value of ``key`` in the meta table, None when it has none."""
        row = self.db.execute("SELECT value FROM meta WHERE key=?", (key,)).fetchone()
        return None if row is None else str(row[0])

    def set_meta(self, items: Iterable[tuple[str, str]]) -> None:
        self.db.executemany("INSERT OR REPLACE INTO meta VALUES (?, ?)", list(items))

    @contextlib.contextmanager
    def transaction(self) -> Iterator[None]:
        """One transaction: committed when the block ends, rolled back when it raises."""
        with self.db:
            yield

    def keys(self) -> set[tuple[int, int]]:
        """Every stored (sweep index, trial)."""
        return {(s, t) for s, t in self.db.execute("SELECT sweep_index, trial FROM trials")}

    def count(self, points: int | None = None, trials: int | None = None) -> int:
        clause, args = where(points, trials)
        return int(self.db.execute(f"SELECT COUNT(*) FROM trials{clause}", args).fetchone()[0])

    def trials_of(self, sweep_index: int, lo: int, hi: int) -> set[int]:
        """The stored trials lo <= t < hi of one sweep point."""
        return {t for (t,) in self.db.execute(
            "SELECT trial FROM trials WHERE sweep_index=? AND trial>=? AND trial<?", (sweep_index, lo, hi))}

    def put(self, items: Sequence[Stored]) -> None:
        """Store trials (replacing the same (sweep index, trial)); call within :meth:`transaction`."""
        self.db.executemany("INSERT OR REPLACE INTO trials VALUES (?, ?, ?, ?)", items)

    def delete(self, keys: Iterable[tuple[int, int]]) -> None:
        self.db.executemany("DELETE FROM trials WHERE sweep_index = ? AND trial = ?", list(keys))

    def trials(self, points: int | None = None, trials: int | None = None) -> Iterator[Stored]:
        """The stored trials in (sweep index, trial) order, streamed (a cursor: nothing is left to clean up
        when its reader stops early)."""
        clause, args = where(points, trials)
        return self.db.execute(
            f"SELECT sweep_index, trial, rows, record FROM trials{clause} ORDER BY sweep_index, trial", args)

    def close(self) -> None:
        self.db.close()


@contextlib.contextmanager
def read_only(db: Path, timeout: float = 30) -> Iterator[sqlite3.Connection]:
    """A read-only connection to a store (readers never block or alter a run that writes)."""
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=timeout)
    try:
        yield con
    finally:
        con.close()


def meta_of(db: Path, timeout: float = 5) -> dict[str, str]:
    """The whole meta table of a store, read-only."""
    with read_only(db, timeout) as con:
        return {str(k): str(v) for k, v in con.execute("SELECT key, value FROM meta").fetchall()}


def has_tables(db: Path, timeout: float = 5) -> bool:
    """Whether the SQLite database ``db`` holds any table."""
    with read_only(db, timeout) as con:
        return int(con.execute("SELECT count(*) FROM sqlite_master").fetchone()[0]) > 0


def trial_count(db: Path, timeout: float = 5) -> int:
    """How many trials a store holds, read-only."""
    with read_only(db, timeout) as con:
        return int(con.execute("SELECT COUNT(*) FROM trials").fetchone()[0])


def extent_of(con: sqlite3.Connection) -> tuple[int | None, int | None]:
    """The (sweep points, trials) the last export of a store held (None: every stored one)."""
    meta = dict(con.execute("SELECT key, value FROM meta WHERE key IN ('export_points', 'export_trials')"))
    return (int(meta["export_points"]) if meta.get("export_points") else None,
            int(meta["export_trials"]) if meta.get("export_trials") else None)


def stored_rows(db: Path, timeout: float = 30) -> Iterator[str]:
    """The rows JSON of every trial the last export held, in (sweep index, trial) order, streamed."""
    with read_only(db, timeout) as con:
        clause, args = where(*extent_of(con))
        for (text,) in con.execute(f"SELECT rows FROM trials{clause} ORDER BY sweep_index, trial", args):
            yield text


def stored_records(db: Path, timeout: float = 30) -> Iterator[tuple[int, int, str | bytes]]:
    """(sweep index, trial, stored record) of every trial with a record that the last export held, in
    order, streamed."""
    with read_only(db, timeout) as con:
        points, trials = extent_of(con)
        clause, args = where(points, trials)
        clause = f"{clause} AND record != ''" if clause else " WHERE record != ''"
        yield from con.execute(f"SELECT sweep_index, trial, record FROM trials{clause} ORDER BY sweep_index, trial",
                               args)


def records_form(db: Path, timeout: float = 30) -> str | None:
    """The form of the records the last export of a store wrote (``jsonl``, ``gz``, ``store``), None when
    ``db`` is no store or says nothing."""
    if not db.is_file():
        return None
    try:
        with read_only(db, timeout) as con:
            row = con.execute("SELECT value FROM meta WHERE key='export_records'").fetchone()
    except sqlite3.Error:
        return None
    return None if row is None else str(row[0])


def problem(path: Path, e: sqlite3.Error, what: str = "open") -> str:
    """One line for a database error of the store."""
    text = str(e)
    if "malformed" in text or "not a database" in text:
        return (f"{path}: is damaged ({text}); the finished tables beside it are untouched: move the folder "
                "aside and run into a new one")
    if "readonly" in text or "read-only" in text:
        return f"{path}: cannot {what}: the folder is read-only ({text})"
    if "full" in text:
        return f"{path}: cannot {what}: the disk is full ({text})"
    if "unable to open" in text:
        return f"{path}: cannot {what}: the file cannot be opened ({text}; is the folder writable?)"
    return f"{path}: cannot {what} ({text})"
