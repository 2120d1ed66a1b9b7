"""Executors: results do not depend on the executor, the number of workers or the split of the
agents; a real dask.distributed cluster (two worker processes on 127.0.0.1) gives the same bits."""

import concurrent.futures as cf
import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fql.model.config import PAPER
from fql.model.train import train_batch, train_batch_numpy
from fql.planners.tabular import TabularGrid, step_pairs, tabular_generator, train_tabular
from fql.planners.tabular_compiled import train_tabular_compiled
from fql.runtime import parallel
from fql.storage.paths import ROOT

CFG = PAPER.replace(episodes=150, trace_lambda=0.3, p_greedy_final=0.9)
SIZES = np.repeat([0.1, 0.2, 0.3, 0.4], 3)
SEEDS = np.tile([0, 1, 2], 4)


def train(executor):
    return train_batch(CFG, SIZES, SEEDS, snapshot_every=50, executor=executor)


def same(a, b):
    return (np.array_equal(a.q, b.q) and np.array_equal(a.snapshots, b.snapshots)
            and np.array_equal(a.td_abs, b.td_abs) and np.array_equal(a.steps, b.steps))


@pytest.fixture(scope="module")
def inline():
    return train(None)


def test_one_and_two_process_workers_are_bit_identical(inline):
    with cf.ProcessPoolExecutor(1) as one, cf.ProcessPoolExecutor(2) as two:
        assert same(train(one), inline)
        assert same(train(two), inline)
    assert same(inline, train_batch_numpy(CFG, SIZES, SEEDS, snapshot_every=50))


def test_the_split_of_the_agents_does_not_change_the_result(inline, monkeypatch):
    for per_worker in (1, 3, 100):
        monkeypatch.setattr(parallel, "CHUNKS_PER_WORKER", per_worker)
        with cf.ThreadPoolExecutor(2) as pool:
            assert same(train(pool), inline)
    # an agent's q-table does not depend on which agents are trained beside it
    alone = train_batch(CFG, SIZES[5:6], SEEDS[5:6], executor=None).q[0]
    assert np.array_equal(alone, inline.q[5])


def test_split_covers_every_item_in_order():
    for n in (1, 2, 7, 120):
        for workers in (1, 2, 5):
            chunks = parallel.split(n, workers)
            assert [i for c in chunks for i in c] == list(range(n))


def test_default_executor_follows_the_environment(monkeypatch):
    monkeypatch.delenv(parallel.SCHEDULER_ENV, raising=False)
    monkeypatch.setenv(parallel.WORKERS_ENV, "1")
    assert parallel.default_executor() is None
    monkeypatch.setenv(parallel.WORKERS_ENV, "2")
    pool = parallel.default_executor()
    assert isinstance(pool, parallel.LocalPool) and parallel.executor_workers(pool) == 2
    assert parallel.default_executor() is pool  # created once, reused
    monkeypatch.setenv(parallel.WORKERS_ENV, "zero")
    with pytest.raises(ValueError, match="FQL_WORKERS='zero' is invalid: allowed an integer in \\[1, "):
        parallel.default_executor()


def test_the_progress_bar_advances_by_chunks(monkeypatch):
    seen = []

    class Bar:
        def update(self, k):
            seen.append(k)

        def close(self):
            seen.append("closed")

    from fql.model import train as train_module
    monkeypatch.setattr(train_module, "progress_bar", lambda total, enabled, desc="": Bar())
    with cf.ThreadPoolExecutor(2) as pool:
        train_batch(CFG, SIZES, SEEDS, executor=pool, progress=True)
    assert seen[-1] == "closed" and sum(seen[:-1]) == SIZES.size * CFG.episodes
    assert len(seen) > 2


def test_dask_local_cluster_is_bit_identical(inline):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        executor = client.get_executor()
        assert parallel.executor_workers(executor) == 2
        assert same(train(executor), inline)
        # tabular Q-learning on the cluster too
        cfg = PAPER.replace(episodes=150)
        grid = TabularGrid.like_fis(cfg)
        gens = [tabular_generator(cfg.seed, s, i) for s, i in zip(SIZES, SEEDS, strict=True)]
        shape = (grid.n_d, grid.n_v, grid.d_range, grid.v_range)
        q, steps = train_tabular_compiled(cfg, SIZES, gens, shape, step_pairs(cfg.actions, (1.0,)),
                                          executor=executor)
        ref = train_tabular(cfg, SIZES, SEEDS, grid, compiled=False)
        assert np.array_equal(q, ref.q) and np.array_equal(steps, ref.steps)
        # and through the environment variable that points make reproduce at a scheduler
        with pytest.MonkeyPatch.context() as mp:
            from fql.model import train as train_module
            mp.setattr(train_module, "INLINE_WORK", 0)
            mp.setenv(parallel.SCHEDULER_ENV, cluster.scheduler_address)
            assert same(train("default"), inline)
            parallel._CLIENTS.pop(cluster.scheduler_address).close()


def tls_files(folder):
    """A CA and one certificate for 127.0.0.1 signed by it (PEM), made with openssl."""
    def run(*args):
        subprocess.run(["openssl", *args], cwd=folder, check=True, capture_output=True, timeout=60)

    run("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2", "-keyout", "ca.key",
        "-out", "ca.pem", "-subj", "/CN=fql test CA")
    run("req", "-newkey", "rsa:2048", "-nodes", "-keyout", "node.key", "-out", "node.csr",
        "-subj", "/CN=127.0.0.1")
    (folder / "ext").write_text("subjectAltName=IP:127.0.0.1\n")
    run("x509", "-req", "-in", "node.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial",
        "-days", "2", "-out", "node.pem", "-extfile", "ext")
    return folder / "ca.pem", folder / "node.pem", folder / "node.key"


TRAIN_ON_SCHEDULER = """
import hashlib
from fql.model import train
from test_parallel import CFG, SEEDS, SIZES
train.INLINE_WORK = 0
r = train.train_batch(CFG, SIZES, SEEDS, snapshot_every=50)
print(hashlib.sha256(r.q.tobytes() + r.snapshots.tobytes()).hexdigest())
"""


def test_a_tls_scheduler_is_used_through_dask_s_tls_settings_as_the_readme_says(inline, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    if shutil.which("openssl") is None:
        pytest.skip("openssl is needed to make the certificates")
    from distributed.security import Security

    ca, cert, key = tls_files(tmp_path)
    security = Security(tls_ca_file=str(ca), tls_scheduler_cert=str(cert), tls_scheduler_key=str(key),
                        tls_worker_cert=str(cert), tls_worker_key=str(key), tls_client_cert=str(cert),
                        tls_client_key=str(key), require_encryption=True)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, protocol="tls",
                                  host="127.0.0.1", security=security, dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tls://")
        env = {**os.environ, parallel.SCHEDULER_ENV: address,
               "PYTHONPATH": os.pathsep.join([str(Path(__file__).parent), str(ROOT)])}
        run = [sys.executable, "-c", TRAIN_ON_SCHEDULER]
        bare = subprocess.run(run, env=env, capture_output=True, text=True, timeout=300)
        assert bare.returncode != 0 and "needs dask's TLS settings" in bare.stderr
        env.update({"DASK_DISTRIBUTED__COMM__TLS__CA_FILE": str(ca),
                    "DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT": str(cert),
                    "DASK_DISTRIBUTED__COMM__TLS__CLIENT__KEY": str(key),
                    "DASK_DISTRIBUTED__COMM__REQUIRE_ENCRYPTION": "True"})
        r = subprocess.run(run, env=env, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
    digest = hashlib.sha256(inline.q.tobytes() + inline.snapshots.tobytes()).hexdigest()
    assert r.stdout.split()[-1] == digest
