"""The package's architecture: layers that import only downwards, and no import cycles."""

from __future__ import annotations

from pathlib import Path

import pytest

import fql
from fql.storage import digest

PACKAGE = Path(fql.__file__).parent
# lowest first: a module may import its own layer and the layers before it, never after it
LAYERS = ("runtime", "model", "planners", "storage", "studies", "views", "pipeline")


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    """Every module and the package's modules it imports, at any depth (functions included),
    absolute or relative (:func:`fql.storage.digest.imported_modules`, tested on its own in
    tests/test_code_digest.py)."""
    files = sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)
    return {module_name(p): digest.imported_modules(module_name(p)) for p in files}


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


def test_the_public_face_re_exports_the_api():
    for name in fql.__all__:
        assert hasattr(fql, name), name
    assert fql.FQLConfig().episodes == 10_000
