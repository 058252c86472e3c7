"""The course site's Sphinx extension: the site carries its own browser assets, so it works offline.

jupyter-book loads MathJax and the ipywidgets embed manager (require.js, ``@jupyter-widgets/html-manager``)
from content delivery networks by default: offline, or behind a campus proxy, the maths then shows as
LaTeX source and the panels as nothing. Here those assets come from the npm registry at the versions
pinned in ``docs/book/package.json`` and ``package-lock.json`` (``npm ci --prefix docs/book`` installs
them into ``docs/book/node_modules``, which git ignores). At the end of the build the files listed in
:data:`VENDORED` are copied into the site's ``_static/npm/``, and the Sphinx configuration points at
them (``mathjax_path``, myst-nb's ``nb_ipywidgets_js``).

The extension also warns about every figure of the book without alt text: a notebook cell gives its
figures one with the cell metadata ``{"mystnb": {"image": {"alt": "..."}}}``.

``docs/book/_config.yml`` loads it (``sphinx: extra_extensions``).
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path

from bipedlab.config import PANEL_VIEW_ENV_VAR

VENDOR_DIR = "npm"
"""The assets' folder inside the site's ``_static``; they keep their paths inside ``node_modules``."""

MATHJAX = "mathjax/es5/tex-mml-chtml.js"
"""MathJax 3's TeX-to-HTML component (the one Sphinx loads from a CDN by default)."""
REQUIREJS = "requirejs/require.js"
"""The module loader the ipywidgets embed manager needs on the page."""
WIDGET_MANAGER = "@jupyter-widgets/html-manager/dist/embed-amd.js"
"""Renders the widget state stored in an executed notebook (the panels' figures and sliders)."""

VENDORED = (
    MATHJAX,
    "mathjax/es5/output/chtml/fonts/woff-v2",  # the fonts of MathJax's HTML output, loaded beside it
    "mathjax/es5/input/tex/extensions",        # TeX packages MathJax loads on first use (autoload)
    REQUIREJS,
    WIDGET_MANAGER,
    "@jupyter-widgets/html-manager/dist/",     # the manager's icon fonts (Font Awesome), loaded beside it
)
"""What the site serves, as paths inside ``node_modules``: files, or folders copied whole (a trailing
``/`` copies only the folder's font files, not its other bundles and source maps)."""

REQUIRE_CONFIG = "widgets-require-config.js"
"""Written by this extension into the site's ``_static``, between require.js and the widget manager."""
REQUIRE_CONFIG_SOURCE = f"""// Written by bipedlab.course.book_site. require.js resolves the widget manager's modules, and with them
// the URLs of its icon fonts, against its base URL: the site's _static/{VENDOR_DIR}/, not the page's folder.
requirejs.config({{baseUrl: new URL("{VENDOR_DIR}/", document.currentScript.src).href}});
"""

FONT_SUFFIXES = (".woff2", ".woff", ".ttf", ".eot", ".svg")

INSTALL_HINT = "npm ci --prefix docs/book"


def node_modules(book_dir: Path) -> Path:
    """Where ``npm ci --prefix docs/book`` installs the pinned assets."""
    return Path(book_dir) / "node_modules"


def require_assets(modules: Path) -> None:
    """Raise FileNotFoundError, naming what is missing and the install command, unless every entry of
    :data:`VENDORED` is installed under ``modules``."""
    missing = [entry for entry in VENDORED if not (modules / entry).exists()]
    if missing:
        raise FileNotFoundError(f"the site's pinned assets are not installed in {modules} (missing: "
                                f"{', '.join(missing)}): run `{INSTALL_HINT}`")


def copy_assets(modules: Path, static_dir: Path) -> None:
    """Copy every entry of :data:`VENDORED` from ``modules`` into ``static_dir/npm``, and write
    :data:`REQUIRE_CONFIG` into ``static_dir``."""
    require_assets(modules)
    (static_dir / REQUIRE_CONFIG).write_text(REQUIRE_CONFIG_SOURCE, encoding="utf-8")
    for entry in VENDORED:
        source, target = modules / entry, static_dir / VENDOR_DIR / entry
        if entry.endswith("/"):
            target.mkdir(parents=True, exist_ok=True)
            for font in (path for path in source.iterdir() if path.suffix in FONT_SUFFIXES):
                shutil.copy2(font, target / font.name)
        elif source.is_dir():
            shutil.copytree(source, target, dirs_exist_ok=True)
        else:
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target)


def _point_at_the_assets(app, config) -> None:
    require_assets(node_modules(app.srcdir))  # fail before the long part of the build, not after it
    config.mathjax_path = f"{VENDOR_DIR}/{MATHJAX}"  # relative: Sphinx resolves it in the site's _static
    config.nb_ipywidgets_js = {f"{VENDOR_DIR}/{REQUIREJS}": {}, REQUIRE_CONFIG: {},
                               f"{VENDOR_DIR}/{WIDGET_MANAGER}": {}}  # in this order on every page with widgets


def _warn_about_figures_without_alt(app, doctree, docname) -> None:
    from docutils import nodes
    from sphinx.util import logging

    logger = logging.getLogger(__name__)
    for image in doctree.findall(nodes.image):
        if not str(image.get("alt", "")).strip():
            logger.warning(f"a figure without alt text ({image.get('uri')}): give its cell the metadata "
                           '{"mystnb": {"image": {"alt": "..."}}}', location=image)


def _copy_assets_into_the_site(app, exception) -> None:
    if exception is None and app.builder.format == "html":
        copy_assets(node_modules(app.srcdir), Path(app.outdir) / "_static")


def setup(app):
    # The site shows each live panel as its static figure (the PNG view): the canvas view's front end is a
    # JupyterLab extension, which the site's widget manager would fetch from a content delivery network.
    # The kernels that execute the notebooks for the site inherit this process's environment.
    os.environ[PANEL_VIEW_ENV_VAR] = "png"
    app.connect("config-inited", _point_at_the_assets)
    app.connect("doctree-resolved", _warn_about_figures_without_alt)
    app.connect("build-finished", _copy_assets_into_the_site)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
