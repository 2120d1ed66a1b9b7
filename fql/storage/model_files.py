"""Trained q-tables on disk: ``.npz`` files that carry their full configuration.

Files are written to a temporary name and renamed, so an interrupted save leaves no partial
model. Loading checks the format, the shapes and (when given) the expected configuration, and
raises ``ValueError`` rather than return a wrong model. No pickles (``allow_pickle=False``).
"""

from __future__ import annotations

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


def atomic_write(path: Path, write) -> None:
    """Call ``write(tmp_path)`` then rename onto ``path`` (same folder, so the rename is atomic).

    An ``OSError`` without a file name (a full disk while writing) is raised again naming
    ``path``."""
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = _new_temporary(path)
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        if exc.filename is None or (tmp is not None and Path(exc.filename) == tmp):
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
        raise
    finally:
        if tmp is not None and os.path.exists(tmp):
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


def load_models(path: Path, expected: FQLConfig | None = None) -> SavedModels:
    """Load a file written by :func:`save_models`; ``expected`` must match its configuration."""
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
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise ValueError(f"model file {path} is damaged or not an fql model: {exc}") from exc
    if fmt != FORMAT:
        raise ValueError(f"model file {path} has format {fmt!r}: allowed {FORMAT!r}")
    try:
        cfg = FQLConfig.from_dict(json.loads(cfg_json))
    except (ValueError, TypeError) as exc:
        raise ValueError(f"model file {path} holds an invalid configuration: {exc}") from exc
    expect = (sizes.size, seeds.size, cfg.n_rules, cfg.q_width)
    if q.shape != expect:
        raise ValueError(f"model file {path} is damaged: q has shape {q.shape}, expected {expect} "
                         f"for its sizes, seeds and configuration: delete it to train anew")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"model file {path} is damaged: q has non-finite values "
                         f"({int(np.sum(~np.isfinite(q)))} of {q.size}): delete it to train anew")
    if expected is not None and expected.learner_dict() != cfg.learner_dict():
        have, want = cfg.learner_dict(), expected.learner_dict()
        diff = sorted(k for k in set(have) | set(want) if have.get(k) != want.get(k))
        raise ValueError(f"model file {path} was trained with another configuration "
                         f"(fields differ: {', '.join(diff)})")
    if every and (snaps.shape[1:] != q.shape or td.shape != snaps.shape[:3]
                  or not np.all(np.isfinite(snaps)) or not np.all(np.isfinite(td))):
        raise ValueError(f"model file {path} is damaged: snapshots {snaps.shape} and td_abs "
                         f"{td.shape} must match q {q.shape} and be finite")
    return SavedModels(q=q, sizes=sizes, seeds=seeds, config=cfg, snapshots=snaps, td_abs=td,
                       snapshot_every=every, key=key)
