"""Trained q-tables on disk: ``.npz`` files that carry their full configuration.

Files are written to a temporary name and renamed, so an interrupted save leaves no partial
model. Loading checks the format, the shapes and (when given) the expected configuration, and
raises ``ValueError`` rather than return a wrong model. No pickles (``allow_pickle=False``).
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import secrets
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fql.model.config import FQLConfig

FORMAT = "fql-qtables-v1"


@dataclass
class SavedModels:
    """q-tables ``(n_sizes, n_seeds, rules, q_width)`` with their sizes (m) and seed indices."""

    q: np.ndarray
    sizes: np.ndarray
    seeds: np.ndarray
    config: FQLConfig
    snapshots: np.ndarray | None = None  # (n_snap, n_sizes, n_seeds, rules, q_width)
    td_abs: np.ndarray | None = None  # (n_blocks, n_sizes, n_seeds)
    snapshot_every: int = 0  # 0: no snapshots
    key: str = ""  # the cache key's fields as canonical JSON (fql.storage.store); "" for none


def _new_temporary(path: Path) -> Path:
    """Create an empty ``.<name>.<random>.tmp`` beside ``path`` with the mode the umask gives
    (``tempfile.mkstemp`` would make it owner-only, 0600, whatever the umask)."""
    for _ in range(100):
        tmp = path.parent / f".{path.name}.{secrets.token_hex(4)}.tmp"
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except FileExistsError:
            continue
        return tmp
    raise FileExistsError(errno.EEXIST, "no free temporary name", str(path))


FULL = (errno.ENOSPC, errno.EDQUOT)  # no room left: a full disk, or a quota used up
READ_ONLY = (errno.EROFS, errno.EACCES, errno.EPERM)  # a folder that cannot be written


def write_error(path: Path, exc: OSError) -> OSError:
    """``exc``, raised while writing ``path``, as an ``OSError`` of the same errno that names
    ``path`` (not a temporary file) and, for a full disk or a folder that cannot be written,
    what to do."""
    path = Path(path)
    folder = path.parent
    if exc.errno in FULL:
        text = (f"no space left on the disk holding {folder} ({exc.strerror or exc}): free space "
                f"there (df -h {folder}), or write the results to another disk, then rerun")
    elif exc.errno in READ_ONLY:
        text = (f"the folder {folder} cannot be written ({exc.strerror or exc}): make it writable, "
                f"or write the results to another folder, then rerun")
    else:
        text = exc.strerror or str(exc)
    return OSError(exc.errno, text, str(path))


def atomic_write(path: Path, write) -> None:
    """Call ``write(tmp_path)`` then rename onto ``path`` (same folder, so the rename is atomic).

    Any ``OSError`` on the way (a full disk, a read-only folder) is raised as
    :func:`write_error`: naming ``path``, with what to do; the temporary file is removed."""
    atomic_writes([(path, write)])


def atomic_writes(items) -> None:
    """:func:`atomic_write` of several files that belong together (a figure's PNG and SVG):
    every ``write(tmp_path)`` first, then the renames, so that a write that fails (a full
    disk) replaces none of them."""
    done: list[tuple[Path, Path]] = []
    path = None
    try:
        for path, write in ((Path(p), w) for p, w in items):
            path.parent.mkdir(parents=True, exist_ok=True)
            done.append((path, _new_temporary(path)))
            write(done[-1][1])
        for path, tmp in done:
            os.replace(tmp, path)
    except OSError as exc:  # making a folder, a temporary file, writing it, renaming it
        raise write_error(path, exc) from exc
    finally:
        for _, tmp in done:
            if os.path.exists(tmp):
                with contextlib.suppress(OSError):
                    os.remove(tmp)


def save_models(path: Path, models: SavedModels) -> None:
    cfg = models.config
    q = np.asarray(models.q, dtype=float)
    expect = (len(models.sizes), len(models.seeds), cfg.n_rules, cfg.q_width)
    if q.shape != expect:
        raise ValueError(f"q has shape {q.shape}: allowed {expect} for this configuration")

    extra = {}
    if models.snapshot_every:
        if models.snapshots is None or models.td_abs is None:
            raise ValueError(f"snapshot_every={models.snapshot_every!r} needs snapshots and td_abs: "
                             "allowed snapshot_every=0 without them")
        snaps = np.asarray(models.snapshots, dtype=float)
        td = np.asarray(models.td_abs, dtype=float)
        if snaps.shape[1:] != q.shape or td.shape != snaps.shape[:3]:
            raise ValueError(f"snapshots {snaps.shape} and td_abs {td.shape}: allowed "
                             f"(n_snap, *{q.shape}) and (n_snap, {q.shape[0]}, {q.shape[1]})")
        extra = {"snapshots": snaps, "td_abs": td}

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            np.savez(fh, format=np.array(FORMAT), config=np.array(json.dumps(cfg.to_dict(),
                                                                                sort_keys=True)),
                     q=q, sizes=np.asarray(models.sizes, dtype=float),
                     seeds=np.asarray(models.seeds, dtype=np.int64),
                     snapshot_every=np.array(int(models.snapshot_every)),
                     key=np.array(str(models.key)), **extra)

    atomic_write(Path(path), write)


DELETE_HINT = "delete it to train anew"  # what every damage message ends with


def damaged(path: Path, what: str) -> ValueError:
    """The error for a model file that cannot be used: ``path``, what is wrong, and the fix."""
    return ValueError(f"model file {path} {what}: {DELETE_HINT}")


def _check_kinds(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """:func:`damaged` unless every array of ``arrays`` holds what :func:`save_models` writes:
    integer ``seeds``, floats otherwise, ``sizes`` and ``seeds`` in 1-D (a file of strings or
    complex numbers is not a model, though numpy reads it)."""
    for name, a in arrays.items():
        integers = name == "seeds"
        if a.dtype.kind not in ("iu" if integers else "f") \
                or (name in ("sizes", "seeds") and a.ndim != 1):
            raise damaged(path, f"is damaged: {name} holds {a.dtype} of shape {a.shape}, expected "
                                f"{'integers' if integers else 'floats'}"
                                + (" in a 1-D array" if name in ("sizes", "seeds") else ""))


def load_models(path: Path, expected: FQLConfig | None = None) -> SavedModels:
    """Load a file written by :func:`save_models`; ``expected`` must match its configuration.
    A file that is not one (not a zip archive of arrays, missing or damaged arrays) raises
    ``ValueError`` naming it, with :data:`DELETE_HINT`."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            fmt = str(z["format"])
            cfg_json = str(z["config"])
            q, sizes, seeds = z["q"], z["sizes"], z["seeds"]
            every = int(z["snapshot_every"])
            key = str(z["key"]) if "key" in z.files else ""
            snaps = z["snapshots"] if every else None
            td = z["td_abs"] if every else None
    except FileNotFoundError:
        raise
    except (OSError, ValueError, KeyError, EOFError, TypeError, zipfile.BadZipFile) as exc:
        # TypeError: np.load gave one array (np.save's format), not an archive
        raise damaged(path, f"is damaged or not an fql model ({type(exc).__name__}: {exc})") from exc
    if fmt != FORMAT:
        raise damaged(path, f"has format {fmt!r}: allowed {FORMAT!r}")
    arrays = {"q": q, "sizes": sizes, "seeds": seeds, **({"snapshots": snaps, "td_abs": td}
                                                          if every else {})}
    _check_kinds(path, arrays)
    try:
        cfg = FQLConfig.from_dict(json.loads(cfg_json))
    except (ValueError, TypeError) as exc:
        raise damaged(path, f"holds an invalid configuration ({exc})") from exc
    expect = (sizes.size, seeds.size, cfg.n_rules, cfg.q_width)
    if q.shape != expect:
        raise damaged(path, f"is damaged: q has shape {q.shape}, expected {expect} for its sizes, "
                            "seeds and configuration")
    if not np.all(np.isfinite(q)):
        raise damaged(path, f"is damaged: q has non-finite values "
                            f"({int(np.sum(~np.isfinite(q)))} of {q.size})")
    if expected is not None and expected.learner_dict() != cfg.learner_dict():
        have, want = cfg.learner_dict(), expected.learner_dict()
        diff = sorted(k for k in set(have) | set(want) if have.get(k) != want.get(k))
        raise ValueError(f"model file {path} was trained with another configuration "
                         f"(fields differ: {', '.join(diff)})")
    if every and (snaps.shape[1:] != q.shape or td.shape != snaps.shape[:3]
                  or not np.all(np.isfinite(snaps)) or not np.all(np.isfinite(td))):
        raise damaged(path, f"is damaged: snapshots {snaps.shape} and td_abs {td.shape} must "
                            f"match q {q.shape} and be finite")
    return SavedModels(q=q, sizes=sizes, seeds=seeds, config=cfg, snapshots=snaps, td_abs=td,
                       snapshot_every=every, key=key)
