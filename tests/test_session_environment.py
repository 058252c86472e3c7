"""The processes the test session's background thread starts get the session's environment, not the live one.

The notebook kernels, the course site's build and the background computations start in a thread beside the
unit tests, and some unit tests change ``os.environ`` for a while (``monkeypatch.setenv``). A kernel used to
inherit whatever ``os.environ`` held at its start: in one CI run notebook 05 was executed while
``tests/test_canvas_view.py`` had set ``BIPEDLAB_PANEL_VIEW=canvas``, its panel made the canvas view, and
the course site built from that execution fetched anywidget's front end from a content delivery network.
"""
from __future__ import annotations

import nbformat
from nbformat.v4 import new_code_cell, new_notebook

from bipedlab.config import PANEL_VIEW_ENV_VAR
from tests.background import execute_notebook, session_environment

PROBE = "import os; print(repr(os.environ.get({name!r})))"


def test_a_kernel_started_while_a_test_changes_the_environment_gets_the_sessions(monkeypatch, tmp_path):
    names = (PANEL_VIEW_ENV_VAR, "MPLBACKEND")
    session = session_environment()
    source = tmp_path / "probe.ipynb"
    nbformat.write(new_notebook(cells=[new_code_cell(PROBE.format(name=name)) for name in names]), source)
    monkeypatch.setenv(PANEL_VIEW_ENV_VAR, "canvas")  # what the canvas view's test sets
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    run = execute_notebook(source, tmp_path / "executed", cell_timeout=120)
    assert run.error is None, run.error
    seen = [cell.outputs[0]["text"].strip() for cell in nbformat.read(run.executed, as_version=4).cells]
    assert seen == [repr(session.get(name)) for name in names]
    assert seen[0] != repr("canvas")


def test_the_session_environment_is_a_copy(monkeypatch):
    monkeypatch.setenv(PANEL_VIEW_ENV_VAR, "canvas")
    environment = session_environment()
    assert environment.get(PANEL_VIEW_ENV_VAR) != "canvas"
    environment["MPLBACKEND"] = "svg"
    assert session_environment().get("MPLBACKEND") != "svg"
