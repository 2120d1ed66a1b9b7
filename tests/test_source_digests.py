"""An edit anywhere in the layered package invalidates what it should, shown on a scratch copy:
the report's source digest changes with any module; the keys of stored models change with the
code of a module training runs (found from the imports), not with its comments or docstrings,
and not with a view."""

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

    append_comment(root / "fql" / "views" / "figures" / "paper.py")  # a view: not part of training
    after_view = digests(root)
    assert after_view["source"] != before["source"]
    assert after_view["model_key"] == before["model_key"]

    env_py = root / "fql" / "model" / "env.py"  # the world's code: stored models are stale
    env_py.write_text(env_py.read_text(encoding="utf-8") + "\nEDITED = 1\n", encoding="utf-8")
    after_world = digests(root)
    assert after_world["source"] != after_view["source"]
    assert after_world["model_key"] != after_view["model_key"]


# ---- the keys of stored models: the code training runs, found from its imports -----------------
KEYS = """
import json
from fql.model.config import PAPER
from fql.storage import store
two = PAPER.replace(durations=(0.6, 1.0, 1.4))
print(json.dumps({"one": store.model_key(PAPER, (0.2,), (0,), None),
                  "two": store.model_key(two, (0.2,), (0,), None)}))
"""


def keys(root: Path) -> dict[str, str]:
    env = {**os.environ, "PYTHONPATH": str(root), "FQL_ROOT": str(root), "FQL_WORKERS": "1"}
    out = subprocess.run([sys.executable, "-c", KEYS], cwd=root, env=env, capture_output=True,
                         text=True, check=True, timeout=120)
    return json.loads(out.stdout.strip().splitlines()[-1])


def edit(path: Path, old: str, new: str) -> None:
    text = path.read_text(encoding="utf-8")
    assert old in text, (path, old)
    path.write_text(text.replace(old, new, 1), encoding="utf-8")


def test_a_comment_or_docstring_edit_of_the_training_code_keeps_the_model_keys(tmp_path):
    root = scratch_copy(tmp_path)
    before = keys(root)
    model = root / "fql" / "model"
    edit(model / "protocols.py", '"""The paper\'s experiment protocols', '"""The experiment protocols')
    edit(root / "fql" / "runtime" / "parallel.py", "import math\n", "import math  # ceil\n")
    append_comment(model / "checks.py")
    append_comment(model / "agent.py")
    assert keys(root) == before


def test_an_edit_of_protocols_checks_or_parallel_changes_the_keys_of_the_learners_running_them(
        tmp_path):
    root = scratch_copy(tmp_path)
    seen = [keys(root)]
    for path in (root / "fql" / "model" / "protocols.py", root / "fql" / "model" / "checks.py",
                 root / "fql" / "runtime" / "parallel.py"):
        path.write_text(path.read_text(encoding="utf-8") + "\nEDITED = 1\n", encoding="utf-8")
        seen.append(keys(root))
    # train_agents runs all three, with or without durations (one trainer, one key scheme)
    assert len({k["one"] for k in seen}) == 4 and len({k["two"] for k in seen}) == 4
    assert all(k["one"] != k["two"] for k in seen)


TRAIN_TWICE = """
import json
import numpy as np
from fql.model import protocols, train
from fql.model.config import PAPER
from fql.storage import store
from fql.storage.paths import Paths

# the numpy trainer (bit-identical to the compiled one) spares the scratch copy a compilation
protocols.train_batch = lambda *args, executor=None, **kw: train.train_batch_numpy(*args, **kw)
cfg = PAPER.replace(episodes=30, n_seeds=2, obstacle_sizes=(0.2,))
t = store.load_or_train(cfg, Paths("results"), progress=False)
print(json.dumps({"q": np.asarray(t.q).sum().item(), "seeds": np.asarray(t.seeds).tolist()}))
"""


def test_a_training_edit_that_changes_what_is_trained_trains_anew_instead_of_loading(tmp_path):
    root = scratch_copy(tmp_path)
    env = {**os.environ, "PYTHONPATH": str(root), "FQL_ROOT": str(root), "FQL_WORKERS": "1"}

    def run() -> dict:
        out = subprocess.run([sys.executable, "-c", TRAIN_TWICE], cwd=root, env=env,
                             capture_output=True, text=True, check=True, timeout=300)
        return json.loads(out.stdout.strip().splitlines()[-1])

    first = run()
    assert run() == first  # loaded: the same code gives the same model
    # train_agents edited to train other seeds than those it is asked for
    edit(root / "fql" / "model" / "protocols.py", "    ns, nr = sizes_a.size, seeds_a.size\n",
         "    seeds_a = seeds_a + 10\n    ns, nr = sizes_a.size, seeds_a.size\n")
    edited = run()
    assert edited["seeds"] == [10, 11] and edited["q"] != first["q"]
    assert len(list((root / "results" / "models").glob("*.npz"))) == 2
