"""What a running notebook is doing, on the runner's terminal.

:class:`Live` shows the cell being run (its number and first line), the time since the notebook
started and, while agents train, the trainer's progress (agent-episodes done of the total, rate,
ETA), which the trainer writes to the file named by ``$FQL_PROGRESS_FILE``
(:mod:`fql.model.progress`; the runner sets it for the kernel). Two forms:

- on a terminal (``tty=True``): one line redrawn in place with a carriage return every
  :data:`TTY_INTERVAL` seconds, replaced at the end by the notebook's status;
- elsewhere (CI, a log file): a plain line at most every :data:`PLAIN_INTERVAL` seconds, nothing
  for a notebook shorter than that, never a carriage return.

Nothing of it reaches the executed notebooks. The clock is a parameter, for the tests.
"""

from __future__ import annotations

import contextlib
import shutil
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from fql.model.progress import read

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


class Live:
    """The status of the running notebook, written through ``log`` (``print``-like)."""

    def __init__(self, log: Callable[..., None], tty: bool, progress_file: Path | None = None,
                 clock: Callable[[], float] = time.monotonic, width: int | None = None) -> None:
        self.log, self.tty, self.progress_file, self.clock = log, tty, progress_file, clock
        self.interval = TTY_INTERVAL if tty else PLAIN_INTERVAL
        self.width = width
        self._lock = threading.Lock()
        self.prefix, self.stem, self.cell, self.n_cells, self.source = "", "", 0, 0, ""
        self._start = self._last = 0.0
        self._running, self._shown = False, False

    # ---- called by the runner and by nbclient's hooks ----------------------------------------
    def start(self, prefix: str, stem: str, n_cells: int) -> None:
        """A notebook starts: ``[3/11] 03_table1 ...`` (open line), ``n_cells`` cells."""
        with self._lock:
            self.prefix, self.stem, self.n_cells = prefix, stem, n_cells
            self.cell, self.source = 0, ""
            self._start = self._last = self.clock()
            self._running, self._shown = True, False
            if self.progress_file is not None:  # a report left by the previous notebook's kernel
                self.progress_file.unlink(missing_ok=True)
            self.log(f"{prefix} ...", end=" ", flush=True)

    def on_cell_start(self, cell, cell_index: int, **_) -> None:
        """nbclient's ``on_cell_start`` hook: remember the cell (code cells only)."""
        if cell.get("cell_type") != "code" or not str(cell.get("source", "")).strip():
            return
        with self._lock:
            self.cell = cell_index + 1
            lines = [ln.strip() for ln in str(cell["source"]).splitlines()]
            code = [ln for ln in lines if ln and not ln.startswith("#")]
            self.source = (code or lines or [""])[0]

    def tick(self) -> None:
        """Write the status if it is due (every :attr:`interval` seconds)."""
        with self._lock:
            now = self.clock()
            if not self._running or now - self._last < self.interval:
                return
            self._last = now
            if self.tty:
                self.log("\r" + self._fit(f"{self.prefix} ... {self.status(now)}") + CLEAR,
                         end="", flush=True)
            else:
                self.log(("\n" if not self._shown else "") + f"  {self.stem}: {self.status(now)}",
                         flush=True)
            self._shown = True

    def finish(self, text: str) -> None:
        """The notebook ended with ``text`` (``ran (12.3 s)``, ``FAILED ...``)."""
        with self._lock:
            if not self._running:
                return
            self._running = False
            if self.tty and self._shown:
                self.log(f"\r{self.prefix} ... {text}{CLEAR}", flush=True)
            elif self._shown:
                self.log(f"{self.prefix} {text}", flush=True)
            else:
                self.log(text, flush=True)

    # ---- the text ------------------------------------------------------------------------------
    def status(self, now: float | None = None) -> str:
        """``[0:42] cell 5/12, training 45% ... ETA 10 s: agents = paper_agents(...)`` (the
        cell's first line last: on a narrow terminal it is what gets cut)."""
        now = self.clock() if now is None else now
        text = f"[{_seconds(now - self._start)}]"
        if self.cell:
            text += f" cell {self.cell}/{self.n_cells}"
        train = training_text(read(self.progress_file)) if self.progress_file else ""
        text += f", {train}" if train else ""
        return text + (f": {self.source}" if self.cell and self.source else "")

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
