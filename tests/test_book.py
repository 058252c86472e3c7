"""The course site builds from the session's executed notebooks.

The notebooks are executed once per test session (``conftest.py``: one test per notebook, the executed
copies in ``build/notebooks/``). This test builds the book from those copies with ``execute_notebooks:
off`` -- it runs no notebook again -- into a temporary output folder (so it starts without a cache and
leaves the repository's ``docs/book/_build`` alone), and checks what a reader gets: the landing page, a
page for every notebook in ``notebooks/`` with the outputs of its executed cells (text and figures), the
report-to-notebook map and the model conventions page showing ``docs/model.md``. The README's own command,
``BIPEDLAB_FAST=1 jupyter-book build docs/book``, executes the notebooks itself (``_config.yml``).
Without jupyter-book installed it skips, except in CI (``CI=true``), where it fails.
"""
from __future__ import annotations

import html
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml  # jupyterlab's (jupyter-events) dependency, so installed with the course

from bipedlab.config import fast_mode

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
BOOK = REPO / "docs" / "book"
BUILD_TIMEOUT = 600  # [s]; the build alone, without executing: about a minute on a loaded 2-core machine


def _in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() in {"true", "1", "yes"}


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


@pytest.fixture(scope="module")
def book(tmp_path_factory, notebook_runner):
    try:
        import jupyter_book  # noqa: F401
    except ImportError:
        reason = "the book build needs jupyter-book 1.x (python -m pip install -r environment.txt)"
        if _in_ci():
            pytest.fail(reason + " -- CI=true, so this is an error")
        pytest.skip(reason)
    runs = [notebook_runner.result(path) for path in sorted((REPO / "notebooks").glob("*.ipynb"))]
    failed = [run.source.name for run in runs if run.error is not None]
    if failed:
        pytest.fail(f"no book without the notebooks: {', '.join(failed)} failed (see their own tests)")
    work = tmp_path_factory.mktemp("book")
    source = _book_source({run.source.name: run.executed for run in runs}, work / "source")
    out = work / "out"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])))
    # the console script `jupyter-book`, run with this interpreter
    cmd = [sys.executable, "-c", "from jupyter_book.cli.main import main; main()",
           "build", str(source), "--path-output", str(out)]
    done = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=BUILD_TIMEOUT,
                          stdin=subprocess.DEVNULL)
    log = done.stdout + done.stderr
    (work / "build.log").write_text(log)
    assert done.returncode == 0, f"jupyter-book build failed ({done.returncode}):\n{log[-6000:]}"
    return out / "_build" / "html", log


def _page(html_dir: Path, name: str) -> str:
    path = html_dir / name
    assert path.is_file(), f"{name} was not built (have: {sorted(p.name for p in html_dir.iterdir())})"
    return path.read_text(encoding="utf-8")


def _text(page: str) -> str:
    return html.unescape(re.sub(r"<[^>]+>", " ", page))


def test_the_build_reports_no_errors(book):
    _, log = book
    assert "build succeeded" in log
    assert "Executing" not in log  # myst-nb's line for each notebook it runs: the book reuses the session's runs
    problems = [line for line in log.splitlines() if re.search(r"\b(ERROR|CRITICAL|SEVERE)\b", line)]
    assert problems == []


def test_landing_page_links_every_notebook(book):
    html_dir, _ = book
    index = _page(html_dir, "index.html")
    assert "intro.html" in index  # jupyter-book writes index.html as a redirect to the root page
    intro = _page(html_dir, "intro.html")
    assert "Run the course" in _text(intro)
    for notebook in sorted((REPO / "notebooks").glob("*.ipynb")):
        assert f'href="notebooks/{notebook.stem}.html' in intro, f"the landing page has no link to {notebook.name}"


def test_every_notebook_page_carries_its_outputs(book):
    html_dir, _ = book
    notebooks = sorted((REPO / "notebooks").glob("*.ipynb"))
    assert len(notebooks) >= 5
    for notebook in notebooks:
        page = _page(html_dir / "notebooks", f"{notebook.stem}.html")
        outputs = re.findall(r'class="cell_output', page)
        assert len(outputs) >= 3, f"{notebook.name}: {len(outputs)} cell outputs on its page"
        assert "Traceback" not in _text(page), f"{notebook.name} shows an error"
    # the figures are there as images, and the computed text output too, from this session's path
    page05 = _page(html_dir / "notebooks", "05_virtual_constraints.html")
    images = re.findall(r'<img[^>]+src="\.\./(_images/[^"]+\.png)"', page05)
    assert len(images) >= 3
    assert all((html_dir / image).stat().st_size > 5000 for image in images)
    assert re.search(rf"fast mode \(BIPEDLAB_FAST\):\s*{fast_mode()}", _text(page05))


def test_report_map_and_model_conventions_pages(book):
    html_dir, _ = book
    map_page = _page(html_dir, "map.html")
    for notebook in sorted((REPO / "notebooks").glob("*.ipynb")):
        assert f'href="notebooks/{notebook.stem}.html' in map_page, f"the report map has no row for {notebook.name}"
    mapping = _text(map_page)
    assert "eq. 13" in mapping and "Tables 1, 2 and 3" in mapping
    assert "Eq. 2" in mapping  # the README's "Where we depart from the report", included
    model_source = REPO / "docs" / "model.md"
    assert model_source.is_file(), "docs/model.md (the model conventions) is missing; the book's model page shows it"
    model = _text(_page(html_dir, "model.html"))
    headings = re.findall(r"^#+\s+(.+?)\s*$", model_source.read_text(encoding="utf-8"), flags=re.M)
    assert headings, "docs/model.md has no heading"
    plain = [re.sub(r"[`*_$\\]", "", h) for h in headings[:3]]
    assert all(h.split()[0] in model for h in plain), f"model.html does not show docs/model.md ({plain})"


def test_every_notebook_page_has_binder_and_colab_buttons(book):
    # the address and branch of docs/book/_config.yml's repository entry; the links open notebooks/ at the
    # repository's root (the book's notebooks/ is a link that Colab cannot follow)
    html_dir, _ = book
    repository = yaml.safe_load((BOOK / "_config.yml").read_text(encoding="utf-8"))["repository"]
    owner_and_name = repository["url"].removeprefix("https://github.com/")
    for notebook in sorted((REPO / "notebooks").glob("*.ipynb")):
        page = html.unescape(_page(html_dir / "notebooks", f"{notebook.stem}.html"))
        binder = (f"https://mybinder.org/v2/gh/{owner_and_name}/{repository['branch']}"
                  f"?urlpath=lab/tree/notebooks/{notebook.name}")
        colab = f"https://colab.research.google.com/github/{owner_and_name}/blob/{repository['branch']}/notebooks/{notebook.name}"
        assert f'href="{binder}"' in page, f"{notebook.name}: no Binder button ({binder})"
        assert f'href="{colab}"' in page, f"{notebook.name}: no Colab button ({colab})"
