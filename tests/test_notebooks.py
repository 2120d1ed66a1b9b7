"""The notebook contract (every notebook, whoever wrote it): committed without outputs, one
cell tagged ``parameters`` declaring ``output_dir = "results"`` and ``quick = False``, every
parameter readable by papermill, kernel ``python3``, a report fragment named after it."""

from __future__ import annotations

import ast

import nbformat
import papermill
import pytest

from fql.pipeline.rules import discover
from fql.storage.paths import NOTEBOOKS

BOOKS = discover(NOTEBOOKS)


def test_the_suite_has_the_paper_notebooks():
    stems = [p.stem for p in BOOKS]
    for prefix in ("01_", "02_", "03_", "04_", "05_", "06_"):
        assert any(s.startswith(prefix) for s in stems), f"no notebook {prefix}*"
    assert stems == sorted(stems)


@pytest.mark.parametrize("path", BOOKS, ids=[p.stem for p in BOOKS])
def test_notebook_is_committed_clean_and_follows_the_contract(path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    assert nb.metadata.get("kernelspec", {}).get("name") == "python3"
    code = [c for c in nb.cells if c.cell_type == "code"]
    for c in code:
        assert c.get("outputs") == [], f"{path.name}: a cell has outputs"
        assert c.get("execution_count") is None, f"{path.name}: a cell has an execution count"
    tagged = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1 and tagged[0].cell_type == "code", \
        f"{path.name}: needs exactly one code cell tagged 'parameters'"
    declared = papermill.inspect_notebook(str(path))
    assert declared["output_dir"]["default"] == '"results"'
    assert declared["quick"]["default"] == "False"
    # papermill must read every assignment (it skips lines with a second '=', e.g. in a comment)
    names = {t.id for node in ast.parse(tagged[0].source).body if isinstance(node, ast.Assign)
             for t in node.targets if isinstance(t, ast.Name)}
    assert names == set(declared), f"{path.name}: papermill reads {sorted(declared)}"
    # the fragment sections/<stem>.md is named after the notebook
    assert path.stem in "".join(c.source for c in code), \
        f"{path.name}: write its fragment as sections/{path.stem}.md"


@pytest.mark.parametrize("path", BOOKS, ids=[p.stem for p in BOOKS])
def test_a_notebook_deletes_no_file(path):
    """Outputs a notebook no longer makes are removed by the runner, from the notebook's own
    stamp; a notebook deleting files itself would take those of notebooks beside it (a
    recordings notebook once removed every other notebook's ``.rrd``)."""
    code = "".join(c.source for c in nbformat.read(path, as_version=4).cells if c.cell_type == "code")
    for call in (".unlink(", "os.remove(", "os.unlink(", "rmtree(", ".rmdir("):
        assert call not in code, f"{path.name} calls {call}: leave stale outputs to the runner"
