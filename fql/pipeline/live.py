"""What a running notebook is doing, on the runner's terminal.

:class:`Live` shows the cell being run (its number and first line), the time since the notebook
started and, while agents train, the trainer's progress (agent-episodes done of the total, rate,
ETA), which the trainer writes to the progress file the runner's kernel set-up registers
(:func:`fql.runtime.progress.file_reporter`). Two forms:

- on a terminal (``tty=True``): one line redrawn in place with a carriage return every
  :data:`TTY_INTERVAL` seconds, replaced at the end by the notebook's status;
- elsewhere (CI, a log file): a plain line at most every :data:`PLAIN_INTERVAL` seconds, nothing
  for a notebook shorter than that, never a carriage return.

With notebooks running side by side (``lanes`` > 1) each has its own progress file; a notebook's
line is written when it ends (``[3/12] 03_table1 ran (2.1 s)``, in the order they end), and the
status between shows every running notebook: on a terminal one line redrawn in place
(``running: 02_train [0:05] cell 3/8, training 45% ...; 03_table1 [2 s] cell 2/6``), elsewhere a
plain line per running notebook every :data:`PLAIN_INTERVAL` seconds.

Nothing of it reaches the executed notebooks. The clock is a parameter, for the tests.
"""

from __future__ import annotations

import contextlib
import shutil
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from fql.runtime.progress import read

TTY_INTERVAL = 1.0  # s between two redraws on a terminal
PLAIN_INTERVAL = 10.0  # s between two plain lines
POLL = 0.25  # s between two looks at the clock by the ticker thread
CLEAR = "\x1b[K"  # erase to the end of the line


def _count(x: float) -> str:
    for size, suffix in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if abs(x) >= size:
            return f"{x / size:.1f}{suffix}"
    return f"{x:.0f}"


def _seconds(s: float) -> str:
    s = max(int(round(s)), 0)
    return f"{s // 60}:{s % 60:02d}" if s >= 60 else f"{s} s"


def training_text(state: dict | None) -> str:
    """``training 45% 1.2M/2.7M agent-episodes, 150k/s, ETA 10 s`` from a progress report
    (``""`` when there is none or the training it reports has ended)."""
    if not state or state.get("done") or not state.get("total"):
        return ""
    n, total, elapsed = float(state["n"]), float(state["total"]), float(state["elapsed"])
    unit = state.get("unit", "agent-episode")
    text = f"{state.get('desc', 'training')} {100 * n / total:.0f}% {_count(n)}/{_count(total)} {unit}s"
    if n > 0 and elapsed > 0:
        rate = n / elapsed
        text += f", {_count(rate)}/s, ETA {_seconds((total - n) / rate)}"
    return text


@dataclass
class _Running:
    """One running notebook."""

    prefix: str
    stem: str
    n_cells: int
    progress_file: Path | None
    start: float
    last: float
    cell: int = 0
    source: str = ""
    shown: bool = False


class Live:
    """The status of the running notebooks, written through ``log`` (``print``-like).

    ``progress_file``: the file every notebook's trainer reports to, unless :meth:`start` names
    one; ``lanes``: how many notebooks run at once (1: one line per notebook, opened when it
    starts)."""

    def __init__(self, log: Callable[..., None], tty: bool, progress_file: Path | None = None,
                 clock: Callable[[], float] = time.monotonic, width: int | None = None,
                 lanes: int = 1) -> None:
        self.log, self.tty, self.progress_file, self.clock = log, tty, progress_file, clock
        self.interval = TTY_INTERVAL if tty else PLAIN_INTERVAL
        self.width, self.lanes = width, lanes
        self._lock = threading.Lock()
        self._running: dict[str, _Running] = {}
        self._last = 0.0
        self._open = False  # a redrawn status line of several notebooks is on the terminal

    # ---- called by the runner and by nbclient's hooks ----------------------------------------
    def start(self, prefix: str, stem: str, n_cells: int, progress_file: Path | None = None) -> None:
        """A notebook starts: ``[3/11] 03_table1 ...`` (open line, one lane), ``n_cells`` cells,
        its trainer reporting to ``progress_file`` (default: the one given to the constructor)."""
        with self._lock:
            now = self.clock()
            target = progress_file if progress_file is not None else self.progress_file
            self._running[stem] = _Running(prefix, stem, n_cells, target, now, now)
            if target is not None:  # a report left by an earlier kernel
                target.unlink(missing_ok=True)
            if self.lanes == 1:
                self._last = now
                self.log(f"{prefix} ...", end=" ", flush=True)

    def on_cell_start(self, cell, cell_index: int, stem: str | None = None, **_) -> None:
        """nbclient's ``on_cell_start`` hook: remember the cell (code cells only) of notebook
        ``stem`` (default: the one started last)."""
        if cell.get("cell_type") != "code" or not str(cell.get("source", "")).strip():
            return
        with self._lock:
            r = self._find(stem)
            if r is None:
                return
            r.cell = cell_index + 1
            lines = [ln.strip() for ln in str(cell["source"]).splitlines()]
            code = [ln for ln in lines if ln and not ln.startswith("#")]
            r.source = (code or lines or [""])[0]

    def cell_hook(self, stem: str) -> Callable[..., None]:
        """The ``on_cell_start`` hook of notebook ``stem``."""
        def hook(cell, cell_index: int, **kwargs) -> None:
            self.on_cell_start(cell, cell_index, stem=stem)
        return hook

    def tick(self) -> None:
        """Write the status if it is due (every :attr:`interval` seconds)."""
        with self._lock:
            now = self.clock()
            if not self._running or now - self._last < self.interval:
                return
            if self.lanes == 1:
                r = self._find(None)
                if now - r.start < self.interval:
                    return
                self._last = now
                if self.tty:
                    self.log("\r" + self._fit(f"{r.prefix} ... {self._status(r, now)}") + CLEAR,
                             end="", flush=True)
                else:
                    self.log(("\n" if not r.shown else "") + f"  {r.stem}: {self._status(r, now)}",
                             flush=True)
                r.shown = True
                return
            due = [r for r in self._running.values() if now - r.start >= self.interval]
            if not due:
                return
            self._last = now
            if self.tty:
                parts = [f"{r.stem} {self._status(r, now, source=False)}" for r in due]
                self.log("\r" + self._fit("running: " + "; ".join(parts)) + CLEAR, end="",
                         flush=True)
                self._open = True
            else:
                for r in due:
                    self.log(f"  {r.stem}: {self._status(r, now)}", flush=True)

    def finish(self, text: str, stem: str | None = None) -> None:
        """Notebook ``stem`` (default: the one started last) ended with ``text`` (``ran (12.3
        s)``, ``FAILED ...``)."""
        with self._lock:
            r = self._find(stem)
            if r is None:
                return
            del self._running[r.stem]
            if self.lanes > 1:
                if self._open:
                    self.log("\r" + CLEAR, end="", flush=True)  # the status line goes
                    self._open = False
                self.log(f"{r.prefix} {text}", flush=True)
            elif self.tty and r.shown:
                self.log(f"\r{r.prefix} ... {text}{CLEAR}", flush=True)
            elif r.shown:
                self.log(f"{r.prefix} {text}", flush=True)
            else:
                self.log(text, flush=True)

    def forget(self, stem: str) -> None:
        """Notebook ``stem`` stopped with the run (interrupted): no status line for it."""
        with self._lock:
            self._running.pop(stem, None)

    # ---- the text ------------------------------------------------------------------------------
    def status(self, now: float | None = None, stem: str | None = None) -> str:
        """``[0:42] cell 5/12, training 45% ... ETA 10 s: agents = paper_agents(...)`` of
        notebook ``stem`` (default: the one started last; the cell's first line last: on a
        narrow terminal it is what gets cut)."""
        with self._lock:
            r = self._find(stem)
            return "" if r is None else self._status(r, self.clock() if now is None else now)

    def _find(self, stem: str | None) -> _Running | None:
        if stem is not None:
            return self._running.get(stem)
        return next(reversed(self._running.values()), None)

    def _status(self, r: _Running, now: float, source: bool = True) -> str:
        text = f"[{_seconds(now - r.start)}]"
        if r.cell:
            text += f" cell {r.cell}/{r.n_cells}"
        train = training_text(read(r.progress_file)) if r.progress_file else ""
        text += f", {train}" if train else ""
        return text + (f": {r.source}" if source and r.cell and r.source else "")

    def _fit(self, line: str) -> str:
        width = self.width or shutil.get_terminal_size((100, 24)).columns
        return line if len(line) < width else line[:max(width - 2, 10)] + "…"

    @contextlib.contextmanager
    def ticking(self, poll: float = POLL) -> Iterator[None]:
        """Call :meth:`tick` from a daemon thread while the block runs."""
        stop = threading.Event()

        def loop() -> None:
            while not stop.wait(poll):
                self.tick()

        thread = threading.Thread(target=loop, name="fql-live", daemon=True)
        thread.start()
        try:
            yield
        finally:
            stop.set()
            thread.join()
