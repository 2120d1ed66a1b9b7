"""One naming scheme for outputs: every table and figure is ``NN_what``, named after the notebook
number that writes it (the paper's names kept inside: ``03_table1``, ``04_figure3_...``)."""

import json
import re
from pathlib import Path

import fql

ROOT = Path(fql.__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))
WRITES = re.compile(r'paths\.(table|figure)\(f?"([^"]+)"\)')


def written_names() -> dict[str, list[str]]:
    out = {}
    for nb in NOTEBOOKS:
        cells = json.loads(nb.read_text(encoding="utf-8"))["cells"]
        code = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
        out[nb.stem] = [name for _, name in WRITES.findall(code)]
    return out


def test_every_table_and_figure_a_notebook_writes_starts_with_its_number():
    names = written_names()
    assert sum(map(len, names.values())) > 30  # the scan finds the writes
    wrong = [(stem, n) for stem, ns in names.items() for n in ns if not n.startswith(stem[:3])]
    assert not wrong, wrong


def test_every_committed_table_and_figure_follows_the_scheme():
    numbers = {nb.stem[:2] for nb in NOTEBOOKS}
    files = [p for d in ("tables", "figures") for p in (ROOT / "results" / d).glob("*.*")]
    assert files
    wrong = [p.name for p in files if not (re.match(r"^\d\d_", p.name) and p.name[:2] in numbers)]
    assert not wrong, wrong


def test_report_links_point_at_committed_files():
    report = (ROOT / "results" / "README.md").read_text(encoding="utf-8")
    links = re.findall(r"\]\(((?:figures|tables)/[^)#]+)\)", report) + \
        re.findall(r"`((?:tables|figures)/[^`]+\.(?:csv|md|png|svg))`", report)
    assert links
    missing = sorted({link for link in links if not (ROOT / "results" / link).exists()})
    assert not missing, missing
