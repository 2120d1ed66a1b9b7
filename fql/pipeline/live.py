"""What the workflow's jobs are doing, on the terminal of ``make reproduce``: :class:`Live`
reads the state each job writes (:class:`fql.pipeline.job.Status`: the cell that runs, since
when, how it ended) and its trainer's progress (:mod:`fql.model.progress`), and writes a line
per job as it ends (``03_table1 ran (2.1 s)``) and between, on a terminal, one line redrawn in
place every :data:`TTY_INTERVAL` seconds (``running: 12_step_duration [0:42] cell 5/22, training
45% 1.2M/2.7M agent-episodes, 150k/s, ETA 10 s; 13_which_reading [20 s] cell 7/13``, with the
cell's first line when one job runs), elsewhere a plain line per running job every
:data:`PLAIN_INTERVAL` seconds. The clock (wall time, as the jobs write it) is a parameter.
"""

from __future__ import annotations

import contextlib
import json
import shutil
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from fql.model.progress import read

TTY_INTERVAL, PLAIN_INTERVAL = 1.0, 10.0  # s between two status lines: on a terminal, elsewhere
CLEAR = "\x1b[K"  # erase to the end of the line


def _count(x: float) -> str:
    return next((f"{x / size:.1f}{s}" for size, s in ((1e9, "G"), (1e6, "M"), (1e3, "k"))
                 if abs(x) >= size), f"{x:.0f}")


def _seconds(s: float) -> str:
    s = max(int(round(s)), 0)
    return f"{s // 60}:{s % 60:02d}" if s >= 60 else f"{s} s"


def training_text(state: dict | None) -> str:
    """``training 45% 1.2M/2.7M agent-episodes, 150k/s, ETA 10 s`` from a progress report
    (``""`` when there is none or the training it reports has ended)."""
    if not state or state.get("done") or not state.get("total"):
        return ""
    n, total, elapsed = float(state["n"]), float(state["total"]), float(state["elapsed"])
    text = (f"{state.get('desc', 'training')} {100 * n / total:.0f}% {_count(n)}/{_count(total)} "
            f"{state.get('unit', 'agent-episode')}s")
    if n > 0 and elapsed > 0:
        text += f", {_count(n / elapsed)}/s, ETA {_seconds((total - n) * elapsed / n)}"
    return text


class Live:
    """The jobs reporting to ``folder``; ``ended``: the states of those that ran or failed, in
    the order they ended (a job stopped with the run, ``interrupted``, gets no line)."""

    def __init__(self, folder: Path, log: Callable[..., None], tty: bool,
                 clock: Callable[[], float] = time.time) -> None:
        self.folder, self.log, self.tty, self.clock = Path(folder), log, tty, clock
        self.interval = TTY_INTERVAL if tty else PLAIN_INTERVAL
        self.ended: list[dict] = []
        self._last, self._open, self._lock = clock(), False, threading.Lock()

    def poll(self) -> None:
        """A line for every job that ended since, then the status if it is due."""
        with self._lock:
            now, states = self.clock(), []
            for f in sorted(self.folder.glob("[!.]*.json")):
                with contextlib.suppress(OSError, ValueError):
                    states.append(json.loads(f.read_text(encoding="utf-8")))
            for s in states:
                if s["state"] in ("ran", "failed") and s["name"] not in {e["name"] for e in self.ended}:
                    self.ended.append(s)
                    self._clear()
                    self.log(f"{s['name']} {s['state']} ({s.get('seconds', 0):.1f} s)"
                             + (f": {s['message']}" if s.get("message") else ""), flush=True)
            due = [s for s in states if s["state"] == "running" and now - s["started"] >= self.interval]
            if not due or now - self._last < self.interval:
                return
            self._last = now
            if not self.tty:
                for s in due:
                    self.log(f"  {s['name']}: {self.status(s, now)}", flush=True)
                return
            line = "running: " + "; ".join(f"{s['name']} {self.status(s, now, len(due) == 1)}"
                                           for s in due)
            width = shutil.get_terminal_size((100, 24)).columns
            self.log("\r" + (line if len(line) < width else line[:max(width - 2, 10)] + "…")
                     + CLEAR, end="", flush=True)
            self._open = True

    def _clear(self) -> None:
        if self._open:  # the redrawn status line goes
            self.log("\r" + CLEAR, end="", flush=True)
            self._open = False

    def status(self, s: dict, now: float, source: bool = True) -> str:
        """``[0:42] cell 5/12, training 45% ... ETA 10 s: agents = paper_agents(...)`` (the
        cell's first line last: on a narrow terminal it is what gets cut)."""
        text = f"[{_seconds(now - s['started'])}]" + (f" cell {s['cell']}/{s.get('cells', '?')}"
                                                      if s.get("cell") else "")
        train = training_text(read(self.folder / f"{s['name']}.training"))
        return text + (f", {train}" if train else "") + (f": {s['source']}" if source and s.get(
            "source") else "")

    @contextlib.contextmanager
    def ticking(self, poll: float = 0.25) -> Iterator[None]:
        """:meth:`poll` every ``poll`` seconds from a thread while the block runs, and once after."""
        stop = threading.Event()

        def loop() -> None:
            while not stop.wait(poll):
                self.poll()

        thread = threading.Thread(target=loop, daemon=True)
        thread.start()
        try:
            yield
        finally:
            stop.set()
            thread.join()
            self.poll()
            with self._lock:
                self._clear()
