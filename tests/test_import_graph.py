"""No import circle among the modules of ``vsme.simulate``, counting every import.

``tests/test_architecture.py`` checks the floors of the whole package and the cycles of
the imports that run; here, inside ``simulate``, every import counts: at module level,
inside functions and under ``if TYPE_CHECKING:``. A circle through a function-level or
a type-only import still ties the modules together (neither can be read, moved or
tested without the other), so the engines stand on modules below both of them
(``spec``, ``status``, ``packing``) and the public API (``seeks``) stands on the engines.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = "vsme.simulate"
SRC = Path(__file__).resolve().parents[1] / "src" / "vsme" / "simulate"


def _targets(node: ast.Import | ast.ImportFrom, modules: set[str], package: str) -> list[str]:
    """Modules of the package (short names; ``__init__`` for the package itself) that
    one import statement of one of its modules reads."""
    pkg = package.split(".")

    def module_or_package(name: str) -> str:
        return name if name in modules else "__init__"

    if isinstance(node, ast.Import):
        parts = [a.name.split(".") for a in node.names]
        return [module_or_package(p[len(pkg)]) if len(p) > len(pkg) else "__init__"
                for p in parts if p[: len(pkg)] == pkg]
    if node.level > 1:  # the modules are one level deep: '..' is outside the package
        return []
    if node.level == 1:
        rest = node.module.split(".") if node.module else []
    else:
        parts = (node.module or "").split(".")
        if parts[: len(pkg)] != pkg:
            return []
        rest = parts[len(pkg):]
    if rest:  # from .x import y, from vsme.simulate.x import y
        return [module_or_package(rest[0])]
    return [module_or_package(a.name) for a in node.names]  # from . import x, from vsme.simulate import x


def import_graph(root: Path, package: str = PACKAGE) -> dict[str, set[str]]:
    """Module -> the modules of the same package it imports, anywhere in its source
    (module level, functions, ``TYPE_CHECKING`` blocks); self-imports left out."""
    files = {p.stem: p for p in sorted(root.glob("*.py"))}
    modules = set(files)
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        found: set[str] = set()
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                found.update(_targets(node, modules, package))
        found.discard(name)
        graph[name] = found
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str]:
    """One cycle of ``graph`` as ``[a, b, ..., a]`` (empty if there is none)."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str]:
        state[m] = 1
        stack.append(m)
        for t in sorted(graph.get(m, ())):
            if state.get(t) == 1:
                return stack[stack.index(t):] + [t]
            if t not in state:
                got = visit(t)
                if got:
                    return got
        stack.pop()
        state[m] = 2
        return []

    for m in sorted(graph):
        if m not in state:
            got = visit(m)
            if got:
                return got
    return []


def test_simulate_has_no_import_cycle() -> None:
    graph = import_graph(SRC)
    cycle = find_cycle(graph)
    assert not cycle, "import cycle in vsme.simulate: " + " -> ".join(cycle)


def test_the_engines_stand_on_the_shared_modules() -> None:
    """The layout the no-cycle rule leads to: ``spec``, ``status`` and ``packing`` below
    the one seek loop (``loop``), the loop below both engines, the engines side by side,
    ``seeks`` above them."""
    g = import_graph(SRC)
    below = {"spec", "status", "packing"}
    for m in below:
        assert not g[m] & {"loop", "kernel", "lanes", "seeks"}, (m, sorted(g[m]))
    assert {"packing", "status"} <= g["loop"] and not g["loop"] & {"kernel", "lanes", "seeks"}
    assert "kernel" not in g["lanes"] and "lanes" not in g["kernel"]
    assert "loop" in g["kernel"] and "loop" in g["lanes"]
    assert "packing" in g["kernel"] and "packing" in g["lanes"]
    assert not g["kernel"] & {"seeks"} and not g["lanes"] & {"seeks"}
    assert not g["status"] - {"__init__"}, "status needs nothing else of the package"


def test_the_graph_counts_function_and_type_checking_imports(tmp_path: Path) -> None:
    """The checker sees imports inside functions and under TYPE_CHECKING, relative and
    absolute, and reports the circle they make (the layout before spec and packing:
    the engine imported the API for a type, the API imported the engines in a function)."""
    (tmp_path / "__init__.py").write_text("from .api import run\n")
    (tmp_path / "api.py").write_text("def run():\n    from .engine import go\n    return go()\n")
    (tmp_path / "engine.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from vsme.simulate.api import run\n"
        "def go():\n    pass\n")
    (tmp_path / "leaf.py").write_text("import numpy\nfrom .. import _errors\n")
    g = import_graph(tmp_path)
    assert g == {"__init__": {"api"}, "api": {"engine"}, "engine": {"api"}, "leaf": set()}
    assert find_cycle(g) == ["api", "engine", "api"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) == []
