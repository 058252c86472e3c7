"""Every figure a notebook draws is in its executed copy, whatever ``MPLBACKEND`` says.

The session executes each notebook once (``conftest.py``) with ``MPLBACKEND=Agg`` in the environment, as
containers and this test configuration set it. Under Agg a kernel shows no pyplot figure at all, silently;
the notebooks therefore select the inline backend in their first code cell (``%matplotlib inline``).

The count is read off the source: a code cell that, when it runs, creates a pyplot figure
(``plt.subplots(...)``, ``plt.figure(...)``, or a call of a function defined earlier in the notebook that
does) must show at least one image. A cell that only defines such a function draws nothing yet. Widget
panels and animations are left out: their pictures live in widget state or HTML, not in image outputs.
"""
from __future__ import annotations

import ast
from pathlib import Path

import nbformat
import pytest
from IPython.core.inputtransformer2 import TransformerManager

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
PYPLOT_FIGURE_MAKERS = {"subplots", "figure"}


def _makes_a_figure(node: ast.AST, drawing_functions: set[str]) -> bool:
    """Whether ``node`` calls ``plt.subplots``/``plt.figure`` or one of ``drawing_functions``."""
    for call in ast.walk(node):
        if not isinstance(call, ast.Call):
            continue
        called = call.func
        if (isinstance(called, ast.Attribute) and called.attr in PYPLOT_FIGURE_MAKERS
                and isinstance(called.value, ast.Name) and called.value.id == "plt"):
            return True
        if isinstance(called, ast.Name) and called.id in drawing_functions:
            return True
    return False


def figure_cells(sources: list[str]) -> list[int]:
    """The numbers (1 = first code cell) of the code cells that make a pyplot figure when they run."""
    to_python = TransformerManager().transform_cell  # %matplotlib and other magics -> plain Python
    drawing_functions: set[str] = set()
    drawing_cells = []
    for number, source in enumerate(sources, start=1):
        draws = False
        for statement in ast.parse(to_python(source)).body:
            if isinstance(statement, ast.FunctionDef):
                if _makes_a_figure(statement, drawing_functions):
                    drawing_functions.add(statement.name)
            elif _makes_a_figure(statement, drawing_functions):
                draws = True
        if draws:
            drawing_cells.append(number)
    return drawing_cells


def _images(cell) -> int:
    return sum(1 for output in cell.get("outputs", []) if "image/png" in output.get("data", {}))


def test_figure_cells_are_the_cells_that_draw_when_they_run():
    sources = [
        "%matplotlib inline\nimport matplotlib.pyplot as plt",           # 1: the backend, no figure
        "fig, ax = plt.subplots()\nax.plot([0, 1])",                     # 2: draws
        "def panel(x):\n    fig = plt.figure()\n    return fig",          # 3: defines a drawing function
        "def helper(x):\n    return 2 * x",                             # 4: defines a plain one
        "helper(1)",                                                     # 5: draws nothing
        "for x in range(2):\n    panel(x)",                              # 6: draws, through panel
        "plt.show()",                                                    # 7: shows, makes no figure
    ]
    assert figure_cells(sources) == [2, 6]


@pytest.mark.slow
@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=lambda path: path.stem)
def test_every_figure_cell_shows_its_figure(notebook, notebook_runner):
    run = notebook_runner.result(notebook)
    if run.error is not None:
        pytest.fail(f"{notebook.name} did not execute (see its own test)")
    cells = [cell for cell in nbformat.read(run.executed, as_version=4).cells if cell.cell_type == "code"]
    blank = [number for number in figure_cells([cell.source for cell in cells]) if _images(cells[number - 1]) == 0]
    assert not blank, (f"{notebook.name}: code cells {blank} make a pyplot figure but show no image "
                       f"(is `%matplotlib inline` still in the first code cell?)")
