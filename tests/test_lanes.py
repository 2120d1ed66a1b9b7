"""Notebooks run side by side (fql.pipeline.reproduce --lanes): the same bytes as one after
another, each notebook's own outputs in its stamp, models trained once, and failures and
interruptions handled as with one lane. Tiny notebooks written here; kernels only where needed."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_live import Clock, Written, code_cell
from test_reproduce import ENV, INTERRUPTED, TRAIN_BODY, assert_kernel_gone, quiet, write_notebook

from fql.pipeline import reproduce
from fql.pipeline.kernel_setup import written_path
from fql.pipeline.live import PLAIN_INTERVAL, Live
from fql.storage.paths import ROOT, Paths

# runs of the runner take the checkout's lock: under pytest-xdist they share one worker
pytestmark = pytest.mark.xdist_group("checkout_lock")

# trains (or loads) the one model every notebook asks for, writes a table, a file opened
# directly and a report section; its kernel's time window goes to a file outside the output
SHARED_BODY = '''import hashlib, json, os, pathlib, time
import pandas as pd
from fql.model.config import FQLConfig
from fql.pipeline.report import section, write_section
from fql.storage.files import write_table
from fql.storage.paths import Paths
from fql.storage.store import load_or_train
t0 = time.monotonic()
barrier = os.environ.get("FQL_TEST_BARRIER")
if barrier:  # wait (at most 60 s) until a second notebook has started: overlap by construction
    pathlib.Path(barrier, stem).touch()
    while len(os.listdir(barrier)) < 2 and time.monotonic() < t0 + 60:
        time.sleep(0.05)
paths = Paths(output_dir).make()
agents = load_or_train(FQLConfig(episodes=300, n_seeds=2, obstacle_sizes=(0.2,)), paths, progress=False)
digest = hashlib.sha256(agents.q.tobytes()).hexdigest()[:16]
write_table(pd.DataFrame({"name": [name], "q": [digest]}), paths.table(f"{name}_q"))
with open(paths.root / f"{name}_direct.txt", "w") as fh:  # not through the atomic writers
    fh.write(digest + "\\n")
write_section(paths, stem, section(f"Notebook {name}", f"q digest {digest}"))
print(digest)
span = pathlib.Path(windows, stem).write_text(json.dumps([t0, time.monotonic()]))'''


def shared(folder: Path, windows: Path, n: int = 4) -> list[Path]:
    names = "abcdefgh"[:n]
    return [write_notebook(folder / f"0{i}_{c}.ipynb",
                           f'output_dir = "results"\nquick = False\nname = "{c}"\n'
                           f'stem = "0{i}_{c}"\nwindows = "{windows}"', SHARED_BODY)
            for i, c in enumerate(names)]


def tree(root: Path) -> dict[str, bytes]:
    """Every file under ``root`` but the models, stamps without their run time."""
    out = {}
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root).as_posix()
        if not p.is_file() or rel.startswith("models/"):
            continue
        data = p.read_bytes()
        if rel.startswith(".stamps/"):
            stamp = json.loads(data)
            stamp.pop("seconds")
            data = json.dumps(stamp, sort_keys=True).encode()
        out[rel] = data
    return out


def test_two_lanes_give_the_bytes_and_stamps_of_one_and_train_the_shared_model_once(
        tmp_path, monkeypatch):
    windows = tmp_path / "windows"
    notebooks = shared(tmp_path / "nb", windows)
    paths = Paths(tmp_path / "out")
    got = {}
    for lanes in (1, 2):
        shutil.rmtree(paths.root, ignore_errors=True)
        shutil.rmtree(windows, ignore_errors=True)
        windows.mkdir()
        if lanes == 2:  # the first two notebooks wait for each other; never met with one lane
            (tmp_path / f"barrier{lanes}").mkdir()
            monkeypatch.setenv("FQL_TEST_BARRIER", str(tmp_path / f"barrier{lanes}"))
        outcomes = reproduce.run(notebooks, paths, False, log=quiet, lanes=lanes)
        monkeypatch.delenv("FQL_TEST_BARRIER", raising=False)
        assert [o.status for o in outcomes] == ["ran"] * 4
        assert [o.notebook for o in outcomes] == [nb.stem for nb in notebooks]  # name order
        got[lanes] = tree(paths.root)
        assert len(list(paths.models.iterdir())) == 1  # one model file, no lock left
        spans = sorted(json.loads((windows / nb.stem).read_text()) for nb in notebooks)
        overlaps = sum(b[0] < a[1] for a, b in zip(spans, spans[1:], strict=False))
        assert (overlaps > 0) is (lanes == 2)  # side by side only with two lanes
    assert got[1] == got[2]
    stamp = json.loads(got[2][".stamps/01_b.json"])
    assert sorted(stamp["outputs"]) == ["b_direct.txt", "sections/01_b.md", "tables/b_q.csv",
                                        "tables/b_q.md"]  # its own files, not its neighbour's
    assert "README.md" in got[2] and len({got[2][f"tables/{c}_q.csv"][-17:] for c in "abcd"}) == 1
    # up to date with either number of lanes; stale ones rerun
    assert [o.status for o in reproduce.run(notebooks, paths, False, log=quiet, lanes=2)] == \
        ["up to date"] * 4
    (paths.root / "c_direct.txt").unlink()
    outcomes = reproduce.run(notebooks, paths, False, log=quiet, lanes=2)
    assert [o.status for o in outcomes] == ["up to date", "up to date", "ran", "up to date"]
    assert tree(paths.root) == got[2] | {".stamps/02_c.json": tree(paths.root)[".stamps/02_c.json"]}


def test_a_failure_in_one_lane_lets_the_other_finish_and_starts_nothing_more(tmp_path, capsys):
    folder = tmp_path / "nb"
    params = 'output_dir = "results"\nquick = False'
    slow = write_notebook(folder / "00_slow.ipynb", params, '''import time
from fql.pipeline.report import section, write_section
from fql.storage.paths import Paths
failed = Paths(output_dir).notebooks / "01_fail.failed.ipynb"
t0 = time.monotonic()
while not failed.exists() and time.monotonic() < t0 + 60:  # ends after the other lane failed
    time.sleep(0.05)
time.sleep(0.5)
write_section(Paths(output_dir).make(), "00_slow", section("Slow", "done"))''')
    write_notebook(folder / "01_fail.ipynb", params, "raise RuntimeError('broken on purpose')")
    write_notebook(folder / "02_after.ipynb", params, "raise AssertionError('started after a failure')")
    out = Paths(tmp_path / "out").make()
    out.report.write_text("the whole committed report\n")
    code = reproduce.main(["--notebooks", str(folder), "--output", str(out.root), "--lanes", "2",
                           "--no-progress"])
    captured = capsys.readouterr()
    assert code == 1, captured.err
    assert captured.err == "error: notebook 01_fail failed in cell [3]: RuntimeError: broken on purpose\n"
    assert "[1/3] 00_slow ran" in captured.out and "[2/3] 01_fail FAILED (executed copy: " in captured.out
    assert (out.notebooks / "01_fail.failed.ipynb").exists()
    assert (out.root / ".stamps" / "00_slow.json").exists() and (out.notebooks / "00_slow.ipynb").exists()
    assert not (out.notebooks / "02_after.ipynb").exists()
    assert not (out.notebooks / "02_after.failed.ipynb").exists()
    assert out.report.read_text() == "the whole committed report\n"
    assert not [p for p in out.root.rglob("*") if reproduce._is_temp(p)]
    assert slow.exists()


@pytest.mark.parametrize(("sig", "group"), [(signal.SIGINT, True), (signal.SIGTERM, False)],
                         ids=["ctrl-c", "sigterm"])
def test_interrupting_two_lanes_kills_both_kernels_and_leaves_no_partial_files(tmp_path, sig, group):
    folder = tmp_path / "nb"
    markers = [tmp_path / "marker0", tmp_path / "marker1"]
    for i, marker in enumerate(markers):  # two trainings of a few seconds, other keys
        write_notebook(folder / f"0{i}_train.ipynb",
                       f'output_dir = "results"\nquick = False\nepisodes = {2_000_000 + i}\n'
                       f'marker = "{marker}"', TRAIN_BODY)
    out = tmp_path / "out"
    args = [sys.executable, "-m", "fql.pipeline.reproduce", "--notebooks", str(folder),
            "--output", str(out), "--lanes", "2"]
    proc = subprocess.Popen(args, cwd=ROOT, env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while not all(m.exists() for m in markers) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert all(m.exists() for m in markers), proc.communicate()
    time.sleep(0.8)  # both inside training
    if group:
        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    out_text, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err == INTERRUPTED, err
    assert out_text == "", out_text  # no notebook ended: nothing printed
    for marker in markers:
        assert_kernel_gone(marker)
    left = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    assert left == [], left  # no model, lock, table, executed or failed notebook, temp file


def test_ctrl_c_while_the_runner_imports_prints_the_one_line(tmp_path):
    """The runner catches SIGTERM from its first lines on (its handler for both signals);
    a Ctrl-C then, during the imports, gives the message and 130, not a traceback."""
    proc = subprocess.Popen([sys.executable, "-m", "fql.pipeline.reproduce", "--output",
                             str(tmp_path / "out")], cwd=ROOT, env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    status = Path(f"/proc/{proc.pid}/status")
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and proc.poll() is None:
        caught = [ln for ln in status.read_text().splitlines() if ln.startswith("SigCgt:")]
        if caught and int(caught[0].split()[1], 16) & (1 << (signal.SIGTERM - 1)):
            break
        time.sleep(0.002)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err == INTERRUPTED and out == ""
    assert not (tmp_path / "out").exists()


def test_lanes_must_be_a_positive_integer(tmp_path, capsys, monkeypatch):
    for bad in ("0", "two", "-1"):
        code = reproduce.main(["--lanes", bad, "--output", str(tmp_path / "out")])
        assert code == 2
        assert capsys.readouterr().err.startswith(f"error: lanes={bad} is invalid: allowed an integer >= 1")
    monkeypatch.setenv(reproduce.LANES_ENV, "3")
    assert reproduce.default_lanes() == 3
    monkeypatch.setenv(reproduce.LANES_ENV, "x")
    with pytest.raises(reproduce.ParameterError, match="FQL_LANES=x is invalid"):
        reproduce.default_lanes()
    monkeypatch.delenv(reproduce.LANES_ENV)
    assert reproduce.default_lanes() == len(os.sched_getaffinity(0))
    assert not (tmp_path / "out").exists()


def test_the_longest_notebook_starts_first_with_two_lanes(tmp_path):
    paths = Paths(tmp_path / "out")
    (paths.root / ".stamps").mkdir(parents=True)
    notebooks = [tmp_path / f"0{i}_n.ipynb" for i in range(4)]
    for i, seconds in ((1, 5.0), (3, 40.0)):
        (paths.root / ".stamps" / f"0{i}_n.json").write_text(json.dumps({"seconds": seconds}))
    assert reproduce.schedule(paths, notebooks, 2) == [3, 1, 0, 2]
    assert reproduce.schedule(paths, notebooks, 1) == [0, 1, 2, 3]


def test_without_stamps_the_notebooks_own_estimate_orders_them(tmp_path):
    paths = Paths(tmp_path / "out")
    notebooks = [tmp_path / f"0{i}_n.ipynb" for i in range(4)]
    for i, meta in enumerate(({}, {"fql": {"expected_seconds": 30}}, {"fql": {"expected_seconds": -1}},
                              {"fql": {"expected_seconds": 90.5}})):
        notebooks[i].write_text(json.dumps({"cells": [], "metadata": meta}))
    assert [reproduce.expected_seconds(nb) for nb in notebooks] == [0.0, 30.0, 0.0, 90.5]
    assert reproduce.schedule(paths, notebooks, 2) == [3, 1, 0, 2]
    (paths.root / ".stamps").mkdir(parents=True)  # a stamp, where there is one, wins
    (paths.root / ".stamps" / "01_n.json").write_text(json.dumps({"seconds": 100.0}))
    assert reproduce.schedule(paths, notebooks, 2) == [1, 3, 0, 2]
    assert reproduce.expected_seconds(tmp_path / "missing.ipynb") == 0.0


def test_the_kernel_set_up_names_the_progress_file_and_records_writes(tmp_path):
    root = tmp_path / "out"
    assert written_path("open", (str(root / "a.csv"), "w", 0)) == str(root / "a.csv")
    assert written_path("open", (str(root / "a.csv"), "rb", 0)) is None
    assert written_path("open", (str(root / "b"), None, os.O_WRONLY | os.O_CREAT)) == str(root / "b")
    assert written_path("open", (3, "w", 0)) is None  # a file descriptor
    assert written_path("os.rename", (str(root / ".t.tmp"), str(root / "t"), None, None)) == str(root / "t")
    assert written_path("import", ("numpy",)) is None
    journal = tmp_path / "journal"
    script = (f"import runpy; setup = runpy.run_path({str(reproduce.KERNEL_SETUP)!r})['setup']\n"
              f"setup({str(tmp_path / 'p.json')!r}, {str(journal)!r}, {str(root)!r})\n"
              "import os, pathlib\n"
              f"root = pathlib.Path({str(root)!r}); root.mkdir()\n"
              "(root / 'x.txt').write_text('x'); (root / '.y.tmp').write_text('y')\n"
              "os.replace(root / '.y.tmp', root / 'y.txt'); (root / 'x.txt').read_text()\n"
              f"open({str(tmp_path / 'elsewhere')!r}, 'w').close()\n"
              "from fql.runtime import progress; bar = progress.reported(None, 3, 'x'); bar.close()\n"
              "print(progress.read(" + repr(str(tmp_path / 'p.json')) + ")['total'])")
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "3"  # the registered reporter writes the progress file
    assert reproduce.kernel_writes(journal, root) == {"x.txt", ".y.tmp", "y.txt"}


def test_side_by_side_the_status_shows_every_running_notebook(tmp_path):
    clock, out = Clock(), Written()
    live = Live(out, tty=False, clock=clock, lanes=2)
    live.start("[1/3] 01_a", "01_a", 4, tmp_path / "a.json")
    live.start("[2/3] 02_b", "02_b", 6, tmp_path / "b.json")
    live.cell_hook("01_a")(code_cell("x = slow()"), 2)
    live.cell_hook("02_b")(code_cell("y = 1"), 1)
    assert out.text == ""  # nothing until a notebook ends or the status is due
    clock.t += PLAIN_INTERVAL
    live.tick()
    assert out.text.splitlines() == ["  01_a: [10 s] cell 3/4: x = slow()",
                                     "  02_b: [10 s] cell 2/6: y = 1"]
    live.finish("ran (12.0 s)", "02_b")
    live.finish("ran (13.0 s)", "01_a")
    assert out.text.splitlines()[-2:] == ["[2/3] 02_b ran (12.0 s)", "[1/3] 01_a ran (13.0 s)"]
    tty = Written()
    live = Live(tty, tty=True, clock=clock, width=200, lanes=2)
    live.start("[1/2] 01_a", "01_a", 4)
    live.start("[2/2] 02_b", "02_b", 6)
    clock.t += 2
    live.tick()
    assert tty.text == "\rrunning: 01_a [2 s]; 02_b [2 s]\x1b[K"
    live.finish("ran (2.0 s)", "01_a")
    assert tty.text.endswith("\r\x1b[K[1/2] 01_a ran (2.0 s)\n")


def test_make_passes_lanes_through(tmp_path):
    folder = tmp_path / "m"
    folder.mkdir()
    for name in ("Makefile", "environment.txt", "pyproject.toml"):
        shutil.copy(ROOT / name, folder / name)
    env = {k: v for k, v in os.environ.items() if not k.startswith("MAKE")}

    def line(*args: str) -> list[str]:
        r = subprocess.run(["make", "--no-print-directory", "-C", str(folder), "-n", "reproduce",
                            *args], env=env, capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stderr
        (cmd,) = [x for x in r.stdout.splitlines() if "-m fql.pipeline.reproduce" in x]
        return cmd.split()

    assert "--lanes" not in line()  # the runner's default: one per core
    assert line("LANES=1")[-2:] == ["--lanes", "'1'"]
    assert line("LANES=2", "QUICK=1")[-3:] == ["--quick", "--lanes", "'2'"]
