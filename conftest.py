"""Test-session set-up shared by the unit tests and the notebooks.

* The notebooks take their fast path (``BIPEDLAB_FAST=1``: same code, smaller optimisation budgets)
  unless the caller chose otherwise: ``BIPEDLAB_FAST=0 pytest`` executes the full runs. The notebook
  kernels inherit this environment.
* Figures of the unit tests render off-screen (Agg). The notebooks choose the inline backend themselves
  (``%matplotlib inline`` in their first code cell), so their figures are in their outputs under any
  ``MPLBACKEND``; ``tests/test_notebook_figures.py`` counts them.
* Every notebook in ``notebooks/`` is one test, ``notebooks/NN_x.ipynb::run`` (marked ``notebook`` and
  ``slow``). It is executed once per session with nbclient, in a kernel of this interpreter, next to the
  notebook (as a student runs it); the first cell that raises fails the test, and the failure shows that
  cell and its traceback. The executed copy (outputs and widget state) is written to ``build/notebooks/``
  (git-ignored): the course site (``tests/test_book.py``) is built from those copies and the figure
  test reads them, so no notebook runs twice.
* The executions start in one background thread as soon as collection ends, one kernel at a time, while
  the unit tests run in this process: the notebooks use the second core. The tests that wait for them
  (the notebooks, then the tests that use the ``notebook_runner`` fixture) are moved to the end.
* The same thread then computes the background fixtures (``tests/background.py``: the course site build,
  the planted submissions' grades), each a job that waits for other processes; their tests are moved to
  the end too, so they find the value ready instead of the unit tests' core computing it.
"""
from __future__ import annotations

import os
import queue
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from tests import background
from tests.browser import support

os.environ.setdefault("BIPEDLAB_FAST", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

try:
    from hypothesis import HealthCheck, settings

    settings.register_profile(
        "bipedlab", deadline=None, max_examples=60, suppress_health_check=[HealthCheck.too_slow]
    )
    settings.load_profile("bipedlab")
except ImportError:  # hypothesis is a test dependency; without it only the property tests are missing
    pass

ROOT = Path(__file__).resolve().parent
NOTEBOOK_DIR = ROOT / "notebooks"
EXECUTED_DIR = ROOT / "build" / "notebooks"
CELL_TIMEOUT = 600  # [s] per cell; the slowest fast-path cell takes about a minute on a busy 2-core machine


def course_notebooks() -> list[Path]:
    """The notebooks of the course, in chapter order (the file names start with the chapter number)."""
    return sorted(NOTEBOOK_DIR.glob("*.ipynb"))


@dataclass(frozen=True)
class JobRun:
    """One background fixture's computation (``tests/background.py``): its value or what it raised."""

    name: str
    value: Any
    failure: BaseException | None  # pytest.skip/pytest.fail included: re-raised by the fixture
    seconds: float


class NotebookRunner:
    """Executes notebooks, then background jobs, in one background thread, each at most once per session,
    in the order requested. A task is a notebook's path or a job's name (``tests.background.JOBS``)."""

    def __init__(self, out_dir: Path, cell_timeout: float):
        self.out_dir = out_dir
        self.cell_timeout = cell_timeout
        self.runs: dict[Path, background.NotebookRun] = {}
        self.jobs: dict[str, JobRun] = {}
        self._finished: dict[Path | str, threading.Event] = {}
        self._todo: queue.Queue[Path | str] = queue.Queue()
        self._lock = threading.Lock()
        self._worker: threading.Thread | None = None
        self._job_root: tempfile.TemporaryDirectory | None = None

    def request(self, tasks) -> None:
        """Queue the tasks (notebook paths, job names) not queued yet; returns at once. A job that reads
        the notebooks is queued after all of them."""
        with self._lock:
            for task in tasks:
                if isinstance(task, str) and background.JOBS[task].needs_notebooks:
                    self._queue(course_notebooks())
                self._queue([task])
            if self._worker is None and self._finished:
                # daemon: an interrupted session does not wait for the notebook that is running
                self._worker = threading.Thread(target=self._work, name="notebook-runner", daemon=True)
                self._worker.start()

    def _queue(self, tasks) -> None:
        for task in tasks:
            if task not in self._finished:
                self._finished[task] = threading.Event()
                self._todo.put(task)

    def result(self, source: Path) -> background.NotebookRun:
        """The run of ``source``, waiting for it (and queueing it if nobody asked before)."""
        self._wait(source)
        return self.runs[source]

    def job_result(self, name: str):
        """The value of the background fixture ``name``, waiting for it; raises what the job raised."""
        self._wait(name)
        run = self.jobs[name]
        if run.failure is not None:
            raise run.failure
        return run.value

    def _wait(self, task) -> None:
        self.request([task])
        if threading.current_thread() is self._worker:  # a job reading a notebook: done before it (request)
            if not self._finished[task].is_set():
                self._run(task)
        self._finished[task].wait()

    def _run(self, task) -> None:
        if isinstance(task, Path):
            self.runs[task] = background.execute_notebook(task, self.out_dir, self.cell_timeout)
        else:
            start = time.perf_counter()
            value, failure = None, None
            try:
                if self._job_root is None:
                    self._job_root = tempfile.TemporaryDirectory(prefix="bipedlab-background-")
                value = background.run_job(background.JOBS[task], self, Path(self._job_root.name))
            except BaseException as error:  # noqa: BLE001 -- the fixture re-raises it in its test
                failure = error
            self.jobs[task] = JobRun(task, value, failure, time.perf_counter() - start)
        self._finished[task].set()

    def _work(self) -> None:
        while True:
            task = self._todo.get()
            if not self._finished[task].is_set():
                self._run(task)


RUNNER = background.RUNNER_KEY


class NotebookError(Exception):
    """A cell of a notebook raised (or timed out); the message shows the cell and its traceback."""


class NotebookItem(pytest.Item):
    """A notebook executed top to bottom: it passes when no cell raises."""

    def runtest(self) -> None:
        run = self.config.stash[RUNNER].result(self.path)
        if run.error is not None:
            raise NotebookError(f"{self.path.name} (executed copy: {run.executed}):\n{run.error}")

    def repr_failure(self, excinfo, style=None):
        if isinstance(excinfo.value, NotebookError):
            return str(excinfo.value)
        return super().repr_failure(excinfo, style)

    def reportinfo(self):
        return self.path, None, f"notebook {self.path.name}"


class NotebookFile(pytest.File):
    def collect(self):
        item = NotebookItem.from_parent(self, name="run")
        item.add_marker(pytest.mark.notebook)
        item.add_marker(pytest.mark.slow)
        yield item


def pytest_configure(config):
    background.freeze_session_environment()  # before any test can change os.environ
    config.stash[RUNNER] = NotebookRunner(EXECUTED_DIR, CELL_TIMEOUT)


def pytest_collect_file(file_path, parent):
    if parent.config.getoption("nbval", False) or parent.config.getoption("nbval_lax", False):
        return None  # `pytest --nbval-lax notebooks/x.ipynb`: nbval checks the notebook cell by cell instead
    if file_path.suffix == ".ipynb" and file_path.parent == NOTEBOOK_DIR:
        return NotebookFile.from_parent(parent, path=file_path)
    return None


@pytest.fixture(scope="session")
def notebook_runner(pytestconfig) -> NotebookRunner:
    """The session's notebook executions: ``notebook_runner.result(path)`` is the run of one notebook."""
    return pytestconfig.stash[RUNNER]


def _needed_tasks(item) -> list[Path | str]:
    """What a selected test waits for: its own notebook, the one it is parametrised with, or all of them
    (``notebook_runner``); the background fixtures it uses (``tests/background.py``), by name."""
    if isinstance(item, NotebookItem):
        return [item.path]
    fixtures = getattr(item, "fixturenames", ())
    jobs = [name for name in fixtures if name in background.JOBS]
    if "notebook_runner" not in fixtures:
        return jobs
    params = getattr(getattr(item, "callspec", None), "params", {})
    named = [value for value in params.values() if isinstance(value, Path) and value.suffix == ".ipynb"]
    return (named or course_notebooks()) + jobs


@pytest.hookimpl(trylast=True)  # after -m/-k/--deselect have removed what does not run
def pytest_collection_modifyitems(session, config, items):
    waiting = {id(item): _needed_tasks(item) for item in items}
    # notebook tests first among the waiting ones (in chapter order), the tests reading their copies or a
    # background fixture after them, the browser tests last: chromium, the server and a kernel are three processes, so they use both
    # cores once the background executions are done, while single-threaded unit tests run beside those
    rank = {id(item): (3 if item.get_closest_marker("browser") else 0 if not waiting[id(item)]
                       else 1 if isinstance(item, NotebookItem) else 2) for item in items}
    items.sort(key=lambda item: rank[id(item)])  # stable: the order within each group is kept
    if config.option.collectonly:
        return
    runner = config.stash[RUNNER]
    for item in items:
        runner.request(waiting[id(item)])


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    if support.PANEL_REPORTS:
        terminalreporter.section("panels in the browser (tests/browser/test_jupyterlab.py)")
        for report in support.PANEL_REPORTS:
            terminalreporter.write_line(report)
    runner = config.stash[RUNNER]
    runs, jobs = runner.runs, runner.jobs
    if not runs and not jobs:
        return
    terminalreporter.section("notebook executions (background, one kernel at a time)")
    for run in sorted(runs.values(), key=lambda r: r.source.name):
        state = "ok" if run.error is None else "FAILED"
        terminalreporter.write_line(f"{run.seconds:7.1f} s  {run.source.name}  {state}  -> {run.executed}")
    for job in jobs.values():  # in the order they ran, after the notebooks queued before them
        state = "ok" if job.failure is None else f"raised {type(job.failure).__name__}"
        terminalreporter.write_line(f"{job.seconds:7.1f} s  background fixture {job.name}  {state}")
    total = sum(r.seconds for r in runs.values()) + sum(j.seconds for j in jobs.values())
    terminalreporter.write_line(f"{total:7.1f} s  in total")
