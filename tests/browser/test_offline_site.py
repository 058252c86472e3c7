"""The course site works offline: every notebook page in a real (headless) Chromium with the internet cut.

The site is the book that ``tests/test_book.py`` checks (the session fixture ``book`` of
``tests/conftest.py``: built once, from the session's executed notebooks). It is served by ``http.server``
on a free localhost port; every request for another host is aborted (playwright's ``page.route``). Each
notebook page must then show

* its maths typeset: MathJax's output elements (``mjx-container``) and no ``$$`` left in the prose;
* every image loaded (``naturalWidth > 0``), the panels' figures (drawn by the ipywidgets embed manager from
  the widget state stored in the executed notebook) included;
* no failed request, no request for another host, and no console message about a file that did not load.

The other console errors are printed, not asserted: they come from the upstream packages, with or without
the internet (the theme's "invalid theme mode" on a fresh profile, its ``THEBE_JS_URL`` declared twice, the
widget manager calling MathJax 2's ``MathJax.Hub.Queue`` to typeset widget labels under MathJax 3).

Browser: Debian's ``chromium`` driven by ``playwright`` from pip, as in ``test_jupyterlab.py``. Without
them the test skips, except in CI (``CI=true``), where it fails.
"""
from __future__ import annotations

import contextlib
import functools
import http.server
import re
import threading
from pathlib import Path
from urllib.parse import urlparse

import pytest

from tests.browser.support import CHROMIUM_FLAGS, require_browser

pytestmark = [pytest.mark.browser, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[2]
PAGE_TIMEOUT = 90_000  # [ms] one page loaded, its maths typeset and its widgets drawn (a few s when quiet)
LOCAL_HOST = "127.0.0.1"
FAILED_LOAD = re.compile(r"Failed to load|net::ERR_")
"""A console message that reports a file the page could not load."""


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format, *args):  # the test reports the failed requests itself
        pass


@contextlib.contextmanager
def _served(folder: Path):
    """``folder`` served over HTTP on a free localhost port, in a thread; yields the base URL."""
    handler = functools.partial(_QuietHandler, directory=str(folder))
    server = http.server.ThreadingHTTPServer((LOCAL_HOST, 0), handler)
    thread = threading.Thread(target=server.serve_forever, name="site-server", daemon=True)
    thread.start()
    try:
        yield f"http://{LOCAL_HOST}:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=10)


PAGE_STATE = """async () => {
    await MathJax.startup.promise;
    await document.fonts.ready;
    const images = Array.from(document.images);
    await Promise.all(images.map(img => img.complete ? null : new Promise(done => {
        img.addEventListener('load', done); img.addEventListener('error', done); })));
    const prose = document.querySelector('main').cloneNode(true);
    prose.querySelectorAll('pre, code, script, .cell_output').forEach(node => node.remove());
    return {
        typeset: document.querySelectorAll('mjx-container').length,
        rawDisplayMath: (prose.textContent.match(/\\$\\$/g) || []).length,
        images: images.map(img => ({src: img.currentSrc.slice(0, 80), width: img.naturalWidth})),
        widgetViews: document.querySelectorAll('script[type="application/vnd.jupyter.widget-view+json"]').length,
        widgetImages: document.querySelectorAll('.jupyter-widgets img, .widget-image').length,
    };
}"""


def test_every_notebook_page_works_with_the_internet_cut(book):
    chromium = require_browser()
    from playwright.sync_api import sync_playwright

    notebooks = sorted((REPO / "notebooks").glob("*.ipynb"))
    blocked, failed, console_errors, page_errors, report = [], [], [], [], {}
    with _served(book.html) as base, sync_playwright() as driver:
        browser = driver.chromium.launch(executable_path=chromium, args=CHROMIUM_FLAGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.set_default_timeout(PAGE_TIMEOUT)

            def only_local(route):
                if urlparse(route.request.url).hostname == LOCAL_HOST:
                    route.continue_()
                else:
                    blocked.append(route.request.url)
                    route.abort()

            page.route("**/*", only_local)
            page.on("requestfailed", lambda request: failed.append(f"{request.url} ({request.failure})"))
            page.on("response", lambda response: response.status >= 400
                    and failed.append(f"{response.url} (HTTP {response.status})"))
            page.on("console", lambda message: message.type == "error" and console_errors.append(
                f"{urlparse(page.url).path}: {message.text}"))
            page.on("pageerror", lambda error: page_errors.append(f"{urlparse(page.url).path}: {error}"))
            for notebook in notebooks:
                page.goto(f"{base}/notebooks/{notebook.stem}.html", wait_until="load")
                if page.locator('script[type="application/vnd.jupyter.widget-view+json"]').count():
                    # the embed manager replaces each view's script by the widget it draws
                    page.wait_for_selector(".jupyter-widgets", state="attached")
                report[notebook.name] = page.evaluate(PAGE_STATE)
        finally:
            browser.close()
    for name, state in report.items():
        print(f"{name}: {state['typeset']} typeset formulas, {len(state['images'])} images "
              f"({state['widgetImages']} drawn by widgets of {state['widgetViews']} widget views)")
    print("console errors and uncaught exceptions (upstream; not asserted unless a load failed):",
          *sorted(set(console_errors + page_errors)), sep="\n  ")
    assert blocked == [], f"the site asked other hosts for {len(blocked)} files: {blocked[:5]}"
    assert failed == [], f"failed requests: {failed[:5]}"
    assert [message for message in console_errors if FAILED_LOAD.search(message)] == []
    for name, state in report.items():
        assert state["typeset"] > 0, f"{name}: no typeset maths"
        assert state["rawDisplayMath"] == 0, f"{name}: $$ left in the prose (maths not typeset)"
        unloaded = [image["src"] for image in state["images"] if image["width"] == 0]
        assert state["images"] and unloaded == [], f"{name}: images not loaded: {unloaded}"
        if state["widgetViews"]:
            assert state["widgetImages"] > 0, f"{name}: its panels show no figure"
