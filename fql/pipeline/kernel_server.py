"""Notebook kernels forked from one warm process, so that a run pays the kernels' start once.

Every notebook runs in a kernel of its own. Started the usual way, each kernel spends about two
seconds of CPU before its first cell: the Python start, ipykernel, numpy, pandas, matplotlib,
numba and the package. :func:`serve` does that once per run and then forks one child per kernel;
each child becomes the kernel that ``python -m ipykernel_launcher`` would have started, in the
caller's working folder, environment and standard streams, in a session of its own.

- :func:`serve` (``python kernel_server.py serve SOCKET``, in the project's folder): binds the Unix socket
  ``SOCKET`` at once, imports :data:`PRELOAD`, then answers requests; it exits when its standard
  input closes (the runner ended), killing the kernels it still has.
- :func:`connect` (``python -S kernel_server.py connect SOCKET -- KERNEL_COMMAND...``): the
  command the kernel manager starts in place of ``KERNEL_COMMAND``. It hands its standard
  streams, working folder, environment and arguments to the server, passes on every signal it
  gets (interrupt, terminate, hang-up, quit) to the forked kernel's process group, and exits
  with the kernel's status. If the server is gone, refuses, or the kernel command is not
  ``python -m ipykernel_launcher``, it becomes ``KERNEL_COMMAND`` itself (``os.execv``): a
  kernel started the usual way.
- The server refuses a request whose environment differs from its own in anything but
  :data:`PER_KERNEL_ENV`: the preloaded modules read theirs when imported (``NUMBA_CACHE_DIR``,
  ``MPLBACKEND``, ``PYTHONHASHSEED``...), so a kernel with another environment starts the usual
  way.
- If the client is killed (``SIGKILL`` cannot be passed on), the server kills its kernel.

A forked kernel computes what a kernel started the usual way computes: its modules are the same
files, imported in the same environment; random streams are seeded by the notebooks (and
Python's ``random`` is reseeded in every child, numpy's legacy global stream too). Only the
standard library is imported at module level, so that :func:`connect` starts in milliseconds.
"""

from __future__ import annotations

import contextlib
import json
import os
import selectors
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

DISABLE_ENV = "FQL_FORK_KERNELS"  # "0": the runner starts every kernel the usual way
# variables that may differ between the server and a kernel: set by the kernel manager for each
# kernel, by pytest for each test phase, and the terminal's size; no preloaded module reads them
# when imported
PER_KERNEL_ENV = ("JPY_PARENT_PID", "PYTEST_CURRENT_TEST", "COLUMNS", "LINES")
PRELOAD = ("fql.model.compiled",  # first: it sets NUMBA_CACHE_DIR before numba is imported
           "numpy", "pandas", "numba", "matplotlib", "matplotlib.pyplot", "IPython",
           "ipykernel.kernelapp", "ipykernel.ipkernel", "fql.model.train", "fql.model.protocols",
           "fql.model.policy", "fql.storage.store", "fql.studies.experiments", "fql.views.plots",
           "fql.pipeline.report", "fql.planners.tabular_compiled",
           "fql.planners.dp_compiled", "fql.planners.search_compiled")
WORTH_IT = 2  # kernels a run starts from which the server pays for itself (its start: 1.9 s
# of CPU once; a kernel started the usual way: about 2 s each, under 1 s for a notebook that
# imports little)
FORWARDED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT)
LAUNCHER = ("-m", "ipykernel_launcher")  # the kernel command after the interpreter
_HEADER = struct.Struct("!I")  # length of the JSON message that follows


def _send(sock: socket.socket, message: dict, fds: Sequence[int] = ()) -> None:
    data = json.dumps(message).encode()
    payload = _HEADER.pack(len(data)) + data
    if fds:
        socket.send_fds(sock, [payload], list(fds))
    else:
        sock.sendall(payload)


def _receive(sock: socket.socket, max_fds: int = 0) -> tuple[dict | None, list[int]]:
    """One message and the file descriptors sent with it; ``(None, [])`` at end of stream."""
    fds: list[int] = []
    if max_fds:
        data, fds, _, _ = socket.recv_fds(sock, 1 << 20, max_fds)
    else:
        data = sock.recv(1 << 20)
    while len(data) < _HEADER.size or len(data) < _HEADER.size + _HEADER.unpack_from(data)[0]:
        more = sock.recv(1 << 20)
        if not more:
            for fd in fds:
                os.close(fd)
            return None, []
        data += more
    n = _HEADER.unpack_from(data)[0]
    return json.loads(data[_HEADER.size:_HEADER.size + n]), fds


# ---- the client: what the kernel manager starts ----------------------------------------------
def connect(address: str, command: Sequence[str]) -> None:
    """Have the server at ``address`` fork the kernel ``command`` (``[python, -m,
    ipykernel_launcher, ...]``) and stand in for it until it exits; or become ``command``."""
    pid = None
    if tuple(command[1:3]) == LAUNCHER:
        try:
            sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            sock.connect(address)
            _send(sock, {"argv": list(command[3:]), "cwd": os.getcwd(), "env": dict(os.environ)},
                  fds=(0, 1, 2))
            reply, _ = _receive(sock)
            pid = None if reply is None else reply.get("pid")
            if reply is not None and reply.get("differ"):
                print("kernel started the usual way: its environment is not the kernel server's "
                      f"in {', '.join(reply['differ'])}", file=sys.stderr, flush=True)
        except OSError:
            pid = None
    if pid is None:  # no server, or it refused: the kernel the usual way
        os.execv(command[0], list(command))

    def forward(signum: int, frame: object) -> None:
        try:
            os.killpg(pid, signum)  # the kernel leads its own session (and process group)
        except OSError:
            pass

    for s in FORWARDED:
        signal.signal(s, forward)
    status, _ = _receive(sock)  # a signal interrupts the wait; the call resumes (PEP 475)
    if status is None:  # the server died: so did its kernels
        os._exit(1)
    code = status["status"]
    if code < 0:  # killed by a signal: die of it too
        for s in FORWARDED:
            signal.signal(s, signal.SIG_DFL)
        os.kill(os.getpid(), -code)
    os._exit(code)


# ---- the server ------------------------------------------------------------------------------
def environment_differences(env: dict[str, str], mine: dict[str, str]) -> list[str]:
    """The variables in which ``env`` differs from ``mine`` (the server's at its start), but
    for :data:`PER_KERNEL_ENV`, sorted."""
    names = (set(env) | set(mine)) - set(PER_KERNEL_ENV)
    return sorted(k for k in names if env.get(k) != mine.get(k))


def _prepare_child(request: dict, fds: list[int], own: Sequence[socket.socket | int],
                   preload_env: dict[str, str]) -> None:
    """In the forked child: a session of its own, default signals, the caller's streams, folder
    and environment (with ``preload_env``, what the preloaded modules set in theirs when
    imported), fresh random seeds."""
    os.setsid()
    signal.set_wakeup_fd(-1)
    for s in (signal.SIGCHLD, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT):
        signal.signal(s, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    for thing in own:  # the server's sockets and pipe
        thing.close() if isinstance(thing, socket.socket) else os.close(thing)
    for target, fd in enumerate(fds):
        os.dup2(fd, target)
        os.close(fd)
    os.chdir(request["cwd"])
    os.environ.clear()
    os.environ.update(request["env"])
    os.environ.update(preload_env)
    sys.path[0] = os.getcwd()  # as for ``python -m``
    import random

    import numpy as np

    random.seed()
    np.random.seed()
    _as_imported_in_a_kernel()


# pandas chooses this default when imported, from whether it runs in a Jupyter kernel (20) or
# not (0: fit the terminal's width); the server imported it outside a kernel
PANDAS_KERNEL_DEFAULTS = {"display.max_columns": 20}


def _as_imported_in_a_kernel() -> None:
    """Give the preloaded pandas the defaults its import would have chosen in a kernel
    (:data:`PANDAS_KERNEL_DEFAULTS`), as the current values and as what ``reset_option``
    restores."""
    if "pandas" not in sys.modules:
        return
    from pandas._config import config

    for key, value in PANDAS_KERNEL_DEFAULTS.items():
        config._registered_options[key] = config._registered_options[key]._replace(defval=value)
        config.set_option(key, value)


def run_kernel(argv: Sequence[str]) -> None:
    """``python -m ipykernel_launcher *argv`` in this process; returns when the kernel ends
    (the interpreter then exits as that command would, with its clean-up)."""
    import importlib.util
    import runpy

    parent = os.environ.get("JPY_PARENT_PID")  # read by ipykernel when imported (the server's)
    handle = [f"--IPKernelApp.parent_handle={parent}"] if parent else []
    sys.argv = [importlib.util.find_spec("ipykernel_launcher").origin, *argv, *handle]
    runpy.run_module("ipykernel_launcher", run_name="__main__", alter_sys=True)


def load_compiled(modules: Sequence[str]) -> int:
    """Load every compiled version that numba's disk cache holds of the compiled functions of
    ``modules`` (imported), so that forked kernels and their pool's workers start with them;
    returns how many were loaded. Only versions already on disk are loaded (an empty cache
    loads none: the kernels then compile as they would have); a cache numba cannot read is
    skipped."""
    from numba.core.registry import CPUDispatcher

    loaded = 0
    for name in modules:
        for obj in vars(sys.modules[name]).values():
            if not isinstance(obj, CPUDispatcher) or obj.__module__ != name:
                continue
            try:
                magic = obj.targetctx.codegen().magic_tuple()  # this machine's CPU and flags
                signatures = [key[0] for key in obj._cache._cache_file._load_index()
                              if key[1] == magic]
                for sig in signatures:
                    obj.compile(sig)
                    loaded += 1
            except Exception:  # noqa: BLE001, S112 (left for the kernel to load or compile)
                continue
    return loaded


def _status(wait_status: int) -> int:
    """``subprocess``'s return code of a wait status: the exit code, or minus the signal."""
    return -os.WTERMSIG(wait_status) if os.WIFSIGNALED(wait_status) else os.WEXITSTATUS(wait_status)


def serve(address: str, preload: Sequence[str] = PRELOAD,
          start_env: dict[str, str] | None = None) -> list[str] | None:
    """Bind ``address``, import ``preload``, then fork a kernel for each request until standard
    input closes (returns None). In each forked child it returns the kernel's arguments, for
    :func:`run_kernel`, with the child set up (:func:`_prepare_child`). ``start_env``: the
    environment the server was started with (default: the current one), which a kernel's must
    equal."""
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(address)
    listener.listen(64)  # requests wait here while the modules below are imported
    import importlib

    start_env = dict(os.environ if start_env is None else start_env)
    for name in preload:
        importlib.import_module(name)
    load_compiled(preload)
    preload_env = {k: v for k, v in os.environ.items() if start_env.get(k) != v}
    wake_r, wake_w = os.pipe()
    os.set_blocking(wake_w, False)
    signal.set_wakeup_fd(wake_w)
    signal.signal(signal.SIGCHLD, lambda *_: None)
    selector = selectors.DefaultSelector()
    selector.register(listener, selectors.EVENT_READ, "listen")
    selector.register(wake_r, selectors.EVENT_READ, "child")
    selector.register(sys.stdin.fileno(), selectors.EVENT_READ, "stdin")
    child = False
    kernels: dict[int, socket.socket] = {}  # pid -> the client's connection
    by_connection: dict[socket.socket, int] = {}
    try:
        while True:
            for key, _ in selector.select():
                if key.data == "stdin":
                    if not os.read(sys.stdin.fileno(), 4096):
                        return  # the runner is gone: the kernels go with it (finally)
                elif key.data == "listen":
                    conn, _ = listener.accept()
                    try:  # a client that goes, or sends what is not a request, is refused
                        request, fds = _receive(conn, max_fds=3)
                        differ = ([] if not isinstance(request, dict)
                                  else environment_differences(dict(request["env"]), start_env))
                        bad = not isinstance(request, dict) or len(fds) != 3 or bool(differ)
                    except (OSError, ValueError, KeyError, TypeError):
                        request, fds, differ, bad = None, [], [], True
                    if bad:
                        for fd in fds:
                            os.close(fd)
                        with contextlib.suppress(OSError):
                            _send(conn, {"pid": None, "differ": differ})
                        conn.close()
                        continue
                    own = [listener, wake_r, wake_w, conn, *by_connection]
                    pid = os.fork()
                    if pid == 0:
                        child = True
                        selector.close()
                        _prepare_child(request, fds, own, preload_env)
                        return list(request["argv"])
                    for fd in fds:
                        os.close(fd)
                    kernels[pid], by_connection[conn] = conn, pid
                    selector.register(conn, selectors.EVENT_READ, "client")
                    with contextlib.suppress(OSError):  # a client gone already: seen as closed
                        _send(conn, {"pid": pid})
                elif key.data == "child":  # reaped below, with every wake-up
                    while len(os.read(wake_r, 4096)) == 4096:
                        pass
                else:  # a client closed its end: it was killed; its kernel goes too
                    conn = key.fileobj
                    pid = by_connection.get(conn)
                    if pid is not None:
                        _kill(pid)
                    selector.unregister(conn)
            _reap(kernels, by_connection, selector)
    finally:
        if not child:
            for pid in kernels:
                _kill(pid)


def _kill(pid: int) -> None:
    """SIGKILL to the kernel ``pid`` and its process group (its pool's workers)."""
    for kill in (os.killpg, os.kill):
        try:
            kill(pid, signal.SIGKILL)
        except OSError:
            pass


def _reap(kernels: dict[int, socket.socket], by_connection: dict[socket.socket, int],
          selector: selectors.BaseSelector) -> None:
    """Tell each finished kernel's client its status."""
    while kernels:
        try:
            pid, wait_status = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return
        conn = kernels.pop(pid, None)
        if conn is None:
            continue
        del by_connection[conn]
        try:
            _send(conn, {"status": _status(wait_status)})
        except OSError:
            pass
        try:
            selector.unregister(conn)
        except (KeyError, ValueError):
            pass
        conn.close()


# ---- the runner's side -----------------------------------------------------------------------
def enabled() -> bool:
    """Whether kernels are forked: ``os.fork`` exists and ``FQL_FORK_KERNELS`` is not "0"."""
    raw = os.environ.get(DISABLE_ENV, "1")
    if raw not in ("0", "1"):
        raise ValueError(f"{DISABLE_ENV}={raw!r} is invalid: allowed 1 (fork the kernels from one "
                         "warm process, the default) or 0 (start each kernel the usual way)")
    return raw == "1" and hasattr(os, "fork") and hasattr(socket, "send_fds")


class Server:
    """The server of one run, started on the first :meth:`address` (a run with every notebook
    up to date starts none), its socket in ``folder``; :meth:`close` ends it. ``wanted`` False
    (the runner: fewer than :data:`WORTH_IT` notebooks to run) makes :meth:`address` None."""

    def __init__(self, folder: Path, wait: float = 10.0) -> None:
        self.path, self.wait = str(Path(folder) / "kernels.sock"), wait
        self.process: subprocess.Popen | None = None
        self.environment: dict[str, str] = {}  # the server's, which a kernel's must equal
        self.wanted = True
        self.lock = threading.Lock()

    def address(self) -> str | None:
        """The socket to connect to; None when not :func:`enabled` or if the server did not
        bind within ``wait`` s (kernels then start the usual way)."""
        with self.lock:
            if self.process is None:
                if not self.wanted or not enabled():
                    return None
                root = Path(__file__).resolve().parents[2]
                self.environment = dict(os.environ)
                self.process = subprocess.Popen(
                    [sys.executable, str(Path(__file__).resolve()), "serve", self.path],
                    stdin=subprocess.PIPE, start_new_session=True, cwd=root, env=self.environment)
                deadline = time.monotonic() + self.wait
                while (not os.path.exists(self.path) and self.process.poll() is None
                       and time.monotonic() < deadline):
                    time.sleep(0.01)
            alive = self.process.poll() is None and os.path.exists(self.path)
            return self.path if alive else None

    def close(self) -> None:
        """End the server (closing its standard input), and any kernel it still has."""
        with self.lock:
            if self.process is None:
                return
            with contextlib.suppress(OSError):
                self.process.stdin.close()
            try:
                self.process.wait(5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


@contextlib.contextmanager
def started(folder: Path) -> Iterator[Server]:
    """A :class:`Server` for the block, ended with it."""
    server = Server(folder)
    try:
        yield server
    finally:
        server.close()


def kernel_manager_class(address: str) -> type[Any]:
    """A jupyter kernel manager whose kernels come from the server at ``address``: the kernel
    command is wrapped in :func:`connect` (which falls back to the command itself)."""
    from jupyter_client import AsyncKernelManager

    class ForkedKernelManager(AsyncKernelManager):
        def format_kernel_cmd(self, extra_arguments: list[str] | None = None) -> list[str]:
            cmd = super().format_kernel_cmd(extra_arguments)
            return [sys.executable, "-S", str(Path(__file__).resolve()), "connect", address, "--",
                    *cmd]

    return ForkedKernelManager


def main(argv: Sequence[str]) -> None:
    if len(argv) >= 2 and argv[0] == "serve":
        start_env = dict(os.environ)  # before any import of the package changes it
        sys.path[0] = os.getcwd()  # the project's folder, as for ``python -m`` (not this one's)
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the runner ends the server (stdin, kill)
        kernel = serve(argv[1], start_env=start_env)
        if kernel is not None:  # a forked child: become the kernel
            run_kernel(kernel)
    elif len(argv) >= 4 and argv[0] == "connect" and argv[2] == "--":
        connect(argv[1], argv[3:])
    else:
        print("usage: kernel_server.py serve SOCKET | connect SOCKET -- KERNEL_COMMAND...",
              file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main(sys.argv[1:])
