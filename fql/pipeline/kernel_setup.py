"""What the runner sets up in a notebook's kernel before its first cell.

- The file this notebook's training reports its progress to, one per notebook, so that
  notebooks running side by side are shown apart: a reporter registered with
  :func:`fql.runtime.progress.register`.
- With a ``journal``: every file this process opens for writing or renames into place under
  ``root`` (``sys.addaudithook``: the ``open`` and ``os.rename`` events, which ``os.replace``
  raises too) is appended to ``journal``, one absolute path a line. When notebooks run side by
  side in one output folder, the runner counts as a notebook's outputs only the changed files its
  own kernel wrote.

The runner has the kernel run this file with :func:`runpy.run_path` (the kernel's
``IPKernelApp.exec_lines``, which run outside the notebook's cells, namespace and history), so
that nothing of the package is imported before the notebook imports it but the progress
registry :mod:`fql.runtime.progress` (standard library only).
"""

from __future__ import annotations

import os
import sys

_WRITE_FLAGS = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_APPEND | os.O_TRUNC


def written_path(event: str, args: tuple) -> str | None:
    """The path an audit event writes (``open`` for writing, ``os.rename``'s target), or None."""
    if event == "open":
        path, mode, flags = args
        writes = any(c in mode for c in "wax+") if isinstance(mode, str) else bool(flags & _WRITE_FLAGS)
    elif event == "os.rename":
        path, writes = args[1], True
    else:
        return None
    if not writes or isinstance(path, int) or path is None:
        return None
    return os.path.abspath(os.fsdecode(path))


def record_writes(journal: str, root: str) -> None:
    """Append to ``journal`` every path under ``root`` that this process writes from now on."""
    fd = os.open(journal, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o600)
    prefix = os.path.join(os.path.abspath(root), "")

    def hook(event: str, args: tuple) -> None:
        if event != "open" and event != "os.rename":
            return
        try:
            path = written_path(event, args)
            if path is not None and path.startswith(prefix):
                os.write(fd, os.fsencode(path) + b"\n")  # os.write raises no audit event
        except Exception:  # noqa: S110 (a path that cannot be read is not a result file)
            pass

    sys.addaudithook(hook)


def setup(progress: str, journal: str | None = None, root: str = ".") -> None:
    """Report the trainer's progress to the file ``progress``, and record the writes under
    ``root`` in ``journal``."""
    from fql.runtime.progress import file_reporter, register

    register(file_reporter(progress))
    if journal is not None:
        record_writes(journal, root)
