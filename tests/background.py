"""Session fixtures computed in the background: the course site build, the planted submissions' grades.

A fixture made with :func:`background_fixture` is a *job* of the session's background runner (the thread of
the notebook executions, ``conftest.py``): it runs there, after the notebooks queued before it, as soon as
collection ends, and the tests that use it are moved to the end of the session (beside the tests that read
the notebooks' executed copies). A job must spend its time waiting for other processes (a kernel, a build,
a command line), never computing in this interpreter: it shares the GIL with the unit tests.

Why: the unit tests keep one core busy in this process; the other runs the notebook kernels, one at a time,
and then only the niced lower-bound job of ``.ci/run``. A job queued after the notebooks uses that core, and
the tests that wait for it find it done, instead of the unit tests' core doing it (the book build and the
grading runs were about 40 s of the unit tests' wall time in CI). What the tests check is unchanged: a
job's result, or its exception (``pytest.skip``/``pytest.fail`` included), is the fixture's.
"""
from __future__ import annotations

import tempfile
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
