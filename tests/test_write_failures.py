"""Writing results on a full disk or into a read-only folder (fql.storage.model_files.atomic_write,
used by every writer: tables, figures, models, recordings): the error names the target, not the
temporary file, says what to do, and leaves no temporary file behind. Shown with the write made to
fail (always) and on real file systems: a 64 kB tmpfs and a read-only bind mount, each in a mount
namespace of its own (``unshare -m``; skipped where that is not allowed). A model store in a
read-only folder still serves the models it holds."""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from fql.model.config import PAPER
from fql.storage import files, model_files, store
from fql.storage.paths import ROOT, Paths

CFG = PAPER.replace(episodes=20, n_seeds=1, obstacle_sizes=(0.2,))


def no_temporary_files(folder: Path) -> bool:
    return not [p for p in folder.rglob("*") if p.name.endswith(".tmp")]


def test_a_full_disk_names_the_target_and_what_to_do(tmp_path, monkeypatch):
    target = tmp_path / "tables" / "t.csv"

    def full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Path, "write_text", full)
    with pytest.raises(OSError) as err:
        files.write_text(target, "x")
    assert err.value.errno == errno.ENOSPC and err.value.filename == str(target)
    assert "no space left on the disk holding" in str(err.value) and "free space" in str(err.value)
    assert no_temporary_files(tmp_path)


def test_a_read_only_folder_names_the_target_not_the_temporary_file(tmp_path, monkeypatch):
    target = tmp_path / "models" / "fql-0.npz"
    target.parent.mkdir()
    real_open = os.open

    def read_only(path, *args, **kwargs):
        if Path(path).parent == target.parent:
            raise OSError(errno.EROFS, "Read-only file system", str(path))
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(model_files.os, "open", read_only)
    with pytest.raises(OSError) as err:
        model_files.atomic_write(target, lambda tmp: tmp.write_bytes(b"x"))
    assert err.value.errno == errno.EROFS and err.value.filename == str(target)
    assert ".tmp" not in str(err.value)
    assert f"the folder {target.parent} cannot be written" in str(err.value)
    assert "make it writable" in str(err.value)


# ---- on real file systems, in a mount namespace of their own ---------------------------------
def mounts_allowed() -> bool:
    if shutil.which("unshare") is None:
        return False
    r = subprocess.run(["unshare", "-m", "sh", "-c", "mount -t tmpfs -o size=64k tmpfs /mnt"],
                       capture_output=True, timeout=30)
    return r.returncode == 0


needs_mounts = pytest.mark.skipif(not mounts_allowed(), reason="unshare -m and mount not allowed")

ON_MOUNT = textwrap.dedent("""
    import errno, json, sys
    from pathlib import Path
    import numpy as np
    from fql.model.config import PAPER
    from fql.storage import files, model_files, store
    from fql.storage.paths import Paths
    mnt, what = Path(sys.argv[1]), sys.argv[2]
    cfg = PAPER.replace(episodes=20, n_seeds=1, obstacle_sizes=(0.2,))
    out = {}

    def attempt(name, fn):
        try:
            fn()
            out[name] = None
        except OSError as exc:
            out[name] = [exc.errno, exc.filename, str(exc)]

    if what == "full":
        attempt("text", lambda: files.write_text(mnt / "tables" / "big.csv", "x" * 200_000))
        q = np.zeros((1, 1, cfg.n_rules, len(cfg.actions)))
        models = model_files.SavedModels(q, np.array([0.2]), np.array([0]), cfg,
                                         snapshots=np.zeros((40, *q.shape)),
                                         td_abs=np.zeros((40, 1, 1)), snapshot_every=1)
        attempt("model", lambda: model_files.save_models(mnt / "models" / "fql-big.npz", models))
        from fql.model.protocols import trace_episode
        from fql.views.recording import record_episode  # rerun's file writer hung on a full disk

        trace = trace_episode(np.zeros((cfg.n_rules, len(cfg.actions))), 0.2, cfg, 0.1)
        attempt("recording", lambda: record_episode(mnt / "rerun" / "ep.rrd", trace, cfg, 0.2))
    else:
        attempt("text", lambda: files.write_text(mnt / "tables" / "t.csv", "x"))
        attempt("stored", lambda: store.load_or_train(cfg, Paths(mnt), progress=False))
        attempt("new", lambda: store.load_or_train(cfg.replace(gamma=0.5), Paths(mnt), progress=False))
    print(json.dumps(out))
""")


def on_mount(tmp_path: Path, mount: str, what: str) -> dict:
    import json

    mnt = tmp_path / "mnt"
    mnt.mkdir(exist_ok=True)
    env = {**os.environ, "FQL_WORKERS": "1", "PYTHONPATH": str(ROOT)}
    script = f'{mount} && exec "$0" -c "$1" "$2" "$3"'
    r = subprocess.run(["unshare", "-m", "--propagation", "private", "sh", "-c", script,
                        sys.executable, ON_MOUNT, str(mnt), what], env=env, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


@needs_mounts
def test_a_full_tmpfs_names_the_target_and_leaves_no_temporary_file(tmp_path):
    mnt = tmp_path / "mnt"
    out = on_mount(tmp_path, f"mount -t tmpfs -o size=64k tmpfs {mnt} && mkdir {mnt}/tables "
                             f"{mnt}/models {mnt}/rerun", "full")
    for name, target in (("text", mnt / "tables" / "big.csv"), ("model", mnt / "models" / "fql-big.npz"),
                         ("recording", mnt / "rerun" / "ep.rrd")):
        code, filename, text = out[name]
        assert code == errno.ENOSPC and filename == str(target), out
        assert "no space left on the disk holding" in text and "free space" in text
    assert not mnt.joinpath("tables").exists()  # the tmpfs went with its namespace


@needs_mounts
def test_a_read_only_bind_mount_names_the_target_and_still_serves_stored_models(tmp_path):
    src = tmp_path / "src"
    stored = store.load_or_train(CFG, Paths(src).make(), progress=False)  # a store, then made read-only
    mnt = tmp_path / "mnt"
    out = on_mount(tmp_path, f"mount --bind {src} {mnt} && mount -o remount,bind,ro {mnt}", "ro")
    code, filename, text = out["text"]
    assert code == errno.EROFS and filename == str(mnt / "tables" / "t.csv"), out
    assert ".tmp" not in text and "cannot be written" in text
    assert out["stored"] is None  # loaded without taking the lock it cannot create
    code, filename, text = out["new"]
    assert code == errno.EROFS and filename.startswith(str(mnt / "models" / "fql-")), out
    assert filename.endswith(".npz") and "cannot be written" in text
    assert no_temporary_files(src) and np.asarray(stored.q).shape == (1, 1, CFG.n_rules, 5)
