"""The optimisers' tqdm bar ends as *complete* when the run converged (issue 10, defect 2).

In JupyterLab a tqdm bar closed with n < total turns red ("danger") and stays at e.g. 43 %: a converged
Nelder-Mead run that used fewer evaluations than its budget looked like a failure.
"""
from __future__ import annotations

import numpy as np
import pytest

import tqdm.auto

pytest.importorskip("ipywidgets")
from tqdm.notebook import tqdm as notebook_tqdm  # noqa: E402

from bipedlab.optimization.driver import optimize_gait  # noqa: E402
from bipedlab.optimization.pd_objective import GaitParameters  # noqa: E402

TARGET = GaitParameters().to_vector()


def quadratic(p) -> float:
    """A smooth bowl around the course gait: Nelder-Mead converges in a few hundred evaluations."""
    return float(np.sum(((np.asarray(p) - TARGET) / (1.0 + np.abs(TARGET))) ** 2))


@pytest.fixture
def bars(monkeypatch):
    made = []

    class Recording(notebook_tqdm):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            made.append(self)

    monkeypatch.setattr(tqdm.auto, "tqdm", Recording)
    return made


def _style(bar) -> str:
    return bar.container.children[1].bar_style


def test_converged_run_closes_its_bar_as_complete(bars):
    result = optimize_gait(quadratic, "nelder-mead", max_evaluations=5000, tol=1e-3, progress=True)
    assert result.stop_reason == "converged" and result.evaluations < 5000
    (bar,) = bars
    assert bar.n == result.evaluations
    assert bar.total == bar.n  # 100 %, not evaluations / budget
    assert bar.container.children[1].max == bar.n
    assert _style(bar) == "success"


def test_interrupted_run_keeps_its_bar_unfinished(bars):
    calls = {"n": 0}

    def interrupting(p):
        calls["n"] += 1
        if calls["n"] == 30:
            raise KeyboardInterrupt
        return quadratic(p)

    result = optimize_gait(interrupting, "nelder-mead", max_evaluations=5000, progress=True)
    assert result.stop_reason == "interrupted"
    (bar,) = bars
    assert bar.n < bar.total and _style(bar) == "danger"
