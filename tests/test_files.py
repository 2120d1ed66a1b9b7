"""Result files: atomic text, CSV + Markdown tables, deterministic PNG + SVG figures."""

import errno
import os
import stat
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from fql.storage.files import markdown_table, save_figure, write_table, write_text  # noqa: E402


def test_markdown_table_formats_floats_only():
    df = pd.DataFrame({"size (m)": [0.1, 0.25], "n": [3, 30], "name": ["a", "b"]})
    assert markdown_table(df, "%.2f").splitlines() == [
        "| size (m) | n | name |", "|---|---|---|", "| 0.10 | 3 | a |", "| 0.25 | 30 | b |"]


def test_write_table_writes_csv_and_markdown(tmp_path):
    df = pd.DataFrame({"x": [1.0 / 3.0], "k": [2]})
    md = write_table(df, tmp_path / "sub" / "t.csv")
    assert (tmp_path / "sub" / "t.csv").read_text() == "x,k\n0.333333,2\n"
    assert (tmp_path / "sub" / "t.md").read_text() == md + "\n"
    assert "| 0.333333 | 2 |" in md
    assert write_text(tmp_path / "a.md", "é\n").read_text(encoding="utf-8") == "é\n"
    assert not list(tmp_path.rglob("*.tmp"))


def test_write_table_can_leave_out_the_markdown_of_a_long_table(tmp_path):
    df = pd.DataFrame({"a": np.arange(3), "b": [0.5, 1.25, 2.0]})
    assert write_table(df, tmp_path / "long.csv", markdown=False) == ""
    assert (tmp_path / "long.csv").read_text() == "a,b\n0,0.5\n1,1.25\n2,2\n"
    assert not (tmp_path / "long.md").exists()


def test_save_figure_same_bytes_twice_and_closes(tmp_path):
    def draw(name):
        fig, ax = plt.subplots()
        ax.plot([0, 1], [0, 1])
        return save_figure(fig, tmp_path / f"{name}.png")

    png_a, svg_a = draw("a")
    png_b, svg_b = draw("b")
    assert png_a.read_bytes() == png_b.read_bytes() and svg_a.read_bytes() == svg_b.read_bytes()
    assert svg_a.suffix == ".svg" and png_a.read_bytes()[:4] == b"\x89PNG"
    assert not plt.get_fignums()


@pytest.mark.parametrize("umask", [0o022, 0o002, 0o077])
def test_written_files_get_the_mode_the_umask_gives(tmp_path, umask):
    from fql.model.config import PAPER
    from fql.storage.model_files import SavedModels, save_models

    old = os.umask(umask)
    try:
        write_text(tmp_path / "a.md", "x\n")
        write_table(pd.DataFrame({"x": [1]}), tmp_path / "t.csv")
        fig, ax = plt.subplots()
        save_figure(fig, tmp_path / "f.png")
        q = np.zeros((1, 1, PAPER.n_rules, len(PAPER.actions)))
        save_models(tmp_path / "m.npz", SavedModels(q, np.array([0.2]), np.array([0]), PAPER))
    finally:
        os.umask(old)
    modes = {p.name: stat.S_IMODE(p.stat().st_mode) for p in tmp_path.iterdir()}
    assert modes == dict.fromkeys(["a.md", "t.csv", "t.md", "f.png", "f.svg", "m.npz"],
                                  0o666 & ~umask)


def test_a_write_error_without_a_file_name_names_the_target(tmp_path, monkeypatch):
    def full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")  # as a failing write() gives

    monkeypatch.setattr(Path, "write_text", full)
    with pytest.raises(OSError, match="No space left") as err:
        write_text(tmp_path / "README.md", "text\n")
    assert err.value.filename == str(tmp_path / "README.md") and err.value.errno == errno.ENOSPC
    assert not list(tmp_path.iterdir())  # no temporary file left


def _full_disk(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


def test_a_figure_whose_svg_cannot_be_written_keeps_its_old_png(tmp_path, monkeypatch):
    # the PNG was renamed into place before the SVG failed: a new PNG beside an old SVG
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    png, svg = save_figure(fig, tmp_path / "f.png")
    old = png.read_bytes(), svg.read_bytes()
    fig, ax = plt.subplots()
    ax.plot([1, 0], [0, 1])
    real = type(fig).savefig
    monkeypatch.setattr(type(fig), "savefig", lambda self, tmp, format, **kw: _full_disk()
                        if format == "svg" else real(self, tmp, format=format, **kw))
    with pytest.raises(OSError, match="f.svg"):
        save_figure(fig, tmp_path / "f.png")
    assert (png.read_bytes(), svg.read_bytes()) == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.png", "f.svg"]


def test_a_table_whose_markdown_cannot_be_written_keeps_its_old_csv(tmp_path, monkeypatch):
    csv = tmp_path / "t.csv"
    write_table(pd.DataFrame({"x": [1]}), csv)
    real = Path.write_text
    monkeypatch.setattr(Path, "write_text", lambda self, *a, **kw: _full_disk()
                        if self.name.startswith(".t.md.") else real(self, *a, **kw))
    with pytest.raises(OSError, match="t.md"):
        write_table(pd.DataFrame({"x": [2]}), csv)
    assert csv.read_text() == "x\n1\n" and csv.with_suffix(".md").read_text().endswith("| 1 |\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv", "t.md"]
