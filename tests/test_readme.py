"""The README's result numbers are rendered from the committed tables, never typed by hand."""

import pytest

from fql.pipeline import report
from fql.storage.paths import ROOT, Paths


def test_readme_blocks_agree_with_the_committed_tables():
    text = report.README.read_text(encoding="utf-8")
    rendered = report.render_readme(text, Paths())
    assert rendered == text, ("README.md's generated blocks differ from results/tables: run "
                              "make reproduce (or fql.pipeline.report.write_readme) and commit")


def test_every_block_is_filled_from_the_tables():
    text = report.README.read_text(encoding="utf-8")
    blocks = {m.group("name"): m.group("body") for m in report.BLOCK.finditer(text)}
    assert sorted(blocks) == sorted(report.README_BLOCKS)
    assert all(body.strip() for body in blocks.values())
    assert "| Table 1: success rate, L_obs = 0.1 m (%) |" in blocks["at-a-glance"]


def test_a_changed_table_changes_the_readme(tmp_path):
    paths = Paths(tmp_path / "results")
    paths.tables.mkdir(parents=True)
    for f in Paths().tables.glob("*.csv"):
        (paths.tables / f.name).write_bytes(f.read_bytes())
    text = report.README.read_text(encoding="utf-8")
    t1 = paths.table("03_table1")
    lines = t1.read_text().splitlines()
    cells = lines[1].split(",")
    cells[3] = "12.345"  # the mean of the first size
    t1.write_text("\n".join([lines[0], ",".join(cells), *lines[2:]]) + "\n")
    changed = report.render_readme(text, paths)
    assert changed != text and "12.3 [" in changed


def test_missing_or_unknown_blocks_are_refused():
    with pytest.raises(ValueError, match="README blocks"):
        report.render_readme("no blocks here\n", Paths())
    text = "<!-- generated: nonsense -->\nx\n<!-- /generated -->\n"
    with pytest.raises(ValueError, match="README blocks"):
        report.render_readme(text, Paths())


def test_readme_has_no_path_outside_the_repository():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "../" not in text
