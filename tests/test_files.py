"""Result files: atomic text, CSV + Markdown tables, deterministic PNG + SVG figures."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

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
