"""One job of ``workflow/Snakefile``, run by Snakemake in the output folder:

    python -m fql.pipeline.job NOTEBOOK PARAMETERS_JSON OUTPUT ...  # a notebook, by papermill
    python -m fql.pipeline.job --report QUICK STEMS_JSON README.md  # the report; the store pruned

With ``$FQL_STATUS_DIR`` set, the job writes its state to ``<name>.json`` there and names
``<name>.training`` to its trainer (:mod:`fql.pipeline.live` reads both). However it ends
otherwise (Ctrl-C, SIGTERM, its parent gone, its kernel dead, a failed cell) it leaves no partial
result: it kills what it started, by id, and deletes the outputs its rule declares, their
temporary files and the key locks of the model store that no process holds (a killed training's).
Exit codes: 0, 1 failed, 130 interrupted.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import signal
import sys
import threading
import time
from pathlib import Path

from fql.storage.paths import ROOT

STATUS_ENV = "FQL_STATUS_DIR"
FAILED = Path(".snakemake/failed")  # executed copies of failed runs, in the output folder
stopping = threading.Event()


class Status:
    """The job's state, ``$FQL_STATUS_DIR/<name>.json`` (nothing without the variable)."""

    def __init__(self, name: str) -> None:
        folder = os.environ.get(STATUS_ENV)
        self.path = Path(folder) / f"{name}.json" if folder else None
        self.state = {"name": name, "state": "running", "started": time.time()}
        self.write()

    def write(self, **fields) -> None:
        self.state.update(fields)
        if self.path is not None:
            with contextlib.suppress(OSError):
                tmp = self.path.with_name(f".{self.path.name}.tmp")
                tmp.write_text(json.dumps(self.state), encoding="utf-8")
                os.replace(tmp, self.path)

    def on_cell_start(self, cell, cell_index: int, **_) -> None:
        """nbclient's hook: the code cell that starts (its first line), or the stop."""
        if stopping.is_set():
            raise KeyboardInterrupt
        lines = [ln.strip() for ln in str(cell.get("source", "")).splitlines() if ln.strip()]
        if cell.get("cell_type") == "code" and lines:
            self.write(cell=cell_index + 1, source=next((ln for ln in lines if ln[0] != "#"), lines[0]))


def _stop(signum, frame) -> None:
    """Ctrl-C, SIGTERM: kill the kernel and its workers, then unwind."""
    import logging

    import psutil

    if not stopping.is_set():
        stopping.set()
        logging.disable(logging.CRITICAL)  # the kernel's client, seeing it die, says nothing
        children = psutil.Process().children(recursive=True)
        for child in children:
            with contextlib.suppress(psutil.Error):
                child.kill()
        psutil.wait_procs(children, timeout=5)
        raise KeyboardInterrupt


def _watch(parent: int) -> None:
    """SIGTERM to this job once its parent (Snakemake) is gone."""
    while os.getppid() == parent:
        time.sleep(0.5)
    os.kill(os.getpid(), signal.SIGTERM)


def clean(outputs: list[str], models: Path = Path("models")) -> None:
    """Delete ``outputs`` with their temporary files, and every key lock of ``models`` that no
    process holds with its model's temporary files."""
    for out in map(Path, outputs):
        for f in [out, *out.parent.glob(f".{out.name}.*.tmp"), out.parent / f".{out.stem}.running.ipynb"]:
            f.unlink(missing_ok=True)
    for lock in models.glob(".*.lock.tmp"):
        with contextlib.suppress(OSError), open(lock, "a") as fh:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)  # raises while a training holds it
            for f in [*models.glob(f".{lock.name[1:].removesuffix('.lock.tmp')}.*.tmp"), lock]:
                f.unlink()


def run_notebook(notebook: Path, params: dict, status: Status) -> None:
    sys.modules.setdefault("rfc3987_syntax", None)  # nbformat's optional IRI checker: 1 s, unused
    import papermill

    from fql.model.progress import ENV
    from fql.pipeline.executed import write_scrubbed

    if status.path is not None:
        os.environ[ENV] = str(status.path.with_suffix(".training"))  # inherited by the kernel
    status.write(cells=len(json.loads(notebook.read_text(encoding="utf-8"))["cells"]) + 1)
    tmp, failed = Path(f"notebooks/.{notebook.stem}.running.ipynb"), FAILED / f"{notebook.stem}.ipynb"
    tmp.parent.mkdir(parents=True, exist_ok=True)
    try:
        papermill.execute_notebook(str(notebook), str(tmp), parameters=params, kernel_name="python3",
                                   progress_bar=False, log_output=False, cwd=str(ROOT),
                                   start_timeout=120, extra_arguments=["--log-level=CRITICAL"],
                                   on_cell_start=status.on_cell_start)
    except papermill.PapermillExecutionError:
        if not stopping.is_set():
            failed.parent.mkdir(parents=True, exist_ok=True)
            os.replace(tmp, failed)
        raise
    write_scrubbed(tmp)
    os.replace(tmp, f"notebooks/{notebook.stem}.ipynb")
    failed.unlink(missing_ok=True)


def failure(exc: BaseException) -> str:
    ename, evalue = getattr(exc, "ename", type(exc).__name__), getattr(exc, "evalue", str(exc))
    if ename == "DeadKernelError":
        return f"its kernel died ({evalue}): rerun; if it dies again, run it alone and check its memory use"
    cell = getattr(exc, "exec_count", None)
    return f"failed{f' in cell [{cell}]' if cell is not None else ''}: {ename}: {evalue}"


def main(argv: list[str]) -> int:
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _stop)
    with contextlib.suppress(Exception):  # the kernel's orphans (its dead worker pool) come here
        __import__("ctypes").CDLL(None).prctl(36, 1)  # Linux PR_SET_CHILD_SUBREAPER
    threading.Thread(target=_watch, args=(os.getppid(),), daemon=True).start()
    report = argv[0] == "--report"
    name, outputs = ("report", argv[3:]) if report else (Path(argv[0]).stem, argv[2:])
    status, t0, message = Status(name), time.perf_counter(), ""
    try:
        if report:
            from fql.pipeline.report import write_report
            from fql.storage.paths import Paths
            from fql.storage.store import prune_models

            write_report(Paths(Path.cwd()), json.loads(argv[2]), argv[1] == "True")
            pruned = prune_models(Paths(Path.cwd()))
            message = f"deleted {len(pruned)} model file(s) no key can reach" if pruned else ""
        else:
            run_notebook(Path(argv[0]), json.loads(argv[1]), status)
    except BaseException as exc:  # noqa: BLE001 (every way out leaves no partial result)
        interrupted = stopping.is_set() or isinstance(exc, KeyboardInterrupt)
        with contextlib.suppress(KeyboardInterrupt):
            _stop(0, None)  # the kernel and its workers go, if they have not
        clean(outputs)
        status.write(state="interrupted" if interrupted else "failed", message=failure(exc),
                     seconds=time.perf_counter() - t0)
        if not interrupted:
            print(f"error: {name} {failure(exc)}", file=sys.stderr, flush=True)
        os._exit(130 if interrupted else 1)  # not the killed kernel's client's clean-up: it talks
    status.write(state="ran", seconds=time.perf_counter() - t0, message=message)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
