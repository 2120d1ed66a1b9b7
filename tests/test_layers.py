"""The package's architecture: layers that import only downwards, and no import cycles."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import fql

PACKAGE = Path(fql.__file__).parent
# lowest first: a module may import its own layer and the layers before it, never after it
LAYERS = ("model", "planners", "storage", "studies", "views", "pipeline")


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(path: Path, known: set[str], here: str | None = None) -> set[str]:
    """Every ``fql`` module that ``path`` (module ``here``) imports, at any depth (functions
    included), absolute or relative."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    here = module_name(path) if here is None else here
    package = here if path.name == "__init__.py" else here.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            names = [base] + [f"{base}.{a.name}" for a in node.names]
        for name in names:
            if name in known:
                out.add(name)
    out.discard(here)
    return out


def import_graph() -> dict[str, set[str]]:
    files = sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)
    known = {module_name(p) for p in files}
    return {module_name(p): imported_modules(p, known) for p in files}


def layer(module: str) -> int | None:
    parts = module.split(".")
    return LAYERS.index(parts[1]) if len(parts) > 1 and parts[1] in LAYERS else None


def test_every_module_sits_in_a_layer():
    loose = [m for m in import_graph() if m != "fql" and layer(m) is None]
    assert not loose, f"modules outside the layers {LAYERS}: {loose}"


def test_no_module_imports_a_higher_layer():
    upward = [(m, d) for m, deps in import_graph().items() if layer(m) is not None
              for d in deps if layer(d) is not None and layer(d) > layer(m)]
    assert not upward, f"upward imports (module -> higher layer): {upward}"


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` as a list of modules, or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for d in sorted(graph.get(m, ())):
            # a package's __init__ importing its own submodules is not a cycle of theirs
            if d.startswith(m + "."):
                continue
            if state.get(d) == 1:
                return stack[stack.index(d):] + [d]
            if d not in state and (c := visit(d)):
                return c
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state and (c := visit(m)):
            return c
    return None


def test_no_import_cycles():
    assert find_cycle(import_graph()) is None, find_cycle(import_graph())


@pytest.mark.parametrize("graph, cyclic", [
    ({"a": {"b"}, "b": {"c"}, "c": set()}, False),
    ({"a": {"b"}, "b": {"a"}}, True),
    ({"a": {"b"}, "b": {"c"}, "c": {"a"}}, True),
])
def test_the_cycle_finder_finds_cycles(graph, cyclic):
    assert (find_cycle(graph) is not None) == cyclic


def test_the_walk_sees_imports_inside_functions_and_relative_ones(tmp_path):
    known = {"fql.pipeline.report", "fql.model.config", "fql.views.plots"}
    probe = tmp_path / "probe.py"
    probe.write_text("from .config import X\n"
                     "def f():\n    from fql.pipeline import report\n"
                     "    import fql.views.plots\n")
    found = imported_modules(probe, known, "fql.model.probe")
    assert found == {"fql.pipeline.report", "fql.model.config", "fql.views.plots"}
    assert [layer(m) for m in sorted(found)] == [0, 5, 4]


def test_the_public_face_re_exports_the_api():
    for name in fql.__all__:
        assert hasattr(fql, name), name
    assert fql.FQLConfig().episodes == 10_000
