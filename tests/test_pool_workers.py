"""The process pool's workers (fql.runtime.parallel): they end with the process that started them,
whatever ends it (SIGKILL included, prctl or not, forked from a thread that has ended since);
idle ones are released; a worker killed under a run is named with its signal and what to lower."""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
import subprocess
import sys
import time

import numpy as np
import psutil
import pytest

from fql.model import train as train_module
from fql.model.config import PAPER
from fql.model.train import train_batch
from fql.runtime import parallel

CFG = PAPER.replace(episodes=60)
SIZES = np.repeat([0.1, 0.2, 0.3, 0.4], 2)
SEEDS = np.tile([0, 1], 4)
DEADLINE = 20.0  # s: a fail-safe for the polls below, not a measure (they end at the first pass)

OWNER = """
import json, sys, threading, time
from fql.runtime import parallel
if "--no-prctl" in sys.argv:  # as on a system without prctl: the watchdog thread alone
    parallel._set_parent_death_signal = lambda: False
pools = []
if "--from-thread" in sys.argv:  # the pool started by a thread that ends before the work
    t = threading.Thread(target=lambda: pools.append(parallel.default_executor()))
    t.start()
    t.join()
else:
    pools.append(parallel.default_executor())
pool = pools[0]
assert pool.submit(sum, [1, 2]).result() == 3  # the workers outlive the thread that forked them
busy = [pool.submit(time.sleep, 120) for _ in range(2)]
print(json.dumps(sorted(p.pid for p in pool._processes.values())), flush=True)
time.sleep(120)
"""


def gone(pid: int) -> bool:
    try:
        return psutil.Process(pid).status() == psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return True


def wait_until(condition, deadline: float = DEADLINE) -> bool:
    end = time.monotonic() + deadline
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.05)
    return condition()


@pytest.mark.parametrize("how", [[], ["--from-thread"], ["--no-prctl"]],
                         ids=["prctl", "forked-from-an-ended-thread", "watchdog"])
def test_pool_workers_end_when_the_process_that_started_them_is_killed(how):
    env = {**os.environ, parallel.WORKERS_ENV: "2"}
    env.pop(parallel.SCHEDULER_ENV, None)
    owner = subprocess.Popen([sys.executable, "-c", OWNER, *how], stdout=subprocess.PIPE,
                             text=True, env=env)
    workers: list[int] = []
    try:
        workers = json.loads(owner.stdout.readline())
        assert len(workers) == 2 and all(not gone(w) for w in workers)
        owner.send_signal(signal.SIGKILL)
        owner.wait(timeout=30)
        assert wait_until(lambda: all(gone(w) for w in workers)), \
            [w for w in workers if not gone(w)]
    finally:
        owner.kill()
        owner.wait(timeout=30)
        for w in workers:  # what this test started and a failure left behind
            if not gone(w):
                os.kill(w, signal.SIGKILL)
        owner.stdout.close()


def test_a_worker_whose_parent_is_gone_before_it_starts_ends_at_once():
    # the race prctl leaves open: the parent dies between the fork and the prctl call
    child = multiprocessing.get_context("fork").Process(target=parallel._end_with_parent,
                                                         args=(os.getpid() + 10**6,))
    child.start()
    child.join(DEADLINE)
    assert child.exitcode is not None and child.exitcode != 0


def _own_workers() -> list[int]:
    return sorted(pid for pool in parallel._POOLS.values() for pid in pool._processes)


def test_idle_pool_workers_are_released_and_a_later_run_gives_the_same_result(monkeypatch):
    monkeypatch.setenv(parallel.WORKERS_ENV, "2")
    monkeypatch.delenv(parallel.SCHEDULER_ENV, raising=False)
    monkeypatch.setattr(train_module, "INLINE_WORK", 0)
    monkeypatch.setattr(parallel, "IDLE_SECONDS", 0.5)
    inline = train_batch(CFG, SIZES, SEEDS, executor=None)
    first = train_batch(CFG, SIZES, SEEDS)  # on the default pool
    workers = _own_workers()
    assert len(workers) == 2
    assert wait_until(lambda: all(gone(w) for w in workers) and not _own_workers())
    again = train_batch(CFG, SIZES, SEEDS)  # workers anew
    assert np.array_equal(first.q, inline.q) and np.array_equal(again.q, inline.q)
    assert len(_own_workers()) == 2 and set(_own_workers()).isdisjoint(workers)
    parallel.release_pools()
    assert not _own_workers()


def test_a_pool_in_use_is_not_released_while_it_works(monkeypatch):
    monkeypatch.setenv(parallel.WORKERS_ENV, "2")
    monkeypatch.delenv(parallel.SCHEDULER_ENV, raising=False)
    monkeypatch.setattr(parallel, "IDLE_SECONDS", 0.05)
    pool = parallel.default_executor()
    out = parallel.run_chunks(time.sleep, [range(1)] * 4, lambda c: (0.3,), pool)
    assert out == [None] * 4 and _own_workers()  # four chunks of 0.3 s, released after them
    assert wait_until(lambda: not _own_workers())
    held = parallel.default_executor()  # a pool held across the release still works
    assert held is pool and held.submit(abs, -2).result() == 2 and len(_own_workers()) == 2
    parallel.release_pools()


def _die(sig: int) -> None:
    os.kill(os.getpid(), sig)


def test_a_worker_killed_under_a_run_is_named_with_its_signal_and_what_to_lower(monkeypatch):
    monkeypatch.setenv(parallel.WORKERS_ENV, "2")
    monkeypatch.delenv(parallel.SCHEDULER_ENV, raising=False)
    pool = parallel.default_executor()
    with pytest.raises(parallel.cf.process.BrokenProcessPool) as err:
        parallel.run_chunks(_die, [range(1)] * 2, lambda c: (signal.SIGKILL,), pool)
    text = str(err.value)
    assert "killed by signal 9 (SIGKILL)" in text and "memory" in text
    assert f"{parallel.WORKERS_ENV}=2" in text and "seeds" in text
    # the broken workers are replaced: the next run has workers anew
    assert parallel.run_chunks(abs, [range(1)] * 2, lambda c: (-1,), pool) == [1, 1]
    parallel.release_pools()


INTERRUPTED = """
import json, os, signal, threading, time
from fql.runtime import parallel
pool = parallel.process_pool(2)
assert pool.submit(abs, -1).result() == 1
print(json.dumps(sorted(pool._processes)), flush=True)
threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT)).start()  # Ctrl-C under the run
try:
    parallel.run_chunks(time.sleep, [range(1)] * 4, lambda c: (120,), pool)
except KeyboardInterrupt:
    print(json.dumps(sorted(pool._processes)), flush=True)  # none: ended with the interrupt
input()  # the test has looked at the workers
print(parallel.run_chunks(abs, [range(1)] * 2, lambda c: (-3,), pool), flush=True)
"""


def test_an_interrupted_run_ends_its_workers_at_once_and_the_pool_serves_the_next_run():
    # without that, the workers compute their chunks (two minutes here) for nothing, and the
    # interrupted process waits for them before it can exit
    env = {**os.environ, parallel.WORKERS_ENV: "2"}
    env.pop(parallel.SCHEDULER_ENV, None)
    owner = subprocess.Popen([sys.executable, "-c", INTERRUPTED], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True, env=env)
    workers: list[int] = []
    try:
        workers = json.loads(owner.stdout.readline())
        assert len(workers) == 2
        assert json.loads(owner.stdout.readline()) == []
        assert wait_until(lambda: all(gone(w) for w in workers)), \
            [w for w in workers if not gone(w)]
        out, _ = owner.communicate("\n", timeout=60)
        assert owner.returncode == 0 and out.strip() == "[3, 3]"
    finally:
        owner.kill()
        owner.wait(timeout=30)
        for w in workers:
            if not gone(w):
                os.kill(w, signal.SIGKILL)
