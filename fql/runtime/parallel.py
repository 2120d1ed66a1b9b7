"""Independent work spread over a :class:`concurrent.futures.Executor`: every core, or a cluster.

The work items (agents, or greedy episodes) are independent and each draws from its own
stream, so the results do not depend on the executor, the number of workers or the split.

The default executor (:func:`default_executor`):

- ``FQL_SCHEDULER=tcp://host:8786`` set: the executor of a ``dask.distributed`` client of that
  scheduler (``Client(address).get_executor()``), so that a cluster does the work;
- otherwise a process pool with ``FQL_WORKERS`` workers (default: one per core), one per
  process (:class:`LocalPool`): its workers are forked when work comes, kept while it comes and
  ended :data:`IDLE_SECONDS` after the last (a worker holds a copy of the process, hundreds of
  MB); ``FQL_WORKERS=1`` runs everything in the calling process.

The pool's workers end with the process that started them, whatever ends it (SIGKILL, the
out-of-memory killer): each asks the kernel for SIGKILL when its parent dies
(``prctl(PR_SET_PDEATHSIG)``, Linux), or, where that is not available, watches its parent from
a thread. A worker killed under a run is named in the error, with its signal and what to lower.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import ctypes
import math
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from fql.runtime.settings import SCHEDULER_ENV, WORKERS_ENV, check_settings, scheduler, workers

CHUNKS_PER_WORKER = 16  # work items are cut into this many chunks per worker (load balance)
IDLE_SECONDS = 30.0  # s without work after which the workers of a pool of this process end
CLIENT_TIMEOUT = 10.0  # s for dask's client to connect to a scheduler that accepted a connection
WATCH_INTERVAL = 0.5  # s between two looks of a worker without prctl at its parent
PR_SET_PDEATHSIG = 1  # prctl option (linux/prctl.h): the signal a process gets when its parent dies

_POOLS: dict[int, LocalPool] = {}
_CLIENTS: dict[str, Any] = {}


def local_workers() -> int:
    """Workers of the local pool: ``FQL_WORKERS`` (checked), default one per core."""
    return workers()


# -- the workers end with their parent ---------------------------------------------------------
def _set_parent_death_signal() -> bool:
    """Ask the kernel to SIGKILL this process when its parent dies (``prctl(PR_SET_PDEATHSIG)``);
    False where that is not available (not Linux, no C library)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent: int) -> None:
    """End this process (exit code 1) once its parent ``parent`` is gone, from a daemon thread
    that looks every :data:`WATCH_INTERVAL` seconds (an orphan's parent becomes another)."""
    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(WATCH_INTERVAL)
        os._exit(1)

    threading.Thread(target=watch, name="fql-watch-parent", daemon=True).start()


def _end_with_parent(parent: int) -> None:
    """Initializer of every pool worker: end with process ``parent``, the one that started it.

    prctl's signal comes when the *thread* that forked the worker ends, so the workers are forked
    by a thread that lives as long as they do (:class:`_Workers`). A parent that died between the
    fork and this call is caught by looking again once the signal is set."""
    if not _set_parent_death_signal():
        _watch_parent(parent)
    if os.getppid() != parent:
        os._exit(1)


class _Workers:
    """A running ``ProcessPoolExecutor`` and the thread its workers were forked from, alive
    until it is shut down."""

    def __init__(self, workers: int) -> None:
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else None
        self.executor = cf.ProcessPoolExecutor(
            workers, mp_context=multiprocessing.get_context(method),
            initializer=_end_with_parent, initargs=(os.getpid(),))
        self._done = threading.Event()
        started, failed = threading.Event(), []

        def parent() -> None:  # forks the workers (with fork, all of them at the first submit)
            try:
                self.executor.submit(int).result()
            except BaseException as exc:  # noqa: BLE001 (raised in the creating thread)
                failed.append(exc)
            finally:
                started.set()
            self._done.wait()

        threading.Thread(target=parent, name="fql-pool-parent", daemon=True).start()
        try:
            started.wait()
        except BaseException:  # interrupted (Ctrl-C in a notebook) while forking: no pool
            started.wait()
            self.shutdown()
            raise
        if failed:
            self.shutdown()
            raise failed[0]

    def shutdown(self) -> None:
        """Shut the executor down (its workers end), then let the forking thread end."""
        try:
            self.executor.shutdown(wait=True, cancel_futures=True)
        finally:
            self._done.set()

    def terminate(self) -> None:
        """End the workers now (SIGTERM), the work they run abandoned, then shut down."""
        for process in list((self.executor._processes or {}).values()):
            with contextlib.suppress(OSError, ValueError):  # ended already, or closed
                process.terminate()
        self.shutdown()


class LocalPool(cf.Executor):
    """A pool of ``workers`` processes that forks its workers when work comes and shuts them down
    after :data:`IDLE_SECONDS` without any (no future pending), so that an idle process (a
    notebook's kernel) holds none; the next ``submit`` forks them anew, and a pool broken by a
    dead worker is replaced at the next ``submit``. ``shutdown`` ends the workers once their
    running work is done, ``terminate`` at once (an interrupted run); the pool stays usable.
    Which workers run the work never changes a result."""

    def __init__(self, workers: int) -> None:
        self._max_workers = workers
        self._lock = threading.Lock()
        self._workers: _Workers | None = None
        self._pending = 0  # futures submitted and not done
        self._last = time.monotonic()  # when the last of them was done
        self._timer: threading.Timer | None = None

    @property
    def _processes(self) -> dict:
        """The worker processes running now (pid -> ``multiprocessing.Process``)."""
        w = self._workers
        return dict(w.executor._processes or {}) if w is not None else {}

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future:
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()
            for attempt in (1, 2):
                if self._workers is None:
                    self._workers = _Workers(self._max_workers)
                try:
                    future = self._workers.executor.submit(fn, *args, **kwargs)
                    break
                except cf.process.BrokenProcessPool:  # a worker died: a pool anew
                    broken, self._workers = self._workers, None
                    threading.Thread(target=broken.shutdown, daemon=True).start()
                    if attempt == 2:
                        raise
            self._pending += 1
        future.add_done_callback(self._finished)
        return future

    def _finished(self, future: cf.Future) -> None:
        with self._lock:
            self._pending -= 1
            self._last = time.monotonic()
            if not self._pending:
                self._schedule_release()

    def _schedule_release(self) -> None:
        """(Under the lock) release the workers :data:`IDLE_SECONDS` after the last work."""
        if self._timer is not None:
            self._timer.cancel()
        wait = max(self._last + IDLE_SECONDS - time.monotonic(), 0.0)
        self._timer = threading.Timer(wait, self._release_if_idle)
        self._timer.daemon, self._timer.name = True, "fql-pool-release"
        self._timer.start()

    def _release_if_idle(self) -> None:
        with self._lock:
            if self._pending or self._workers is None:
                return
            if time.monotonic() - self._last < IDLE_SECONDS:  # used since the timer was set
                self._schedule_release()
                return
            workers, self._workers = self._workers, None
        workers.shutdown()

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """End the workers once their running work is done (the next ``submit`` forks them
        anew)."""
        workers = self._take()
        if workers is not None:
            workers.shutdown()

    def terminate(self) -> None:
        """End the workers now, abandoning the work they run (an interrupted run: Ctrl-C); the
        next ``submit`` forks them anew."""
        workers = self._take()
        if workers is not None:
            workers.terminate()

    def _take(self) -> _Workers | None:
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()
            workers, self._workers = self._workers, None
        return workers


def release_pools() -> None:
    """End the workers of every pool of this process now; the next run forks them anew."""
    for pool in list(_POOLS.values()):
        pool.shutdown()


def _forget_in_child() -> None:
    """In a forked child: the parent's pools and clients are not the child's to use."""
    _POOLS.clear()
    _CLIENTS.clear()


os.register_at_fork(after_in_child=_forget_in_child)


def process_pool(workers: int) -> LocalPool:
    """The :class:`LocalPool` of ``workers`` workers of this process (one per number).

    On Linux the workers are forked, so they start with what this process has loaded (the
    compiled loops among it).
    """
    if workers not in _POOLS:
        _POOLS[workers] = LocalPool(workers)
    return _POOLS[workers]


def dask_executor(address: str) -> cf.Executor:
    """``dask.distributed.Client(address).get_executor()``, one client per address."""
    if address not in _CLIENTS:
        from dask.distributed import Client

        try:
            _CLIENTS[address] = Client(address, timeout=CLIENT_TIMEOUT)
        except Exception as exc:  # noqa: BLE001 (dask's errors do not name the variable)
            hint = ("; a tls:// scheduler needs dask's TLS settings (DASK_DISTRIBUTED__COMM__TLS__"
                    "CA_FILE, ..._CLIENT__CERT, ..._CLIENT__KEY: README, Every core, or a cluster)"
                    if address.startswith("tls://") else "; is the address that of a dask scheduler?")
            raise RuntimeError(f"{SCHEDULER_ENV}={address!r}: no dask client could connect within "
                               f"{CLIENT_TIMEOUT:g} s ({type(exc).__name__}: {exc}){hint}") from exc
    return _CLIENTS[address].get_executor()


def default_executor() -> cf.Executor | None:
    """The executor of :mod:`fql.runtime.parallel`'s rules, or ``None`` (in this process); every
    setting is checked first (:func:`fql.runtime.settings.check_settings`)."""
    check_settings()
    address = scheduler()
    if address:
        return dask_executor(address)
    n = workers()
    return process_pool(n) if n > 1 else None


def chosen_executor(executor: cf.Executor | None | str, small: bool) -> cf.Executor | None:
    """What a computation's ``executor`` argument means: an ``Executor`` or ``None`` (this
    process) as given; ``"default"``: every setting checked (small work too), then this process
    for ``small`` work, else :func:`default_executor`."""
    if isinstance(executor, str) and executor == "default":
        check_settings()
        return None if small else default_executor()
    if executor is not None and not callable(getattr(executor, "submit", None)):
        raise ValueError(f"executor={executor!r} is invalid: allowed an Executor, None or "
                         "'default'")
    return executor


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

    ``done(chunk)`` is called in this process as each chunk finishes (progress bars). A worker
    that dies under the run raises ``BrokenProcessPool`` naming it, its signal and what to lower
    (a :class:`LocalPool` forks a pool anew for the next run). An interrupt (``KeyboardInterrupt``)
    ends a :class:`LocalPool`'s workers at once, so that it returns without waiting for the
    chunks they run.
    """
    if executor is None:
        out = []
        for c in chunks:
            out.append(fn(*args_of(c)))
            if done is not None:
                done(c)
        return out
    futures = {executor.submit(fn, *args_of(c)): i for i, c in enumerate(chunks)}
    processes = list((getattr(executor, "_processes", None) or {}).values())
    results: list[Any] = [None] * len(chunks)
    try:
        for f in cf.as_completed(futures):
            i = futures[f]
            results[i] = f.result()
            if done is not None:
                done(chunks[i])
    except cf.process.BrokenProcessPool as exc:
        raise cf.process.BrokenProcessPool(_broken_message(processes, executor)) from exc
    except BaseException as exc:
        for f in futures:
            f.cancel()
        if not isinstance(exc, Exception) and isinstance(executor, LocalPool):
            # an interrupt (Ctrl-C, a kernel's interrupt): the running and queued chunks are
            # abandoned with their workers, instead of being waited for at exit or computed
            # in the background for nothing
            executor.terminate()
        raise
    return results


def _broken_message(processes: list, executor: cf.Executor) -> str:
    """What ended a broken pool: its worker killed by a signal (or exited), and what to lower."""
    end = time.monotonic() + 5.0  # the pool's own thread ends the other workers (SIGTERM)
    for p in processes:
        p.join(max(end - time.monotonic(), 0.0))
    while any(p.exitcode is None for p in processes) and time.monotonic() < end:
        time.sleep(0.02)  # reaped by the pool's thread: its exit code is set in a moment
    dead = [p for p in processes if p.exitcode not in (None, 0, -signal.SIGTERM)] or \
        [p for p in processes if p.exitcode not in (None, 0)]
    if dead:
        how = []
        for p in dead:
            if p.exitcode < 0:
                sig = -p.exitcode
                name = signal.Signals(sig).name if sig in signal.valid_signals() else "?"
                how.append(f"worker pid {p.pid} was killed by signal {sig} ({name})")
            else:
                how.append(f"worker pid {p.pid} exited with code {p.exitcode}")
        what = "; ".join(how)
    else:
        what = "a worker ended abruptly"
    n = executor_workers(executor)
    return (f"a process of the pool of {n} workers died under the run: {what}. A worker killed "
            f"by SIGKILL is most often the out-of-memory killer's doing (memory ran out): lower "
            f"{WORKERS_ENV}={n} (each worker holds its own share of the work and a copy of the "
            f"process), or the work run at once (fewer seeds, obstacle sizes or readings), or free "
            f"memory, then rerun")


__all__ = ["CLIENT_TIMEOUT", "IDLE_SECONDS", "SCHEDULER_ENV", "WORKERS_ENV", "LocalPool",
           "check_settings", "chosen_executor", "dask_executor", "default_executor",
           "executor_workers", "local_workers", "process_pool", "release_pools", "run_chunks",
           "split"]
