"""The Dask client of a batch: the caller's, a running scheduler's (``--scheduler tcp://HOST:PORT``), or a
local cluster started for the batch (``LocalCluster``: one single-threaded worker process a core, or
``--workers N``), its numerical libraries on one thread."""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from contextlib import contextmanager

from ..errors import OptionError

#: Set in every local worker before it starts: numpy's BLAS, OpenMP and numba on one thread.
ONE_THREAD = {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1, "NUMBA_NUM_THREADS": 1,
              "MALLOC_TRIM_THRESHOLD_": 65536}


@contextmanager
def connect(client=None, scheduler: str | None = None, workers: int | None = None) -> Iterator:
    """The client to run on (closed at the end when made here): ``client``; else the scheduler at
    ``scheduler`` (an address, or a scheduler file ``*.json``); else a local cluster of ``workers``
    single-threaded worker processes (default one a core)."""
    if client is not None:
        if scheduler is not None or workers is not None:
            raise OptionError("give a Dask client, or a scheduler address / a number of workers, not both")
        yield client
        return
    if scheduler is not None:
        if workers is not None:
            raise OptionError("--workers starts a local cluster; with --scheduler the cluster's workers run the jobs")
        if scheduler.lower().endswith(".json") and not os.path.isfile(scheduler):
            raise OptionError(f"--scheduler {scheduler}: no such scheduler file (dask scheduler --scheduler-file "
                              f"writes it)")
        try:
            remote = _remote(scheduler)
        except (OSError, ValueError, TypeError) as exc:
            raise OptionError(f"--scheduler {scheduler}: no Dask scheduler answers there ({exc})") from None
        with remote:
            yield remote
        return
    with _local_cluster(workers) as local:
        yield local


def _remote(scheduler: str):
    """A client of the scheduler at an address (``tcp://HOST:PORT``) or in a scheduler file (``.json``, as
    ``dask scheduler --scheduler-file FILE`` writes it)."""
    from distributed import Client

    if scheduler.lower().endswith(".json"):
        return Client(scheduler_file=scheduler, timeout="10s")
    return Client(scheduler, timeout="10s")


@contextmanager
def _local_cluster(workers: int | None) -> Iterator:
    import dask
    from distributed import Client, LocalCluster

    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise OptionError(f"workers must be an integer >= 1, got {workers!r}")
    n = workers or os.cpu_count() or 1
    with dask.config.set({"distributed.nanny.pre-spawn-environ": ONE_THREAD}):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=logging.ERROR)
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


def dashboard(client) -> str | None:
    """The address of the scheduler's dashboard, or None when it serves none."""
    if not client.scheduler_info().get("services", {}).get("dashboard"):
        return None
    return str(client.dashboard_link)


def threads(client) -> int:
    """The worker threads the cluster has now."""
    return int(sum(client.nthreads().values()))
