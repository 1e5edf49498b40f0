"""Where independent pieces of work run: local processes by default, a Dask cluster
when a scheduler address is given.

One small interface, two backends (as python-can has one bus and many interfaces):

    with executor_for(None) as ex:                   # local processes
        results = ex.map(fn, items)                  # in the order of items
    with executor_for("tcp://10.0.0.5:8786") as ex:  # a Dask cluster
        results = ex.map(fn, items)

``fn`` must be a module-level function and ``items`` picklable (they travel to other
processes). ``ex.map(fn, items, done)`` calls ``done()`` in this process as each item
finishes, in whatever order they finish; `Counted` turns that into a model.progress
Progress over every map of a computation. The diagnosis maps its candidate fits over an
executor (model/diagnosis/diagnose.py).
Local workers are started with the "spawn" method: a worker forked from a process that
runs threads (a Dask client, h5py's) can inherit a held lock and hang. Like Dask's
workers, each runs its linear algebra on one thread (``SINGLE_THREAD_ENV`` while the pool is
open, which the workers inherit): N processes each spawning N BLAS threads on N cores run
slower than one process. `SerialExecutor` limits its linear algebra to one thread too
(threadpoolctl), so that the executor does not change the results: a fit's round-off, and
so the valley it ends in, depends on how many threads its least-squares steps ran on (a
tank-pressure fit once ended at 1.14 bar on one thread and at 1.59 bar on several).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Protocol, TypeVar

from threadpoolctl import threadpool_limits

from model.progress import Progress

CONNECT_TIMEOUT = "5s"
SINGLE_THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")
T = TypeVar("T")
R = TypeVar("R")
Done = Callable[[], None]
"""Called in the calling process after each item of a map has finished."""


class Executor(Protocol):
    """Runs fn over items, possibly in parallel; results in the order of items."""

    description: str

    def map(self, fn: Callable[[T], R], items: Iterable[T], done: Done | None = None) -> list[R]: ...

    def close(self) -> None: ...


class SerialExecutor:
    """Everything in this process, one after the other (for one worker, and debugging), its
    linear algebra on one thread as in every worker."""

    description = "this process"

    def map(self, fn: Callable[[T], R], items: Iterable[T], done: Done | None = None) -> list[R]:
        results = []
        with threadpool_limits(limits=1):
            for item in items:
                results.append(fn(item))
                if done is not None:
                    done()
        return results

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

    def map(self, fn: Callable[[T], R], items: Iterable[T], done: Done | None = None) -> list[R]:
        futures = [self._pool.submit(fn, item) for item in items]
        for _ in as_completed(futures):
            if done is not None:
                done()
        return [f.result() for f in futures]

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

    def map(self, fn: Callable[[T], R], items: Iterable[T], done: Done | None = None) -> list[R]:
        from distributed import as_completed as finished

        futures = self._client.map(fn, list(items), pure=False)
        for _ in finished(futures):
            if done is not None:
                done()
        return self._client.gather(futures)

    def close(self) -> None:
        self._client.close()


class Counted:
    """An executor whose items, over all its maps, are counted to a Progress as each
    finishes: (items finished, items known). ``expected`` items are known before the first
    map (the diagnosis's first round); each map adds those beyond it."""

    def __init__(self, executor: Executor, progress: Progress, expected: int = 0):
        self.executor, self.progress = executor, progress
        self.description = executor.description
        self.finished, self.submitted, self.known = 0, 0, expected
        progress(0, expected)

    def map(self, fn: Callable[[T], R], items: Iterable[T], done: Done | None = None) -> list[R]:
        items = list(items)
        self.submitted += len(items)
        self.known = max(self.known, self.submitted)
        self.progress(self.finished, self.known)

        def finished_one() -> None:
            self.finished += 1
            self.progress(self.finished, self.known)
            if done is not None:
                done()

        return self.executor.map(fn, items, finished_one)

    def close(self) -> None:
        self.executor.close()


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

