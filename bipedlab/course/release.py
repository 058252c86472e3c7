"""The student release: ``python -m bipedlab release --student DIR [--notebooks SRC]``.

Writes every notebook of SRC (default: the repository's ``notebooks/``) to DIR with its outputs stripped
(:func:`bipedlab.course.strip_notebooks.strip`) and every exercise answer cell (a code cell with the ✏️
marker, :data:`ANSWER_MARKER`) turned back into its stub (:func:`stub_source`): ``name = ...`` for an
assigned answer, ``def f(args): ...`` for a function, so a lecturer may keep worked answers in the
notebooks they teach from. Nothing else is written: the reference solutions live in the repository's
tests, never in a notebook, and the checks recompute their expected values from the package
(``bipedlab.course.exercises``), so no answer is stored in readable form.
"""
from __future__ import annotations

import ast
import json
from dataclasses import dataclass
from pathlib import Path

from bipedlab.course.strip_notebooks import dumps, strip

ANSWER_MARKER = "✏️"
"""The marker in the first comment of an exercise's answer cell ("# ✏️ Exercise 2: your function")."""


@dataclass(frozen=True)
class ReleasedNotebook:
    """One notebook written by :func:`release`: its path and how many answer cells it has."""

    path: Path
    answer_cells: int


def _stub_statement(node: ast.stmt) -> ast.stmt | None:
    """The stub of one top-level statement of an answer cell, or None to drop it (a worked computation)."""
    if isinstance(node, (ast.Import, ast.ImportFrom)):
        return node
    if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
        body = [ast.Expr(ast.Constant(Ellipsis))]
        return type(node)(**{**{f: getattr(node, f) for f in node._fields}, "body": body})
    if isinstance(node, ast.Assign):
        return ast.Assign(targets=node.targets, value=ast.Constant(Ellipsis), lineno=node.lineno)
    if isinstance(node, ast.AnnAssign):
        return ast.Assign(targets=[node.target], value=ast.Constant(Ellipsis), lineno=node.lineno)
    return None


def stub_source(source: str) -> str:
    """The stub of an answer cell's source: its leading comment lines, its imports, ``name = ...`` for every
    assignment and ``def f(args): ...`` for every function (the statements of a worked solution between them
    dropped). A cell that does not parse keeps its comments and gets ``answer = ...``."""
    lines = source.splitlines()
    comments = []
    for line in lines:
        if not line.startswith("#"):
            break
        comments.append(line)
    try:
        tree = ast.parse(source)
    except SyntaxError:
        return "\n".join([*comments, "answer = ..."])
    stubs = [s for s in (_stub_statement(node) for node in tree.body) if s is not None]
    module = ast.fix_missing_locations(ast.Module(body=stubs, type_ignores=[]))
    code = ast.unparse(module) if stubs else "answer = ..."
    return "\n".join([*comments, code])


def is_answer_cell(cell: dict) -> bool:
    return cell.get("cell_type") == "code" and ANSWER_MARKER in "".join(cell.get("source", ""))


def release_notebook(nb: dict) -> tuple[dict, int]:
    """A copy of notebook ``nb`` (parsed JSON) for students: stripped, answer cells as stubs. Returns the
    copy and the number of answer cells."""
    nb = strip(json.loads(json.dumps(nb)))
    count = 0
    for cell in nb["cells"]:
        if is_answer_cell(cell):
            cell["source"] = stub_source("".join(cell["source"]))
            count += 1
    return nb, count


def default_notebooks() -> Path:
    """The repository's notebooks/ folder (next to the package in a source checkout or editable install)."""
    import bipedlab

    return Path(bipedlab.__file__).resolve().parents[1] / "notebooks"


def release(student_dir: str | Path, notebooks: str | Path | None = None) -> list[ReleasedNotebook]:
    """Write the student release of every ``*.ipynb`` in ``notebooks`` to ``student_dir`` (created if
    missing; an existing notebook of the same name is overwritten)."""
    source = Path(notebooks) if notebooks is not None else default_notebooks()
    if not source.is_dir():
        raise ValueError(f"notebooks: {str(source)!r} is not a folder of notebooks (give --notebooks)")
    paths = sorted(source.glob("*.ipynb"))
    if not paths:
        raise ValueError(f"notebooks: {str(source)!r} holds no .ipynb file")
    target = Path(student_dir)
    if target.resolve() == source.resolve():
        raise ValueError(f"student: {str(target)!r} is the source folder; give another folder")
    target.mkdir(parents=True, exist_ok=True)
    written = []
    for path in paths:
        nb, count = release_notebook(json.loads(path.read_text(encoding="utf-8")))
        out = target / path.name
        out.write_text(dumps(nb), encoding="utf-8")
        written.append(ReleasedNotebook(out, count))
    return written


__all__ = ["ANSWER_MARKER", "ReleasedNotebook", "default_notebooks", "is_answer_cell", "release",
           "release_notebook", "stub_source"]
