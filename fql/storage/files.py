"""Writing results without half-written files: text, tables and figures, written then renamed.

Figures are saved as PNG and SVG with fixed metadata (no dates, a fixed SVG hash salt), so the
same commit gives the same bytes.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from fql.storage.model_files import atomic_write, atomic_writes


def write_text(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (temporary file in the same folder, then rename)."""
    atomic_write(Path(path), lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return Path(path)


def write_table(df: pd.DataFrame, csv_path: Path, float_format: str = "%.6g",
                markdown: bool = True) -> str:
    """Write ``df`` as CSV (``csv_path``) and, unless ``markdown`` is False (a table of
    thousands of rows, read by programs), Markdown (same name, ``.md``), both or neither
    replaced; return the Markdown (empty without it)."""
    csv_path = Path(csv_path)
    csv = df.to_csv(index=False, float_format=float_format, lineterminator="\n")
    if not markdown:
        write_text(csv_path, csv)
        return ""
    md = markdown_table(df, float_format)
    atomic_writes([(csv_path, lambda tmp: tmp.write_text(csv, encoding="utf-8")),
                   (csv_path.with_suffix(".md"), lambda tmp: tmp.write_text(md + "\n",
                                                                            encoding="utf-8"))])
    return md


def markdown_table(df: pd.DataFrame, float_format: str = "%.6g") -> str:
    """A plain GitHub Markdown table (no extra dependency)."""
    def cell(x: object) -> str:
        if isinstance(x, float):
            return float_format % x
        return str(x)

    head = "| " + " | ".join(map(str, df.columns)) + " |"
    rule = "|" + "|".join("---" for _ in df.columns) + "|"
    rows = ["| " + " | ".join(cell(x) for x in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join([head, rule, *rows])


def save_figure(fig, path_png: Path) -> tuple[Path, Path]:
    """Save ``fig`` as PNG and SVG (same stem), deterministically and atomically (both or
    neither replaced); close it."""
    import matplotlib
    import matplotlib.pyplot as plt

    path_png = Path(path_png)
    path_svg = path_png.with_suffix(".svg")
    with matplotlib.rc_context({"svg.hashsalt": "fql", "svg.fonttype": "path"}):
        atomic_writes([(path_png, lambda tmp: fig.savefig(tmp, format="png", dpi=120,
                                                          metadata={"Software": None})),
                       (path_svg, lambda tmp: fig.savefig(tmp, format="svg",
                                                          metadata={"Date": None,
                                                                    "Creator": None}))])
    plt.close(fig)
    return path_png, path_svg
