"""A results folder of ``sensorsched run``, opened once: the one reader of what a run wrote.

:meth:`RunDirectory.open` checks that the folder holds what the caller needs (results.csv, the records,
``spec.resolved.yaml``) and says in one line what is missing. Then, each read on first use and kept:
``document`` (``spec.resolved.yaml``, through :func:`~.results.read_resolved`), ``spec`` (its resolved spec,
validated once), ``experiment`` (that spec resolved once: the built components of every sweep point),
``rows`` (results.csv), ``records`` (trials.jsonl, trials.jsonl.gz or the store). ``Results.load``,
``verify``, ``report`` and ``export`` read a run directory through it and nothing else.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import ResultsError
from ..record import TrialRecord, parse_record, record_texts, records_source
from .results import changed_inputs, iter_results_csv, read_resolved, read_results_csv

if TYPE_CHECKING:
    from .experiment_model import Experiment, SweepPoint
    from .spec import Spec

__all__ = ["RunDirectory", "RESOLVED", "TABLE", "RECORDS"]

#: the files a folder may be asked to hold (``RECORDS``: trials.jsonl, trials.jsonl.gz or the store)
RESOLVED, TABLE, RECORDS = "spec.resolved.yaml", "results.csv", "trials.jsonl"


class RunDirectory:
    """A results folder written by ``sensorsched run`` (see the module docstring).

    ``RunDirectory(path)`` reads nothing; :meth:`open` checks first. Every property reads its file once.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self._texts: Sequence[str] | None = None

    @classmethod
    def held(cls, path: str | os.PathLike[str], *, spec: Spec | None = None, experiment: Experiment | None = None,
             rows: list[dict[str, Any]] | None = None, texts: Sequence[str] | None = None,
             records: list[TrialRecord] | None = None) -> RunDirectory:
        """The folder a run has just written, with what the run holds already (its spec and experiment, the
        rows, the records' texts or the records themselves): those are not read or parsed again."""
        d = cls(path)
        given = {"spec": spec, "experiment": experiment, "rows": rows, "records": records}
        d.__dict__.update({k: v for k, v in given.items() if v is not None})
        d._texts = texts
        return d

    @classmethod
    def open(cls, path: str | os.PathLike[str], needs: Sequence[str] = (TABLE, RECORDS)) -> RunDirectory:
        """The folder at ``path``, once it holds each of ``needs`` (in that order; :data:`RECORDS` stands for
        any form of the records); else a :class:`ResultsError` naming the first that is missing, and saying
        so when the run did not finish (its store is there)."""
        d = Path(path)
        if not d.is_dir():
            raise ResultsError(f"{d}: no such results directory")
        for name in needs:
            if name == RECORDS:
                try:
                    records_source(d)
                    continue
                except ResultsError:
                    pass
            if not (d / name).exists():
                if (d / "store.sqlite").exists():
                    raise ResultsError(f"{d}: has no {name}: the run did not finish; run the same sensorsched run "
                                       "command again to resume it")
                raise ResultsError(f"{d}: has no {name} (not a results directory of sensorsched run)")
        return cls(d)

    # --- spec.resolved.yaml ------------------------------------------------------------------------
    @functools.cached_property
    def document(self) -> dict[str, Any]:
        """``spec.resolved.yaml`` as the run wrote it (kind, digest, spec, inputs, provenance); {} when none."""
        return read_resolved(self.path)

    @functools.cached_property
    def spec(self) -> Spec | None:
        """The run's resolved spec, validated once; None when ``spec.resolved.yaml`` holds none."""
        raw = self.document.get("spec")
        if not isinstance(raw, dict):
            return None
        from .spec import parse_spec

        return parse_spec(raw, source=str(self.path / RESOLVED))

    def require_spec(self) -> Spec:
        """:attr:`spec`, or a :class:`ResultsError` when the folder holds no resolved spec."""
        if self.spec is None:
            raise ResultsError(f"{self.path / RESOLVED}: holds no resolved spec under 'spec'")
        return self.spec

    @functools.cached_property
    def experiment(self) -> Experiment:
        """The resolved spec resolved once: every sweep point's built components (a component whose plugin
        is not installed here raises)."""
        from .resolve import resolve

        return resolve(self.require_spec())

    def points(self) -> dict[str, SweepPoint]:
        """The experiment's sweep points by their label (the ``sweep`` column)."""
        return {p.label: p for p in self.experiment.points}

    def sweep_values(self) -> dict[str, dict[str, Any]]:
        """The value of every swept key at each sweep point, by sweep label ({} without a sweep or a spec)."""
        from .spec import sweep_values

        return sweep_values(self.spec) if self.spec is not None else {}

    def changed_inputs(self) -> list[str]:
        """The files the run read whose content has changed since, or that cannot be read: one line each."""
        return changed_inputs(self.document)

    # --- results.csv -------------------------------------------------------------------------------
    @functools.cached_property
    def rows(self) -> list[dict[str, Any]]:
        """The rows of results.csv, numbers as floats (:func:`~.results.read_results_csv`)."""
        try:
            return read_results_csv(self.path / TABLE)
        except OSError as e:
            raise ResultsError(f"{self.path}: cannot read results.csv ({e.strerror or e})") from None

    def iter_rows(self) -> Iterator[dict[str, Any]]:
        """The rows one at a time, streamed (the columns a plugin adds stay text)."""
        return iter_results_csv(self.path / TABLE)

    # --- the records -------------------------------------------------------------------------------
    def record_texts(self) -> Iterator[tuple[str, str]]:
        """(where, JSON text) of every record, streamed (:func:`sensorsched.record.record_texts`)."""
        if self._texts is not None:
            return ((f"trials.jsonl:{n}", t) for n, t in enumerate(self._texts, 1))
        return record_texts(self.path)

    def iter_records(self) -> Iterator[TrialRecord]:
        """The records one at a time, streamed; errors name the file's line (or the store's trial)."""
        for where, text in self.record_texts():
            yield parse_record(text, where)

    @functools.cached_property
    def records(self) -> list[TrialRecord]:
        """Every record, in (sweep point, trial) order."""
        return list(self.iter_records())
