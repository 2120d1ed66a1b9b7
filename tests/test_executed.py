"""Executed notebooks (fql.pipeline.executed): scrubbed of what changes from run to run, the same
bytes from two runs, figures as the saved PNG, no progress widget; the committed ones are linked
from the report and the README."""

from __future__ import annotations

import base64
import json
import re

import nbformat
from nbformat.v4 import new_code_cell, new_notebook, new_output

from fql.pipeline import executed
from fql.pipeline.report import notebook_link, with_notebook_link
from fql.storage.paths import NOTEBOOKS, ROOT, Paths
from tests.test_reproduce import run_cli, write_notebook

FIGURE_BODY = '''import matplotlib.pyplot as plt
from IPython.display import Image, display
from tqdm.auto import tqdm
from fql.model.config import FQLConfig
from fql.storage.files import save_figure
from fql.storage.paths import ROOT, Paths
from fql.storage.store import load_or_train
paths = Paths(output_dir).make()
(paths.sections / "00_fig.md").write_text("## Figure")
for _ in tqdm(range(3), desc="a bar"):  # a widget in a kernel: never saved
    pass
agents = load_or_train(FQLConfig(episodes=30, n_seeds=2, obstacle_sizes=(0.2,)), paths, progress=progress)
fig, ax = plt.subplots(figsize=(3, 2))
ax.plot([0, 1], [0, float(abs(agents.q).sum())])
png, _ = save_figure(fig, paths.figure("tiny"))
display(Image(filename=png))
print("written to", png.resolve(), "in", ROOT)'''


def executed_by_hand(root: str) -> nbformat.NotebookNode:
    """What papermill and nbclient leave in an executed notebook (fields that vary included)."""
    params = new_code_cell("x = 2", id="0a1b2c3d")
    params.metadata = {"tags": ["injected-parameters"],
                       "papermill": {"start_time": "2026-01-01T10:00:00", "duration": 0.5,
                                     "status": "completed", "exception": False}}
    body = new_code_cell("print(x)", id="keepme01", execution_count=2)
    body.metadata = {"tags": ["keep"], "execution": {"iopub.status.busy": "2026-01-01T10:00:01"}}
    body.outputs = [
        new_output("stream", name="stdout", text=f"read {root}/results/tables/t.csv and {root}\n"),
        new_output("stream", name="stderr",
                   text="\rbar:  50%|##   | 1/2\rbar: 100%|####| 2/2\nwarning: kept\n"
                        "/tmp/ipykernel_4242/3407439114.py:13: FutureWarning: w\n"),
        new_output("display_data", data={executed.WIDGET_VIEW: {"model_id": "f00"},
                                         "text/plain": "HBox(...)"}),
        new_output("execute_result", data={"text/plain": f"PosixPath('{root}/a')"}, execution_count=2),
        new_output("error", ename="E", evalue=f"at {root}/b", traceback=[f"File {root}/c.py"]),
    ]
    nb = new_notebook(cells=[params, body])
    nb.metadata = {"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"},
                   "widgets": {"application/vnd.jupyter.widget-state+json": {"state": {}}},
                   "papermill": {"parameters": {"x": 2}, "start_time": "2026-01-01T10:00:00",
                                 "end_time": "2026-01-01T10:00:02", "duration": 2.0,
                                 "input_path": f"{root}/notebooks/a.ipynb",
                                 "output_path": f"{root}/results/notebooks/.a.running.ipynb",
                                 "environment_variables": {"HOME": "/root"}, "version": "2.7.0"}}
    return nb


def test_scrub_removes_what_changes_from_run_to_run_and_keeps_the_outputs(tmp_path):
    root = str(tmp_path / "checkout")
    clean = executed.scrub(executed_by_hand(root), root)
    text = nbformat.writes(clean)
    for varying in ("start_time", "end_time", "duration", "input_path", "output_path",
                    "environment_variables", "iopub", "widget", "model_id", "0a1b2c3d", "4242", root):
        assert varying not in text, varying
    assert clean.metadata.papermill == {"parameters": {"x": 2}}
    params, body = clean.cells
    assert params.id == "injected-parameters" and params.metadata == {"tags": ["injected-parameters"]}
    assert body.id == "keepme01" and body.metadata == {"tags": ["keep"]} and body.execution_count == 2
    kinds = [o.output_type for o in body.outputs]
    assert kinds == ["stream", "stream", "execute_result", "error"]  # the widget view is gone
    assert body.outputs[0].text == "read results/tables/t.csv and .\n"
    assert body.outputs[1].text == ("warning: kept\n"  # the bar's redrawn line is gone, and the pid
                                    "ipykernel/3407439114.py:13: FutureWarning: w\n")
    assert body.outputs[2].data["text/plain"] == "PosixPath('a')"
    assert body.outputs[3].evalue == "at b" and body.outputs[3].traceback == ["File c.py"]
    nbformat.validate(clean)
    assert executed.scrub(clean, root) == clean  # idempotent


def test_write_scrubbed_gives_the_same_bytes_whatever_the_times(tmp_path):
    root = str(tmp_path)
    a, b = executed_by_hand(root), executed_by_hand(root)
    b.metadata.papermill.update(start_time="2027-05-05T00:00:00", duration=99.0)
    b.cells[0].id = "ffffeeee"
    fa, fb = tmp_path / "a.ipynb", tmp_path / "b.ipynb"
    nbformat.write(a, fa)
    nbformat.write(b, fb)
    executed.write_scrubbed(fa, root)
    executed.write_scrubbed(fb, root)
    assert fa.read_bytes() == fb.read_bytes()
    assert fa.read_text().endswith("}\n")


def test_a_notebook_run_twice_through_the_runner_gives_byte_identical_executed_copies(tmp_path):
    nb = write_notebook(tmp_path / "nb" / "00_fig.ipynb",
                        'output_dir = "results"\nquick = False\nprogress = True', FIGURE_BODY)
    (nb.parent / "outputs.yaml").write_text("00_fig:\n  figures: [tiny]\n")
    paths = Paths(tmp_path / "out")
    copies = []
    for _ in range(2):
        r = run_cli(nb, paths.root, "--force")
        assert r.returncode == 0 and "00_fig ran (" in r.stdout, r.stdout + r.stderr
        copies.append((paths.notebooks / "00_fig.ipynb").read_bytes())
    assert copies[0] == copies[1]
    text = copies[0].decode()
    assert str(ROOT) not in text and str(tmp_path) not in text.replace(str(tmp_path) + "/out", "")
    saved = json.loads(text)
    outputs = json.dumps([c.get("outputs", []) for c in saved["cells"]])
    assert "widget" not in outputs and "a bar" not in outputs and "written to" in outputs
    assert "widgets" not in saved["metadata"] and "start_time" not in text
    assert saved["metadata"]["papermill"] == {"parameters": {"output_dir": str(tmp_path / "out"),
                                                             "progress": False, "quick": False}}
    images = [o["data"]["image/png"] for c in saved["cells"] for o in c.get("outputs", [])
              if "image/png" in o.get("data", {})]
    assert [base64.b64decode(i) for i in images] == [paths.figure("tiny").read_bytes()]


def test_every_committed_notebook_is_linked_from_the_readme_and_the_report():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    report = Paths().report.read_text(encoding="utf-8")
    figures = {f.read_bytes() for f in Paths().figures.glob("*.png")}
    for nb in sorted(NOTEBOOKS.glob("[0-9]*.ipynb")):
        assert f"(results/notebooks/{nb.stem}.ipynb)" in readme, nb.stem
        assert notebook_link(nb.stem) in report, nb.stem
        executed_copy = Paths().notebooks / nb.name
        assert executed_copy.is_file(), f"{executed_copy} missing: run make reproduce and commit"
        saved = json.loads(executed_copy.read_text(encoding="utf-8"))
        assert saved["cells"] and "widgets" not in saved["metadata"], nb.stem
        for image in (o["data"]["image/png"] for c in saved["cells"] for o in c.get("outputs", [])
                      if "image/png" in o.get("data", {})):
            assert base64.b64decode(image) in figures, f"{nb.stem}: a figure that is not committed"


def test_the_link_goes_under_the_sections_heading():
    text = with_notebook_link("## Table 1\n\nbody\n\n### sub", "03_table1")
    assert text == ("## Table 1\n\nExecuted notebook: [`notebooks/03_table1.ipynb`]"
                    "(notebooks/03_table1.ipynb)\n\nbody\n\n### sub")
    assert re.match(r"Executed notebook", with_notebook_link("no heading", "x"))
