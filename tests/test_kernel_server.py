"""Kernels forked from one warm process (fql.pipeline.kernel_server): what they run, where they
run, and that signals, kills and a closed server reach them as they reach a usual kernel."""

from __future__ import annotations

import asyncio
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fql.pipeline import kernel_server as ks

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with ks.started(tmp_path_factory.mktemp("kernels")) as srv:
        assert srv.address() is not None
        yield srv


async def _start(manager_class, env=None):
    """A kernel in ``env`` (default: this process's; the tests give the server's, as the runner
    does: a library loaded by an earlier test may have added variables to this process's)."""
    km = manager_class(kernel_name="python3")
    await km.start_kernel(extra_arguments=["--log-level=CRITICAL"], cwd=str(ROOT),
                          env=dict(os.environ if env is None else env))
    kc = km.client()
    kc.start_channels()
    await kc.wait_for_ready(timeout=60)
    return km, kc


async def _run(kc, code: str, timeout: float = 60) -> tuple[dict, str]:
    out: list[str] = []

    def hook(msg):
        if msg["msg_type"] == "stream":
            out.append(msg["content"]["text"])
    reply = await kc.execute_interactive(code, output_hook=hook, timeout=timeout)
    return reply["content"], "".join(out)


async def _stop(km, kc) -> None:
    kc.stop_channels()
    await km.shutdown_kernel(now=True)


FACTS = ("import json, os, sys; print(json.dumps({'pid': os.getpid(), 'ppid': os.getppid(), "
         "'numpy': 'numpy' in sys.modules, 'cwd': os.getcwd(), "
         "'parent': os.environ.get('JPY_PARENT_PID'), "
         "'numba_cache': os.environ.get('NUMBA_CACHE_DIR'), 'sid': os.getsid(0), "
         "'path': sys.path, 'pandas': pandas_defaults()}))")
PANDAS = ("def pandas_defaults():\n"  # pandas decides some display defaults when imported
          "    import pandas as pd\n"
          "    wide = pd.DataFrame([[1.0] * 30] * 3)\n"
          "    now = {k: pd.get_option(k) for k in ('display.max_columns', 'display.width')}\n"
          "    pd.reset_option('display.max_columns')\n"
          "    return now, pd.get_option('display.max_columns'), repr(wide)\n")


def _facts(manager_class, env) -> dict:
    async def go():
        km, kc = await _start(manager_class, env)
        try:
            content, text = await _run(kc, PANDAS + FACTS)
            assert content["status"] == "ok", content
            return json.loads(text)
        finally:
            await _stop(km, kc)
    return asyncio.run(go())


def test_a_kernel_is_forked_from_the_server_in_the_callers_folder_and_environment(server):
    from jupyter_client import AsyncKernelManager

    facts = _facts(ks.kernel_manager_class(server.address()), server.environment)
    usual = _facts(AsyncKernelManager, server.environment)
    assert facts["ppid"] == server.process.pid and usual["ppid"] == os.getpid()
    assert facts["numpy"] and not usual["numpy"]  # preloaded: imported before the first cell
    assert facts["cwd"] == usual["cwd"] == str(ROOT)
    assert facts["path"] == usual["path"]  # the module search path of ``python -m``
    assert facts["pandas"] == usual["pandas"]  # pandas' defaults as if imported in a kernel
    assert facts["parent"] == str(os.getpid())  # the kernel manager's variable, not the server's
    assert facts["numba_cache"]  # what the preloaded package set in its environment
    assert facts["sid"] == facts["pid"]  # a session of its own, as a usual kernel


def test_another_environment_or_no_server_starts_the_kernel_the_usual_way(server):
    other = {**server.environment, "FQL_TEST_OTHER_ENVIRONMENT": "1"}
    facts = _facts(ks.kernel_manager_class(server.address()), other)
    assert facts["ppid"] == os.getpid() and not facts["numpy"]
    facts = _facts(ks.kernel_manager_class(str(ROOT / "no-such-server.sock")), server.environment)
    assert facts["ppid"] == os.getpid() and not facts["numpy"]


SAME = ("import hashlib, numpy as np; from fql.model.config import PAPER; "
        "from fql.model.train import train_batch; "
        "out = train_batch(PAPER.replace(episodes=50), [0.2, 0.3], [0, 1], executor=None); "
        "print(hashlib.sha256(out.q.tobytes()).hexdigest(), np.random.random() < 2)")


def test_a_forked_kernel_computes_what_a_usual_kernel_computes(server):
    from jupyter_client import AsyncKernelManager

    async def go(manager_class):
        km, kc = await _start(manager_class, server.environment)
        try:
            content, text = await _run(kc, SAME)
            assert content["status"] == "ok", content
            return text
        finally:
            await _stop(km, kc)
    forked = asyncio.run(go(ks.kernel_manager_class(server.address())))
    usual = asyncio.run(go(AsyncKernelManager))
    assert forked == usual and forked.endswith("True\n")


def _gone(pid: int, within: float = 15.0) -> bool:
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    return False


def test_an_interrupt_reaches_the_forked_kernel_which_goes_on(server):
    async def go():
        km, kc = await _start(ks.kernel_manager_class(server.address()), server.environment)
        try:
            kc.execute("import time; time.sleep(60)")
            await asyncio.sleep(1.0)
            await km.interrupt_kernel()
            reply = await kc.get_shell_msg(timeout=20)
            assert reply["content"]["status"] == "error"
            assert reply["content"]["ename"] == "KeyboardInterrupt"
            content, text = await _run(kc, "print(6 * 7)")
            assert text == "42\n"
        finally:
            await _stop(km, kc)
    asyncio.run(go())


def test_a_killed_client_takes_its_kernel_and_the_kernels_exit_status_is_the_clients(server):
    async def go():
        km, kc = await _start(ks.kernel_manager_class(server.address()), server.environment)
        content, text = await _run(kc, "import os; print(os.getpid())")
        pid = int(text)
        client = km.provisioner.process
        client.kill()  # SIGKILL cannot be passed on: the server sees the client go
        assert _gone(pid), "the forked kernel outlived its killed client"
        kc.stop_channels()
        await km.shutdown_kernel(now=True)
        km2, kc2 = await _start(ks.kernel_manager_class(server.address()), server.environment)
        kc2.execute("import os; os._exit(3)")
        code = await asyncio.to_thread(km2.provisioner.process.wait, 20)
        kc2.stop_channels()
        return code
    assert asyncio.run(go()) == 3


def test_closing_the_server_ends_the_kernels_it_still_has(tmp_path):
    async def go(srv):
        km, kc = await _start(ks.kernel_manager_class(srv.address()), srv.environment)
        content, text = await _run(kc, "import os; print(os.getpid())")
        kc.stop_channels()
        return km, int(text)

    with ks.started(tmp_path) as srv:
        km, pid = asyncio.run(go(srv))
    assert _gone(pid)
    assert srv.process.returncode == 0


def test_the_switch_is_checked_and_off_starts_no_server(tmp_path, monkeypatch):
    monkeypatch.setenv(ks.DISABLE_ENV, "2")
    with pytest.raises(ValueError, match=r"FQL_FORK_KERNELS='2' is invalid: allowed 1 .* or 0"):
        ks.enabled()
    monkeypatch.setenv(ks.DISABLE_ENV, "0")
    with ks.started(tmp_path) as srv:
        assert srv.address() is None and srv.process is None


def test_the_cached_compiled_code_is_loaded_before_any_call(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    fill = "from fql.model import compiled; compiled._maximum(1.0, 2.0)"
    subprocess.run([sys.executable, "-c", fill], env=env, cwd=ROOT, check=True)
    check = ("from fql.model import compiled; from fql.pipeline.kernel_server import load_compiled; "
             "before = len(compiled._maximum.signatures); n = load_compiled(['fql.model.compiled']); "
             "print(before, n, len(compiled._maximum.signatures))")
    out = subprocess.run([sys.executable, "-c", check], env=env, cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout.split()
    assert out[0] == "0" and int(out[1]) >= 1 and out[2] == "1"


PARENT_BODY = '''import os, pathlib
pathlib.Path(output_dir, "parent.txt").write_text(str(os.getppid()))
'''


@pytest.mark.xdist_group("checkout_lock")  # runs the runner, which takes the checkout's lock
def test_the_runner_forks_kernels_when_two_notebooks_or_more_are_to_run(tmp_path):
    from test_reproduce import write_notebook

    from fql.pipeline import reproduce
    from fql.storage.paths import Paths

    nbs = [write_notebook(tmp_path / "nb" / f"0{i}_parent.ipynb", 'output_dir = "results"\nquick = False',
                          PARENT_BODY.replace("parent.txt", f"parent{i}.txt")) for i in range(2)]
    paths = Paths(tmp_path / "out")

    def parents() -> set[int]:
        return {int(p.read_text()) for p in paths.root.glob("parent*.txt")}

    reproduce.run(nbs, paths, False, report=False, log=lambda *a, **k: None, lanes=1)
    (server,) = parents()
    assert server != os.getpid()  # both from the server, a child of this process
    for p in paths.root.glob("parent*.txt"):
        p.unlink()
    reproduce.run(nbs, paths, False, force=True, report=False, log=lambda *a, **k: None,
                  lanes=2)
    assert len(parents()) == 1 and parents() != {server}  # one server per run
    for p in paths.root.glob("parent*.txt"):
        p.unlink()
    reproduce.run(nbs[:1], paths, False, force=True, report=False, log=lambda *a, **k: None)
    assert parents() == {os.getpid()}  # one notebook to run: started the usual way


def test_a_client_that_sends_nonsense_or_goes_at_once_leaves_the_server_serving(server):
    import socket

    for payload in (b"", b"\x00\x00\x00\x05nonse", b"\x00\x00\x00\x02[]"):
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        s.connect(server.address())
        s.sendall(payload)
        s.close()
    facts = _facts(ks.kernel_manager_class(server.address()), server.environment)
    assert facts["ppid"] == server.process.pid and server.process.poll() is None


@pytest.mark.xdist_group("checkout_lock")  # runs the runner, which takes the checkout's lock
def test_a_bad_switch_stops_the_runner_before_any_work(tmp_path, capsys, monkeypatch):
    from fql.pipeline import reproduce

    monkeypatch.setenv(ks.DISABLE_ENV, "yes")
    code = reproduce.main(["--output", str(tmp_path / "out")])
    assert code == 2
    assert capsys.readouterr().err.startswith("error: FQL_FORK_KERNELS='yes' is invalid: allowed 1")
    assert not (tmp_path / "out").exists()
