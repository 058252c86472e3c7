"""Session fixtures computed in the background: the course site build, the planted submissions' grades.

A fixture made with :func:`background_fixture` is a *job* of the session's background runner (the thread of
the notebook executions, ``conftest.py``): it runs there, after the notebooks queued before it, as soon as
collection ends, and the tests that use it are moved to the end of the session (beside the tests that read
the notebooks' executed copies). A job must spend its time waiting for other processes (a kernel, a build,
a command line), never computing in this interpreter: it shares the GIL with the unit tests. A value that
takes Python work to compute is computed in a process of its own (:func:`computed_in_a_process`).

Why: the unit tests keep one core busy in this process; the other runs the notebook kernels, one at a time,
and then only the niced lower-bound job of ``.ci/run``. A job queued after the notebooks uses that core, and
the tests that wait for it find it done, instead of the unit tests' core doing it (the book build and the
grading runs were about 40 s of the unit tests' wall time in CI). What the tests check is unchanged: a
job's result, or its exception (``pytest.skip``/``pytest.fail`` included), is the fixture's.

Every process that thread starts (:func:`execute_notebook`'s kernels, the book build, :func:`computed_in_a_process`)
gets the environment the session began with (:func:`session_environment`), not the one a unit test may
have changed for a while.
"""
from __future__ import annotations

import os
import pickle
import re
import subprocess
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import pytest


@dataclass(frozen=True)
class Job:
    """A background fixture: ``function(runner, folder)`` computes its value in the runner's thread."""

    name: str
    function: Callable[[Any, Path], Any]
    needs_notebooks: bool  # the job reads every notebook's execution: they are queued before it


JOBS: dict[str, Job] = {}
"""The background fixtures, by fixture name (registered when the module that defines one is imported)."""

_SESSION_ENVIRONMENT: dict[str, str] = {}


def freeze_session_environment() -> None:
    """Take the copy of ``os.environ`` that :func:`session_environment` hands out (``pytest_configure``, before
    any test runs)."""
    _SESSION_ENVIRONMENT.clear()
    _SESSION_ENVIRONMENT.update(os.environ)


def session_environment() -> dict[str, str]:
    """The environment of every process the background thread starts (kernels, the book build, computations):
    a copy of ``os.environ`` as it was when the session began. Not the live ``os.environ``: the unit
    tests run beside that thread, and some of them change it for a while (``monkeypatch.setenv`` of the panel
    view, of the cache directories). A kernel started in that while inherited the change: once the course
    site's notebook 05 was executed with the canvas view a test had asked for, and the site then fetched
    anywidget from the internet."""
    return dict(_SESSION_ENVIRONMENT or os.environ)


def with_the_repository_on_the_path(environment: dict[str, str]) -> dict[str, str]:
    """``environment`` with the repository first on ``PYTHONPATH`` (a subprocess imports ``tests.`` and the
    working tree's ``bipedlab``)."""
    path = os.pathsep.join(filter(None, [str(REPO), environment.get("PYTHONPATH")]))
    return dict(environment, PYTHONPATH=path)


def background_fixture(function=None, *, needs_notebooks: bool = False):
    """Make ``function(runner, folder)`` a session fixture of the same name, computed by the background
    runner; ``folder`` is a fresh temporary directory of its own. ``needs_notebooks``: the job reads the
    notebooks' executions (``runner.result(path)``), so every notebook is queued before it."""
    def wrap(function):
        name = function.__name__
        JOBS[name] = Job(name, function, needs_notebooks)

        def fixture(pytestconfig):
            return runner_of(pytestconfig).job_result(name)
        fixture.__name__ = name
        fixture.__doc__ = function.__doc__
        return pytest.fixture(scope="session", name=name)(fixture)
    return wrap(function) if function is not None else wrap


def runner_of(config):
    """The session's background runner (set up by the root ``conftest.py``)."""
    return config.stash[RUNNER_KEY]


RUNNER_KEY = pytest.StashKey[Any]()


def run_job(job: Job, runner, root: Path):
    """The job's value, computed in a fresh folder under ``root``."""
    return job.function(runner, Path(tempfile.mkdtemp(prefix=f"{job.name}-", dir=root)))


REPO = Path(__file__).resolve().parents[1]
ANSI_ESCAPE = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")  # the kernel colours its tracebacks; CI logs are plain
PROCESS_TIMEOUT = 900  # [s] a computation of a few tens of seconds, on a loaded 2-core machine


def computed_in_a_process(module: str, function: str, folder: Path):
    """``module.function()`` computed by a fresh interpreter (this one's, with this environment), its value
    passed back pickled: Python work of a background job that does not take the unit tests' GIL. The
    function is the test module's own (imported by its name under ``tests.``), so what it computes is
    written once."""
    out = folder / f"{function}.pickle"
    code = (f"import pickle, sys; sys.path.insert(0, {str(REPO)!r}); from {module} import {function}; "
            f"pickle.dump({function}(), open({str(out)!r}, 'wb'))")
    env = with_the_repository_on_the_path(session_environment())
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True, text=True,
                          stdin=subprocess.DEVNULL, timeout=PROCESS_TIMEOUT)
    assert done.returncode == 0, f"{module}.{function}() failed in its process:\n{done.stdout}{done.stderr[-6000:]}"
    with open(out, "rb") as f:
        return pickle.load(f)


@dataclass(frozen=True)
class NotebookRun:
    """One execution of a notebook: where its executed copy is, how long it took, what went wrong."""

    source: Path
    executed: Path  # written even when a cell failed (the outputs up to that cell), unless unreadable
    seconds: float  # wall-clock time of the execution, kernel start included
    error: str | None  # the failing cell and its traceback; None when every cell ran


def execute_notebook(source: Path, out_dir: Path, cell_timeout: float) -> NotebookRun:
    """Execute ``source`` top to bottom in a fresh kernel whose working directory is the notebook's folder and
    whose environment is the session's (:func:`session_environment`)."""
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError, DeadKernelError

    executed = out_dir / source.name
    error = None
    start = time.perf_counter()
    try:
        notebook = nbformat.read(source, as_version=4)
        client = NotebookClient(notebook, timeout=cell_timeout, resources={"metadata": {"path": str(source.parent)}})
        try:
            client.execute(env=session_environment())
        finally:  # the outputs up to a failing cell help to read its traceback
            out_dir.mkdir(parents=True, exist_ok=True)
            nbformat.write(notebook, executed)
    except (CellExecutionError, CellTimeoutError, DeadKernelError) as failure:
        error = ANSI_ESCAPE.sub("", str(failure))
    except Exception:  # the kernel did not start, an unreadable notebook, ...: report it, never hang the session
        error = traceback.format_exc()
    seconds = time.perf_counter() - start
    return NotebookRun(source=source, executed=executed, seconds=seconds, error=error)
