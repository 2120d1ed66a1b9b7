"""The pipeline (fql.pipeline.reproduce): parameter checks, stamps, failures and interruptions.

Kernels are started only where a test needs one, on tiny notebooks written here.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import nbformat
import numpy as np
import psutil
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

from fql.pipeline import reproduce
from fql.pipeline.report import section, write_section
from fql.storage.paths import NOTEBOOKS, ROOT, Paths

# runs of the runner take the checkout's lock: under pytest-xdist they share one worker
pytestmark = pytest.mark.xdist_group("checkout_lock")

ENV = {**os.environ, "MPLBACKEND": "Agg", "RERUN_ANALYTICS": "false", "CI": "1"}

TINY_BODY = '''import pandas as pd
from fql.storage.files import write_table
from fql.storage.paths import Paths
from fql.pipeline.report import section, write_section
paths = Paths(output_dir).make()
write_table(pd.DataFrame({"x": [x]}), paths.table(f"tiny_{x}"))
write_section(paths, "00_tiny", section("Tiny", f"x is {x}"))'''

TRAIN_BODY = '''import os, pathlib
import numpy as np
import pandas as pd
from fql.model.config import FQLConfig
from fql.storage.files import write_table
from fql.storage.paths import Paths
from fql.storage.store import load_or_train
paths = Paths(output_dir).make()
cfg = FQLConfig(episodes=episodes, n_seeds=2, obstacle_sizes=(0.2,))
pathlib.Path(marker).write_text(str(os.getpid()))  # training starts now
agents = load_or_train(cfg, paths, progress=False)
write_table(pd.DataFrame({"q": [float(np.abs(agents.q).sum())]}), paths.table("trained"))'''


def write_notebook(path: Path, params: str, body: str) -> Path:
    cell = new_code_cell(params)
    cell.metadata["tags"] = ["parameters"]
    nb = new_notebook(cells=[new_markdown_cell("# fixture"), cell, new_code_cell(body)])
    nb.metadata = {"kernelspec": {"name": "python3", "display_name": "Python 3",
                                  "language": "python"}}
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, path)
    return path


def tiny(tmp_path: Path) -> Path:
    return write_notebook(tmp_path / "nb" / "00_tiny.ipynb",
                          'output_dir = "results"\nquick = False\nx = 1', TINY_BODY)


def statuses(outcomes) -> list[str]:
    return [o.status for o in outcomes]


def run_cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fql.pipeline.reproduce", *args], cwd=ROOT, env=ENV,
                          capture_output=True, text=True, timeout=timeout)


# ---- parameters, checked before anything runs --------------------------------------------

def assert_kernel_gone(marker: Path) -> None:
    """The kernel whose pid ``marker`` holds has exited (or is a zombie) within 5 s."""
    kernel = int(marker.read_text())
    for _ in range(50):
        if not psutil.pid_exists(kernel) or psutil.Process(kernel).status() == psutil.STATUS_ZOMBIE:
            return
        time.sleep(0.1)
    pytest.fail(f"kernel {kernel} still running")

def test_unknown_parameter_stops_the_run_naming_it(tmp_path, capsys):
    out = tmp_path / "out"
    code = reproduce.main(["--only", "03_table1", "-p", "obstacle_size", "[0.1]",
                           "--output", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert "unknown parameter 'obstacle_size'" in err and "did you mean 'obstacle_sizes'" in err
    assert not out.exists()  # stopped before any work


def test_reserved_and_repeated_parameters_and_bad_only_are_refused(tmp_path, capsys):
    nb = tiny(tmp_path)
    with pytest.raises(reproduce.ParameterError, match="output_dir"):
        reproduce.check_parameters(nb, {"output_dir": "elsewhere"})
    assert reproduce.main(["--notebooks", str(nb.parent), "-p", "x", "1", "-p", "x", "2",
                           "--output", str(tmp_path / "o")]) == 2
    assert "given twice" in capsys.readouterr().err
    with pytest.raises(reproduce.ParameterError, match="matches 0 notebooks"):
        reproduce.select([nb], ["99_missing"])
    assert reproduce.select(reproduce.discover(NOTEBOOKS), ["03"])[0].stem.startswith("03")


def test_a_notebook_without_the_contract_parameters_is_refused(tmp_path):
    nb = write_notebook(tmp_path / "nb" / "00_bad.ipynb", 'output_dir = "results"', "pass")
    with pytest.raises(reproduce.ParameterError, match="does not declare quick"):
        reproduce.check_parameters(nb, {})


def test_parameter_values_are_json_or_python_literals():
    assert reproduce.parse_value("[-1]") == [-1]
    assert reproduce.parse_value("0.2") == 0.2
    assert reproduce.parse_value("(0.1, 0.2)") == (0.1, 0.2)
    assert reproduce.parse_value("True") is True and reproduce.parse_value("null") is None
    assert reproduce.parse_value("greedy") == "greedy"


def test_bad_parameter_fails_in_the_first_cell_with_the_configuration_message(tmp_path):
    out = tmp_path / "out"
    r = run_cli("--quick", "--only", "03_table1", "-p", "obstacle_sizes", "[-1]",
                "--output", str(out))
    assert r.returncode == 1, r.stdout + r.stderr
    assert "ValueError: obstacle_sizes=-1.0 is invalid: allowed " in r.stderr and "(0, 0.4] m" in r.stderr
    assert not (out / "notebooks" / "03_table1.ipynb").exists()
    assert not (out / ".stamps" / "03_table1.json").exists()
    assert not list((out / "tables").glob("*")) and not (out / "README.md").exists()
    failed = nbformat.read(out / "notebooks" / "03_table1.failed.ipynb", as_version=4)
    code = [c for c in failed.cells if c.cell_type == "code"]
    tags = [c.metadata.get("tags", []) for c in code]
    first = [i for i, t in enumerate(tags) if "injected-parameters" in t][0] + 1
    errors = [i for i, c in enumerate(code) if any(o.get("output_type") == "error"
                                                   for o in c.get("outputs", []))]
    assert errors == [first]  # the first cell after the parameters, before any work


# ---- stamps: rerun only what is out of date ----------------------------------------------
def test_stamps_skip_up_to_date_notebooks_and_rerun_on_any_change(tmp_path):
    nb = tiny(tmp_path)
    paths = Paths(tmp_path / "out")

    def run(**extra):
        return statuses(reproduce.run([nb], paths, False, extra, log=lambda *a, **k: None))

    assert run() == ["ran"]
    stamp = json.loads((paths.root / ".stamps" / "00_tiny.json").read_text())
    assert set(stamp["outputs"]) == {"tables/tiny_1.csv", "tables/tiny_1.md", "sections/00_tiny.md"}
    assert (paths.notebooks / "00_tiny.ipynb").exists() and paths.report.exists()
    assert run() == ["up to date"]
    # a parameter: rerun; the table it no longer writes is removed
    assert run(x=2) == ["ran"]
    assert paths.table("tiny_2").exists() and not paths.table("tiny_1").exists()
    assert run(x=2) == ["up to date"]
    # a missing output
    paths.table("tiny_2").unlink()
    assert run(x=2) == ["ran"] and paths.table("tiny_2").exists()
    # the notebook's source
    book = nbformat.read(nb, as_version=4)
    book.cells.append(new_markdown_cell("more"))
    nbformat.write(book, nb)
    assert run(x=2) == ["ran"]
    assert run(x=2) == ["up to date"]


def test_stamp_key_covers_package_environment_parameters_but_not_progress(tmp_path):
    nb = tiny(tmp_path)
    key = reproduce.stamp_key(nb, {"x": 1}, package="a", environment="e")
    assert key == reproduce.stamp_key(nb, {"x": 1, "progress": True}, package="a",
                                      environment="e")
    assert key != reproduce.stamp_key(nb, {"x": 1}, package="b", environment="e")
    assert key != reproduce.stamp_key(nb, {"x": 1}, package="a", environment="f")
    assert key != reproduce.stamp_key(nb, {"x": 2}, package="a", environment="e")
    assert reproduce.stamp_key(nb, {"x": 1}) != key  # the real package digest


def test_package_digest_changes_with_any_module(tmp_path):
    pkg = tmp_path / "fql"
    pkg.mkdir()
    (pkg / "a.py").write_text("x = 1\n")
    before = reproduce.package_digest(pkg)
    (pkg / "b.py").write_text("")
    assert reproduce.package_digest(pkg) != before


# ---- interruption ------------------------------------------------------------------------
INTERRUPTED = "interrupted: no partial results kept; rerun to finish\n"


@pytest.mark.parametrize(("sig", "group"), [(signal.SIGINT, True), (signal.SIGTERM, False)],
                         ids=["ctrl-c", "sigterm"])
def test_interrupted_training_leaves_no_partial_files_and_the_next_run_completes(tmp_path, sig,
                                                                                 group):
    """Ctrl-C reaches the whole process group (the kernel too); the run prints one line on
    stderr, nothing else (no traceback, no kernel-client log), and exits 130."""
    nb = write_notebook(tmp_path / "nb" / "00_train.ipynb",
                        f'output_dir = "results"\nquick = False\nepisodes = 2_000_000\n'
                        f'marker = "{tmp_path / "marker"}"', TRAIN_BODY)
    out = tmp_path / "out"
    args = [sys.executable, "-m", "fql.pipeline.reproduce", "--notebooks", str(nb.parent),
            "--output", str(out)]
    proc = subprocess.Popen(args, cwd=ROOT, env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    marker = tmp_path / "marker"
    deadline = time.monotonic() + 120
    while not marker.exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert marker.exists(), proc.communicate()
    time.sleep(0.8)  # inside training (a few seconds with the compiled trainer)
    if group:
        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    out_text, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err == INTERRUPTED, err
    assert out_text == "[1/1] 00_train ... \n"
    assert_kernel_gone(marker)
    left = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    assert left == [], left  # no model, table, executed notebook, temp file
    marker.unlink()
    r = subprocess.run(args, cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert (out / "tables" / "trained.csv").exists() and (out / ".stamps" / "00_train.json").exists()
    assert len(list((out / "models").glob("*.npz"))) == 1
    assert (out / "notebooks" / "00_train.ipynb").exists()
    assert not [p for p in out.rglob("*") if reproduce._is_temp(p)]


# ---- runs side by side, the report, messages ---------------------------------------------
def quiet(*args, **kwargs):
    pass


def test_a_notebook_run_by_hand_writes_into_the_scratch_folder_outside_the_full_runs_outputs(
        tmp_path, monkeypatch):
    """The notebooks' default output folder is the scratch folder: its models are the full
    run's (no retraining by hand), and the full run's scan of its outputs leaves it out."""
    from fql.storage.paths import RESULTS, SCRATCH

    assert SCRATCH.parent == RESULTS and Paths(SCRATCH).models == Paths().models
    assert Paths("results/quick").models == RESULTS / "quick" / "models"
    out = tmp_path / "results"
    monkeypatch.setattr(reproduce, "SCRATCH", out / "scratch")
    for rel in ("figures/a.png", "scratch/figures/a.png", "scratch/tables/t.csv"):
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        (out / rel).write_text("x")
    assert [p.relative_to(out).as_posix() for p in reproduce.own_files(out)] == ["figures/a.png"]
    ignored = subprocess.run(["git", "check-ignore", "-q", str(SCRATCH / "figures" / "a.png")], cwd=ROOT)
    assert ignored.returncode == 0, "results/scratch/ must be ignored by git"


def test_nested_output_folders_keep_their_files_and_share_one_lock(tmp_path, capsys):
    """A full run (``results``) neither scans nor cleans a quick one nested in it
    (``results/quick``), and a second run in the same checkout is refused before any work."""
    nb = tiny(tmp_path)
    outer, inner = Paths(tmp_path / "out"), Paths(tmp_path / "out" / "quick")
    assert statuses(reproduce.run([nb], inner, True, log=quiet)) == ["ran"]
    # a quick run still going on: its temporary files
    running = [inner.notebooks / ".00_tiny.running.ipynb", inner.tables / ".tiny_1.csv.ab12.tmp"]
    for f in running:
        f.write_text("being written")
    before = sorted(p.relative_to(inner.root) for p in inner.root.rglob("*") if p.is_file())
    assert statuses(reproduce.run([nb], outer, False, force=True, log=quiet)) == ["ran"]
    after = sorted(p.relative_to(inner.root) for p in inner.root.rglob("*") if p.is_file())
    assert after == before and all(f.exists() for f in running)
    stamp = json.loads((outer.root / ".stamps" / "00_tiny.json").read_text())
    assert not [rel for rel in stamp["outputs"] if rel.startswith("quick/")]
    assert "quick/tables/tiny_1.csv" not in reproduce.file_states(outer.root)
    # one run at a time per checkout, whichever output folder it writes
    with reproduce.checkout_lock(inner.root):
        code = reproduce.main(["--notebooks", str(nb.parent), "--output", str(outer.root),
                               "--force"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "another reproduce run is going on in this checkout" in err
    assert f"pid {os.getpid()}, writing {inner.root}" in err


def test_only_some_notebooks_leaves_the_whole_report_and_tidies_the_output(tmp_path, capsys,
                                                                           monkeypatch):
    """With other notebooks' report sections missing (a fresh clone), the report is left
    whole; a full disk while writing it names the file; stamps and executed copies of a
    notebook that is gone, and unreachable model files, are deleted."""
    nb = tiny(tmp_path)
    write_notebook(nb.parent / "01_other.ipynb", 'output_dir = "results"\nquick = False',
                   "raise RuntimeError('not run here')")
    out = Paths(tmp_path / "out").make()
    out.report.write_text("the whole committed report\n")
    gone = [out.root / ".stamps" / "05_gone.json", out.notebooks / "05_gone.ipynb",
            out.notebooks / "05_gone.failed.ipynb"]
    (out.root / ".stamps").mkdir()
    for f in gone:
        f.write_text("{}")
    unreachable = out.models / "fql-0123456789abcdef.npz"
    np.savez(unreachable, q=np.zeros(3))  # no stored key: no key reaches it
    args = ["--notebooks", str(nb.parent), "--output", str(out.root), "--only", "00"]
    assert reproduce.main(args) == 0
    printed = capsys.readouterr().out
    assert out.report.read_text() == "the whole committed report\n"
    assert "not written (left as it was): no report section yet from 01_other" in printed
    assert not [f for f in gone if f.exists()] and "05_gone (no such notebook)" in printed
    assert not unreachable.exists() and "deleted 1 file(s) that no key can reach" in printed
    # every section present: the report is written; a full disk meanwhile is named
    write_section(out, "01_other", section("Other", "text"))
    real = Path.write_text

    def full(self, *a, **k):
        if self.name.startswith(".README.md."):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, *a, **k)

    monkeypatch.setattr(Path, "write_text", full)
    assert reproduce.main(args) == 1
    err = capsys.readouterr().err
    assert err == (f"error: cannot write {out.report}: No space left on device: free disk space, "
                   "then rerun (results written so far are kept)\n")
    assert out.report.read_text() == "the whole committed report\n"
    monkeypatch.undo()
    assert reproduce.main(args) == 0
    assert "## Tiny" in out.report.read_text() and "## Other" in out.report.read_text()


def test_a_lock_file_that_cannot_be_opened_is_named_with_what_to_do(tmp_path, capsys,
                                                                   monkeypatch):
    nb = tiny(tmp_path)
    lock = tmp_path / "read-only.lock"
    monkeypatch.setattr(reproduce, "LOCK", lock, raising=False)
    real = open

    def read_only(path, *a, **k):  # as a read-only file gives to a non-root user
        if Path(path).name.endswith(".lock"):
            raise PermissionError(errno.EACCES, "Permission denied", str(path))
        return real(path, *a, **k)

    monkeypatch.setattr(reproduce, "open", read_only, raising=False)
    code = reproduce.main(["--notebooks", str(nb.parent), "--output", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 1
    assert err.startswith(f"error: cannot open the lock file {lock}: Permission denied: make it "
                          "writable")
    assert "notebook" not in err


def test_a_truncated_notebook_is_named_and_refused_before_any_work(tmp_path, capsys):
    nb = tiny(tmp_path)
    nb.write_bytes(nb.read_bytes()[:200])
    out = tmp_path / "out"
    code = reproduce.main(["--notebooks", str(nb.parent), "--output", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"notebook file {nb} cannot be read as a notebook" in err
    assert "restore it (git checkout --" in err and not out.exists()


def test_a_failed_copy_goes_once_the_notebook_succeeds(tmp_path):
    nb = write_notebook(tmp_path / "nb" / "00_check.ipynb",
                        'output_dir = "results"\nquick = False\nx = 1',
                        "assert x > 0, 'x must be positive'\n" + TINY_BODY)
    paths = Paths(tmp_path / "out")
    failed = paths.notebooks / "00_check.failed.ipynb"
    assert statuses(reproduce.run([nb], paths, False, log=quiet)) == ["ran"]
    with pytest.raises(Exception, match="x must be positive"):
        reproduce.run([nb], paths, False, {"x": -1}, log=quiet)
    assert failed.exists()  # the failure came before any output: the last run still stands
    assert statuses(reproduce.run([nb], paths, False, log=quiet)) == ["up to date"]
    assert not failed.exists()
