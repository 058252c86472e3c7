"""The course site builds: ``BIPEDLAB_FAST=1 jupyter-book build docs/book`` (the README's command).

The test runs that command (into a temporary output folder, so it starts without a cache and leaves the
repository's ``docs/book/_build`` alone) and checks what a reader gets: the landing page, a page for every
notebook in ``notebooks/`` with the outputs of its executed cells (text and figures, computed on the fast
path), the report-to-notebook map and the model conventions page showing ``docs/model.md``.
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

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
BOOK = REPO / "docs" / "book"
BUILD_TIMEOUT = 900  # [s]; about 4 min on the fast path with the seven notebooks on a loaded 2-core machine


def _in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() in {"true", "1", "yes"}


@pytest.fixture(scope="module")
def book(tmp_path_factory):
    try:
        import jupyter_book  # noqa: F401
    except ImportError:
        reason = "the book build needs jupyter-book 1.x (python -m pip install -r environment.txt)"
        if _in_ci():
            pytest.fail(reason + " -- CI=true, so this is an error")
        pytest.skip(reason)
    out = tmp_path_factory.mktemp("book")
    env = dict(os.environ, BIPEDLAB_FAST="1",
               PYTHONPATH=os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])))
    env.pop("MPLBACKEND", None)  # conftest's Agg would hide the notebooks' figures
    # the console script `jupyter-book`, run with this interpreter
    cmd = [sys.executable, "-c", "from jupyter_book.cli.main import main; main()",
           "build", str(BOOK), "--path-output", str(out)]
    done = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=BUILD_TIMEOUT,
                          stdin=subprocess.DEVNULL)
    log = done.stdout + done.stderr
    (out / "build.log").write_text(log)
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
    # the figures are there as images, and the computed text output too, from the fast path
    page05 = _page(html_dir / "notebooks", "05_virtual_constraints.html")
    images = re.findall(r'<img[^>]+src="\.\./(_images/[^"]+\.png)"', page05)
    assert len(images) >= 3
    assert all((html_dir / image).stat().st_size > 5000 for image in images)
    assert re.search(r"fast mode \(BIPEDLAB_FAST\):\s*True", _text(page05))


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
