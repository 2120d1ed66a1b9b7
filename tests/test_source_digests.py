"""An edit anywhere in the layered package invalidates what it should, shown on a scratch copy:
the report's source digest changes with any module; the key of stored models changes with a
training module and not with a view."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from fql.storage.paths import ROOT

PROBE = """
import json
from fql.model.config import PAPER
from fql.pipeline import report
from fql.storage import store
print(json.dumps({"source": report.source_digest(),
                  "model_key": store.model_key(PAPER, (0.2,), (0,), None)}))
"""


def scratch_copy(tmp_path: Path) -> Path:
    root = tmp_path / "repo"
    shutil.copytree(ROOT / "fql", root / "fql", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(ROOT / "notebooks", root / "notebooks")
    for name in ("environment.txt", "Makefile"):
        shutil.copy2(ROOT / name, root / name)
    return root


def digests(root: Path) -> dict[str, str]:
    env = {**os.environ, "PYTHONPATH": str(root), "FQL_ROOT": str(root), "FQL_WORKERS": "1"}
    out = subprocess.run([sys.executable, "-c", PROBE], cwd=root, env=env, capture_output=True,
                         text=True, check=True, timeout=120)
    return json.loads(out.stdout.strip().splitlines()[-1])


def append_comment(path: Path) -> None:
    path.write_text(path.read_text(encoding="utf-8") + "\n# an edit\n", encoding="utf-8")


def test_an_edit_in_a_subpackage_changes_the_digests_it_should(tmp_path):
    root = scratch_copy(tmp_path)
    before = digests(root)
    assert before == digests(root)  # deterministic

    append_comment(root / "fql" / "views" / "plots.py")  # a view: not part of training
    after_view = digests(root)
    assert after_view["source"] != before["source"]
    assert after_view["model_key"] == before["model_key"]

    append_comment(root / "fql" / "model" / "env.py")  # the world: stored models are stale
    after_world = digests(root)
    assert after_world["source"] != after_view["source"]
    assert after_world["model_key"] != after_view["model_key"]
