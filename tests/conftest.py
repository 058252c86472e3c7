"""Fixtures shared by the tests of several folders: the course site built once per session (``book``)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import NamedTuple

import pytest
import yaml  # jupyterlab's (jupyter-events) dependency, so installed with the course

from tests.background import background_fixture, session_environment, with_the_repository_on_the_path
from tests.browser.support import in_ci

REPO = Path(__file__).resolve().parents[1]
BOOK = REPO / "docs" / "book"
BUILD_TIMEOUT = 600  # [s]; the build alone, without executing: about a minute on a loaded 2-core machine


class BuiltBook(NamedTuple):
    """The course site built from the session's executed notebooks."""

    html: Path  # the site's folder (index.html, notebooks/*.html, _static/)
    log: str    # jupyter-book's output


def _book_source(executed: dict[str, Path], root: Path) -> Path:
    """A copy of the repository made of links, whose ``docs/book/notebooks`` holds the executed notebooks.

    Everything else is a link to the repository, so the book's relative paths (``../../README.md``,
    ``../model.md``, ``../walk.png``) resolve as in the repository; ``_config.yml`` is the book's own
    with the execution switched off.
    """
    def mirror(source: Path, target: Path, real: set[str]) -> None:
        target.mkdir(parents=True)
        for entry in source.iterdir():
            if entry.name not in real | {".git", "build", "_build"}:
                (target / entry.name).symlink_to(entry)

    mirror(REPO, root, {"docs"})
    mirror(REPO / "docs", root / "docs", {"book"})
    book = root / "docs" / "book"
    mirror(BOOK, book, {"notebooks", "_config.yml"})
    (book / "notebooks").mkdir()
    for name, path in executed.items():
        (book / "notebooks" / name).symlink_to(path)
    config = yaml.safe_load((BOOK / "_config.yml").read_text(encoding="utf-8"))
    config["execute"]["execute_notebooks"] = "off"
    (book / "_config.yml").write_text(yaml.safe_dump(config, sort_keys=False), encoding="utf-8")
    return book


@background_fixture(needs_notebooks=True)
def book(notebook_runner, work: Path) -> BuiltBook:
    """The course site, built once per session (``tests/test_book.py`` and the offline-site browser test
    read it); skips without jupyter-book, except in CI (``CI=true``), where it fails. Built in the
    background right after the notebooks (``tests/background.py``): the build is a process of its own."""
    try:
        import jupyter_book  # noqa: F401
    except ImportError:
        reason = "the book build needs jupyter-book 1.x (python -m pip install -r environment.txt)"
        if in_ci():
            pytest.fail(reason + " -- CI=true, so this is an error")
        pytest.skip(reason)
    runs = [notebook_runner.result(path) for path in sorted((REPO / "notebooks").glob("*.ipynb"))]
    failed = [run.source.name for run in runs if run.error is not None]
    if failed:
        pytest.fail(f"no book without the notebooks: {', '.join(failed)} failed (see their own tests)")
    source = _book_source({run.source.name: run.executed for run in runs}, work / "source")
    out = work / "out"
    env = with_the_repository_on_the_path(session_environment())
    # the console script `jupyter-book`, run with this interpreter
    cmd = [sys.executable, "-c", "from jupyter_book.cli.main import main; main()",
           "build", str(source), "--path-output", str(out)]
    done = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=BUILD_TIMEOUT,
                          stdin=subprocess.DEVNULL)
    log = done.stdout + done.stderr
    (work / "build.log").write_text(log)
    assert done.returncode == 0, f"jupyter-book build failed ({done.returncode}):\n{log[-6000:]}"
    return BuiltBook(html=out / "_build" / "html", log=log)
