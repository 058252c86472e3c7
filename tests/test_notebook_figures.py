"""Every figure a notebook draws is in its executed copy, whatever ``MPLBACKEND`` says.

The session executes each notebook once (``conftest.py``) with ``MPLBACKEND=Agg`` in the environment, as
containers and this test configuration set it. Under Agg a kernel shows no pyplot figure at all, silently;
the notebooks therefore select the inline backend in their first code cell (``%matplotlib inline``).

The count is read off the source: a code cell that creates a pyplot figure (``plt.subplots(...)`` or
``plt.figure(...)``) must show at least one image. Widget panels and animations are left out: their
pictures live in widget state or HTML, not in image outputs.
"""
from __future__ import annotations

import re
from pathlib import Path

import nbformat
import pytest

pytestmark = pytest.mark.slow

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
MAKES_A_FIGURE = re.compile(r"\bplt\.(subplots|figure)\(")


def _images(cell) -> int:
    return sum(1 for output in cell.get("outputs", []) if "image/png" in output.get("data", {}))


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=lambda path: path.stem)
def test_every_figure_cell_shows_its_figure(notebook, notebook_runner):
    run = notebook_runner.result(notebook)
    if run.error is not None:
        pytest.fail(f"{notebook.name} did not execute (see its own test)")
    cells = [cell for cell in nbformat.read(run.executed, as_version=4).cells if cell.cell_type == "code"]
    drawing = [(number, cell) for number, cell in enumerate(cells, start=1) if MAKES_A_FIGURE.search(cell.source)]
    blank = [number for number, cell in drawing if _images(cell) == 0]
    assert not blank, (f"{notebook.name}: code cells {blank} make a pyplot figure but show no image "
                       f"(is `%matplotlib inline` still in the first code cell?)")
