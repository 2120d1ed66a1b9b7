"""The examples beside the suite (examples/*.py): they parse, every name they take from the
package exists, and the package never imports them nor what only they need (torch,
stable-baselines3). Nothing here imports an example, so torch is never needed."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pandas as pd
import pytest

from fql.storage.paths import ROOT, Paths
from fql.studies.comparison import DEEP_RL_BEST, deep_rl_table

EXAMPLES = sorted((ROOT / "examples").glob("*.py"))
ONLY_EXAMPLES = ("torch", "stable_baselines3", "examples")  # what the package must not import


def tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def test_there_is_the_deep_rl_example():
    assert ROOT / "examples" / "sb3_baselines.py" in EXAMPLES


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_every_name_an_example_takes_from_the_package_exists(path):
    taken = [(node.module, alias.name) for node in ast.walk(tree(path))
             if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "fql"
             for alias in node.names]
    assert taken, "the example uses the package"
    for module, name in taken:
        assert hasattr(importlib.import_module(module), name), f"{module}.{name}"


def test_the_package_imports_no_example_and_nothing_only_they_need():
    for path in sorted((ROOT / "fql").rglob("*.py")):
        for node in ast.walk(tree(path)):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            bad = [n for n in names if n.split(".")[0] in ONLY_EXAMPLES]
            assert not bad, f"{path.relative_to(ROOT)} imports {bad}"


def test_deep_rl_table_puts_each_learner_beside_the_suite():
    rows = pd.DataFrame({"learner": ["DQN", "DQN", "PPO"], "L_obs (m)": [0.2, 0.2, 0.2],
                         "seed": [0, 1, 0], "steps": [1000, 1000, 2000],
                         "constant velocity (%)": [90.0, 80.0, 61.6],
                         "random velocity (%)": [70.5, 60.5, 50.0]})
    paths = Paths()
    const, rand = (pd.read_csv(paths.table(f"08_baselines_{p}")) for p in ("constant", "random"))
    out = deep_rl_table(rows, const, rand).set_index("protocol")
    assert len(out) == 2 and (out["L_obs (m)"] == "0.2").all()
    dqn, ppo = "DQN (2 seeds, 1,000 steps)", "PPO (1 seed, 2,000 steps)"
    assert out[dqn].tolist() == ["85 (80-90)", "65.5 (60.5-70.5)"]  # mean (range) over seeds
    assert out[ppo].tolist() == ["61.6", "50"]
    at = const.set_index("L_obs (m)").loc[0.2]
    fql_col = next(c for c in const.columns if c.startswith("FQL"))
    assert out[fql_col].iloc[0] == at[fql_col]  # the committed cell as it is
    best = rand.set_index("L_obs (m)").loc[0.2, "DP policy"]
    assert out[DEEP_RL_BEST].tolist() == [f"{at['bound, discrete steps']:g}", f"{best:g}"]
