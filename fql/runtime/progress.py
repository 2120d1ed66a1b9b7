"""Training progress: the trainers report to the reporters registered here.

A reporter is a callable ``reporter(total, desc) -> bar``, called when a training run starts
(``total`` agent-episodes, ``desc`` what trains); the bar it returns gets ``update(n)`` as
agents finish their episodes and ``close()`` at the end. :func:`register` adds one for the
process (a workflow job registers :func:`file_reporter` in its notebook's kernel,
:mod:`fql.pipeline.job`, and reads the file for its live lines); :func:`silenced` turns them off
for a block. A report never changes a result.

:class:`FileProgress` writes its progress as one line of JSON, replaced atomically at most every
:data:`INTERVAL` seconds and once at the end: ``{"desc": str, "n": done, "total": int, "unit":
str, "elapsed": seconds, "done": bool}`` (``n`` and ``total`` count agent-episodes); a file that
cannot be written is skipped silently. :func:`read` reads it back, :func:`describe` in one line.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

INTERVAL = 0.5  # s between two writes of the file
Reporter = Callable[[int, str], Any]  # (total agent-episodes, desc) -> a bar: update(n), close()
_REPORTERS: list[Reporter] = []


def register(reporter: Reporter) -> Callable[[], None]:
    """Report every training run of this process to ``reporter`` from now on; returns the
    function that removes it again."""
    if not callable(reporter):
        raise ValueError(f"reporter={reporter!r} is invalid: allowed a callable "
                         "reporter(total, desc) returning an object with update(n) and close()")
    _REPORTERS.append(reporter)

    def unregister() -> None:
        with contextlib.suppress(ValueError):
            _REPORTERS.remove(reporter)

    return unregister


@contextlib.contextmanager
def silenced() -> Iterator[None]:
    """No registered reporter hears of the training runs of the block (nested runs whose
    progress another bar shows)."""
    saved = _REPORTERS[:]
    _REPORTERS.clear()
    try:
        yield
    finally:
        _REPORTERS[:] = saved


class FileProgress:
    """A tqdm-like counter (``update``, ``close``) that writes its state to ``path``."""

    def __init__(self, path: str | Path, total: int, desc: str = "training",
                 unit: str = "agent-episode", clock: Callable[[], float] = time.monotonic) -> None:
        self.path, self.total, self.desc, self.unit = Path(path), int(total), desc, unit
        self.n, self._clock = 0, clock
        self._start = self._last = clock()
        self._write(False)

    def update(self, n: int = 1) -> None:
        self.n += int(n)
        if self._clock() - self._last >= INTERVAL:
            self._write(False)

    def close(self) -> None:
        self._write(True)

    def _write(self, done: bool) -> None:
        now = self._clock()
        self._last = now
        line = json.dumps({"desc": self.desc, "n": self.n, "total": self.total, "unit": self.unit,
                           "elapsed": round(now - self._start, 3), "done": done})
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        with contextlib.suppress(OSError):
            tmp.write_text(line + "\n", encoding="utf-8")
            os.replace(tmp, self.path)


def file_reporter(path: str | Path) -> Reporter:
    """The reporter writing each training run's progress to ``path`` (:class:`FileProgress`)."""
    return lambda total, desc: FileProgress(path, total, desc)


class _Both:
    """Forward ``update``/``close`` to several bars."""

    def __init__(self, *bars) -> None:
        self.bars = bars

    def update(self, n: int = 1) -> None:
        for b in self.bars:
            b.update(n)

    def close(self) -> None:
        for b in self.bars:
            b.close()


def reported(bar, total: int, desc: str = "training"):
    """``bar`` (a tqdm bar or ``None``), together with the bar of every registered reporter for
    a run of ``total`` agent-episodes; ``None`` when there is none."""
    bars = [b for b in ([bar] if bar is not None else []) + [r(total, desc) for r in _REPORTERS]
            if b is not None]
    if not bars:
        return None
    return bars[0] if len(bars) == 1 else _Both(*bars)


def read(path: str | Path) -> dict | None:
    """The latest report in ``path``, or ``None`` (no file yet, or not a report)."""
    try:
        state = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return state if isinstance(state, dict) and {"n", "total", "elapsed"} <= set(state) else None


def _count(x: float) -> str:
    return next((f"{x / size:.1f}{s}" for size, s in ((1e9, "G"), (1e6, "M"), (1e3, "k"))
                 if abs(x) >= size), f"{x:.0f}")


def duration(seconds: float) -> str:
    """``42 s``, or ``1:05`` (minutes:seconds) from a minute on."""
    s = max(int(round(seconds)), 0)
    return f"{s // 60}:{s % 60:02d}" if s >= 60 else f"{s} s"


def describe(state: dict | None) -> str:
    """``training 45% 1.2M/2.7M agent-episodes, 150.0k/s, ETA 10 s`` from a report of
    :func:`read` (``""`` when there is none or the training it reports has ended)."""
    if not state or state.get("done") or not state.get("total"):
        return ""
    n, total, elapsed = float(state["n"]), float(state["total"]), float(state["elapsed"])
    text = (f"{state.get('desc', 'training')} {100 * n / total:.0f}% {_count(n)}/{_count(total)} "
            f"{state.get('unit', 'agent-episode')}s")
    if n > 0 and elapsed > 0:
        text += f", {_count(n / elapsed)}/s, ETA {duration((total - n) * elapsed / n)}"
    return text
