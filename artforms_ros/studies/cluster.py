"""Where the studies' runs go: a Dask cluster, the one home of ``artforms sweep``'s and
``artforms robustness``'s parallel runs.

An embedded ``LocalCluster`` of ``workers`` processes (one thread each: the runs are
numba-compiled and hold the GIL) by default, or an existing scheduler (``scheduler=
"tcp://host:8786"``: ``dask scheduler`` and ``dask worker ADDRESS`` processes, on this machine or
others that have the package installed) when one machine is not enough. Dask is imported only
when runs are submitted.
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, Sequence, TypeVar

__all__ = ["run_on_dask"]

T = TypeVar("T")


def run_on_dask(jobs: Sequence[tuple[T, tuple[Any, ...]]], fn: Callable[..., Any], *, workers: int | None = None,
                scheduler: str | None = None, key_prefix: str = "artforms") -> Iterable[tuple[T, Any]]:
    """``fn(*args)`` for each ``(tag, args)`` of ``jobs`` on the cluster; yields ``(tag, result)``
    as each finishes (an exception of a run is raised here). The embedded cluster is closed when
    the generator ends or is closed; a given scheduler is left running."""
    import logging

    from dask.distributed import Client, LocalCluster, as_completed

    for name in ("distributed", "dask"):   # its INFO lines (workers, nanny, scheduler) drown the progress
        logging.getLogger(name).setLevel(logging.WARNING)
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        n = max(1, int(workers or 1))
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        futures = {client.submit(fn, *args, key=f"{key_prefix}-{k}-{tag}", pure=False): tag
                   for k, (tag, args) in enumerate(jobs)}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
