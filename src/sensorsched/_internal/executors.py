"""Executors: a pool of worker processes of our own, and a dask.distributed client.

:class:`WorkerPool` runs chunks of trials in worker processes that it starts itself (forked, forkserver
or spawned; :func:`sensorsched._internal.experiment.start_method`), one pipe per worker and no thread in
this process: the parent waits on the pipes and on each process's sentinel, so it knows which chunk a
worker had when it died and runs that chunk again on a new worker. Each worker gets the pickled
experiment once per run, not with every chunk. Workers ignore SIGINT (a Ctrl-C in a terminal reaches the
whole process group; the parent decides) and are killed by the kernel when the parent dies
(``PR_SET_PDEATHSIG`` on Linux), so no worker outlives its run, however the parent ends.

:func:`dask_stream` sends the chunks to a ``dask.distributed`` cluster (an address, or a LocalCluster):
the experiment is scattered to every worker once; a worker that dies has its tasks rescheduled by the
dask scheduler on the others.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from ..errors import SensorschedError

__all__ = ["WorkerPool", "WorkerDied", "dask_client", "dask_stream", "close_dask", "worker_main"]

log = logging.getLogger("sensorsched")
Chunk = list[tuple[int, int]]
#: times a chunk is run again after the worker running it died, before the run stops
RETRIES = 1
#: workers per pool slot that may die before they are ready, in one run, before the run stops (a worker
#: that cannot start, say a plugin that fails to import, would otherwise be replaced without end)
START_FAILURES = 3


class WorkerDied(SensorschedError):
    """A worker process died (killed, or crashed) running the same chunk more often than :data:`RETRIES`."""


# --- the worker side ---------------------------------------------------------------------------------------
def _die_with_parent(parent: int) -> None:
    """Ask the kernel to SIGKILL this process when its parent process dies (Linux), and exit if the run's
    process ``parent`` is gone already.

    The parent process is the run's process for fork and spawn, and the fork server for forkserver (which
    exits when the run's process does, so its workers go with it); hence the check is whether ``parent``
    is alive, not whether it is this process's parent.
    """
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - no prctl: the parent's cleanup has to do
            pass
    try:
        os.kill(parent, 0)
    except ProcessLookupError:  # the run ended before this worker started
        os._exit(1)
    except PermissionError:  # pragma: no cover - a process of another user took the pid: the run is gone
        os._exit(1)


def worker_main(conn: Any, parent: int) -> None:
    """A worker process: receive (experiment digest, pickled experiment) once per run and chunks of
    tasks, answer each chunk with ``run_chunk``'s results (or the exception it raised)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent(parent)
    from . import trial
    from .trial import run_chunk

    payloads: dict[str, tuple[str, bytes]] = {}
    conn.send(("ready",))
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        if msg[0] == "payload":
            payloads.clear()
            payloads[msg[1]] = (msg[1], msg[2])
            continue
        _, chunk_id, digest, tasks = msg
        trial.progress = _Steps(conn, chunk_id)
        try:
            out: tuple[Any, ...] = ("done", chunk_id, run_chunk(payloads[digest], tasks))
        except Exception as e:  # a bug in a plugin or here: the parent raises it
            out = ("error", chunk_id, _portable(e))
        finally:
            trial.progress = None
        try:
            conn.send(out)
        except (OSError, ValueError):
            return


class _Steps:
    """How far a worker's chunk is, sent to the parent as ``("step", chunk, trials)`` at most every
    :data:`STEP_EVERY` seconds: a long trial moves the progress bar, short ones add no messages."""

    def __init__(self, conn: Any, chunk_id: int):
        self.conn, self.chunk_id = conn, chunk_id
        self.since = time.monotonic()
        self.pending = 0.0

    def __call__(self, trials: float) -> None:
        self.pending += trials
        now = time.monotonic()
        if now - self.since >= STEP_EVERY:
            with contextlib.suppress(OSError, ValueError):
                self.conn.send(("step", self.chunk_id, self.pending))
            self.pending, self.since = 0.0, now


#: the shortest time between two progress messages of one worker, s
STEP_EVERY = 0.5


def _portable(e: BaseException) -> BaseException:
    import pickle

    try:
        pickle.loads(pickle.dumps(e))
        return e
    except Exception:
        return RuntimeError(f"{type(e).__name__}: {e}")


# --- the parent side ---------------------------------------------------------------------------------------
@dataclass(eq=False)
class _Worker:
    process: Any
    conn: Any
    ready: bool = False
    digest: str = ""
    chunk: tuple[int, Chunk] | None = None
    credit: float = 0.0  # trials its chunk reported done so far (the progress bar's share)


@dataclass(eq=False)
class WorkerPool:
    """``size`` worker processes started from the multiprocessing context ``ctx``, kept between runs."""

    size: int
    ctx: Any
    workers: list[_Worker] = field(default_factory=list)
    #: worker processes started over the pool's life (``size`` while none has died)
    started: int = 0

    @property
    def start_method(self) -> str:
        return str(self.ctx.get_start_method())

    def _spawn(self) -> _Worker:
        parent, child = self.ctx.Pipe(duplex=True)
        p = self.ctx.Process(target=worker_main, args=(child, os.getpid()), daemon=True,
                             name=f"sensorsched-worker-{len(self.workers)}")
        p.start()
        child.close()
        w = _Worker(p, parent)
        self.workers.append(w)
        self.started += 1
        return w

    def start(self) -> None:
        while len(self.workers) < self.size:
            self._spawn()

    def run(self, payload: tuple[str, bytes], chunks: Iterator[Chunk],
            local: Callable[[Chunk], list[Any]] | None = None,
            on_step: Callable[[float], None] | None = None) -> Iterator[list[Any]]:
        """Run every chunk on the workers and yield each chunk's results as it finishes (in any order).

        ``local``: while no worker is ready yet (spawned workers import for a while), this process runs
        a chunk itself with it. A worker that dies has its chunk run again on a new worker, at most
        :data:`RETRIES` times per chunk; then :class:`WorkerDied`. ``on_step(trials)``: the share of
        trials a running chunk reports done; taken back (a negative share) when the chunk's results
        arrive or its worker dies.
        """
        from multiprocessing.connection import wait

        self.start()
        run = _PoolRun(self, payload, chunks, on_step)
        while True:
            run.assign()
            if run.busy == 0 and not run.refill():
                return
            # while no worker is ready (spawned workers import for a while) this process runs chunks itself
            starting = local is not None and run.busy == 0 and not any(w.ready for w in self.workers)
            by_handle = self._handles()
            handles: list[Any] = wait(list(by_handle), timeout=0.05 if starting else None)
            if starting and not handles and local is not None:
                yield local(run.queue.popleft()[1])
                continue
            for handle in handles:
                results = run.receive(by_handle[handle], handle)
                if results is not None:
                    yield results

    def _handles(self) -> dict[Any, _Worker]:
        """Each worker by its pipe and by its process's sentinel (what the parent waits on)."""
        by_handle: dict[Any, _Worker] = {}
        for w in self.workers:
            by_handle[w.conn] = w
            by_handle[w.process.sentinel] = w
        return by_handle

    def _forget(self, w: _Worker) -> None:
        self.workers.remove(w)
        with contextlib.suppress(OSError):
            w.conn.close()
        w.process.join(timeout=1)

    def close(self, *, kill: bool = False, timeout: float = 2.0) -> None:
        """Stop every worker: ask them to exit (``kill``: SIGKILL at once) and reap them within ``timeout``;
        a worker still alive then is killed."""
        workers, self.workers = self.workers, []
        for w in workers:
            if kill or w.chunk is not None:
                with contextlib.suppress(OSError, AttributeError):
                    w.process.kill()
            else:
                with contextlib.suppress(OSError, ValueError):
                    w.conn.send(None)
        deadline = time.monotonic() + timeout
        for w in workers:
            w.process.join(timeout=max(0.0, deadline - time.monotonic()))
            if w.process.is_alive():
                w.process.kill()
                w.process.join(timeout=1)
            with contextlib.suppress(OSError):
                w.conn.close()


class _PoolRun:
    """One :meth:`WorkerPool.run`: the chunks not yet handed out, which worker runs which, how often a
    chunk's worker died, and what each message of a worker does to that."""

    def __init__(self, pool: WorkerPool, payload: tuple[str, bytes], chunks: Iterator[Chunk],
                 on_step: Callable[[float], None] | None) -> None:
        self.pool, self.on_step = pool, on_step
        self.digest, self.blob = payload
        self.queue: deque[tuple[int, Chunk]] = deque()
        self.source = enumerate(chunks)
        self.crashes: dict[int, int] = {}
        self.unready_deaths = 0
        self.busy = 0

    def refill(self) -> bool:
        """Whether a chunk waits in the queue (taking the next one from the source if none does)."""
        if self.queue:
            return True
        nxt = next(self.source, None)
        if nxt is None:
            return False
        self.queue.append(nxt)
        return True

    def assign(self) -> None:
        """Hand a chunk to every ready worker that has none (the payload first, once per run)."""
        for w in self.pool.workers:
            if w.ready and w.chunk is None and self.refill():
                w.chunk = self.queue.popleft()
                self.busy += 1
                try:  # a worker that died meanwhile is found by its sentinel, its chunk run again
                    if w.digest != self.digest:
                        w.conn.send(("payload", self.digest, self.blob))
                        w.digest = self.digest
                    w.conn.send(("chunk", w.chunk[0], self.digest, w.chunk[1]))
                except (OSError, ValueError):
                    pass

    def receive(self, w: _Worker, handle: Any) -> list[Any] | None:
        """Act on what woke the parent at ``handle`` of ``w``; a finished chunk's results, else None."""
        if w not in self.pool.workers:
            return None
        msg: Any = None
        if handle is w.conn:
            with contextlib.suppress(EOFError, OSError):
                msg = w.conn.recv()
        if msg is None:
            self.died(w)
        elif msg[0] == "ready":
            w.ready = True
        elif msg[0] == "step":
            w.credit += msg[2]
            if self.on_step is not None:
                self.on_step(msg[2])
        else:
            self.settle(w)
            w.chunk = None
            self.busy -= 1
            if msg[0] == "error":
                raise msg[2]
            return msg[2]
        return None

    def settle(self, w: _Worker) -> None:
        """Take back the progress share that ``w``'s chunk reported."""
        if self.on_step is not None and w.credit:
            self.on_step(-w.credit)
        w.credit = 0.0

    def died(self, w: _Worker) -> None:
        """``w`` died: queue its chunk again (first), start a new worker; :class:`WorkerDied` when the
        same chunk's worker died more than :data:`RETRIES` times or too many die as they start."""
        lost = w.chunk
        self.settle(w)
        self.pool._forget(w)
        if not w.ready:
            self.unready_deaths += 1
            if self.unready_deaths > START_FAILURES * self.pool.size:
                raise WorkerDied(f"worker processes die as they start ({_how(w.process)}, "
                                 f"{self.unready_deaths} times)")
        if lost is not None:
            self.busy -= 1
            self.crashes[lost[0]] = self.crashes.get(lost[0], 0) + 1
            if self.crashes[lost[0]] > RETRIES:
                raise WorkerDied(f"a worker process died ({_how(w.process)}) running the same "
                                 f"trials {self.crashes[lost[0]]} times")
            self.queue.appendleft(lost)
            log.warning("a worker process died (%s); its %d trial(s) run again on a new worker",
                        _how(w.process), len(lost[1]))
        self.pool._spawn()


def _how(process: Any) -> str:
    code = process.exitcode
    if code is None:
        return "still running"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"


# --- dask ------------------------------------------------------------------------------------------------
def dask_client(address: str | None, workers: int) -> Any:
    """A ``dask.distributed.Client`` at ``address``, or on a new LocalCluster of ``workers`` processes."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise SensorschedError("executor: dask needs 'pip install sensorsched[dask]'") from None
    if address:
        try:
            return Client(address, timeout=30)
        except (OSError, TimeoutError) as e:
            raise SensorschedError(f"dask_address: cannot reach scheduler {address!r}: {e}") from None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    client = Client(cluster)
    client._sensorsched_cluster = cluster  # type: ignore[attr-defined]  # closed with the client
    return client


def close_dask(client: Any, futures: Any = ()) -> None:
    """Cancel ``futures``, close the client and the LocalCluster it started (an external cluster goes on)."""
    with contextlib.suppress(Exception):
        if futures:
            client.cancel(list(futures), force=True)
    with contextlib.suppress(Exception):
        client.close(timeout=5)
    cluster = getattr(client, "_sensorsched_cluster", None)
    if cluster is not None:
        with contextlib.suppress(Exception):
            cluster.close(timeout=5)


def dask_stream(client: Any, payload: tuple[str, bytes], chunks: Iterator[Chunk], inflight: int,
                pending: set[Any]) -> Iterator[list[Any]]:
    """Run every chunk on the cluster, ``inflight`` at a time; yield each chunk's results as it finishes.
    ``pending`` holds the futures in flight (the caller cancels them when the run stops)."""
    from distributed import as_completed

    from .trial import run_chunk

    remote = client.scatter(payload, broadcast=True, hash=False)
    ready = as_completed()
    source = iter(chunks)

    def submit() -> bool:
        chunk = next(source, None)
        if chunk is None:
            return False
        fut = client.submit(run_chunk, remote, chunk, pure=False, retries=0)
        pending.add(fut)
        ready.add(fut)
        return True

    for _ in range(inflight):
        if not submit():
            break
    for fut in ready:
        pending.discard(fut)
        try:
            out = fut.result()
        except Exception as e:
            name = type(e).__name__
            if name == "KilledWorker":
                raise WorkerDied(f"dask workers died running the same trials ({e})") from None
            raise
        submit()
        yield out
