"""The course site builds from the session's executed notebooks.

The notebooks are executed once per test session (``conftest.py``: one test per notebook, the executed
copies in ``build/notebooks/``). This test builds the book from those copies with ``execute_notebooks:
off`` -- it runs no notebook again -- into a temporary output folder (so it starts without a cache and
leaves the repository's ``docs/book/_build`` alone), and checks what a reader gets: the landing page, a
page for every notebook in ``notebooks/`` with the outputs of its executed cells (text and figures), the
report-to-notebook map, the model conventions page showing ``docs/model.md`` and the walking NMPC's design
record showing ``docs/walking_nmpc.md``. The README's own command,
``BIPEDLAB_FAST=1 jupyter-book build docs/book``, executes the notebooks itself (``_config.yml``).
Without jupyter-book installed it skips, except in CI (``CI=true``), where it fails. The build is the
session fixture ``book`` of ``tests/conftest.py``: the offline-site browser test (``tests/browser``) reads
the same build.
"""
from __future__ import annotations

import html
import re
from pathlib import Path

import pytest
import yaml  # jupyterlab's (jupyter-events) dependency, so installed with the course

from bipedlab.config import fast_mode

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
BOOK = REPO / "docs" / "book"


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


def test_walking_nmpc_design_record_page(book):
    """The Reference part shows docs/walking_nmpc.md (the NMPC's design record), every heading of it."""
    html_dir, _ = book
    source = REPO / "docs" / "walking_nmpc.md"
    assert source.is_file(), "docs/walking_nmpc.md is missing; the book's walking_nmpc page shows it"
    # Sphinx's smart quotes print an apostrophe as U+2019
    page = re.sub(r"\s+", "", _text(_page(html_dir, "walking_nmpc.html"))).replace("\u2019", "'")
    headings = re.findall(r"^#+\s+(.+?)\s*$", source.read_text(encoding="utf-8"), flags=re.M)
    assert len(headings) >= 8, "docs/walking_nmpc.md has lost its topics"
    missing = [h for h in headings if re.sub(r"[`*\s]", "", h) not in page]
    assert missing == [], f"walking_nmpc.html does not show these headings of docs/walking_nmpc.md: {missing}"
    assert 'href="walking_nmpc.html"' in _page(html_dir, "intro.html"), "the site's navigation misses the record"


def test_every_notebook_page_has_binder_and_colab_buttons(book):
    # the address and branch of docs/book/_config.yml's repository entry; the links open notebooks/ at the
    # repository's root (the book's notebooks/ is a link that Colab cannot follow)
    repository = yaml.safe_load((BOOK / "_config.yml").read_text(encoding="utf-8"))["repository"]
    owner_and_name = repository["url"].removeprefix("https://github.com/")
    for notebook in sorted((REPO / "notebooks").glob("*.ipynb")):
        page = html.unescape(_page(book.html / "notebooks", f"{notebook.stem}.html"))
        binder = (f"https://mybinder.org/v2/gh/{owner_and_name}/{repository['branch']}"
                  f"?urlpath=lab/tree/notebooks/{notebook.name}")
        colab = f"https://colab.research.google.com/github/{owner_and_name}/blob/{repository['branch']}/notebooks/{notebook.name}"
        assert f'href="{binder}"' in page, f"{notebook.name}: no Binder button ({binder})"
        assert f'href="{colab}"' in page, f"{notebook.name}: no Colab button ({colab})"


def test_every_image_of_the_site_has_alt_text(book):
    """Every <img> of every page describes its picture (notebook figures: the cell metadata
    ``mystnb.image.alt``; the walk animations: :func:`bipedlab.viz.animation_player_html`)."""
    pages = sorted(book.html.rglob("*.html"))
    images = {page.relative_to(book.html): re.findall(r"<img\b[^>]*>", page.read_text(encoding="utf-8"))
              for page in pages}
    assert sum(map(len, images.values())) >= 20
    no_alt = [(str(page), tag[:120]) for page, tags in images.items() for tag in tags
              if not re.search(r'\balt="[^"]*\S[^"]*"', tag)]
    assert no_alt == []

