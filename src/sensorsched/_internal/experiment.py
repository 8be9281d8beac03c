"""Run a spec: expand the sweep, run trials through an executor, store and export results.

Executors: ``serial`` (this process), ``processes`` (a local pool sized to the cores; the default) and
``dask`` (a ``dask.distributed`` client at ``dask_address``, or a LocalCluster). Each trial derives its
own seed, so results do not depend on the executor or on the order in which trials finish.
"""

from __future__ import annotations

import atexit
import datetime as _dt
import json
import logging
import os
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, BrokenExecutor, Executor, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

from ..errors import SensorschedError
from ..record import TrialRecord, parse_record
from .limits import check_workers
from .registry import get_registry
from .resolve import Experiment, resolve
from .results import DamagedTrials, ResultStore
from .spec import Spec, load_spec
from .trial import Failure, TrialFailure, TrialOutput, bound_notes, experiment_payload, run_chunk

__all__ = ["run", "Results", "run_file", "default_out", "ERRORS_LOG"]

log = logging.getLogger("sensorsched")
#: the file of a run directory that keeps the tracebacks of plugin errors
ERRORS_LOG = "errors.log"


@dataclass
class Results:
    """Rows of results.csv and records of trials.jsonl of a finished run, with the directory they live in.

    ``record_texts`` are the lines of trials.jsonl; ``records`` decodes them on first use. In a notebook a
    Results shows its summary table; :meth:`to_pandas` gives the rows as a DataFrame with a numeric
    column per swept key; :meth:`report` writes the report. :meth:`load` reads a results directory.
    """

    spec: Spec
    rows: list[dict[str, Any]]
    record_texts: list[str]
    directory: Path | None = None
    warnings: list[str] = field(default_factory=list)

    @classmethod
    def load(cls, directory: str | os.PathLike[str]) -> Results:
        """The results of a directory written by ``sensorsched run`` (results.csv, trials.jsonl and the
        resolved spec)."""
        import yaml

        from .report import check_run_directory
        from .results import read_results_csv

        d = check_run_directory(Path(directory))
        doc = yaml.safe_load((d / "spec.resolved.yaml").read_text()) if (d / "spec.resolved.yaml").exists() else {}
        if not isinstance(doc, dict) or not isinstance(doc.get("spec"), dict):
            raise SensorschedError(f"{d}: spec.resolved.yaml holds no resolved spec")
        from .spec import parse_spec

        spec = parse_spec(doc["spec"], source=str(d / "spec.resolved.yaml"))
        texts = [ln for ln in (d / "trials.jsonl").read_text(encoding="utf-8").splitlines() if ln.strip()]
        return cls(spec, read_results_csv(d / "results.csv"), texts, d)

    @cached_property
    def records(self) -> list[TrialRecord]:
        """The trials.jsonl records, one per trial, in (sweep point, trial) order."""
        return [parse_record(t, f"trials.jsonl:{n}") for n, t in enumerate(self.record_texts, 1)]

    @property
    def failures(self) -> list[dict[str, Any]]:
        """The failure rows (a schedule that could not be planned or evaluated; ``error`` holds why)."""
        return [r for r in self.rows if r.get("error")]

    def sweep_values(self) -> dict[str, dict[str, Any]]:
        """The value of every swept key at each sweep point, by the sweep label of the ``sweep`` column."""
        from .spec import sweep_overrides

        return {label: dict(settings) for label, settings in sweep_overrides(self.spec)} if self.spec.sweep else {}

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

        rows = [dict(r) for r in self.rows]
        return summary_text(rows, normalise(rows, self.records, None))

    def report(self, *, normalise_by: str | None = None) -> Path:
        """Write the report into ``DIRECTORY/report`` and return the path of its ``index.html``."""
        if self.directory is None:
            raise SensorschedError("this Results has no directory to write a report into")
        from .report import write_report

        return Path(write_report(self.directory, normalise_by=normalise_by)["directory"]) / "index.html"

    def __repr__(self) -> str:
        trials = len(self.record_texts)
        fails = len(self.failures)
        return (f"<Results {self.spec.name!r}: {len(self.rows)} rows, {trials} trial record(s)"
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
#: environment variable that forces the start method of the worker processes (fork, forkserver, spawn)
START_METHOD_ENV = "SENSORSCHED_START_METHOD"
_POOL: tuple[int, ProcessPoolExecutor] | None = None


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


def _shared_pool(workers: int) -> ProcessPoolExecutor:
    """A process pool kept for the life of this process, so that consecutive runs (a notebook, the
    benchmarks) do not pay for starting workers each time; workers start by :func:`start_method`."""
    global _POOL
    if _POOL is not None and _POOL[0] != workers:
        _drop_pool()
    if _POOL is None:
        import multiprocessing as mp

        ctx = mp.get_context(start_method())
        if ctx.get_start_method() == "forkserver":
            ctx.set_forkserver_preload(["sensorsched._internal.worker"])
        _POOL = (workers, ProcessPoolExecutor(max_workers=workers, mp_context=ctx))
    return _POOL[1]


def _drop_pool(cancel: bool = False) -> None:
    global _POOL
    if _POOL is not None:
        _POOL[1].shutdown(wait=not cancel, cancel_futures=cancel)
        _POOL = None


atexit.register(_drop_pool)


def _chunks(tasks: Sequence[tuple[int, int]], workers: int) -> list[list[tuple[int, int]]]:
    # a few chunks per worker keeps scheduling overhead small and the load balanced
    size = max(1, min(64, len(tasks) // (workers * 4) or 1))
    return [list(tasks[i : i + size]) for i in range(0, len(tasks), size)]


def _serial(experiment: Experiment, chunks: list[list[tuple[int, int]]]) -> Iterator[list]:
    for c in chunks:
        yield run_chunk(experiment, c)


def _pool(executor: Executor, payload: tuple[str, bytes], chunks: list[list[tuple[int, int]]],
          inflight: int) -> Iterator[list]:
    pending: set[Future] = set()
    queue = list(reversed(chunks))
    while queue or pending:
        while queue and len(pending) < inflight:
            pending.add(executor.submit(run_chunk, payload, queue.pop()))
        done, pending = wait(pending, return_when=FIRST_COMPLETED)
        for fut in done:
            yield fut.result()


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


def _at(source: str, label: str, trial: int, message: str) -> str:
    """``SOURCE: sweep S trial T: message``; a plugin failure's message names its sweep and trial itself."""
    if message.startswith("plugin ") and f" for sweep {label!r} trial {trial}" in message:
        return f"{source}: {message}"
    return f"{source}: sweep {label!r} trial {trial}: {message}"


def _failure_line(source: str, label: str, trial: int, f: Failure) -> str:
    if f.message.startswith("plugin ") and f" for sweep {label!r} trial {trial}" in f.message:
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


#: results folders whose damaged trials are being computed again (a second damage is an error)
_RETRYING: set[Path] = set()


def run(
    spec: Spec | Experiment,
    *,
    out: str | os.PathLike[str] | None = None,
    executor: str | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    source: str | None = None,
    on_trial: Callable[[str, int, list[dict[str, Any]]], None] | None = None,
) -> Results:
    """Run every trial of every sweep point of ``spec`` (a Spec, resolved here, or an Experiment) and
    export the results.

    ``out`` is the results directory (default :func:`default_out`: ``runs/NAME/TIMESTAMP``). A directory
    that holds results of the same spec is resumed: only the missing trials run, and a spec with more
    trials than the directory holds adds them (trial t does not depend on the trial count). A schedule
    that cannot be planned or evaluated becomes a failure row (``on_error: record``, logged on the
    ``sensorsched`` logger and in ``DIR/errors.log``) or stops the run (``on_error: stop``).
    Returns the exported :class:`Results`.
    """
    registry = get_registry()
    experiment = spec if isinstance(spec, Experiment) else resolve(spec, registry, source)
    spec = experiment.spec
    source = experiment.source
    spec_json = spec.model_dump(mode="json")
    digest = spec.store_digest()
    n_workers = workers or spec.workers or os.cpu_count() or 1
    check_workers(n_workers, "workers")  # before anything is written
    out = Path(out) if out is not None else default_out(spec.name)
    store = ResultStore(out, digest, spec.name)
    from .provenance import write_resolved_spec

    write_resolved_spec(Path(out), spec_json, digest)
    tasks = experiment.tasks
    done = store.done()
    todo = [t for t in tasks if t not in done]
    kind = executor or spec.executor
    if kind == "processes" and len(todo) < SERIAL_BELOW:
        kind = "serial"  # starting worker processes costs more than a handful of trials
    chunks = _chunks(todo, n_workers)
    bar = _progress(len(tasks), len(tasks) - len(todo), progress)
    labels = {p.index: p.label for p in experiment.points}
    stop = spec.on_error == "stop"
    # failure lines wait until some trial has results: a run in which every trial fails ends with one error
    pending: list[str] = []
    any_result = bool(done)
    first_failure: tuple[Failure, str] | None = None
    pool: Any = None
    client: Any = None
    try:
        if kind == "serial":
            stream: Iterator[list] = _serial(experiment, chunks)
        elif kind == "processes":
            pool = _shared_pool(n_workers)
            stream = _pool(pool, experiment_payload(experiment), chunks, inflight=2 * n_workers)
        elif kind == "dask":
            from .executors import dask_client

            client = dask_client(spec.dask_address, n_workers)
            stream = _pool(client.get_executor(), experiment_payload(experiment), chunks, inflight=4 * n_workers)
        else:
            raise SensorschedError(f"executor: unknown executor {kind!r} (serial, processes, dask)")
        hook = registry.trial_observer(lambda text: log.warning("warning: %s", text))
        observed = on_trial is not None or bool(registry.pm.hook.sensorsched_trial_done.get_hookimpls())
        for chunk in stream:
            finished = []
            failure: SensorschedError | None = None
            failed: list[tuple[str, Failure]] = []
            for s, t, output in chunk:
                if isinstance(output, TrialFailure):
                    if failure is None:
                        err = output.error()
                        failure = type(err)(_at(source, labels[s], t, output.message))
                    continue
                assert isinstance(output, TrialOutput)
                lines = [(_failure_line(source, labels[s], t, f), f) for f in output.failures]
                failed += lines
                if stop and output.failures:
                    if failure is None:
                        err = output.failures[0].error()
                        failure = type(err)(_at(source, labels[s], t, output.failures[0].message))
                    continue
                for line, f in lines:
                    first_failure = first_failure or (f, line)
                    pending.append(f"failed: {line}" + (f" (traceback in {Path(out) / ERRORS_LOG})"
                                                        if f.traceback else ""))
                if len(json.loads(output.rows_json)) > len(output.failures):
                    any_result = True
                for _, f in lines:
                    if f.traceback:
                        log.debug("%s", f.traceback.rstrip())
                if any_result:
                    for text in pending:
                        log.warning("%s", text)
                    pending.clear()
                finished.append((s, t, output.rows_json, output.record_json))
            store.add_encoded(finished)  # the chunk's finished trials are kept even when one failed
            if failed:
                _log_failures(Path(out), failed)
            for s, t, rows_json, _ in finished if observed else ():
                rows = json.loads(rows_json)
                if on_trial is not None:
                    on_trial(labels[s], t, rows)
                hook(sweep=labels[s], trial=t, rows=rows)
            if bar is not None:
                bar.update(len(finished))
            if failure is not None:
                if any(f.traceback for _, f in failed):
                    failure = type(failure)(f"{failure} (traceback in {Path(out) / ERRORS_LOG})")
                raise failure
    except BrokenExecutor as e:
        _drop_pool(cancel=True)
        n = len(store.done())
        raise SensorschedError(
            f"{source}: a worker process died ({type(e).__name__}); {n} of {len(tasks)} trials are stored, "
            "the others are missing: run the same command again to resume them"
        ) from None
    finally:
        if bar is not None:
            bar.close()
        if pool is not None and sys.exc_info()[0] is not None:
            _drop_pool(cancel=True)  # an interrupted or failed run leaves no workers behind
        if client is not None:
            client.close()
    if not any_result and first_failure is not None:
        store.close()
        f, line = first_failure
        err = f.error()
        n = len(tasks)
        raise type(err)(line if n == 1 else f"{line} (and every other of the {n} trials failed: no results)")
    try:
        rows, texts = store.export(keep=set(tasks))
    except DamagedTrials as e:  # removed from the store: computed again, once, then exported
        store.close()
        if Path(out) in _RETRYING:
            raise
        log.warning("warning: %s", str(e).split("; they are removed", 1)[0] + "; they are computed again")
        _RETRYING.add(Path(out))
        try:
            return run(experiment, out=out, executor=executor, workers=workers, progress=progress, source=source,
                       on_trial=on_trial)
        finally:
            _RETRYING.discard(Path(out))
    store.close()
    notes = _window_notes(spec, rows) + bound_notes(rows)
    for note in notes:
        warnings.warn(note, stacklevel=2)
    return Results(spec, rows, texts, Path(out), notes)


def _window_notes(spec: Spec, rows: list[dict[str, Any]]) -> list[str]:
    if "simulate" not in spec.evaluation.methods:
        return []
    w = spec.evaluation.window
    short: dict[tuple[str, int, str, str], None] = {}  # one entry per schedule, in table order
    for r in rows:
        if r["evaluator"] == "simulate" and r["cycle_time"] is not None and w < 2 * r["cycle_time"]:
            short[(r["sweep"], r["trial"], r["scheduler"], r["plan_objective"])] = None
    if not short:
        return []
    sw, t, name, _ = next(iter(short))
    return [f"{len(short)} schedule(s) have a steady-state window of {w:g} s shorter than two cycles "
            f"(first: sweep {sw!r} trial {t} {name!r}); lengthen evaluation.window"]


def run_file(path: str | Path, *, overrides: Sequence[str] = (), trials: int | None = None,
             **kw: Any) -> Results:
    """Load the spec at ``path`` (with ``KEY=VALUE`` overrides) and :func:`run` it."""
    return run(load_spec(path, overrides=overrides, trials=trials), **kw)
