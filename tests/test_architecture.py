"""The package's architecture: no import cycles (imports inside functions included) and no private names
taken from another bipedlab module."""
from __future__ import annotations

import ast
import shutil
from pathlib import Path

import pytest

import bipedlab

PACKAGE_DIR = Path(bipedlab.__file__).parent


def module_name(path: Path, root: Path) -> str:
    """Dotted name of the module at ``path`` in the package rooted at ``root`` (the package's own folder)."""
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def package_modules(root: Path) -> dict[str, Path]:
    """Every module of the package at ``root``: dotted name -> file."""
    return {module_name(path, root): path for path in sorted(root.rglob("*.py"))}


def imported_names(tree: ast.AST, module: str, is_package: bool):
    """(target module, imported name or None) for every import statement anywhere in ``tree``, with
    relative imports resolved against ``module``."""
    for node in ast.walk(tree):  # every statement, also those inside functions and methods
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, None
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = module.split(".")
                if not is_package:
                    anchor = anchor[:-1]
                anchor = anchor[: len(anchor) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            for alias in node.names:
                yield base, alias.name


def import_graph(root: Path) -> dict[str, set[str]]:
    """module -> the package modules it imports. ``from a.b import c`` is an edge to ``a.b.c`` when c is a
    submodule, else to ``a.b``."""
    modules = package_modules(root)
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        for target, imported in imported_names(tree, name, path.name == "__init__.py"):
            if imported is not None and f"{target}.{imported}" in modules:
                target = f"{target}.{imported}"
            if target in modules and target != name:
                graph[name].add(target)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as [a, b, ..., a], or None (depth-first search)."""
    visiting, done = set(), set()
    path: list[str] = []

    def visit(node):
        visiting.add(node)
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if nxt in visiting:
                return path[path.index(nxt):] + [nxt]
            if nxt not in done:
                found = visit(nxt)
                if found:
                    return found
        visiting.discard(node)
        done.add(node)
        path.pop()
        return None

    for start in sorted(graph):
        if start not in done:
            found = visit(start)
            if found:
                return found
    return None


def private_imports(root: Path) -> list[str]:
    """``module: from other import _name`` for every private name one package module takes from another."""
    modules = package_modules(root)
    found = []
    for name, path in modules.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        for target, imported in imported_names(tree, name, path.name == "__init__.py"):
            if imported is None or target not in modules or target == name:
                continue
            if imported.startswith("_") and not imported.startswith("__"):
                found.append(f"{name}: from {target} import {imported}")
    return found


def test_the_package_has_no_import_cycle():
    cycle = find_cycle(import_graph(PACKAGE_DIR))
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_no_module_imports_a_private_name_of_another():
    assert private_imports(PACKAGE_DIR) == []


def test_the_graph_sees_imports_inside_functions_and_submodules_named_in_from_imports():
    graph = import_graph(PACKAGE_DIR)
    # simulation.hybrid imports the reference engine inside a function, by `from bipedlab.simulation import`
    assert "bipedlab.simulation.reference_engine" in graph["bipedlab.simulation.hybrid"]
    assert "bipedlab.three_link.rules" in graph["bipedlab.simulation.compiled_engine"]


def test_the_detector_reports_a_cycle_planted_in_a_copy_of_the_package(tmp_path):
    copy = tmp_path / "bipedlab"
    shutil.copytree(PACKAGE_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    assert find_cycle(import_graph(copy)) is None
    # the model importing the engine that integrates it, inside a function: the kind of cycle issue 18 found
    rules = copy / "three_link" / "rules.py"
    rules.write_text(rules.read_text() + "\n\ndef planted():\n    from bipedlab.simulation import compiled_engine\n")
    cycle = find_cycle(import_graph(copy))
    assert cycle is not None
    assert cycle[0] == cycle[-1]
    assert {"bipedlab.three_link.rules", "bipedlab.simulation.compiled_engine"} <= set(cycle)


def test_the_private_name_check_reports_a_planted_private_import(tmp_path):
    copy = tmp_path / "bipedlab"
    shutil.copytree(PACKAGE_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    viz = copy / "viz.py"
    viz.write_text(viz.read_text() + "\ndef planted():\n    from bipedlab.simulation.batch import _pool\n")
    planted = set(private_imports(copy)) - set(private_imports(PACKAGE_DIR))
    assert planted == {"bipedlab.viz: from bipedlab.simulation.batch import _pool"}


@pytest.mark.parametrize("graph, expected", [
    ({"a": {"b"}, "b": {"c"}, "c": set()}, None),
    ({"a": {"b"}, "b": {"c"}, "c": {"a"}}, ["a", "b", "c", "a"]),
    ({"a": {"a2"}, "a2": set(), "b": {"c"}, "c": {"b"}}, ["b", "c", "b"]),
])
def test_find_cycle_on_synthetic_graphs(graph, expected):
    assert find_cycle(graph) == expected


def test_relative_imports_are_resolved(tmp_path):
    root = tmp_path / "pkg"
    (root / "sub").mkdir(parents=True)
    (root / "__init__.py").write_text("")
    (root / "sub" / "__init__.py").write_text("from . import a\n")
    (root / "sub" / "a.py").write_text("def f():\n    from ..top import g\n")
    (root / "top.py").write_text("from .sub import a\n")
    graph = import_graph(root)
    assert graph == {"pkg": set(), "pkg.sub": {"pkg.sub.a"}, "pkg.sub.a": {"pkg.top"}, "pkg.top": {"pkg.sub.a"}}
    assert find_cycle(graph) == ["pkg.sub.a", "pkg.top", "pkg.sub.a"]
