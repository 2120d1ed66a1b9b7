"""The pipeline (fql.pipeline.reproduce): parameter checks, stamps, failures and interruptions.

Kernels are started only where a test needs one, on tiny notebooks written here.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import nbformat
import psutil
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

from fql.pipeline import reproduce
from fql.storage.paths import NOTEBOOKS, ROOT, Paths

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


def write_notebook(path: Path, params: str, body: str, inputs: list[str] | None = None) -> Path:
    cell = new_code_cell(params)
    cell.metadata["tags"] = ["parameters"]
    nb = new_notebook(cells=[new_markdown_cell("# fixture"), cell, new_code_cell(body)])
    nb.metadata = {"kernelspec": {"name": "python3", "display_name": "Python 3",
                                  "language": "python"}}
    if inputs is not None:
        nb.metadata["fql"] = {"inputs": inputs}
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, path)
    return path


def tiny(tmp_path: Path, inputs: list[str] | None = None) -> Path:
    return write_notebook(tmp_path / "nb" / "00_tiny.ipynb",
                          'output_dir = "results"\nquick = False\nx = 1', TINY_BODY, inputs)


def statuses(outcomes) -> list[str]:
    return [o.status for o in outcomes]


def run_cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fql.pipeline.reproduce", *args], cwd=ROOT, env=ENV,
                          capture_output=True, text=True, timeout=timeout)


# ---- parameters, checked before anything runs --------------------------------------------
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
    assert "ValueError: obstacle_sizes=-1.0 is invalid: allowed (0, 0.4] m" in r.stderr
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
    nb = tiny(tmp_path, inputs=["inputs/*.txt"])
    paths = Paths(tmp_path / "out")
    (paths.root / "inputs").mkdir(parents=True)
    (paths.root / "inputs" / "data.txt").write_text("one")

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
    # a declared input
    (paths.root / "inputs" / "data.txt").write_text("two")
    assert run(x=2) == ["ran"]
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
    out = tmp_path / "out"
    key = reproduce.stamp_key(nb, {"x": 1}, out, package="a", environment="e")
    assert key == reproduce.stamp_key(nb, {"x": 1, "progress": True}, out, package="a",
                                      environment="e")
    assert key != reproduce.stamp_key(nb, {"x": 1}, out, package="b", environment="e")
    assert key != reproduce.stamp_key(nb, {"x": 1}, out, package="a", environment="f")
    assert key != reproduce.stamp_key(nb, {"x": 2}, out, package="a", environment="e")
    assert reproduce.stamp_key(nb, {"x": 1}, out) != key  # the real package digest


def test_package_digest_changes_with_any_module(tmp_path):
    pkg = tmp_path / "fql"
    pkg.mkdir()
    (pkg / "a.py").write_text("x = 1\n")
    before = reproduce.package_digest(pkg)
    (pkg / "b.py").write_text("")
    assert reproduce.package_digest(pkg) != before


# ---- interruption ------------------------------------------------------------------------
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_training_leaves_no_partial_files_and_the_next_run_completes(tmp_path, sig):
    nb = write_notebook(tmp_path / "nb" / "00_train.ipynb",
                        f'output_dir = "results"\nquick = False\nepisodes = 2_000_000\n'
                        f'marker = "{tmp_path / "marker"}"', TRAIN_BODY)
    out = tmp_path / "out"
    args = [sys.executable, "-m", "fql.pipeline.reproduce", "--notebooks", str(nb.parent),
            "--output", str(out)]
    proc = subprocess.Popen(args, cwd=ROOT, env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    marker = tmp_path / "marker"
    deadline = time.monotonic() + 120
    while not marker.exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert marker.exists(), proc.communicate()
    time.sleep(0.8)  # inside training (a few seconds with the compiled trainer)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    kernel = int(marker.read_text())
    for _ in range(50):
        if not psutil.pid_exists(kernel) or psutil.Process(kernel).status() == psutil.STATUS_ZOMBIE:
            break
        time.sleep(0.1)
    else:
        pytest.fail(f"kernel {kernel} still running")
    left = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    assert left == [".stamps/.lock"], left  # no model, table, executed notebook, temp file
    marker.unlink()
    r = subprocess.run(args, cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert (out / "tables" / "trained.csv").exists() and (out / ".stamps" / "00_train.json").exists()
    assert len(list((out / "models").glob("*.npz"))) == 1
    assert (out / "notebooks" / "00_train.ipynb").exists()
    assert not [p for p in out.rglob("*") if reproduce._is_temp(p)]
