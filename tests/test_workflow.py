"""The workflow on the real notebooks: each declares what it writes (notebooks/outputs.yaml),
writes exactly that in a quick run, and depends on the package modules its imports reach."""

from __future__ import annotations

import pytest

from fql.pipeline import rules
from fql.storage.paths import NOTEBOOKS, Paths
from tests.test_reproduce import files, run_cli

pytestmark = pytest.mark.xdist_group("quick_run")  # one worker runs the quick run, once
BOOKS = rules.discover(NOTEBOOKS)
DECLARED = rules.declarations(NOTEBOOKS, [p.stem for p in BOOKS])


def test_the_committed_results_are_what_the_notebooks_declare():
    committed = {f"{sub}/{p.name}" for sub in ("tables", "figures", "notebooks")
                 for p in (Paths().root / sub).glob("*") if p.is_file()}
    declared = {f for outputs in DECLARED.values() for f in outputs
                if f.split("/")[0] in ("tables", "figures", "notebooks")}
    assert committed == declared


def test_a_notebook_depends_on_the_modules_its_imports_reach():
    mods = {p.stem: rules.modules(rules.read(p)) for p in BOOKS}
    assert [s for s, m in mods.items() if "fql.views.figures.variants" in m] == \
        ["09_improved_fql", "10_open_choices", "11_curves_robustness"]
    assert all("fql.storage.files" in m and "fql.model.env" in m for m in mods.values())
    assert all(m == sorted(set(m)) and all(x.startswith("fql") for x in m) for m in mods.values())


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("quick")
    r = run_cli(NOTEBOOKS / "01_membership_functions.ipynb", out, "--quick", timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    return out, r


def test_a_quick_run_writes_exactly_what_the_notebooks_declare(quick_run):
    out, r = quick_run
    written = [f for f in files(out) if not f.startswith("models/")]
    assert written == sorted({"README.md", *(f for fs in DECLARED.values() for f in fs)})
    assert all(f"{p.stem} ran (" in r.stdout for p in BOOKS) and "report ran (" in r.stdout
    assert list((out / "models").glob("*.npz"))  # the store: a cache, not an output


def test_a_run_after_a_complete_one_does_nothing_and_says_so(quick_run):
    out, _ = quick_run
    r = run_cli(NOTEBOOKS / "01_membership_functions.ipynb", out, "--quick")
    assert (r.returncode, r.stdout) == (0, f"nothing to do: every result in {out} is up to date\n")
