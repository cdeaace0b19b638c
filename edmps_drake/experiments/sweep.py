"""Sweeps on Dask: one engine per run, a progress bar on every sweep, results as Parquet.

:class:`SweepEngine` starts a ``dask.distributed.LocalCluster`` (one process
per worker, one thread each: the pick-up simulation and numpy are not
shared-memory parallel) or connects to an existing scheduler. A sweep is a
list of independent items mapped by a picklable module-level function;
results come back in the items' order.
"""

from __future__ import annotations

import os
import sys
import time
import uuid
import warnings
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

#: Environment of LocalCluster workers: one BLAS thread each, so N workers use N cores.
_WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


class SweepEngine:
    """A Dask client for the experiments' sweeps (use as a context manager).

    Args:
        scheduler: address of a running scheduler (``tcp://host:8786``); None
            starts a LocalCluster.
        n_workers: LocalCluster workers (default: the machine's cores).
        progress_bar: draw a text progress bar while a sweep runs.
        connect_timeout: seconds to wait for ``scheduler`` to answer before giving up.
    """

    def __init__(
        self,
        scheduler: Optional[str] = None,
        n_workers: Optional[int] = None,
        progress_bar: bool = True,
        connect_timeout: float = 10.0,
    ):
        self.scheduler = scheduler
        self.n_workers = n_workers
        self.progress_bar = progress_bar
        self.connect_timeout = connect_timeout
        self._client = None
        self._cluster = None

    def __enter__(self) -> "SweepEngine":
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def start(self) -> "SweepEngine":
        """Starts (or connects to) the cluster; a bad address is a ``ValueError`` naming it."""
        if self._client is not None:
            return self
        from dask.distributed import Client, LocalCluster

        if self.scheduler is not None:
            from .scheduler_check import check_scheduler

            # Client waits for a handshake without a limit: a non-Dask service would hang it.
            check_scheduler(self.scheduler, self.connect_timeout)
            try:
                self._client = Client(self.scheduler, timeout=f"{self.connect_timeout}s")
            except (OSError, TimeoutError, ValueError, MemoryError) as error:
                raise ValueError(
                    f"--scheduler {self.scheduler!r}: no Dask scheduler answers there ({error}); "
                    "start one with `dask scheduler` or leave --scheduler out for a local "
                    "cluster"
                ) from None
            return self
        n_workers = self.n_workers or os.cpu_count() or 1
        with warnings.catch_warnings():
            # Without a dashboard the scheduler still serves its HTTP routes, on 8787 by default or on
            # a free port when another cluster holds it, which it warns about: not ours to report.
            warnings.filterwarnings("ignore", message="Port 8787 is already in use")
            self._cluster = LocalCluster(
                n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=None, env=_WORKER_ENV
            )
        self._client = Client(self._cluster)
        # Every worker up before the first sweep: a sweep timed (or checked) on fewer workers than
        # asked for would say nothing about them.
        self._client.wait_for_workers(n_workers, timeout=60)
        return self

    @property
    def client(self):
        """The ``dask.distributed.Client`` (started on first use), e.g. for ``client.run`` on every worker."""
        return self.start()._client

    @property
    def n_running_workers(self) -> int:
        return len(self.start()._client.scheduler_info()["workers"])

    def map(self, function: Callable[[Any], Any], items: Sequence, name: str) -> list:
        """``[function(item) for item in items]`` on the cluster, with a progress bar named ``name``."""
        return self.submit(function, items, name).gather()

    def submit(self, function: Callable[[Any], Any], items: Sequence, name: str) -> "Sweep":
        """Starts ``[function(item) for item in items]`` on the cluster and returns at once; the
        :class:`Sweep`'s ``gather()`` waits for the results (in the items' order, progress bar named ``name``).
        The caller works on meanwhile: the workers' tasks and its own work share the cores."""
        client = self.start()._client
        # A fresh token per sweep: Dask hands back an existing result for a key it still holds, so
        # two sweeps of the same name would otherwise share results.
        token = uuid.uuid4().hex[:8]
        futures = client.map(function, list(items), pure=False, key=[f"{name}-{token}-{i}" for i in range(len(items))])
        return Sweep(self, futures, name)

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()
        self._client = self._cluster = None


class Sweep:
    """A sweep submitted to a :class:`SweepEngine` (:meth:`SweepEngine.submit`); ``gather()`` its results."""

    def __init__(self, engine: SweepEngine, futures: list, name: str):
        self._engine, self._futures, self.name = engine, futures, name

    def gather(self) -> list:
        """The results in the items' order, once every task is done (a progress bar while waiting)."""
        if self._engine.progress_bar and self._futures:
            print(f"{self.name}: {len(self._futures)} tasks on {self._engine.n_running_workers} workers", flush=True)
            _progress(self._futures, self.name)
        return self._engine.client.gather(self._futures)


def _progress(futures: list, name: str, width: int = 40) -> None:
    """A text bar that advances as tasks finish (client side: ``dask.distributed.progress`` polls
    from the scheduler, and closing the cluster mid-poll logs a cancelled feed as an error).
    Redrawn in place on a terminal; into a log, one line per tenth of the sweep."""
    from dask.distributed import as_completed

    start, total, tty, shown = time.perf_counter(), len(futures), sys.stdout.isatty(), -1
    for done, _ in enumerate(as_completed(futures), start=1):
        filled = width * done // total
        line = (
            f"[{'#' * filled}{' ' * (width - filled)}] {done}/{total} {name} tasks done "
            f"({time.perf_counter() - start:.0f} s)"
        )
        if tty:
            print("\r" + line, end="" if done < total else "\n", flush=True)
        elif 10 * done // total > shown:
            shown = 10 * done // total
            print(line, flush=True)


def write_parquet(rows: Sequence[dict], path: Path) -> Path:
    """``rows`` (one dict per sweep point, same keys) as a Parquet file at ``path``; returns it."""
    import pandas as pd

    from .._atomic import atomic_open

    path = Path(path)
    with atomic_open(path, binary=True) as stream:
        pd.DataFrame(list(rows)).to_parquet(stream, index=False)
    return path
