"""Run a spec: expand the sweep, run trials through an executor, store and export results.

Executors: ``serial`` (this process), ``processes`` (a local pool sized to the cores; the default) and
``dask`` (a ``dask.distributed`` client at ``dask_address``, or a LocalCluster). Each trial derives its
own seed, so results do not depend on the executor or on the order in which trials finish.
"""

from __future__ import annotations

import atexit
import datetime as _dt
import itertools
import json
import logging
import os
import sys
import time
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import SensorschedError
from ..record import TrialRecord
from .eta import duration
from .executors import WorkerDied, WorkerPool
from .experiment_model import Experiment
from .interrupt import Interrupted, signal_name, stop_on_signals
from .limits import check_workers
from .registry import get_registry
from .resolve import resolve
from .results import DamagedTrials, Exported, ResultStore
from .rundir import RunDirectory
from .spec import Spec, load_spec
from .trial import Failure, TrialFailure, TrialOutput, bound_notes, experiment_payload, run_chunk

__all__ = ["run", "Results", "run_file", "default_out", "ERRORS_LOG", "Interrupted", "stop_on_signals"]

log = logging.getLogger("sensorsched")
#: the file of a run directory that keeps the tracebacks of plugin errors
ERRORS_LOG = "errors.log"


class Results:
    """Rows of results.csv and records of trials.jsonl of a finished run, with the directory they live in.

    ``record_texts`` are the lines of trials.jsonl; ``records`` decodes them on first use. In a notebook a
    Results shows its summary table; :meth:`to_pandas` gives the rows as a DataFrame with a numeric
    column per swept key; :meth:`report` writes the report. :meth:`load` reads a results directory.

    A *lazy* Results (what :func:`run` returns for a large sweep, or with ``lazy=True``) holds no rows:
    ``rows``, ``record_texts`` and ``records`` read the directory on first use, and :meth:`iter_rows` and
    :meth:`iter_records` stream it; ``n_rows``, ``n_records`` and ``n_failures`` are known without reading.
    """

    def __init__(self, spec: Spec, rows: list[dict[str, Any]] | None = None, record_texts: list[str] | None = None,
                 directory: Path | None = None, warnings: list[str] | None = None, *,
                 counts: tuple[int, int, int] | None = None, experiment: Experiment | None = None) -> None:
        if (rows is None or record_texts is None) and directory is None:
            raise SensorschedError("a lazy Results needs its directory")
        self.spec = spec
        self._rows = rows
        self._texts = record_texts
        self.directory = directory
        self.warnings = list(warnings or [])
        self._counts = counts
        self._records: list[TrialRecord] | None = None
        self._experiment = experiment
        self._dir: RunDirectory | None = None

    @property
    def lazy(self) -> bool:
        """Whether the rows are read from the directory on use rather than held."""
        return self._rows is None

    @property
    def rows(self) -> list[dict[str, Any]]:
        """The rows of results.csv (read from the directory on first use when lazy)."""
        if self._rows is None:
            self._rows = self._run().rows
        return self._rows

    @property
    def record_texts(self) -> list[str]:
        """The records' JSON texts (read from the directory on first use when lazy)."""
        if self._texts is None:
            self._texts = [t for _, t in self._run().record_texts()]
        return self._texts

    def iter_rows(self) -> Iterator[dict[str, Any]]:
        """The rows one at a time (from the directory when lazy, as :func:`iter_results_csv` types them;
        columns a plugin adds stay text)."""
        if self._rows is not None:
            yield from self._rows
            return
        yield from self._run().iter_rows()

    def iter_records(self) -> Iterator[TrialRecord]:
        """The records one at a time (streamed from the directory when lazy)."""
        if self._records is not None:
            yield from self._records
            return
        yield from self._run().iter_records()

    def _run(self) -> RunDirectory:
        """The results folder, holding what this Results holds (:meth:`run_directory`)."""
        if self._dir is None:
            self._dir = RunDirectory.held(self.directory or Path(), spec=self.spec, experiment=self._experiment,
                                          rows=self._rows, texts=self._texts, records=self._records)
        return self._dir

    def run_directory(self) -> RunDirectory:
        """The results folder as a :class:`~.rundir.RunDirectory` that holds what this Results holds: the
        spec, the experiment when it ran here, the rows and the records (the report of ``run --report``
        parses and builds nothing again)."""
        if self.directory is None:
            raise SensorschedError("this Results has no directory")
        return self._run()

    @property
    def n_rows(self) -> int:
        return self._counts[0] if self._counts and self._rows is None else len(self.rows)

    @property
    def n_records(self) -> int:
        return self._counts[1] if self._counts and self._texts is None else len(self.record_texts)

    @property
    def n_failures(self) -> int:
        return self._counts[2] if self._counts and self._rows is None else len(self.failures)

    @classmethod
    def load(cls, directory: str | os.PathLike[str]) -> Results:
        """The results of a directory written by ``sensorsched run`` (results.csv, the records and the
        resolved spec), read through :class:`~.rundir.RunDirectory`."""
        d = RunDirectory.open(directory)
        return cls(d.require_spec(), d.rows, [t for _, t in d.record_texts()], d.path)

    @property
    def records(self) -> list[TrialRecord]:
        """The trials.jsonl records, one per trial, in (sweep point, trial) order."""
        if self._records is None:
            self._records = self._run().records
        return self._records

    @property
    def failures(self) -> list[dict[str, Any]]:
        """The failure rows (a schedule that could not be planned or evaluated; ``error`` holds why)."""
        return [r for r in self.rows if r.get("error")]

    def sweep_values(self) -> dict[str, dict[str, Any]]:
        """The value of every swept key at each sweep point, by the sweep label of the ``sweep`` column."""
        from .spec import sweep_values

        return sweep_values(self.spec)

    def to_pandas(self) -> Any:
        """The results table as a pandas DataFrame: one row per result, the columns of results.csv, and
        after ``sweep`` one column per swept key holding its value (numeric where the values are numbers),
        named by the key (``vehicle.v_max``)."""
        import pandas as pd

        from .results import all_columns

        df = pd.DataFrame(self.rows, columns=all_columns(self.rows))
        values = self.sweep_values()
        at = 1
        for key in self.spec.sweep:
            name = key if key not in df.columns else f"sweep.{key}"
            col = df["sweep"].map(lambda label, k=key: values.get(label, {}).get(k))
            if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values_of(values, key)):
                col = pd.to_numeric(col)
            df.insert(at, name, col)
            at += 1
        for c in ("value", "bound", "cycle_time", "initial_position"):
            df[c] = pd.to_numeric(df[c])
        return df

    def summary_rows(self) -> list[dict[str, Any]]:
        """The summary table (:func:`sensorsched._internal.report.summarise`) as a list of rows."""
        from .report import summarise

        return summarise(self.rows)

    def summary(self) -> str:
        """A plain-text summary table (see :mod:`sensorsched.report`)."""
        from .report import normalise, summary_text
        from .report.gaps import add_gaps, compare_with_constant, constant_note

        rows = [dict(r) for r in self.rows]
        refs = normalise(rows, lambda: self.records, None)
        add_gaps(rows, lambda: self.records)  # the lower bound and the gap to it, recomputed from the records
        # constant speed from the run's own full-speed schedules; `sensorsched report` also flies it on the fly
        counts = compare_with_constant(rows, lambda: self.records, on_the_fly=False)
        return summary_text(rows, refs, notes=[constant_note(rows, counts)])

    def report(self, *, normalise_by: str | None = None) -> Path:
        """Write the report into ``DIRECTORY/report`` and return the path of its ``index.html``."""
        if self.directory is None:
            raise SensorschedError("this Results has no directory to write a report into")
        from .report import write_report

        return Path(write_report(self.run_directory(), normalise_by=normalise_by)["directory"]) / "index.html"

    def __repr__(self) -> str:
        fails = self.n_failures
        return (f"<Results {self.spec.name!r}: {self.n_rows} rows, {self.n_records} trial record(s)"
                + (f", {fails} failure(s)" if fails else "") + f", in {self.directory}>")

    def _repr_html_(self) -> str:
        import html as _html

        from .report.html import _table
        from .report.tables import value_columns

        head = _html.escape(repr(self))
        return f"<p>{head}</p>" + _table("summary", self.summary_rows(), value_columns(self.rows))


def values_of(values: dict[str, dict[str, Any]], key: str) -> list[Any]:
    return [v.get(key) for v in values.values()]


#: below this many trials to run, the ``processes`` executor runs them in this process instead
SERIAL_BELOW = 8
#: above this many trials, :func:`run` returns a lazy :class:`Results` (rows read from the directory on use)
LAZY_ABOVE = 20_000
#: sweep points whose first trial runs first, for the estimate of the run's time
MAX_PROBES = 64
#: environment variable that forces the start method of the worker processes (fork, forkserver, spawn)
START_METHOD_ENV = "SENSORSCHED_START_METHOD"
_POOL: WorkerPool | None = None


def start_method() -> str:
    """How worker processes start: ``fork`` where that is safe, else ``forkserver``, else ``spawn``.

    A spawned worker imports numpy, scipy, pydantic and the plugins anew (about 0.5 s of CPU each), a
    forked one inherits them at once. Forking is safe when this process runs no other Python thread
    (no lock another thread holds is copied) and the platform forks by default: Linux before Python
    3.12 (later versions warn on forking a process with native threads, such as BLAS's). Otherwise
    the forkserver (a clean process that has imported the worker modules once) forks the workers,
    and where there is none they are spawned. ``SENSORSCHED_START_METHOD`` overrides the choice.
    """
    import multiprocessing as mp
    import threading

    available = mp.get_all_start_methods()
    forced = os.environ.get(START_METHOD_ENV)
    if forced:
        if forced not in available:
            raise SensorschedError(f"{START_METHOD_ENV}: unknown start method {forced!r} on this platform "
                                   f"({', '.join(available)})")
        return forced
    if (sys.platform.startswith("linux") and sys.version_info < (3, 12) and "fork" in available
            and threading.active_count() == 1):
        return "fork"
    return "forkserver" if "forkserver" in available else "spawn"


def _shared_pool(workers: int) -> WorkerPool:
    """A pool of worker processes kept for the life of this process, so that consecutive runs (a notebook,
    the benchmarks) do not pay for starting workers each time; workers start by :func:`start_method`."""
    global _POOL
    if _POOL is not None and _POOL.size != workers:
        _drop_pool()
    if _POOL is None:
        import multiprocessing as mp

        ctx = mp.get_context(start_method())
        if ctx.get_start_method() == "forkserver":
            ctx.set_forkserver_preload(["sensorsched._internal.worker"])
        _POOL = WorkerPool(workers, ctx)
    return _POOL


def pool_start_method() -> str | None:
    """How the workers of the shared pool were started (None: no pool)."""
    return None if _POOL is None else _POOL.start_method


def _drop_pool(cancel: bool = False) -> None:
    """Stop the shared pool's workers (``cancel``: kill them at once, their chunks are dropped)."""
    global _POOL
    if _POOL is not None:
        pool, _POOL = _POOL, None
        pool.close(kill=cancel)


atexit.register(_drop_pool)


def _chunk_size(todo: int, workers: int) -> int:
    # a few chunks per worker keeps scheduling overhead small and the load balanced
    return max(1, min(64, todo // (workers * 4) or 1))


def _chunks(tasks: Iterable[tuple[int, int]], size: int) -> Iterator[list[tuple[int, int]]]:
    chunk: list[tuple[int, int]] = []
    for task in tasks:
        chunk.append(task)
        if len(chunk) == size:
            yield chunk
            chunk = []
    if chunk:
        yield chunk


class _Estimate:
    """Says how long a run will take when that is a minute or more, before the bulk of its trials starts:
    the first missing trial of every sweep point runs first (:func:`_tasks`), and once those ``probes`` are
    done their mean time, times the trials left, over the workers, is the estimate (one trial of each
    point: the points of a sweep differ most in cost). Trials of one point can differ several-fold too, so
    once a tenth of the trials (and twice the probes) are done the pace so far is checked against it, and
    a second line revises it when the end it gives is more than half as far again, or nearer by a third.
    ``quiet``: a progress bar shows it already."""

    def __init__(self, todo: int, workers: int, probes: list[tuple[int, int]], *, quiet: bool):
        self.todo, self.workers, self.quiet = todo, workers, quiet
        self.waiting = set(probes)
        self.seconds: list[float] = []
        self.finished, self.said = 0, quiet or not probes
        self.start = time.monotonic()
        self.end: float | None = None  # when the first estimate says the run ends (monotonic s)
        self.revised = quiet or not probes

    def done(self, chunk: list[tuple[int, int, Any]]) -> None:
        """Count the trials of a finished chunk: (sweep index, trial, output) of each."""
        self.finished += len(chunk)
        for s, t, output in chunk:
            if (s, t) in self.waiting:
                self.waiting.discard((s, t))
                self.seconds.append(float(getattr(output, "seconds", 0.0)))
        if self.waiting:
            return
        now = time.monotonic()
        if not self.said:
            self.said = True
            per_trial = sum(self.seconds) / len(self.seconds)
            left = (self.todo - self.finished) * per_trial / self.workers
            self.end = now + left
            if left >= 60.0:
                n = len(self.seconds)
                log.warning("estimate: about %s more for the %d trials left (%.3g s per trial from the first trial "
                            "of each of %d sweep point%s, %d worker%s)", duration(left), self.todo - self.finished,
                            per_trial, n, "" if n == 1 else "s", self.workers, "" if self.workers == 1 else "s")
            return
        if self.revised or self.end is None or self.finished < max(2 * len(self.seconds), self.todo // 10):
            return
        self.revised = True
        pace = (now - self.start) / self.finished
        left = (self.todo - self.finished) * pace
        said_left = self.end - now
        if left >= 60.0 and (left > 1.5 * max(said_left, 0.0) or left < 2.0 / 3.0 * said_left):
            log.warning("estimate: revised: about %s more for the %d trials left (%.3g s per trial so far, %d "
                        "worker%s)", duration(left), self.todo - self.finished, pace * self.workers, self.workers,
                        "" if self.workers == 1 else "s")


def _tasks(store: ResultStore, n_points: int, n_trials: int, size: int) -> tuple[list[tuple[int, int]],
                                                                                 Iterator[list[tuple[int, int]]]]:
    """The missing trials in chunks of ``size``, the first missing trial of each sweep point first, each a
    chunk of its own (the probes of :class:`_Estimate`); the probes are returned too."""
    probes = [first for s in range(min(n_points, MAX_PROBES))
              if (first := next(store.missing(n_points, n_trials, only=s), None)) is not None]
    taken = set(probes)
    rest = (task for task in store.missing(n_points, n_trials) if task not in taken)
    return probes, itertools.chain(([p] for p in probes), _chunks(rest, size))


class _Steps:
    """The progress bar's share of a chunk run in this process: it moves as the chunk reports trials
    done (:data:`sensorsched._internal.trial.progress`) and takes them back when the chunk's finished
    trials are counted."""

    def __init__(self, bar: Any):
        self.bar, self.credit = bar, 0.0

    def __call__(self, trials: float) -> None:
        self.credit += trials
        self.bar.update(trials)

    def settle(self) -> None:
        if self.credit:
            self.bar.update(-self.credit)
        self.credit = 0.0


def _local(experiment: Experiment, chunk: list[tuple[int, int]], steps: _Steps | None) -> list:
    """One chunk in this process, its progress on the bar as it goes."""
    from . import trial

    trial.progress = steps
    try:
        return run_chunk(experiment, chunk)
    finally:
        trial.progress = None
        if steps is not None:
            steps.settle()


def _serial(experiment: Experiment, chunks: Iterator[list[tuple[int, int]]],
            steps: _Steps | None = None) -> Iterator[list]:
    for c in chunks:
        yield _local(experiment, c, steps)


def _progress(total: int, initial: int, enabled: bool | None) -> Any:
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled or total == 0:
        return None
    from tqdm import tqdm

    class _Bar(tqdm):  # type: ignore[misc,type-arg]
        monitor_interval = 0  # no monitor thread: worker processes can then be forked safely

    return _Bar(total=total, initial=initial, unit="trial", dynamic_ncols=True, file=sys.stderr)


def default_out(name: str, root: str | os.PathLike[str] = "runs") -> Path:
    """The default results directory of a run: ``runs/NAME/TIMESTAMP`` (UTC, to the second; a suffix
    ``-2``, ``-3``, ... when that directory exists already)."""
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%d-%H%M%S")
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "experiment"
    base = Path(root) / safe / stamp
    out, k = base, 1
    while out.exists():
        k += 1
        out = base.with_name(f"{stamp}-{k}")
    return out


def _names_itself(label: str, trial: int, message: str) -> bool:
    """Whether ``message`` is a plugin failure's, which names its sweep and trial itself."""
    return message.startswith("plugin ") and f" for sweep {label!r} trial {trial}" in message


def _at(source: str, label: str, trial: int, message: str) -> str:
    """``SOURCE: sweep S trial T: message`` (``SOURCE: message`` when the message names them)."""
    if _names_itself(label, trial, message):
        return f"{source}: {message}"
    return f"{source}: sweep {label!r} trial {trial}: {message}"


def _failure_line(source: str, label: str, trial: int, f: Failure) -> str:
    """``SOURCE: sweep S trial T scheduler ... evaluator ...: message`` of a schedule's failure."""
    if _names_itself(label, trial, f.message):
        return f"{source}: {f.message}"
    who = f" scheduler {f.scheduler!r}" if f.scheduler else ""
    planned = f" (planned for {f.plan_objective})" if f.plan_objective else ""
    ev = f" evaluator {f.evaluator!r}" if f.evaluator else ""
    return f"{source}: sweep {label!r} trial {trial}{who}{planned}{ev}: {f.message}"


def _log_failures(directory: Path, lines: list[tuple[str, Failure]]) -> None:
    """Append the failures (with the tracebacks of plugin errors) to ``DIR/errors.log``."""
    with open(directory / ERRORS_LOG, "a", encoding="utf-8") as fh:
        for line, f in lines:
            fh.write(f"{_dt.datetime.now(_dt.UTC).isoformat(timespec='seconds')} {f.stage} failure: {line}\n")
            if f.traceback:
                fh.write(f.traceback.rstrip("\n") + "\n")
            fh.write("\n")


def run(
    spec: Spec | Experiment,
    *,
    out: str | os.PathLike[str] | None = None,
    executor: str | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    source: str | None = None,
    on_trial: Callable[[str, int, list[dict[str, Any]]], None] | None = None,
    dask_address: str | None = None,
    records: str = "jsonl",
    parquet: bool = False,
    lazy: bool | None = None,
) -> Results:
    """Run every trial of every sweep point of ``spec`` (a Spec, resolved here, or an Experiment) and
    export the results.

    ``out`` is the results directory (default :func:`default_out`: ``runs/NAME/TIMESTAMP``). A directory
    that holds results of the same spec is resumed: only the missing trials run, and a spec with more
    trials than the directory holds adds them (trial t does not depend on the trial count). A schedule
    that cannot be planned or evaluated becomes a failure row (``on_error: record``, logged on the
    ``sensorsched`` logger and in ``DIR/errors.log``) or stops the run (``on_error: stop``).

    ``executor``, ``workers`` and ``dask_address`` override the spec's. ``records``: ``jsonl`` writes
    trials.jsonl, ``gz`` trials.jsonl.gz, ``store`` keeps the records only in store.sqlite (every reader
    takes any of them). ``parquet`` also writes results.parquet. ``lazy``: return a :class:`Results`
    that reads the directory on use instead of holding every row (default: above :data:`LAZY_ABOVE`
    trials). SIGINT or SIGTERM stop the run within moments (workers are stopped, not waited for) with
    :class:`Interrupted`; the finished trials are stored and the same call resumes.
    Returns the exported :class:`Results`.
    """
    with stop_on_signals():
        return _run(spec, out=out, executor=executor, workers=workers, progress=progress, source=source,
                    on_trial=on_trial, dask_address=dask_address, records=records, parquet=parquet, lazy=lazy)


def _run(spec: Spec | Experiment, *, out: str | os.PathLike[str] | None, executor: str | None,
         workers: int | None, progress: bool | None, source: str | None,
         on_trial: Callable[[str, int, list[dict[str, Any]]], None] | None, dask_address: str | None,
         records: str, parquet: bool, lazy: bool | None) -> Results:
    from .results import RECORDS

    if records not in RECORDS:
        raise SensorschedError(f"records: unknown form {records!r} ({', '.join(RECORDS)})")
    registry = get_registry()
    experiment = spec if isinstance(spec, Experiment) else resolve(spec, registry, source)
    spec = experiment.spec
    source = experiment.source
    spec_json = spec.model_dump(mode="json")
    digest = spec.store_digest()
    inputs = spec.input_digests()
    check_workers(_n_workers(workers, spec), "workers")  # before anything is written
    out = Path(out) if out is not None else default_out(spec.name)
    store = ResultStore(out, digest, spec.name, inputs=inputs)
    try:
        from .provenance import write_resolved_spec

        write_resolved_spec(Path(out), spec_json, digest, inputs)
        return _execute(experiment, store, Path(out), _Options(
            executor=executor, workers=workers, progress=progress, source=source, on_trial=on_trial,
            dask_address=dask_address, records=records, parquet=parquet, lazy=lazy, registry=registry))
    except Interrupted as e:
        raise _interrupted(e, store, experiment, Path(out)) from None
    finally:
        store.close()


def _interrupted(e: Interrupted, store: ResultStore, experiment: Experiment, out: Path) -> Interrupted:
    total = len(experiment.points) * experiment.spec.trials
    try:
        n = store.count(len(experiment.points), experiment.spec.trials)
    except Exception:  # the store cannot be read now: say so rather than a number
        n = -1
    what = f"{n} of {total} trials are stored" if n >= 0 else "the finished trials are stored"
    return Interrupted(e.signum, f"interrupted by {signal_name(e.signum)}: {what} in {out}; run the same "
                       "command again to resume (only the missing trials run)")


def _n_workers(workers: int | None, spec: Spec) -> int:
    """The worker count: given, else the spec's, else the cores."""
    return workers or spec.workers or os.cpu_count() or 1


@dataclass(frozen=True)
class _Options:
    """What :func:`run` was told beyond the experiment and its directory (``source`` names the spec in
    messages)."""

    executor: str | None
    workers: int | None
    progress: bool | None
    source: str
    on_trial: Callable[[str, int, list[dict[str, Any]]], None] | None
    dask_address: str | None
    records: str
    parquet: bool
    lazy: bool | None
    registry: Any


#: a finished trial as stored: (sweep index, trial, rows JSON, record)
_Encoded = tuple[int, int, str, str | bytes]
#: a failure of a schedule: its line (``SOURCE: sweep S trial T ...: message``) and the failure
_Failed = tuple[str, Failure]


def _execute(experiment: Experiment, store: ResultStore, out: Path, opts: _Options) -> Results:
    """Run the trials the store is missing and export the results; trials the export finds damaged are
    removed from the store, computed again once, then exported."""
    spec = experiment.spec
    lazy = len(experiment.points) * spec.trials > LAZY_ABOVE if opts.lazy is None else opts.lazy
    _run_trials(experiment, store, out, opts)
    try:
        exported, texts = _export(experiment, store, opts.records, lazy)
    except DamagedTrials as e:
        log.warning("warning: %s", str(e).split("; they are removed", 1)[0] + "; they are computed again")
        _run_trials(experiment, store, out, opts)
        exported, texts = _export(experiment, store, opts.records, lazy)
    if opts.parquet:
        from .results import write_parquet

        write_parquet(out)
    for note in texts:
        warnings.warn(note, stacklevel=4)
    if lazy:
        return Results(spec, None, None, out, texts, counts=(exported.rows, exported.records, exported.failures),
                       experiment=experiment)
    return Results(spec, exported.row_list, exported.texts, out, texts, experiment=experiment)


def _executor_kind(kind: str, n_todo: int) -> str:
    """The executor that runs ``n_todo`` trials when ``kind`` is asked for."""
    if kind == "processes" and n_todo < SERIAL_BELOW:
        kind = "serial"  # starting worker processes costs more than a handful of trials
    if kind not in ("serial", "processes", "dask"):
        raise SensorschedError(f"executor: unknown executor {kind!r} (serial, processes, dask)")
    return kind


def _run_trials(experiment: Experiment, store: ResultStore, out: Path, opts: _Options) -> None:
    """Run the trials the store is missing on the executor, storing each chunk's finished trials as it
    comes; the first failure stops the run when ``on_error`` is ``stop``, as does a run in which every
    trial fails."""
    spec = experiment.spec
    n_points, n_trials = len(experiment.points), spec.trials
    total = n_points * n_trials
    stored = store.count(n_points, n_trials)
    n_todo = total - stored
    n_workers = _n_workers(opts.workers, spec)
    kind = _executor_kind(opts.executor or spec.executor, n_todo)
    probes, chunks = _tasks(store, n_points, n_trials, _chunk_size(n_todo, n_workers))
    log.info("running: %d of %d trials to run (%s%s)", n_todo, total, kind,
             f", {n_workers} workers" if kind != "serial" else "")
    bar = _progress(total, stored, opts.progress)
    outcomes = _Outcomes(experiment, opts.source, out, any_result=stored > 0)
    launch = _Launch(kind, n_workers, opts.dask_address or spec.dask_address)
    try:
        stream = launch.stream(experiment, chunks, bar, n_todo)
        observe = _observer(opts.registry, opts.on_trial, outcomes.labels)
        eta = _Estimate(n_todo, n_workers if kind != "serial" else 1, probes, quiet=bar is not None)
        for chunk in stream:
            finished, failed = outcomes.take(chunk)
            store.add_encoded(finished)  # the chunk's finished trials are kept even when one failed
            if failed:
                _log_failures(out, failed)
            observe(finished)
            if bar is not None:
                bar.update(len(finished))
            eta.done(chunk)
            outcomes.raise_stop(failed)
    except WorkerDied as e:
        n = store.count(n_points, n_trials)
        raise SensorschedError(
            f"{opts.source}: {e}; {n} of {total} trials are stored, the others are missing: run the same "
            "command again to resume them"
        ) from None
    finally:
        if bar is not None:
            bar.close()
        launch.close(failed=sys.exc_info()[0] is not None)
    outcomes.raise_none_succeeded(total)


class _Launch:
    """The executor of one pass over the missing trials: the stream of finished chunks it gives, and
    what it leaves to clean up (the shared pool of a failed run, a dask client)."""

    def __init__(self, kind: str, n_workers: int, dask_address: str | None) -> None:
        self.kind, self.n_workers, self.dask_address = kind, n_workers, dask_address
        self.pool: WorkerPool | None = None
        self.client: Any = None
        self.futures: set[Any] = set()

    def stream(self, experiment: Experiment, chunks: Iterator[list[tuple[int, int]]], bar: Any,
               n_todo: int) -> Iterator[list]:
        """Each chunk's results as it finishes; the bar moves as chunks report trials done."""
        steps = None if bar is None else _Steps(bar)
        if self.kind == "serial" or not n_todo:
            return _serial(experiment, chunks, steps)
        if self.kind == "processes":
            self.pool = _shared_pool(self.n_workers)
            return self.pool.run(experiment_payload(experiment), chunks,
                                 local=lambda c: _local(experiment, c, steps),
                                 on_step=None if bar is None else bar.update)
        from .executors import dask_client, dask_stream

        self.client = dask_client(self.dask_address, self.n_workers)
        return dask_stream(self.client, experiment_payload(experiment), chunks, 2 * self.n_workers + 2,
                           self.futures)

    def close(self, *, failed: bool) -> None:
        """Stop what the pass started: the pool's workers when the run ``failed`` (an interrupted or failed
        run leaves no workers behind), the dask client and its LocalCluster always."""
        if self.pool is not None and failed:
            _drop_pool(cancel=True)
        if self.client is not None:
            from .executors import close_dask

            close_dask(self.client, self.futures)


class _Outcomes:
    """What the trials of one pass gave, chunk by chunk: the finished trials, the failure lines (logged
    once some trial has results, so that a run in which every trial fails ends with one error) and the
    error that stops the run."""

    def __init__(self, experiment: Experiment, source: str, out: Path, *, any_result: bool) -> None:
        self.source = source
        self.labels = {p.index: p.label for p in experiment.points}
        self.stop = experiment.spec.on_error == "stop"
        self.traceback_note = f" (traceback in {out / ERRORS_LOG})"
        self.pending: list[str] = []
        self.any_result = any_result
        self.first_failure: _Failed | None = None
        self.stopping: SensorschedError | None = None

    def take(self, chunk: list[Any]) -> tuple[list[_Encoded], list[_Failed]]:
        """The chunk's finished trials and its failures; the error that stops the run is kept."""
        finished: list[_Encoded] = []
        failed: list[_Failed] = []
        self.stopping = None
        for s, t, output in chunk:
            if isinstance(output, TrialFailure):
                self._stop_at(s, t, output)
                continue
            assert isinstance(output, TrialOutput)
            lines = [(_failure_line(self.source, self.labels[s], t, f), f) for f in output.failures]
            failed += lines
            if self.stop and output.failures:
                self._stop_at(s, t, output.failures[0])
                continue
            self._tell(lines, output.values > 0)
            finished.append((s, t, output.rows_json, output.record_json))
        return finished, failed

    def _stop_at(self, s: int, t: int, what: TrialFailure | Failure) -> None:
        """The run stops at trial ``t`` of point ``s`` (the first such trial of the chunk counts)."""
        if self.stopping is None:
            err = what.error()
            self.stopping = type(err)(_at(self.source, self.labels[s], t, what.message))

    def _tell(self, lines: list[_Failed], has_results: bool) -> None:
        """Log a trial's failure lines (held back while no trial has results; tracebacks at debug)."""
        for line, f in lines:
            self.first_failure = self.first_failure or (line, f)
            self.pending.append(f"failed: {line}" + (self.traceback_note if f.traceback else ""))
        if has_results:
            self.any_result = True
        for _, f in lines:
            if f.traceback:
                log.debug("%s", f.traceback.rstrip())
        if self.any_result:
            for text in self.pending:
                log.warning("%s", text)
            self.pending.clear()

    def raise_stop(self, failed: list[_Failed]) -> None:
        """Raise the error that stops the run at the last chunk taken, if any."""
        failure = self.stopping
        if failure is None:
            return
        if any(f.traceback for _, f in failed):
            failure = type(failure)(f"{failure}{self.traceback_note}")
        raise failure

    def raise_none_succeeded(self, total: int) -> None:
        """Raise the first failure when no trial of the ``total`` gave results."""
        if self.any_result or self.first_failure is None:
            return
        line, f = self.first_failure
        err = f.error()
        raise type(err)(line if total == 1 else f"{line} (and every other of the {total} trials failed: no results)")


def _observer(registry: Any, on_trial: Callable[[str, int, list[dict[str, Any]]], None] | None,
              labels: dict[int, str]) -> Callable[[list[_Encoded]], None]:
    """Tell ``on_trial`` and the ``sensorsched_trial_done`` hook of the finished trials of a chunk (after
    they are stored); nothing is decoded when no one listens."""
    hook = registry.trial_observer(lambda text: log.warning("warning: %s", text))
    observed = on_trial is not None or bool(registry.pm.hook.sensorsched_trial_done.get_hookimpls())

    def observe(finished: list[_Encoded]) -> None:
        for s, t, rows_json, _ in finished if observed else ():
            rows = json.loads(rows_json)
            if on_trial is not None:
                on_trial(labels[s], t, rows)
            hook(sweep=labels[s], trial=t, rows=rows)

    return observe


def _export(experiment: Experiment, store: ResultStore, records: str, lazy: bool) -> tuple[Exported, list[str]]:
    """Write results.csv and the records from the store; the export and the notes on its rows (short
    steady-state windows, claimed bounds below the steady state). :class:`DamagedTrials` when some
    stored trials cannot be read (they are removed from the store)."""
    n_points, n_trials = len(experiment.points), experiment.spec.trials
    notes = _WindowNotes(experiment)
    broken: list[dict[str, Any]] = []  # rows of schedules whose claimed bound is below their steady state

    def observe(r: dict[str, Any]) -> None:
        notes(r)
        if r.get("bound_exceeded"):
            broken.append(r)

    log.info("exporting: results.csv and the records (%s) of %d trials", records, n_points * n_trials)
    exported = store.export(points=n_points, trials=n_trials, records=records, collect=not lazy, observe=observe)
    return exported, notes.notes() + bound_notes(broken)


class _WindowNotes:
    """The note on schedules whose steady-state window is shorter than two cycles, from the rows streamed
    by the export (the rows of one schedule are consecutive)."""

    def __init__(self, experiment: Experiment) -> None:
        timed = {e.name for e in experiment.points[0].evaluators if e.time_domain} if experiment.points else set()
        self.window = experiment.spec.evaluation.window if timed else None
        self.timed = timed
        self.count = 0
        self.first: tuple[str, int, str, str] | None = None
        self._last: tuple[str, int, str, str] | None = None

    def __call__(self, r: dict[str, Any]) -> None:
        w = self.window
        if w is None or r["evaluator"] not in self.timed or r["cycle_time"] is None or not w < 2 * r["cycle_time"]:
            return
        key = (r["sweep"], r["trial"], r["scheduler"], r["plan_objective"])
        if key != self._last:
            self.count += 1
            self.first = self.first or key
            self._last = key

    def notes(self) -> list[str]:
        if not self.count or self.first is None:
            return []
        sw, t, name, _ = self.first
        return [f"{self.count} schedule(s) have a steady-state window of {self.window:g} s shorter than two cycles "
                f"(first: sweep {sw!r} trial {t} {name!r}); lengthen evaluation.window"]


def run_file(path: str | Path, *, overrides: Sequence[str] = (), trials: int | None = None,
             **kw: Any) -> Results:
    """Load the spec at ``path`` (with ``KEY=VALUE`` overrides) and :func:`run` it."""
    return run(load_spec(path, overrides=overrides, trials=trials), **kw)
