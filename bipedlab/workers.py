"""The one ``workers`` convention of the package's independent runs (scipy's): a map over them.

``workers`` is ``1`` (serial, the builtin map in the calling process), an int ``n > 1`` (a local process pool
of n, started on first use and closed by :meth:`WorkerPool.close`; ``-1``: every usable core,
:func:`bipedlab.config.default_workers`), or any ``map(func, iterable)`` callable that returns the results in
input order, e.g. :func:`dask_map` for a Dask distributed cluster. The optimisers
(:mod:`bipedlab.optimization.driver`) and the NMPC push study (:mod:`bipedlab.analysis.push_distribution`)
go through it, so a lecturer with a cluster runs either there by passing ``dask_map(client)``.
"""
from __future__ import annotations

import concurrent.futures
from typing import Callable, Iterable

import numpy as np

from bipedlab.config import default_workers


def dask_map(client) -> Callable[[Callable, Iterable], list]:
    """A map-like callable over a ``dask.distributed.Client``: ``client.map`` then ``client.gather``.

    Results come back in input order, so an optimiser gives the same answer as with a serial map.
    ``pure=False`` stops Dask from de-duplicating identical candidates by hash (harmless but surprising).
    """

    def _map(func, iterable):
        items = list(iterable)
        if not items:
            return []
        futures = client.map(func, items, pure=False)
        return client.gather(futures)

    return _map


class WorkerPool:
    """A ``workers`` argument as a map (``pool.map(func, iterable) -> list``, in input order): 1 is the builtin
    serial map, n > 1 a process pool (started lazily, closed by :meth:`close`), a callable is used as it is.
    ``threads`` keeps the int (callers that batch through threads, e.g. simulate_many, use it instead of the
    pool); ``serial`` says the map runs in the calling process."""

    def __init__(self, workers):
        self.executor = None
        self.threads = None  # the int, for objectives that batch through simulate_many
        self.serial = False
        if callable(workers):
            self.map = workers
        elif isinstance(workers, (int, np.integer)) and not isinstance(workers, bool):
            if workers == -1:
                workers = default_workers()
            if workers < 1:
                raise ValueError(f"workers must be >= 1 or -1 (all cores), got {workers}")
            self.threads = int(workers)
            if workers == 1:
                self.serial = True
                self.map = lambda func, iterable: list(map(func, iterable))
            else:
                self._start_executor = lambda: concurrent.futures.ProcessPoolExecutor(max_workers=int(workers))

                def _map(func, iterable):
                    if self.executor is None:  # started lazily: unused when simulate_many batches
                        self.executor = self._start_executor()
                    items = list(iterable)
                    chunk = max(1, len(items) // (4 * int(workers)))
                    return list(self.executor.map(func, items, chunksize=chunk))

                self.map = _map
        else:
            raise TypeError(f"workers must be an int or a map-like callable, got {type(workers).__name__}")

    def close(self, cancel: bool = False) -> None:
        if self.executor is not None:
            self.executor.shutdown(wait=not cancel, cancel_futures=cancel)
            self.executor = None

    def __enter__(self) -> "WorkerPool":
        return self

    def __exit__(self, *exc) -> None:
        self.close(cancel=exc[0] is not None)


__all__ = ["WorkerPool", "dask_map"]
