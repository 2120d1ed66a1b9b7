"""``make reproduce``: run every notebook that is out of date through papermill, then the report.

    python -m fql.pipeline.reproduce [--quick] [--only NAME ...] [-p NAME VALUE ...] [--force]
                                     [--lanes N]

- Notebooks ``notebooks/*.ipynb`` run with kernel ``python3`` (papermill's Python API), each
  given ``output_dir`` ("results", or "results/quick" with ``--quick``) and ``quick``; the
  executed copies go to ``<output>/notebooks/``, and the kernel runs in that folder, as Jupyter
  runs a notebook's kernel in the notebook's folder (the links a notebook shows are relative to
  it: :func:`fql.pipeline.report.shown_section`).
- ``--lanes N`` (default ``$FQL_LANES``, else one per core): N notebooks run at once, each lane
  taking the next notebook when its last one ends; with 1 they run one after another in name
  order, with more the longest first (by the time each took last, from its stamp; name order for
  those never run). Notebooks share trained models only through the model store, whose per-key
  lock makes a notebook wait for the training another one has started
  (:func:`fql.storage.store.key_lock`), and each writes files of its own, so the results do not
  depend on the lanes. A notebook's outputs are the files its own kernel wrote
  (:mod:`fql.pipeline.kernel_setup`). After a failure no further notebook starts; those running
  finish.
- Parameters given with ``-p NAME VALUE`` (VALUE read as JSON or a Python literal, else a
  string) are checked against ``papermill.inspect_notebook`` before anything runs: an unknown
  name stops the run with an error naming it (papermill itself only warns).
- A notebook reruns only when it is out of date: its stamp ``<output>/.stamps/<stem>.json``
  holds a hash of the notebook's source, the package (every ``fql/**/*.py``),
  ``environment.txt`` and its parameters, and the hash of every file the notebook wrote; a
  change of any of them, or a missing or changed output, reruns it. A notebook writes all its outputs on every
  run; a file it wrote last time and not this time (a renamed figure) is deleted. Trained
  models are not outputs: they are a cache keyed by configuration hash (:mod:`fql.storage.store`).
- The executed copies are scrubbed of what changes from run to run (times, durations, paths,
  kernel ids, progress widgets: :mod:`fql.pipeline.executed`), so the same commit gives the
  same bytes and they are committed under ``results/notebooks/`` like the tables (the quick
  run's under ``results/quick/notebooks/`` are not).
- While a notebook runs, the terminal shows its cell, the time since it started and the
  training progress (:mod:`fql.pipeline.live`; each kernel reports to a file of its own): redrawn
  in place on a terminal, a plain line at most every 10 s otherwise.
- Interruption safety: a notebook executes into a temporary copy renamed on success, every
  result file is written atomically (:mod:`fql.storage.files`), and the stamp is written last. On
  Ctrl-C or SIGTERM the kernel is killed and temporary files are removed; the next run starts
  again where the stamps say.
- One run at a time per checkout (lock file :data:`fql.storage.paths.LOCK`): the full and the
  quick run share ``results/``. An output folder nested in another (``results/quick`` in
  ``results``) is outside the other's output scan and temporary-file cleanup.
- At the end ``<output>/README.md`` is written from the notebooks' report fragments
  (:mod:`fql.pipeline.report`), when every notebook has one (else it is left as it was, and
  the run says so); the stamps and executed copies of notebooks that no longer exist, and
  the model files no key can reach (:func:`fql.storage.store.prune_models`), are deleted.

Exit codes: 0 success, 1 a notebook failed or a file could not be written, 2 bad command line,
parameters or notebook file, or another run in this checkout, 130 interrupted.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import difflib
import fcntl
import hashlib
import json
import logging
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

INTERRUPTED = "interrupted: no partial results kept; rerun to finish"


def _interrupted_while_starting(signum, frame) -> None:
    """Ctrl-C or SIGTERM before :func:`main` handles them (the imports below): nothing has
    been written yet; the one line, exit 130, no traceback."""
    print(INTERRUPTED, file=sys.stderr, flush=True)
    os._exit(130)


if __name__ == "__main__":
    for _sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(_sig, _interrupted_while_starting)
    # jsonschema (under nbformat) imports this optional IRI-format checker when it is installed;
    # building its grammar takes about 2 s of the runner's start, and the notebook schema uses
    # no IRI format: the runner goes without it
    sys.modules.setdefault("rfc3987_syntax", None)

from fql.pipeline import kernel_server  # noqa: E402
from fql.pipeline.executed import write_scrubbed  # noqa: E402
from fql.pipeline.live import Live  # noqa: E402
from fql.storage.digest import package_digest, sha256_file  # noqa: E402
from fql.storage.files import write_text  # noqa: E402
from fql.storage.paths import LOCK, NOTEBOOKS, ROOT, SCRATCH, Paths  # noqa: E402

ENVIRONMENT = ROOT / "environment.txt"
RESERVED = ("output_dir", "quick")  # given by the pipeline to every notebook
PASSED_IF_DECLARED = ("progress",)  # given (False) when the notebook declares it; not in the stamp
NOT_OUTPUTS = ("notebooks", ".stamps", "models", "README.md")  # top-level names under <output>
RUNNING_SUFFIX = ".running.ipynb"
FAILED_SUFFIX = ".failed.ipynb"
LANES_ENV = "FQL_LANES"  # default of --lanes
KERNEL_SETUP = Path(__file__).with_name("kernel_setup.py")


class ParameterError(ValueError):
    """A parameter the notebook does not declare, or one the pipeline sets itself."""


class PipelineError(RuntimeError):
    """A failure outside any notebook; the message names the file and what to do."""


# ---- hashing ---------------------------------------------------------------------------------
def environment_digest(environment: Path = ENVIRONMENT) -> str:
    return sha256_file(environment) if environment.exists() else "missing"


# ---- notebooks and parameters ----------------------------------------------------------------
def discover(folder: Path = NOTEBOOKS) -> list[Path]:
    """Every notebook of ``folder`` in name order (hidden files skipped)."""
    return sorted(p for p in Path(folder).glob("*.ipynb") if not p.name.startswith("."))


def select(notebooks: list[Path], only: Sequence[str] | None) -> list[Path]:
    """The notebooks named in ``only`` (stem, file name or unique prefix such as ``03``)."""
    if not only:
        return notebooks
    chosen = []
    for name in only:
        stem = Path(name).name.removesuffix(".ipynb")
        hits = [p for p in notebooks if p.stem == stem] or [p for p in notebooks
                                                             if p.stem.startswith(stem)]
        if len(hits) != 1:
            raise ParameterError(f"--only {name!r} matches {len(hits)} notebooks: allowed one of "
                                 f"{[p.stem for p in notebooks]}")
        if hits[0] not in chosen:
            chosen.append(hits[0])
    return [p for p in notebooks if p in chosen]


def parse_value(text: str) -> Any:
    """A ``-p`` value: JSON (``[0.1, 0.2]``, ``3``, ``true``, ``null``), else a Python
    literal (``(0.1,)``, ``True``, ``None``), else the string itself."""
    try:
        return json.loads(text)
    except ValueError:
        pass
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def declared_parameters(notebook: Path) -> dict[str, dict]:
    import papermill

    try:
        return papermill.inspect_notebook(str(notebook))
    except Exception as exc:  # truncated, not JSON, not a notebook
        raise _unreadable(notebook, exc) from exc


def _unreadable(notebook: Path, exc: Exception) -> ParameterError:
    first = (str(exc).strip().splitlines() or [type(exc).__name__])[0][:200]
    return ParameterError(f"notebook file {_relative(notebook)} cannot be read as a notebook "
                          f"({type(exc).__name__}: {first}): restore it (git checkout -- "
                          f"{_relative(notebook)}) or remove it")


def check_parameters(notebook: Path, extra: dict[str, Any]) -> dict[str, dict]:
    """Raise :class:`ParameterError` naming any parameter of ``extra`` that ``notebook``'s
    ``parameters`` cell does not declare (with the closest declared name), any reserved one,
    or a notebook that lacks ``output_dir``/``quick``. Returns the declared parameters."""
    declared = declared_parameters(notebook)
    missing = [r for r in RESERVED if r not in declared]
    if missing:
        raise ParameterError(f"notebook {notebook.stem} does not declare {', '.join(missing)} in a "
                             f"cell tagged 'parameters' (every notebook must)")
    for name in extra:
        if name in RESERVED:
            raise ParameterError(f"parameter {name!r} is set by the pipeline: use "
                                 f"{'--output' if name == 'output_dir' else '--quick'}")
        if name not in declared:
            close = difflib.get_close_matches(name, list(declared), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ParameterError(f"unknown parameter {name!r} for notebook {notebook.stem}{hint}: "
                                 f"it declares {', '.join(sorted(declared))}")
    return declared


def stamp_key(notebook: Path, params: dict[str, Any],
              package: str | None = None, environment: str | None = None) -> str:
    """The hash a notebook's stamp must hold for it to be up to date."""
    blob = {"notebook": sha256_file(notebook),
            "package": package_digest() if package is None else package,
            "environment": environment_digest() if environment is None else environment,
            "parameters": {k: v for k, v in params.items() if k not in PASSED_IF_DECLARED}}
    return hashlib.sha256(json.dumps(blob, sort_keys=True, default=str).encode()).hexdigest()


# ---- outputs and stamps ----------------------------------------------------------------------
def _is_temp(path: Path) -> bool:
    n = path.name
    return (n.startswith(".") and n.endswith(".tmp")) or n.endswith(RUNNING_SUFFIX)


def own_files(output: Path) -> Iterator[Path]:
    """Every file under ``output``, except those of another output folder nested in it (a
    folder with its own ``.stamps``, such as ``results/quick`` in ``results``, or the scratch
    folder of notebooks run by hand, :data:`fql.storage.paths.SCRATCH`)."""
    for folder, dirs, files in os.walk(output):
        dirs[:] = sorted(d for d in dirs if not (Path(folder, d) / ".stamps").is_dir()
                         and Path(folder, d) != SCRATCH)
        for name in sorted(files):
            yield Path(folder, name)


def file_states(output: Path) -> dict[str, tuple[int, int, int]]:
    """``{relative path: (mtime_ns, size, inode)}`` of the files that can be outputs."""
    states = {}
    for p in own_files(output):
        rel = p.relative_to(output)
        if rel.parts[0] in NOT_OUTPUTS or _is_temp(p):
            continue
        with contextlib.suppress(FileNotFoundError):
            st = p.stat()
            states[rel.as_posix()] = (st.st_mtime_ns, st.st_size, st.st_ino)
    return states


def stamp_path(paths: Paths, notebook: Path) -> Path:
    return paths.root / ".stamps" / f"{notebook.stem}.json"


def executed_path(paths: Paths, notebook: Path, suffix: str = ".ipynb") -> Path:
    return paths.notebooks / f"{notebook.stem}{suffix}"


def read_stamp(path: Path) -> dict | None:
    try:
        stamp = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return stamp if isinstance(stamp, dict) else None


def up_to_date(paths: Paths, notebook: Path, key: str) -> bool:
    """Stamp present with ``key``, executed copy present, every recorded output unchanged."""
    stamp = read_stamp(stamp_path(paths, notebook))
    if stamp is None or stamp.get("key") != key or not executed_path(paths, notebook).exists():
        return False
    for rel, digest in stamp.get("outputs", {}).items():
        f = paths.root / rel
        if not f.is_file() or sha256_file(f) != digest:
            return False
    return True


def remove_temporaries(output: Path) -> list[Path]:
    """Delete temporary files left under ``output`` by an interrupted write."""
    removed = []
    for p in own_files(output):
        if _is_temp(p):
            with contextlib.suppress(OSError):
                p.unlink()
                removed.append(p)
    return removed


@contextlib.contextmanager
def checkout_lock(what: str, lock: Path | None = None) -> Iterator[None]:
    """One reproduce run at a time per checkout (``lock``, default :data:`LOCK`): runs into
    ``results`` and ``results/quick`` touch nested folders. ``what`` is written into the lock
    for the message a second run gives."""
    lock = LOCK if lock is None else Path(lock)
    try:
        fh = open(lock, "a+", encoding="utf-8")  # noqa: SIM115 (held for the whole run)
    except OSError as exc:
        raise PipelineError(f"cannot open the lock file {lock}: {exc.strerror}: make it writable "
                            f"(chmod u+w {lock}) or delete it, then rerun") from exc
    with fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.seek(0)
            holder = fh.read().strip() or "a run"
            raise ParameterError(f"another reproduce run is going on in this checkout ({holder}): "
                                 f"wait for it to end, then rerun (lock file {lock})") from None
        try:
            fh.seek(0)
            fh.truncate()
            fh.write(f"pid {os.getpid()}, writing {_relative(what)}\n")
            fh.flush()
        except OSError as exc:
            raise PipelineError(f"cannot write the lock file {lock}: {exc.strerror}: make it "
                                f"writable (chmod u+w {lock}) or delete it, then rerun") from exc
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _kill_children() -> None:
    """Kill the processes this pipeline started (the kernel), by id."""
    import psutil

    for child in psutil.Process().children(recursive=True):
        with contextlib.suppress(psutil.Error):
            child.kill()


@contextlib.contextmanager
def _handling(handler: Any) -> Iterator[None]:
    """Ctrl-C (SIGINT) and SIGTERM go to ``handler`` inside the block; the previous handlers
    come back after it (outside the main thread nothing changes)."""
    try:
        previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def signals_ignored() -> contextlib.AbstractContextManager[None]:
    """Ignore a second Ctrl-C or SIGTERM while cleaning up after the first."""
    return _handling(signal.SIG_IGN)


def sigterm_as_interrupt() -> contextlib.AbstractContextManager[None]:
    """Ctrl-C (SIGINT) and SIGTERM both end the run as ``KeyboardInterrupt``, with logging
    silenced first: the kernel's client, seeing its kernel die during the clean-up, says
    nothing (the run prints one line)."""
    def handler(signum, frame):
        logging.disable(logging.CRITICAL)
        raise KeyboardInterrupt(f"signal {signum}")

    return _handling(handler)


# ---- running ---------------------------------------------------------------------------------
@dataclass
class Outcome:
    notebook: str
    status: str  # "ran", "up to date", "failed"
    seconds: float = 0.0
    message: str = ""


def _relative(path: Path) -> str:
    path = Path(path).resolve()
    try:
        return path.relative_to(ROOT).as_posix()
    except ValueError:
        return str(path)


def kernel_arguments(progress: Path | None = None, journal: Path | None = None,
                     root: Path | None = None) -> list[str]:
    """The kernel's command-line options: quiet start-up, and (``progress``) the set-up of
    :mod:`fql.pipeline.kernel_setup` run before the first cell, outside the notebook."""
    args = ["--log-level=CRITICAL"]  # the kernel's own start-up warnings
    if progress is not None:
        call = (f"__import__('runpy').run_path({str(KERNEL_SETUP)!r})['setup']({str(progress)!r}, "
                f"{str(journal) if journal else None!r}, {str(root or ROOT)!r})")
        args.append(f"--IPKernelApp.exec_lines={call}")
    return args


def execute(notebook: Path, paths: Paths, params: dict[str, Any], live: Live | None = None,
            progress: Path | None = None, journal: Path | None = None,
            stopping: threading.Event | None = None,
            kernels: kernel_server.Server | None = None) -> None:
    """Run one notebook into a temporary copy, scrubbed of what changes from run to run
    (:func:`fql.pipeline.executed.scrub`) and renamed to ``<output>/notebooks/<stem>.ipynb`` on
    success (``<stem>.failed.ipynb`` keeps the copy of a failed run, unless ``stopping`` is set:
    the run was interrupted). ``live`` is told which cell runs (nbclient's ``on_cell_start``
    hook); the kernel's trainer reports to ``progress`` and its writes go to ``journal``
    (:func:`kernel_arguments`). ``kernels``: the server that forks the kernel
    (:mod:`fql.pipeline.kernel_server`), or None to start it the usual way."""
    import papermill

    client: dict[str, Any] = ({"on_cell_start": live.cell_hook(notebook.stem)}
                              if live is not None else {})  # options of nbclient's client
    address = kernels.address() if kernels is not None else None
    if address is not None:
        client["kernel_manager_class"] = kernel_server.kernel_manager_class(address)

    paths.notebooks.mkdir(parents=True, exist_ok=True)
    tmp = paths.notebooks / f".{notebook.stem}{RUNNING_SUFFIX}"
    failed = executed_path(paths, notebook, FAILED_SUFFIX)
    try:
        papermill.execute_notebook(
            str(notebook), str(tmp), parameters=params, kernel_name="python3",
            progress_bar=False, log_output=False, cwd=str(paths.notebooks), start_timeout=120,
            extra_arguments=kernel_arguments(progress, journal, paths.root), **client)
        write_scrubbed(tmp)
    except papermill.PapermillExecutionError as exc:
        if exc.ename == "KeyboardInterrupt" or (stopping is not None and stopping.is_set()):
            # the kernel was interrupted with the run (Ctrl-C reaches the whole process group)
            with contextlib.suppress(OSError):
                tmp.unlink()
            raise
        os.replace(tmp, failed)
        raise
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    os.replace(tmp, executed_path(paths, notebook))
    with contextlib.suppress(OSError):
        failed.unlink()


def run_one(notebook: Path, paths: Paths, params: dict[str, Any], live: Live | None,
            force: bool, key: str, progress: Path | None = None, journal: Path | None = None,
            stopping: threading.Event | None = None,
            kernels: kernel_server.Server | None = None) -> Outcome:
    """Run ``notebook`` unless it is up to date, then write its stamp. Its outputs: the files
    of the output folder that changed while it ran, and (``journal``, notebooks running side
    by side) that its kernel wrote. ``kernels``: as for :func:`execute`."""
    if not force and up_to_date(paths, notebook, key):
        with contextlib.suppress(FileNotFoundError):  # a failed copy of an earlier try
            executed_path(paths, notebook, FAILED_SUFFIX).unlink()
        return Outcome(notebook.stem, "up to date")
    t0 = time.perf_counter()
    before = file_states(paths.root)
    old = read_stamp(stamp_path(paths, notebook)) or {}
    if journal is not None:
        journal.unlink(missing_ok=True)
    execute(notebook, paths, params, live, progress, journal, stopping, kernels)
    after = file_states(paths.root)
    changed = {rel for rel, st in after.items() if before.get(rel) != st}
    written = sorted(changed if journal is None else changed & kernel_writes(journal, paths.root))
    outputs = {rel: sha256_file(paths.root / rel) for rel in written}
    _remove_obsolete(paths, notebook, old.get("outputs", {}), outputs, changed)
    seconds = time.perf_counter() - t0
    write_text(stamp_path(paths, notebook),  # last: the notebook is done only when this exists
               json.dumps({"key": key, "notebook": notebook.name,
                           "parameters": {k: v for k, v in params.items()
                                          if k not in PASSED_IF_DECLARED},
                           "outputs": outputs, "seconds": round(seconds, 1)},
                          indent=1, sort_keys=True, default=str) + "\n")
    return Outcome(notebook.stem, "ran", seconds)


def kernel_writes(journal: Path, root: Path) -> set[str]:
    """The paths, relative to ``root``, a kernel recorded in ``journal`` (empty if none)."""
    try:
        lines = journal.read_text(encoding="utf-8", errors="replace").splitlines()
    except FileNotFoundError:
        return set()
    base = Path(root).resolve()
    out = set()
    for line in lines:
        with contextlib.suppress(ValueError):
            out.add(Path(line).resolve().relative_to(base).as_posix())
    return out


def _remove_obsolete(paths: Paths, notebook: Path, old: dict[str, str], new: dict[str, str],
                     changed: set[str] = frozenset()) -> None:
    """Delete files this notebook wrote last time but not this time (renamed figures ...),
    unless another notebook's stamp claims them, they were changed since, or they were written
    while it ran (by a notebook running beside it)."""
    others = set()
    for s in (paths.root / ".stamps").glob("*.json"):
        if s.stem != notebook.stem:
            others |= set((read_stamp(s) or {}).get("outputs", {}))
    for rel, digest in old.items():
        f = paths.root / rel
        if (rel not in new and rel not in others and rel not in changed and f.is_file()
                and sha256_file(f) == digest):
            f.unlink()


def default_lanes() -> int:
    """``$FQL_LANES``, else the cores this process may use."""
    raw = os.environ.get(LANES_ENV)
    if raw is None or not raw.strip():
        return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return check_lanes(raw, LANES_ENV)


def check_lanes(value: Any, name: str = "lanes") -> int:
    """``value`` as a number of lanes, or :class:`ParameterError` naming ``name``."""
    try:
        lanes = int(str(value).strip())
    except ValueError:
        lanes = 0
    if lanes < 1:
        raise ParameterError(f"{name}={value} is invalid: allowed an integer >= 1 (notebooks run "
                             f"at once; 1: one after another)")
    return lanes


def expected_seconds(notebook: Path) -> float:
    """The notebook's own estimate of its run, ``metadata.fql.expected_seconds`` (s, >= 0), for
    the order of a run without stamps (a fresh clone); 0 when it gives none or is unreadable."""
    try:
        meta = json.loads(notebook.read_text(encoding="utf-8")).get("metadata", {})
    except (OSError, ValueError):
        return 0.0
    seconds = (meta.get("fql") or {}).get("expected_seconds", 0) if isinstance(meta, dict) else 0
    return float(seconds) if isinstance(seconds, int | float) and seconds >= 0 else 0.0


def schedule(paths: Paths, notebooks: Sequence[Path], lanes: int) -> list[int]:
    """The order the notebooks start in: name order with one lane; else the longest first, by
    the seconds its stamp holds from its last run, or without a stamp by the notebook's
    :func:`expected_seconds` (stable: name order for the others)."""
    if lanes == 1:
        return list(range(len(notebooks)))

    def last(i: int) -> float:
        stamp = read_stamp(stamp_path(paths, notebooks[i]))
        if stamp is None:
            return expected_seconds(notebooks[i])
        seconds = stamp.get("seconds", 0)
        return float(seconds) if isinstance(seconds, int | float) else 0.0

    return sorted(range(len(notebooks)), key=lambda i: -last(i))


def run(notebooks: list[Path], paths: Paths, quick: bool, extra: dict[str, Any] | None = None,
        force: bool = False, progress: bool | None = None, report: bool = True,
        all_notebooks: list[Path] | None = None, log=print, lanes: int = 1) -> list[Outcome]:
    """Check every notebook's parameters, then run those out of date, ``lanes`` at a time,
    then write the report.

    ``progress``: the live status (:class:`fql.pipeline.live.Live`) redrawn in place (True) or
    as a plain line every 10 s (False); default: in place on a terminal unless ``CI`` is set.
    Notebooks that declare ``progress`` get False: the runner shows the training progress, and
    a bar inside the notebook would be saved into its executed copy.

    Raises :class:`ParameterError` before any run on a bad parameter, and
    ``papermill.PapermillExecutionError`` when a notebook fails (the first to fail; no notebook
    starts after it, those running finish). Returns the outcomes in name order.
    """
    extra = dict(extra or {})
    lanes = max(1, min(check_lanes(lanes), len(notebooks) or 1))
    try:
        kernel_server.enabled()  # FQL_FORK_KERNELS checked before any work
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    if progress is None:
        progress = sys.stdout.isatty() and not os.environ.get("CI")
    plans = []
    for nb in notebooks:
        declared = check_parameters(nb, extra)
        params: dict[str, Any] = {"output_dir": _relative(paths.root), "quick": bool(quick)}
        params.update(extra)
        for name in PASSED_IF_DECLARED:
            if name in declared and name not in extra:
                params[name] = False
        plans.append((nb, params))
    package, environment = package_digest(), environment_digest()
    with checkout_lock(paths.root), sigterm_as_interrupt(), _progress_folder() as folder, \
            kernel_server.started(folder) as kernels:
        live = Live(log, bool(progress), lanes=lanes)
        paths.make()
        (paths.root / ".stamps").mkdir(exist_ok=True)  # marks an output folder (own_files)
        remove_temporaries(paths.root)
        if all_notebooks is not None:
            _remove_gone(paths, [p.stem for p in all_notebooks], log)
        order = deque(schedule(paths, [nb for nb, _ in plans], lanes))
        keys = [stamp_key(nb, params, package, environment) for nb, params in plans]
        to_run = sum(force or not up_to_date(paths, nb, k) for (nb, _), k in zip(plans, keys,
                                                                                    strict=True))
        kernels.wanted = to_run >= kernel_server.WORTH_IT  # one kernel: its usual start is cheaper
        done: dict[int, Outcome] = {}
        failures: list[BaseException] = []
        stopping, taking = threading.Event(), threading.Lock()

        def one(i: int) -> None:
            nb, params = plans[i]
            key = keys[i]
            progress_file = folder / f"{nb.stem}.json"
            journal = folder / f"{nb.stem}.written" if lanes > 1 else None
            live.start(f"[{i + 1}/{len(plans)}] {nb.stem}", nb.stem, _cell_count(nb), progress_file)
            try:
                out = run_one(nb, paths, params, live, force, key, progress_file, journal, stopping,
                              kernels)
            except Exception as exc:
                if stopping.is_set() or getattr(exc, "ename", None) == "KeyboardInterrupt":
                    # its kernel was killed or interrupted with the run: no status line
                    live.forget(nb.stem)
                    raise
                exc.fql_notebook = nb.stem  # for the message of main()
                failed = executed_path(paths, nb, FAILED_SUFFIX)
                live.finish("FAILED" + (f" (executed copy: {_relative(failed)})"
                                        if failed.exists() else ""), nb.stem)
                raise
            live.finish(out.status + (f" ({out.seconds:.1f} s)" if out.status == "ran" else ""),
                        nb.stem)
            done[i] = out

        def lane() -> None:
            while not stopping.is_set():
                with taking:
                    if not order or failures:
                        return
                    i = order.popleft()
                try:
                    one(i)
                except BaseException as exc:  # noqa: BLE001 (handed to the main thread)
                    with taking:
                        failures.append(exc)
                    return

        threads = [threading.Thread(target=lane, name=f"fql-lane-{n}", daemon=True)
                   for n in range(lanes)]
        try:
            with live.ticking():
                for t in threads:
                    t.start()
                for t in threads:
                    while t.is_alive():  # short waits: Ctrl-C and SIGTERM reach this thread
                        t.join(0.1)
            if failures:
                raise failures[0]
        except BaseException as exc:
            stopping.set()
            if isinstance(exc, KeyboardInterrupt):
                logging.disable(logging.CRITICAL)  # before the kernel dies: its clients say nothing
            with signals_ignored() if isinstance(exc, KeyboardInterrupt) else contextlib.nullcontext():
                while any(t.is_alive() for t in threads):  # kill kernels until no lane starts one
                    _kill_children()
                    for t in threads:
                        t.join(0.1)
                _kill_children()
                remove_temporaries(paths.root)
            raise
        outcomes = [done[i] for i in sorted(done)]
        from fql.pipeline.report import write_report  # numpy, pandas, numba: after the notebooks
        from fql.storage.store import prune_models

        if report:
            stems = [p.stem for p in (all_notebooks if all_notebooks is not None else notebooks)]
            missing = [s for s in stems if not (paths.sections / f"{s}.md").is_file()]
            if missing:
                log(f"report: {_relative(paths.report)} not written (left as it was): no report "
                    f"section yet from {', '.join(missing)}; a run of every notebook writes it",
                    flush=True)
            else:
                log(f"report: {_relative(write_report(paths, stems, quick))}", flush=True)
        pruned = prune_models(paths)
        if pruned:
            log(f"models: deleted {len(pruned)} file(s) that no key can reach "
                f"(trained by other training code) from {_relative(paths.models)}", flush=True)
    return outcomes


def _cell_count(notebook: Path) -> int:
    """Cells of ``notebook`` once papermill has added its parameters cell."""
    return len(json.loads(notebook.read_text(encoding="utf-8")).get("cells", [])) + 1


@contextlib.contextmanager
def _progress_folder() -> Iterator[Path]:
    """A temporary folder for the kernels' progress files and write journals (one of each per
    notebook, named to its kernel by :func:`kernel_arguments`), for as long as the block runs."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="fql-progress-") as folder:
        yield Path(folder)


def _remove_gone(paths: Paths, stems: Sequence[str], log) -> None:
    """Delete the stamp and the executed copies of every notebook that no longer exists."""
    for stamp in sorted((paths.root / ".stamps").glob("*.json")):
        if stamp.stem in stems:
            continue
        gone = [stamp, paths.notebooks / f"{stamp.stem}.ipynb",
                paths.notebooks / f"{stamp.stem}{FAILED_SUFFIX}"]
        for f in gone:
            with contextlib.suppress(FileNotFoundError):
                f.unlink()
        log(f"removed the stamp and executed copy of {stamp.stem} (no such notebook)", flush=True)


def _print_failure(exc: Exception, notebook: str | None) -> None:
    if isinstance(exc, OSError) and not hasattr(exc, "ename"):
        print(f"error: {_os_error(exc)}", file=sys.stderr)
        return
    ename = getattr(exc, "ename", type(exc).__name__)
    evalue = getattr(exc, "evalue", str(exc))
    cell = getattr(exc, "exec_count", None)
    where = f" in cell [{cell}]" if cell is not None else ""
    name = f" {notebook}" if notebook else ""
    if ename == "DeadKernelError":
        print(f"error: the kernel of notebook{name} died ({evalue}): rerun; if it dies again, "
              f"run that notebook alone (ONLY={notebook}) and check its memory use", file=sys.stderr)
        return
    print(f"error: notebook{name} failed{where}: {ename}: {evalue}", file=sys.stderr)


def _os_error(exc: OSError) -> str:
    """``cannot write <file>: <reason>: <what to do>`` (``cannot access`` for other errors)."""
    import errno

    target = _relative(Path(exc.filename)) if exc.filename else "a file"
    reason = os.strerror(exc.errno) if exc.errno else exc.strerror or str(exc)  # the advice: below
    verb = "cannot write"
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        todo = "free disk space, then rerun (results written so far are kept)"
    elif exc.errno == errno.EROFS:
        todo = "write to a writable disk (--output), then rerun"
    elif exc.errno in (errno.EACCES, errno.EPERM):
        verb, todo = "cannot access", "make it readable and writable, then rerun"
    else:
        verb, todo = "cannot access", "check the path, then rerun"
    return f"{verb} {target}: {reason}: {todo}"


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m fql.pipeline.reproduce", description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small preset, into results/quick")
    ap.add_argument("--only", nargs="+", metavar="NAME", help="run only these notebooks "
                    "(stem, file name or unique prefix); the report still covers all")
    ap.add_argument("-p", "--parameter", nargs=2, action="append", default=[],
                    metavar=("NAME", "VALUE"), help="extra notebook parameter (JSON or Python literal)")
    ap.add_argument("--force", action="store_true", help="rerun even when up to date")
    ap.add_argument("--output", help="output folder (default results, or results/quick)")
    ap.add_argument("--notebooks", default=str(NOTEBOOKS), help="folder of the notebooks")
    ap.add_argument("--no-report", action="store_true", help="do not write README.md")
    ap.add_argument("--lanes", metavar="N", help=f"notebooks run at once (default ${LANES_ENV}, "
                    "else one per core; 1: one after another, in name order)")
    ap.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                    help="live status redrawn in place (default: on a terminal unless CI is "
                    "set); --no-progress: a plain line every 10 s")
    return ap.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    for k, v in (("MPLBACKEND", "Agg"), ("RERUN_ANALYTICS", "false"), ("PYTHONHASHSEED", "0")):
        os.environ.setdefault(k, v)
    t0 = time.perf_counter()
    log = _Log()
    try:
        extra: dict[str, Any] = {}
        for name, value in args.parameter:
            if name in extra:
                raise ParameterError(f"parameter {name!r} given twice")
            extra[name] = parse_value(value)
        every = discover(Path(args.notebooks))
        if not every:
            raise ParameterError(f"no notebooks in {args.notebooks}")
        chosen = select(every, args.only)
        lanes = default_lanes() if args.lanes is None else check_lanes(args.lanes)
        paths = Paths(args.output or ("results/quick" if args.quick else "results"))
        with sigterm_as_interrupt():
            run(chosen, paths, args.quick, extra, args.force, args.progress, not args.no_report,
                all_notebooks=every, log=log, lanes=lanes)
    except ParameterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        logging.disable(logging.CRITICAL)  # the kernel's clients, dying with it, say nothing
        if log.open_line:
            print(flush=True)  # ends the open progress line, on stdout
        print(INTERRUPTED, file=sys.stderr, flush=True)
        return 130
    except PipelineError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except Exception as exc:  # a notebook failed (papermill), the kernel died, a write failed
        _print_failure(exc, getattr(exc, "fql_notebook", None))
        return 1
    print(f"done in {time.perf_counter() - t0:.1f} s", flush=True)
    return 0


class _Log:
    """``print``, remembering whether it left a line open (``[3/11] 03_table1 ...``)."""

    open_line = False

    def __call__(self, *args, end: str = "\n", **kwargs) -> None:
        print(*args, end=end, **kwargs)
        self.open_line = end != "\n"


if __name__ == "__main__":
    code = main()
    if code == 130:  # no atexit clean-up of the killed kernel's client: it would print its errors
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)
