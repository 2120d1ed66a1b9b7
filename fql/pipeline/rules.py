"""What ``workflow/Snakefile`` knows of a notebook: its parameters (the names its cell tagged
``parameters`` assigns), the package modules it runs (those its code imports, with all they
import: :func:`fql.storage.digest.module_closure`) and the files it writes (``outputs.yaml``
beside the notebooks, :data:`KINDS`, with its executed copy and report section).
docs/workflow.md says how the rules use them.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import json
import os
import re
from pathlib import Path

from fql.storage.digest import PACKAGE, module_closure, module_path, normalised_source

KINDS = {"tables": ("tables", (".csv", ".md")), "figures": ("figures", (".png", ".svg")),
         "recordings": ("rerun", (".rrd",))}  # kind: (folder, the files one name stands for)
NAME = re.compile(r"[0-9A-Za-z][0-9A-Za-z_.-]*")


class NotebookError(ValueError):
    """A notebook or declaration the workflow cannot use; the message says what to do."""


def discover(folder: Path) -> list[Path]:
    """Every notebook of ``folder`` in name order (hidden files skipped)."""
    return sorted(p for p in Path(folder).glob("*.ipynb") if not p.name.startswith("."))


def read(notebook: Path) -> dict:
    try:
        nb = json.loads(Path(notebook).read_text(encoding="utf-8"))
        if not isinstance(nb, dict) or not isinstance(nb.get("cells"), list):
            raise ValueError("no list of cells")
    except (OSError, ValueError) as exc:
        raise NotebookError(f"notebook file {notebook} cannot be read as a notebook ({exc!r:.80}): "
                            f"restore it (git checkout -- {notebook}) or remove it") from exc
    return nb


def _trees(nb: dict, tag: str | None = None) -> list[ast.Module]:
    """The code cells (those tagged ``tag``) parsed, IPython's ``%`` and ``!`` lines left out."""
    return [ast.parse("\n".join("" if ln.lstrip().startswith(("%", "!")) else ln
                                for ln in "".join(c.get("source", "")).splitlines()))
            for c in nb["cells"] if c.get("cell_type") == "code"
            and (tag is None or tag in c.get("metadata", {}).get("tags", []))]


def parameters(nb: dict) -> set[str]:
    """The names the (first) cell tagged ``parameters`` assigns."""
    return {n.id for tree in _trees(nb, "parameters")[:1] for node in tree.body
            if isinstance(node, ast.Assign) for t in node.targets for n in ast.walk(t)
            if isinstance(n, ast.Name)}


def modules(nb: dict) -> list[str]:
    """The package modules the notebook's code imports, with all they import (sorted)."""
    found = set()
    for node in (n for tree in _trees(nb) for n in ast.walk(tree)):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            found.update([node.module, *(f"{node.module}.{a.name}" for a in node.names)])
    return module_closure(sorted(m for m in found if m.split(".")[0] == PACKAGE.name
                                 and module_path(m) is not None))


@functools.cache
def _digest(module: str) -> str:
    return hashlib.sha256(normalised_source(module_path(module)).encode()).hexdigest() + "\n"


def code_files(names: list[str], folder: Path) -> list[str]:
    """A file per module in ``folder`` holding the digest of its code without comments and
    docstrings, rewritten only when that changes: its time is that of the last change of code."""
    for name in names:
        f = Path(folder) / f"{name}.sha256"
        if not f.is_file() or f.read_text(encoding="utf-8") != _digest(name):
            f.parent.mkdir(parents=True, exist_ok=True)
            tmp = f.with_name(f".{f.name}.{os.getpid()}.tmp")
            tmp.write_text(_digest(name), encoding="utf-8")
            os.replace(tmp, f)
    return [str(Path(folder) / f"{name}.sha256") for name in names]


def declarations(folder: Path, stems: list[str]) -> dict[str, list[str]]:
    """``{stem: the files it writes}`` from ``folder/outputs.yaml``, which must declare exactly
    the notebooks ``stems``, with names of :data:`KINDS` only."""
    import yaml

    path = Path(folder) / "outputs.yaml"
    try:
        spec = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise NotebookError(f"{path} cannot be read ({exc}): it declares what each notebook "
                            "writes") from exc
    if not isinstance(spec, dict) or sorted(spec) != sorted(stems):
        raise NotebookError(f"{path} declares {sorted(spec) if isinstance(spec, dict) else spec}:"
                            f" allowed exactly the notebooks {', '.join(sorted(stems))}")
    out = {}
    for stem, kinds in spec.items():
        out[stem] = [f"notebooks/{stem}.ipynb", f"sections/{stem}.md"]
        for kind, names in (kinds or {}).items():
            if kind not in KINDS or not isinstance(names, list) \
                    or not all(isinstance(n, str) and NAME.fullmatch(n) for n in names):
                raise NotebookError(f"{path}: {stem}.{kind}={names!r} is invalid: allowed "
                                    f"{', '.join(KINDS)}, each a list of plain file names")
            out[stem] += [f"{KINDS[kind][0]}/{n}{s}" for n in names for s in KINDS[kind][1]]
    return out


def priority(nb: dict) -> int:
    """The notebook's estimate of its run, ``metadata.fql.expected_seconds`` (s; 0 if none):
    Snakemake starts the jobs of higher priority first."""
    seconds = (nb.get("metadata", {}).get("fql") or {}).get("expected_seconds", 0)
    return int(seconds) if isinstance(seconds, int | float) and seconds > 0 else 0
