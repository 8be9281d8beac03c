"""Executors beyond the standard library's: a dask.distributed client."""

from __future__ import annotations

from typing import Any

from ..errors import SensorschedError

__all__ = ["dask_client"]


def dask_client(address: str | None, workers: int) -> Any:
    """A ``dask.distributed.Client`` at ``address``, or on a new LocalCluster of ``workers`` processes."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise SensorschedError("executor: dask needs 'pip install sensorsched[dask]'") from None
    if address:
        try:
            return Client(address, timeout=30)
        except OSError as e:
            raise SensorschedError(f"dask_address: cannot reach scheduler {address!r}: {e}") from None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    client = Client(cluster)
    client._sensorsched_cluster = cluster  # type: ignore[attr-defined]  # kept alive with the client
    return client
