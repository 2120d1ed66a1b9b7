"""Independent work spread over a :class:`concurrent.futures.Executor`: every core, or a cluster.

The work items (agents, or greedy episodes) are independent and each draws from its own
stream, so the results do not depend on the executor, the number of workers or the split.

The default executor (:func:`default_executor`):

- ``FQL_SCHEDULER=tcp://host:8786`` set: the executor of a ``dask.distributed`` client of that
  scheduler (``Client(address).get_executor()``), so that a cluster does the work;
- otherwise a process pool with ``FQL_WORKERS`` workers (default: one per core), created once
  per process and reused; ``FQL_WORKERS=1`` runs everything in the calling process.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing
import os
from collections.abc import Callable, Sequence
from typing import Any

SCHEDULER_ENV = "FQL_SCHEDULER"
WORKERS_ENV = "FQL_WORKERS"
CHUNKS_PER_WORKER = 16  # work items are cut into this many chunks per worker (load balance)

_POOLS: dict[int, cf.ProcessPoolExecutor] = {}
_CLIENTS: dict[str, Any] = {}


def local_workers() -> int:
    """Workers of the local pool: ``FQL_WORKERS``, default one per core."""
    raw = os.environ.get(WORKERS_ENV)
    if raw is None:
        return os.cpu_count() or 1
    try:
        n = int(raw)
    except ValueError:
        n = 0
    if n < 1:
        raise ValueError(f"{WORKERS_ENV}={raw!r} is invalid: allowed an integer >= 1")
    return n


def process_pool(workers: int) -> cf.ProcessPoolExecutor:
    """The process pool of ``workers`` workers of this process (created on first use).

    On Linux the workers are forked, so they start with the compiled loops already loaded.
    """
    if workers not in _POOLS:
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else None
        _POOLS[workers] = cf.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context(method))
    return _POOLS[workers]


def dask_executor(address: str) -> cf.Executor:
    """``dask.distributed.Client(address).get_executor()``, one client per address."""
    if address not in _CLIENTS:
        from dask.distributed import Client

        _CLIENTS[address] = Client(address)
    return _CLIENTS[address].get_executor()


def default_executor() -> cf.Executor | None:
    """The executor of :mod:`fql.runtime.parallel`'s rules, or ``None`` (in this process)."""
    address = os.environ.get(SCHEDULER_ENV)
    if address:
        return dask_executor(address)
    workers = local_workers()
    return process_pool(workers) if workers > 1 else None


def executor_workers(executor: cf.Executor | None) -> int:
    """Number of workers of ``executor`` (1 for ``None``; the cores, if it does not say)."""
    if executor is None:
        return 1
    n = getattr(executor, "_max_workers", None)
    if n is None and hasattr(executor, "_client"):  # dask's ClientExecutor
        n = sum(executor._client.nthreads().values())
    return max(int(n or os.cpu_count() or 1), 1)


def split(n: int, workers: int) -> list[range]:
    """``range(n)`` cut into contiguous chunks, about ``CHUNKS_PER_WORKER`` per worker."""
    n_chunks = min(n, max(1, workers * CHUNKS_PER_WORKER if workers > 1 else 1))
    size = math.ceil(n / n_chunks)
    return [range(a, min(a + size, n)) for a in range(0, n, size)]


def run_chunks(fn: Callable[..., Any], chunks: Sequence[range], args_of: Callable[[range], tuple],
               executor: cf.Executor | None, done: Callable[[range], None] | None = None
               ) -> list[Any]:
    """``[fn(*args_of(c)) for c in chunks]``, on ``executor`` (or here, for ``None``).

    ``done(chunk)`` is called in this process as each chunk finishes (progress bars).
    """
    if executor is None:
        out = []
        for c in chunks:
            out.append(fn(*args_of(c)))
            if done is not None:
                done(c)
        return out
    futures = {executor.submit(fn, *args_of(c)): i for i, c in enumerate(chunks)}
    results: list[Any] = [None] * len(chunks)
    try:
        for f in cf.as_completed(futures):
            i = futures[f]
            results[i] = f.result()
            if done is not None:
                done(chunks[i])
    except BaseException:
        for f in futures:
            f.cancel()
        raise
    return results


__all__ = ["SCHEDULER_ENV", "WORKERS_ENV", "dask_executor", "default_executor",
           "executor_workers", "local_workers", "process_pool", "run_chunks", "split"]
