"""Where independent pieces of work run: local processes by default, a Dask cluster
when a scheduler address is given.

One small interface, two backends (as python-can has one bus and many interfaces):

    with executor_for(None) as ex:                   # local processes
        results = ex.map(fn, items)                  # in the order of items
    with executor_for("tcp://10.0.0.5:8786") as ex:  # a Dask cluster
        results = ex.map(fn, items)

``fn`` must be a module-level function and ``items`` picklable (they travel to other
processes). The diagnosis maps its candidate fits over an executor
(model/diagnosis/diagnose.py).
Local workers are started with the "spawn" method: a worker forked from a process that
runs threads (a Dask client, h5py's) can inherit a held lock and hang. Like Dask's
workers, each runs its linear algebra on one thread (``SINGLE_THREAD_ENV`` while the pool is
open, which the workers inherit): N processes each spawning N BLAS threads on N cores run
slower than one process.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor
from typing import Protocol, TypeVar

CONNECT_TIMEOUT = "5s"
SINGLE_THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")
T = TypeVar("T")
R = TypeVar("R")


class Executor(Protocol):
    """Runs fn over items, possibly in parallel; results in the order of items."""

    description: str

    def map(self, fn: Callable[[T], R], items: Iterable[T]) -> list[R]: ...

    def close(self) -> None: ...


class SerialExecutor:
    """Everything in this process, one after the other (for one worker, and debugging)."""

    description = "this process"

    def map(self, fn: Callable[[T], R], items: Iterable[T]) -> list[R]:
        return [fn(item) for item in items]

    def close(self) -> None:
        pass


class LocalExecutor:
    """A pool of local worker processes (concurrent.futures)."""

    def __init__(self, workers: int | None = None):
        self.workers = workers or os.cpu_count() or 1
        self.description = f"{self.workers} local processes"
        self._saved_env = {name: os.environ.get(name) for name in SINGLE_THREAD_ENV}
        os.environ.update({name: "1" for name in SINGLE_THREAD_ENV})
        self._pool = ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"))

    def map(self, fn: Callable[[T], R], items: Iterable[T]) -> list[R]:
        return list(self._pool.map(fn, items))

    def close(self) -> None:
        self._pool.shutdown()
        for name, value in self._saved_env.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


class DaskExecutor:
    """The workers of a running Dask scheduler (dask.distributed)."""

    def __init__(self, address: str):
        from distributed import Client

        try:
            self._client = Client(address, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError) as exc:
            raise ConnectionError(f"no Dask scheduler answers at {address} ({exc}); start one with "
                                  "`dask scheduler` and workers with `dask worker ADDRESS`") from exc
        workers = len(self._client.scheduler_info().get("workers", {}))
        self.description = f"Dask scheduler {address} ({workers} workers)"

    def map(self, fn: Callable[[T], R], items: Iterable[T]) -> list[R]:
        items = list(items)
        futures = self._client.map(fn, items, pure=False)
        return self._client.gather(futures)

    def close(self) -> None:
        self._client.close()


class _Managed:
    """An executor as a context manager that closes it."""

    def __init__(self, executor: Executor):
        self.executor = executor

    def __enter__(self) -> Executor:
        return self.executor

    def __exit__(self, *exc) -> None:
        self.executor.close()


def executor_for(scheduler: str | None = None, workers: int | None = None) -> _Managed:
    """Dask at ``scheduler`` if given; else local processes (one: this process)."""
    if scheduler:
        return _Managed(DaskExecutor(scheduler))
    if workers == 1:
        return _Managed(SerialExecutor())
    return _Managed(LocalExecutor(workers))

