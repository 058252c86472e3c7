"""``python -m bipedlab release --student DIR``: the notebooks without outputs, every answer cell a stub, no
reference solution anywhere in DIR, and the released check cells answer "not attempted"."""
from __future__ import annotations

import ast
import inspect
import json
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient
from nbformat.v4 import new_code_cell, new_notebook

from bipedlab.__main__ import main
from bipedlab.course.release import ANSWER_MARKER, stub_source
from tests.exercise_solutions import solutions
from tests.exercise_solutions.solutions import REFERENCE

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


def is_stub(source: str) -> bool:
    """Every statement is an import, ``name = ...`` or a function whose body is ``...``."""
    for node in ast.parse(source).body:
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Constant) and node.value.value is Ellipsis:
            continue
        if isinstance(node, ast.FunctionDef) and len(node.body) == 1 and isinstance(node.body[0], ast.Expr) \
                and getattr(node.body[0].value, "value", None) is Ellipsis:
            continue
        if not isinstance(node, (ast.Import, ast.ImportFrom)):
            return False
    return True


def solution_lines() -> set[str]:
    """The working lines of the reference solutions (tests/exercise_solutions/solutions.py): the function
    bodies of the REFERENCE entries, without their signatures, returns of a bare name and short lines."""
    lines = set()
    for answer in REFERENCE.values():
        if callable(answer) and inspect.isfunction(answer):
            for line in inspect.getsource(answer).splitlines()[1:]:
                line = line.strip()
                if len(line) > 20 and not line.startswith(("#", "from ", "import ")):
                    lines.add(line)
    return lines


def released_text(folder: Path) -> str:
    return "\n".join(p.read_text(encoding="utf-8") for p in sorted(folder.rglob("*")) if p.is_file())


@pytest.fixture(scope="module")
def release_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("student")
    assert main(["release", "--student", str(out)]) == 0
    return out


def test_every_notebook_is_released_without_outputs_and_with_stub_answers(release_dir):
    released = sorted(p.name for p in release_dir.glob("*.ipynb"))
    assert released == sorted(p.name for p in NOTEBOOKS.glob("*.ipynb"))
    for name in released:
        nb = nbformat.read(release_dir / name, as_version=4)
        assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), name
        answers = [c.source for c in nb.cells if c.cell_type == "code" and ANSWER_MARKER in c.source]
        checks = [c.source for c in nb.cells if c.cell_type == "code" and 'check("' in c.source]
        assert len(answers) == len(checks) >= 2, name
        assert all(is_stub(source) for source in answers), name


def test_the_release_holds_no_reference_solution(release_dir):
    text = released_text(release_dir)
    lines = solution_lines()
    assert len(lines) > 20  # the check below has something to look for
    assert not [line for line in lines if line in text]
    assert solutions.__name__ not in text and "exercise_solutions" not in text


def test_a_solved_answer_cell_becomes_its_stub_again(tmp_path):
    source = tmp_path / "src"
    source.mkdir()
    nb = nbformat.read(NOTEBOOKS / "04_integrators.ipynb", as_version=4)
    solved = inspect.getsource(solutions.semi_implicit_step).replace("semi_implicit_step", "my_semi_implicit_euler")
    cell = next(c for c in nb.cells if c.cell_type == "code" and "def my_semi_implicit_euler" in c.source)
    stub = cell.source
    cell.source = "# ✏️ Exercise 1: your stepper\n" + solved
    nbformat.write(nb, source / "04_integrators.ipynb")
    out = tmp_path / "student"
    assert main(["release", "--student", str(out), "--notebooks", str(source)]) == 0
    released = nbformat.read(out / "04_integrators.ipynb", as_version=4)
    assert stub in [c.source for c in released.cells]
    assert "v = x[n:] + dt * f(t, x)[n:]" not in released_text(out)


def test_stub_source_keeps_comments_imports_names_and_signatures():
    solved = ("# ✏️ Exercise 2: your function\nimport math\n\ndef height(q, *, l=0.5):\n"
              "    a = math.cos(q[0])\n    return l * a\nlevel: float = height([0.0])\nprint(level)\nq = [1, 2]")
    assert stub_source(solved) == ("# ✏️ Exercise 2: your function\nimport math\n\ndef height(q, *, l=0.5):\n"
                                   "    ...\nlevel = ...\nq = ...")
    assert stub_source("# ✏️ one number\nM11 = (") == "# ✏️ one number\nanswer = ..."


@pytest.mark.slow
def test_the_released_check_cells_say_not_attempted(release_dir):
    # the exercise part (the import of check, the stubs, the checks) of two released notebooks, in one kernel:
    # 01 (an expression, a function, a value) and 04 (a function of four arguments, two values); the whole
    # notebooks run as the course's own notebook tests (their committed answer cells are the same stubs)
    cells = []
    for name in ("01_kinematics.ipynb", "04_integrators.ipynb"):
        for cell in nbformat.read(release_dir / name, as_version=4).cells:
            if cell.cell_type == "code" and (ANSWER_MARKER in cell.source or cell.source.startswith('check("')
                                             or cell.source == "from bipedlab.course.exercises import check"):
                cells.append(new_code_cell(cell.source))
    nb = new_notebook(cells=cells)
    NotebookClient(nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(release_dir)}}).execute()
    checks = [c for c in nb.cells if 'check("' in c.source]
    printed = ["".join(o.get("text", "") for o in c.outputs) for c in checks]
    assert len(checks) == 6
    assert all(text.count("not attempted yet") == 1 for text in printed), printed
    assert "✔" not in json.dumps(nb)
