"""The sliders as a student meets them: JupyterLab in a real (headless) Chromium.

Each test opens a notebook in JupyterLab, runs its first cells (to its imports) and its panel cell with Shift+Enter on the
fast path (the server, and so the kernel, has ``BIPEDLAB_FAST=1``; conftest.py executes every notebook whole
anyway), moves a slider of the panel with the keyboard, as a student would with the
arrow keys on the focused handle, and checks that the kernel answered: the panel's read-out text and the
bytes of its figure changed. Each key press is timed in the page (:data:`LATENCY_PROBE_JS`): from the
``keydown`` event to the rendered frame that shows the new picture (a PNG decoded, or the canvas view's
frame drawn: the gain and VMC panels switch to their canvas view, ``bipedlab/widgets/canvas_view.py``, once
it has rendered, and the test waits for that) and the new read-out; the test prints the median and p90 of
that, of the same press timed from Python (playwright's round trips included) and of the kernel side the
read-out states, and where a press goes by the page's clocks (:func:`press_parts`: the kernel's WebSocket
messages stamped as they leave and arrive). Measured and printed, never asserted. The server passes its
environment to the kernel: ``BIPEDLAB_PANEL_VIEW=png pytest tests/browser`` measures the PNG view.

* Browser: Debian's ``chromium`` (``apt-get install chromium``) driven by ``playwright`` from pip, pointed
  at the system binary (``executable_path``); playwright's own browser download is never used.
* The server runs on a free localhost port, token-less, on a *temporary copy* of ``notebooks/`` with
  temporary settings, workspaces, config and runtime dirs and autosave off, so it starts clean and the
  repository's notebooks are never saved with outputs (checked at the end).
* Without chromium or playwright the tests skip, except in CI (``CI=true``), where they fail.
* On failure a full-page screenshot, the server log and the panel's images are kept in
  ``BIPEDLAB_BROWSER_ARTIFACTS`` (default: the test's tmp dir; the path is in the failure message).
  ``BIPEDLAB_BROWSER_ARTIFACTS=/some/dir pytest tests/browser`` also keeps the screenshots of a passing run.
"""
from __future__ import annotations

import base64
import contextlib
import hashlib
import io
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.browser import support
from tests.browser.support import CHROMIUM_FLAGS, require_browser

pytestmark = [pytest.mark.browser, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[2]
NOTEBOOKS = REPO / "notebooks"
SERVER_START_TIMEOUT = 90.0   # [s] JupyterLab up and answering /api/status
RUN_CELLS_TIMEOUT = 240.0     # [s] one cell executed (the imports cell compiles nothing: numba's cache is warm)
UPDATE_TIMEOUT = 90.0         # [s] one slider move -> new read-out and figure


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _tree_digest(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.glob("*.ipynb"))}


STUDENT_WINDOWING = "contentVisibility"
"""How the lab renders a notebook: JupyterLab's default, what a student's lab does (every cell in the DOM; the
browser skips laying out and painting the cells out of view). The tests ran with "none" (every cell laid
out and painted) until 2026-12-17: a frame of 05's page cost 16 ms of the browser's main thread there
against 9-12 ms here (traces of 8 key presses each, same load), and the main thread is what a key press
waits for."""


def _write_settings(settings_dir: Path) -> None:
    """User settings of the throw-away JupyterLab: no autosave, the student's windowing
    (:data:`STUDENT_WINDOWING`), no news or update checks."""
    settings = {
        "@jupyterlab/docmanager-extension/plugin": {"autosave": False},
        "@jupyterlab/notebook-extension/tracker": {"windowingMode": STUDENT_WINDOWING},
        "@jupyterlab/apputils-extension/notification": {"checkForUpdates": False, "fetchNews": "false"},
    }
    for plugin, values in settings.items():
        path = settings_dir / (plugin + ".jupyterlab-settings")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(values))


class Lab:
    """A JupyterLab server on a temporary copy of notebooks/ (started by the ``lab`` fixture)."""

    def __init__(self, root: Path):
        self.root = root
        self.work = root / "notebooks"
        shutil.copytree(NOTEBOOKS, self.work, ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
        _write_settings(root / "settings")
        self.port = _free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.log_path = root / "jupyterlab.log"
        env = dict(os.environ)
        env.pop("MPLBACKEND", None)  # the kernel should use the inline backend, as a student's does
        env.update(
            BIPEDLAB_FAST="1",
            JUPYTER_CONFIG_DIR=str(root / "config"),
            JUPYTER_RUNTIME_DIR=str(root / "runtime"),
            IPYTHONDIR=str(root / "ipython"),
            PYTHONPATH=os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])),
        )
        cmd = [
            sys.executable, "-m", "jupyterlab", "--no-browser", "--allow-root", "--ip=127.0.0.1",
            f"--port={self.port}", "--ServerApp.port_retries=0",
            "--IdentityProvider.token=", "--ServerApp.password=", "--ServerApp.disable_check_xsrf=True",
            f"--ServerApp.root_dir={self.work}", "--ServerApp.terminals_enabled=False",
            f"--LabApp.user_settings_dir={root / 'settings'}", f"--LabApp.workspaces_dir={root / 'workspaces'}",
            "--LabApp.expose_app_in_browser=True", "--LabApp.news_url=",
            "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
        ]
        self._log = open(self.log_path, "wb")
        self.process = subprocess.Popen(cmd, env=env, cwd=self.work, stdout=self._log, stderr=subprocess.STDOUT,
                                        stdin=subprocess.DEVNULL, start_new_session=True)
        self._wait_ready()

    def api(self, path: str, method: str = "GET", timeout: float = 10.0):
        request = urllib.request.Request(self.url + path, method=method, data=b"" if method != "GET" else None)
        with urllib.request.urlopen(request, timeout=timeout) as response:
            body = response.read()
        return json.loads(body) if body else None

    def _wait_ready(self) -> None:
        deadline = time.monotonic() + SERVER_START_TIMEOUT
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"JupyterLab exited with {self.process.returncode}:\n{self.log()}")
            with contextlib.suppress(OSError, ValueError):
                self.api("/api/status", timeout=2.0)
                return
            time.sleep(0.3)
        raise RuntimeError(f"JupyterLab did not answer within {SERVER_START_TIMEOUT:.0f} s:\n{self.log()}")

    def log(self) -> str:
        self._log.flush()
        return self.log_path.read_text(errors="replace")[-6000:]

    def shutdown_kernels(self) -> None:
        for kernel in self.api("/api/kernels"):
            with contextlib.suppress(urllib.error.URLError):
                self.api(f"/api/kernels/{kernel['id']}", method="DELETE", timeout=30.0)

    def stop(self) -> None:
        """Kernels first (DELETE), then the server (POST /api/shutdown), SIGTERM / SIGKILL as fall-backs."""
        with contextlib.suppress(OSError, ValueError):
            self.shutdown_kernels()
        with contextlib.suppress(OSError, ValueError):
            self.api("/api/shutdown", method="POST", timeout=10.0)
        try:
            self.process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(self.process.pid, signal.SIGTERM)
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait(timeout=10)
        self._log.close()


LATENCY_PROBE_JS = """(() => {
  // In every page: when a key goes down, when a panel's picture is on screen, when its read-out changed, on
  // the page's clock (performance.now, the clock of event.timeStamp). Only inside the element marked
  // data-latency-probe (the panel's cell, marked by press_and_time_update).
  const probe = window.__bipedlabLatency = {};
  probe.reset = () => { for (const k of ['keydown', 'pointerup', 'pictures', 'frames', 'painted', 'readout', 'sent',
    'received']) 
    probe[k] = []; probe.waiting = []; };
  probe.reset();
  // a press is done when the new picture is on screen and the read-out has changed: the observers below say
  // so as it happens, and the test waits on that promise instead of polling the page (a poll every frame runs
  // on the page's main thread, the one that draws the picture, and slows down what it measures)
  const done = () => probe.keydown.length > 0 && probe.painted.length > 0 && probe.readout.length > 0;
  const settle = () => { if (done()) for (const resolve of probe.waiting.splice(0)) resolve(true); };
  probe.whenDone = (timeout) => new Promise((resolve) => {
    if (done()) return resolve(true);
    probe.waiting.push(resolve);
    setTimeout(() => resolve(false), timeout);
  });
  // the kernel's WebSocket: when each message leaves and arrives [ms, bytes] (the listener is added before
  // JupyterLab's own handler, so it stamps a message before JupyterLab handles it)
  const size = (data) => data.byteLength ?? data.size ?? data.length ?? 0;
  const NativeWebSocket = window.WebSocket;
  window.WebSocket = class extends NativeWebSocket {
    constructor(...args) {
      super(...args);
      this.addEventListener('message', (event) => probe.received.push([performance.now(), size(event.data)]));
    }
    send(data) { probe.sent.push([performance.now(), size(data)]); return super.send(data); }
  };
  const inPanel = (event) => event.target.closest && event.target.closest('[data-latency-probe]');
  document.addEventListener('keydown', (event) => { if (inPanel(event)) probe.keydown.push(event.timeStamp); }, true);
  document.addEventListener('pointerup', (event) => probe.pointerup.push(event.timeStamp), true);
  // after the next frame is rendered: a task posted from an animation frame callback runs once the frame's
  // rendering steps are done (the callback itself runs before them). Posted at user-blocking priority
  // (scheduler.postTask), it runs before the page's other waiting tasks, e.g. the handler of the kernel's
  // next WebSocket message, so its time is the frame's end and not the end of whatever else was queued;
  // a MessageChannel message (the fallback) waits behind them
  const afterNextFrame = (mark) => requestAnimationFrame((frameStart) => {
    probe.frames.push(frameStart);  // when that frame began (its animation callbacks' time stamp)
    if (window.scheduler && window.scheduler.postTask) {
      window.scheduler.postTask(() => mark(performance.now()), {priority: 'user-blocking'});
      return;
    }
    const channel = new MessageChannel();
    channel.port1.onmessage = () => mark(performance.now());
    channel.port2.postMessage(null);
  });
  const watch = () => new MutationObserver((records) => {
    for (const record of records) {
      const node = record.target.nodeType === 1 ? record.target : record.target.parentElement;
      if (!node || !node.closest('[data-latency-probe]')) continue;
      if (node.tagName === 'IMG' && record.attributeName === 'src') {
        // the image widget swaps the src to a new blob; decode() resolves when its pixels are ready
        probe.pictures.push(performance.now());
        node.decode().then(() => afterNextFrame((t) => { probe.painted.push(t); settle(); }), () => {});
      } else if (node.tagName === 'CANVAS' && record.attributeName === 'data-frame') {
        // the canvas view (bipedlab/widgets/canvas_view.js) numbers a frame once it has drawn all of it
        probe.pictures.push(performance.now());
        afterNextFrame((t) => { probe.painted.push(t); settle(); });
      } else if (record.type !== 'attributes' && node.closest('.widget-html, .bipedlab-readout')) {
        probe.readout.push(performance.now());
        settle();
      }
    }
  }).observe(document.documentElement, {subtree: true, childList: true, characterData: true,
                                        attributes: true, attributeFilter: ['src', 'data-frame']});
  if (document.documentElement) watch(); else document.addEventListener('DOMContentLoaded', watch);
})()"""


@pytest.fixture(scope="module")
def chromium():
    return require_browser()


@pytest.fixture(scope="module")
def artifacts(tmp_path_factory) -> Path:
    chosen = os.environ.get("BIPEDLAB_BROWSER_ARTIFACTS")
    path = Path(chosen) if chosen else tmp_path_factory.mktemp("browser-artifacts")
    path.mkdir(parents=True, exist_ok=True)
    return path


@pytest.fixture(scope="module")
def lab(chromium, tmp_path_factory):
    before = _tree_digest(NOTEBOOKS)
    server = Lab(tmp_path_factory.mktemp("jupyterlab"))
    try:
        yield server
    finally:
        server.stop()
    assert server.process.returncode is not None
    # the repository's notebooks were never touched (the server only saw the copy)
    assert _tree_digest(NOTEBOOKS) == before


@pytest.fixture(scope="module")
def browser(chromium, tmp_path_factory):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        context = playwright.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")),  # a fresh --user-data-dir
            executable_path=chromium, headless=True, args=CHROMIUM_FLAGS,
            viewport={"width": 1400, "height": 1000}, device_scale_factor=1,
        )
        context.set_default_timeout(60_000)
        context.add_init_script(LATENCY_PROBE_JS)
        try:
            yield context
        finally:
            context.close()


# --- reading JupyterLab's state (window.jupyterapp, exposed by --LabApp.expose_app_in_browser) -------------

NOTEBOOK_STATE_JS = """() => {
  const panel = window.jupyterapp && window.jupyterapp.shell.currentWidget;
  if (!panel || !panel.content || !panel.content.model || !panel.sessionContext) return null;
  const kernel = panel.sessionContext.session && panel.sessionContext.session.kernel;
  const cells = panel.content.model.cells;
  let code = 0, done = 0, errors = [];
  for (let i = 0; i < cells.length; i++) {
    const cell = cells.get(i);
    if (cell.type !== 'code') continue;
    code += 1;
    if (cell.executionCount !== null && cell.executionCount !== undefined) done += 1;
    for (let k = 0; k < cell.outputs.length; k++) {
      const out = cell.outputs.get(k).toJSON();
      if (out.output_type === 'error') errors.push(`cell ${i}: ${out.ename}: ${out.evalue}`);
    }
  }
  const running = document.querySelectorAll('.jp-NotebookPanel:not(.lm-mod-hidden) .jp-InputPrompt');
  const busyPrompts = Array.from(running).filter(p => p.textContent.includes('*')).length;
  return {kernel: kernel ? kernel.status : 'none', code, done, errors, busyPrompts};
}"""

FIGURE_BYTES_JS = """async (cell) => {
  const out = [];  // the pictures shown: a panel's PNG is hidden once its canvas view has taken over
  for (const img of Array.from(cell.querySelectorAll('.jp-OutputArea img')).filter(i => i.offsetParent)) {
    const response = await fetch(img.src);
    const bytes = new Uint8Array(await response.arrayBuffer());
    let s = '';
    for (let i = 0; i < bytes.length; i += 8192) s += String.fromCharCode.apply(null, bytes.subarray(i, i + 8192));
    out.push(btoa(s));
  }
  for (const canvas of Array.from(cell.querySelectorAll('.jp-OutputArea canvas')).filter(c => c.offsetParent)) out.push(canvas.toDataURL('image/png').split(',')[1]);
  return out;
}"""


def _state(page):
    return page.evaluate(NOTEBOOK_STATE_JS)


def _wait(page, predicate, timeout: float, what: str, poll: float = 0.5):
    deadline = time.monotonic() + timeout
    last = None
    while time.monotonic() < deadline:
        last = predicate()
        if last:
            return last
        page.wait_for_timeout(poll * 1000)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what} (last: {last!r})")


def _wait_kernel_idle(page, timeout: float = 120.0, poll: float = 0.5):
    def idle():
        s = _state(page)
        return s if s and s["kernel"] == "idle" and s["busyPrompts"] == 0 else None
    return _wait(page, idle, timeout, "an idle kernel", poll=poll)


def open_notebook(page, lab: Lab, name: str):
    # a workspace of its own (reset): otherwise the tabs of earlier tests are restored beside it, and their
    # hidden cells and sliders match the locators
    page.goto(f"{lab.url}/lab/workspaces/{Path(name).stem}/tree/{name}?reset")
    page.locator(".jp-NotebookPanel .jp-Cell").first.wait_for(state="visible", timeout=120_000)
    _wait_kernel_idle(page, timeout=120.0)


SETUP_AND_PANEL_JS = """(marker) => {
  // the code cells up to the first that imports bipedlab (the hosted-runtime cell, then the imports), and the
  // first code cell whose source contains the marker (the panel)
  const cells = window.jupyterapp.shell.currentWidget.content.model.cells;
  const setup = [];
  let imported = false, panel = null;
  for (let i = 0; i < cells.length; i++) {
    const cell = cells.get(i);
    if (cell.type !== 'code') continue;
    const source = cell.sharedModel.getSource();
    if (!imported) { setup.push(i); imported = /^(from|import) bipedlab/m.test(source); }
    if (panel === null && source.includes(marker)) panel = i;
  }
  return [setup, panel];
}"""
CELL_DONE_JS = """(i) => {
  const cell = window.jupyterapp.shell.currentWidget.content.model.cells.get(i);
  return cell.executionCount !== null && cell.executionCount !== undefined;
}"""


def run_cell(page, index: int) -> None:
    """Click the cell's prompt (select it, command mode) and press Shift+Enter, as a student runs one cell;
    wait until it has run."""
    cell = page.locator(".jp-NotebookPanel:not(.lm-mod-hidden) .jp-Cell").nth(index)
    cell.scroll_into_view_if_needed(timeout=20_000)
    cell.locator(".jp-InputPrompt").first.click(timeout=20_000)
    page.keyboard.press("Escape")
    page.keyboard.press("Shift+Enter")

    def finished():
        s = _state(page)
        if s and s["errors"]:
            raise AssertionError("a cell raised: " + "; ".join(s["errors"]))
        done = page.evaluate(CELL_DONE_JS, index)
        return s if done and s["kernel"] == "idle" and s["busyPrompts"] == 0 else None

    _wait(page, finished, RUN_CELLS_TIMEOUT, f"cell {index} to run")


def run_panel_cells(page, marker: str) -> dict:
    """Run the notebook's first code cells up to its imports and then the cell whose source contains
    ``marker`` (the panel), each with Shift+Enter: how a student jumps to a panel. Every notebook is also
    executed top to bottom by conftest.py, so running all of it here again would only cost time."""
    setup, panel = page.evaluate(SETUP_AND_PANEL_JS, marker)
    assert panel is not None, f"no code cell contains {marker!r}"
    assert len(setup) <= 3, f"no bipedlab import among the first code cells: {setup}"
    for index in setup:
        run_cell(page, index)
    run_cell(page, panel)
    return _state(page)


def slider(page, label: str):
    """The ipywidgets slider whose description starts with ``label`` (waits for the widget to render)."""
    row = page.locator(".widget-slider").filter(
        has=page.locator(".widget-label", has_text=re.compile("^" + re.escape(label)))
    )
    _wait(page, lambda: row.count() >= 1, 60.0, f"a slider labelled {label!r} to render")
    assert row.count() == 1, f"expected one slider labelled {label!r}, found {row.count()}"
    return row.first


def figure_bytes(cell) -> list[bytes]:
    for attempt in range(5):  # an image replaced mid-read revokes its blob URL: read again
        try:
            return [base64.b64decode(b) for b in cell.evaluate(FIGURE_BYTES_JS)]
        except Exception:  # noqa: BLE001 - playwright's evaluation error; retried
            if attempt == 4:
                raise
            time.sleep(0.5)
    return []


PICTURES_JS = """Array.from(cell.querySelectorAll('.jp-OutputArea img, .jp-OutputArea canvas.bipedlab-canvas'))
    .map(p => p.tagName === 'IMG' ? p.src : 'frame ' + p.dataset.frame).join(' ')"""
PANEL_SIGNATURE_JS = """(cell) => [
  """ + PICTURES_JS + """,
  Array.from(cell.querySelectorAll('.widget-html, .bipedlab-readout')).map(h => h.innerText).join(' '),
]"""
UPDATED_JS = """([cell, old]) => {
  const imgs = """ + PICTURES_JS + """;
  const text = Array.from(cell.querySelectorAll('.widget-html, .bipedlab-readout')).map(h => h.innerText).join(' ');
  return (imgs === '' || imgs !== old[0]) && text !== old[1];
}"""


READOUT_CLIPPED_JS = """() => Array.from(document.querySelectorAll('.bipedlab-readout')).filter(r => r.offsetParent)
  .map(r => r.scrollHeight - r.clientHeight)"""
VIEW_JS = """(cell) => {
  // "canvas" once a panel's canvas view has drawn and is shown, "png" for a panel without one (its PNG is the
  // picture), null while the canvas view has not taken over yet
  const canvas = cell.querySelector('.jp-OutputArea canvas.bipedlab-canvas');
  if (!canvas) return 'png';
  return canvas.offsetParent && canvas.dataset.frame ? 'canvas' : null;
}"""


LAYOUT_JS = """(cell) => ({
  readouts: Array.from(cell.querySelectorAll('.widget-readout')).filter(r => r.offsetParent)
    .map(r => [r.innerText, r.scrollWidth, r.clientWidth]),
  texts: Array.from(cell.querySelectorAll('.widget-html pre, .bipedlab-readout pre')).map(p => [p.scrollWidth, p.clientWidth]),
  images: Array.from(cell.querySelectorAll('.jp-OutputArea img')).filter(i => i.offsetParent)
    .map(i => [i.naturalWidth, i.clientWidth]).concat(Array.from(cell.querySelectorAll('.jp-OutputArea canvas'))
    .filter(c => c.offsetParent).map(c => [c.width, c.clientWidth])),
})"""


def check_layout(cell) -> dict:
    """What a student reads: every slider read-out shows its whole value (no "100.(" cut off), the text
    read-outs fit the cell without scrolling sideways, and no figure is stretched beyond its pixels (soft
    text). Returns the measurements."""
    layout = cell.evaluate(LAYOUT_JS)
    cut = [text for text, scroll, client in layout["readouts"] if scroll > client]
    assert not cut, f"slider read-outs cut off: {cut}"
    assert all(scroll <= client for scroll, client in layout["texts"]), f"a text read-out overflows: {layout}"
    # 2 % of slack: the pose panel of 01 shows its 336-px figure in a 340-px box
    stretched = [(natural, shown) for natural, shown in layout["images"] if shown > 1.02 * natural]
    assert not stretched, f"figures stretched beyond their pixels (natural, shown): {stretched}"
    return layout


@dataclass(frozen=True)
class KeyPressTiming:
    """One key press on a panel's slider [s]: ``in_page`` from the keydown event to the first rendered frame
    showing the new picture, decoded, with the new read-out (the page's own clock); ``from_python`` the same
    press timed around playwright's calls (its round trips to the browser included); ``kernel`` the update
    time the read-out states (None when it states none)."""

    in_page: float
    from_python: float
    kernel: float | None
    parts: dict[str, float] | None = None  # where the press went (press_and_time_update), None if unknown


def press_and_time_update(page, cell, handle, key: str) -> KeyPressTiming:
    """Press ``key`` on the focused slider handle once the kernel is idle (an isolated press, as a student's
    at a human pace), and time it until the panel shows a new picture and a new read-out. Measured and
    reported, never asserted."""
    element = cell.element_handle()
    _wait_kernel_idle(page, timeout=UPDATE_TIMEOUT, poll=0.05)
    element.evaluate("(cell) => cell.setAttribute('data-latency-probe', '')")
    old = page.evaluate(PANEL_SIGNATURE_JS, element)
    page.evaluate("() => window.__bipedlabLatency.reset()")
    start = time.perf_counter()
    handle.press(key)
    finished = page.evaluate("(ms) => window.__bipedlabLatency.whenDone(ms)", UPDATE_TIMEOUT * 1000)
    from_python = time.perf_counter() - start
    assert finished, f"no new picture and read-out within {UPDATE_TIMEOUT:.0f} s of pressing {key}"
    assert page.evaluate(UPDATED_JS, [element, old]), "the probe saw a change, but the panel shows the old picture"
    probe = page.evaluate("() => window.__bipedlabLatency")
    in_page = (max(probe["painted"][0], probe["readout"][0]) - probe["keydown"][0]) / 1000
    kernel = re.search(r"update took\s+(\d+(?:\.\d+)?)\s*ms", page.evaluate(PANEL_SIGNATURE_JS, element)[1])
    kernel = float(kernel.group(1)) / 1000 if kernel else None
    return KeyPressTiming(in_page, from_python, kernel, press_parts(probe, kernel))


PART_NAMES = ("key to WebSocket", "to the picture's message, less the kernel's update", "the kernel's update",
              "the picture's message to its frame drawn", "to the frame on screen")
AFTER_DRAWN = "(the read-out's change after the picture drawn)"
FRAME_BEGAN = "(the next frame began after the picture drawn)"


def press_parts(probe: dict, kernel: float | None) -> dict[str, float] | None:
    """Where one key press went, on the page's clock [s]: key -> the first WebSocket message out, -> the
    largest message in before the picture was drawn (the picture's: PNG or canvas scene) less the kernel's
    update (the read-out's figure), the update itself, -> the picture drawn (decoded, or the canvas view's
    frame drawn), -> that frame rendered on screen."""
    key = probe["keydown"][0]
    sent = [t for t, _ in probe["sent"] if t >= key]
    if not sent or kernel is None or not probe["pictures"]:
        return None
    drawn = probe["pictures"][0]
    incoming = [(n, t) for t, n in probe["received"] if sent[0] <= t <= drawn]
    if not incoming:
        return None
    _, message = max(incoming)
    times = (sent[0] - key, message - sent[0] - 1000 * kernel, 1000 * kernel, drawn - message, probe["painted"][0] - drawn)
    parts = {name: value / 1000 for name, value in zip(PART_NAMES, times)}
    if probe["readout"]:
        parts[AFTER_DRAWN] = (probe["readout"][0] - drawn) / 1000
    if probe["frames"]:
        parts[FRAME_BEGAN] = (probe["frames"][0] - drawn) / 1000
    return parts


def median_p90(values) -> tuple[float, float]:
    """Median and 90th percentile (linear interpolation between order statistics) of ``values``."""
    import numpy as np

    return float(np.median(values)), float(np.percentile(values, 90))


def latency_line(name: str, values) -> str:
    median, p90 = median_p90(values)
    return f"{name} median {1000 * median:.0f} ms, p90 {1000 * p90:.0f} ms ({', '.join(f'{1000 * v:.0f}' for v in values)})"


@dataclass(frozen=True)
class Drag:
    """A handle dragged with the mouse: how many new pictures arrived while the button was down, and after
    it was released (at most the one update under way and the newest position: no backlog)."""

    pictures_while_dragging: int
    pictures_after_release: int
    moves: int


def drag_handle(page, cell, handle, dx: float, moves: int = 15, pause_ms: int = 40) -> Drag:
    """Drag ``handle`` by ``dx`` px in ``moves`` mouse moves ``pause_ms`` apart, as a hand would, then wait
    until the kernel has answered everything."""
    element = cell.element_handle()
    _wait_kernel_idle(page, timeout=UPDATE_TIMEOUT, poll=0.05)
    element.evaluate("(cell) => cell.setAttribute('data-latency-probe', '')")
    box = handle.bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.evaluate("() => window.__bipedlabLatency.reset()")
    page.mouse.move(x, y)
    page.mouse.down()
    for i in range(1, moves + 1):
        page.mouse.move(x + dx * i / moves, y)
        page.wait_for_timeout(pause_ms)
    page.mouse.up()
    page.wait_for_timeout(300)
    _wait_kernel_idle(page, timeout=UPDATE_TIMEOUT, poll=0.05)
    probe = page.evaluate("() => window.__bipedlabLatency")
    released = probe["pointerup"][-1]
    return Drag(sum(t < released for t in probe["pictures"]), sum(t >= released for t in probe["pictures"]), moves)


def readout_text(cell) -> str:
    """The panel's text read-out (the HTML widgets), without the latency line that changes every update."""
    text = "\n".join(cell.locator(".widget-html, .bipedlab-readout").all_inner_texts())
    return re.sub(r"[^\n]*\btook\b[^\n]*|\d+(\.\d+)?\s*ms\b", "", text).strip()


def _number(readout: str) -> float:
    return float(re.search(r"[-+]?\d+(\.\d*)?(e[-+]?\d+)?", readout.replace("\u2212", "-")).group(0))


def changed_pixels(a: bytes, b: bytes) -> float:
    """Fraction of pixels that differ between two PNGs of the same size (1.0 when the sizes differ)."""
    from PIL import Image, ImageChops

    ia, ib = (Image.open(io.BytesIO(x)).convert("RGB") for x in (a, b))
    if ia.size != ib.size:
        return 1.0
    diff = ImageChops.difference(ia, ib).convert("L").point(lambda v: 255 if v > 0 else 0)
    return diff.histogram()[255] / (ia.size[0] * ia.size[1])


@contextlib.contextmanager
def evidence(page, artifacts: Path, name: str, lab: Lab):
    """Keep a full-page screenshot and the server log when the block fails."""
    try:
        yield
    except Exception as error:
        shot = artifacts / f"{name}-failure.png"
        with contextlib.suppress(Exception):
            page.screenshot(path=str(shot), full_page=True)
        with contextlib.suppress(Exception):
            (artifacts / f"{name}-jupyterlab.log").write_text(lab.log())
        raise AssertionError(f"{error}\n(screenshot and server log in {artifacts})") from error


def move_slider_and_check(page, lab, artifacts, *, notebook: str, panel_cell: str, label: str, keys: list[str],
                          min_changed_pixels: float, file_browser: bool = False, drag_px: float | None = None):
    """Open ``notebook``, run its imports and its panel (the code cell containing ``panel_cell``), press ``keys`` on the slider ``label`` and check that the panel followed, with the
    layout checks of :func:`check_layout` before and after; ``file_browser``: with JupyterLab's file browser
    open beside the notebook (the narrowest usual layout); ``drag_px``: then drag the handle that far with the
    mouse (:func:`drag_handle`)."""
    page_name = Path(notebook).stem
    with evidence(page, artifacts, page_name, lab):
        open_notebook(page, lab, notebook)
        if file_browser and not page.locator(".jp-FileBrowser").is_visible():
            page.locator("[data-id='filebrowser']").first.click()
        assert page.locator(".jp-FileBrowser").is_visible() or not file_browser
        state = run_panel_cells(page, panel_cell)
        assert state["errors"] == []
        handle_row = slider(page, label)
        cell = page.locator(".jp-Cell").filter(has=handle_row)
        assert cell.count() == 1
        handle_row.scroll_into_view_if_needed()
        value_before = handle_row.locator(".widget-readout").inner_text()
        _wait(page, lambda: readout_text(cell) and figure_bytes(cell), 60.0, "the panel's read-out and figure")
        view = _wait(page, lambda: cell.evaluate(VIEW_JS), 60.0, "the canvas view to take over from the PNG")
        text_before = readout_text(cell)
        figure_before = figure_bytes(cell)
        assert text_before, "the panel shows no read-out"
        assert figure_before and all(len(f) > 1000 for f in figure_before), "the panel shows no figure"
        cell.screenshot(path=str(artifacts / f"{page_name}-before.png"))
        check_layout(cell)

        handle = handle_row.locator(".noUi-handle").first
        handle.focus()
        timings = [press_and_time_update(page, cell, handle, key) for key in keys]  # one key at a time
        _wait(page, lambda: handle_row.locator(".widget-readout").inner_text() != value_before, 30.0,
              "the slider's value to move")
        value_after = handle_row.locator(".widget-readout").inner_text()

        def updated():
            figure = figure_bytes(cell)
            if readout_text(cell) != text_before and figure and figure != figure_before:
                s = _state(page)
                return figure if s["kernel"] == "idle" and s["busyPrompts"] == 0 else None
            return None

        _wait(page, updated, UPDATE_TIMEOUT, f"the read-out and figure to follow {label} {value_before} -> {value_after}")
        page.wait_for_timeout(500)
        _wait_kernel_idle(page, timeout=UPDATE_TIMEOUT)  # every queued update answered: the final picture
        text_after, figure_after = readout_text(cell), figure_bytes(cell)
        cell.screenshot(path=str(artifacts / f"{page_name}-after.png"))
        for i, (a, b) in enumerate(zip(figure_before, figure_after)):
            (artifacts / f"{page_name}-figure{i}-before.png").write_bytes(a)
            (artifacts / f"{page_name}-figure{i}-after.png").write_bytes(b)

        assert text_after != text_before
        check_layout(cell)
        assert len(figure_after) == len(figure_before)
        fraction = max(changed_pixels(a, b) for a, b in zip(figure_before, figure_after))
        assert fraction >= min_changed_pixels, f"only {fraction:.2%} of the figure's pixels changed"
        drag = drag_handle(page, cell, handle, drag_px) if drag_px is not None else None
        lab.shutdown_kernels()
        in_page = [t.in_page for t in timings]
        from_python = [t.from_python for t in timings]
        kernel_side = [t.kernel for t in timings]
        report = {"notebook": notebook, "slider": label, "view": view, "keys": keys, "load_average": os.getloadavg(),
                  "in_page_s": in_page, "from_python_s": from_python, "kernel_update_s": kernel_side,
                  "parts_s": [t.parts for t in timings],
                  "in_page_median_p90_s": median_p90(in_page),
                  "from_python_median_p90_s": median_p90(from_python), "changed_pixels": fraction,
                  "drag": None if drag is None else vars(drag)}
        (artifacts / f"{page_name}-latency.json").write_text(json.dumps(report, indent=1))
        lines = [latency_line("key press -> new picture and read-out, in the page:", in_page),
                 latency_line("the same timed from Python (playwright's round trips included):", from_python)]
        if None not in kernel_side:
            lines.append(latency_line("kernel side (the read-out's update time):", kernel_side))
        parts = [t.parts for t in timings if t.parts is not None]
        if parts:
            lines.append(f"where a press goes (medians of {len(parts)}): " + ", ".join(
                f"{name} {1000 * median_p90([p[name] for p in parts])[0]:.0f} ms" for name in PART_NAMES
                if all(name in p for p in parts)) + "".join(
                f" {extra[:-1]}: {1000 * median_p90([p[extra] for p in parts])[0]:.0f} ms)"
                for extra in (AFTER_DRAWN, FRAME_BEGAN) if all(extra in p for p in parts)))
        if drag is not None:
            lines.append(f"a drag of {drag_px:g} px in {drag.moves} moves: {drag.pictures_while_dragging} new pictures "
                         f"while the button was down, {drag.pictures_after_release} after its release")
        report = (f"{notebook} ({view} view): {label} {value_before} -> {value_after} in {len(keys)} key presses, load average "
                  f"{os.getloadavg()[0]:.2f}\n  " + "\n  ".join(lines))
        print("\n" + report)
        support.PANEL_REPORTS.append(report)
        return {"value": (value_before, value_after), "text": (text_before, text_after), "changed": fraction,
                "drag": drag}


def test_gain_panel_of_05_follows_a_gain_slider(lab, browser, artifacts):
    page = browser.new_page()
    try:
        result = move_slider_and_check(
            page, lab, artifacts, notebook="05_virtual_constraints.ipynb", panel_cell="gain_panel(", label="kP2",
            keys=["PageUp"] * 4 + ["ArrowUp", "ArrowDown"] * 4, min_changed_pixels=0.002,  # 12 presses: a p90
            drag_px=60.0,
        )
        # the canvas view's read-out is a box of fixed height (a layout boundary): its content fits it, in this
        # lab and in a narrower one (the box is measured again when its width changes)
        page.set_viewport_size({"width": 520, "height": 1000})
        page.wait_for_timeout(500)
        clipped = page.evaluate(READOUT_CLIPPED_JS)
        assert clipped and max(clipped) <= 1, f"the read-out's box is {max(clipped)} px shorter than its content"
    finally:
        page.close()
    before, after = (_number(v) for v in result["value"])
    assert after > before  # PageUp moves the handle up: kP2 grew
    drag = result["drag"]
    assert drag.pictures_while_dragging >= 1  # continuous_update: the picture follows the hand
    # ipywidgets keeps one value in flight and only the newest waiting: no backlog of stale frames
    assert drag.pictures_after_release <= 2


def test_vmc_panel_of_06_fits_a_1280_px_lab_and_says_when_a_push_never_happened(lab, browser, artifacts):
    page = browser.new_page()
    page.set_viewport_size({"width": 1280, "height": 900})  # a laptop, with the file browser open
    try:
        result = move_slider_and_check(
            page, lab, artifacts, notebook="06_vmc_oscillators.ipynb", panel_cell="vmc_panel()", label="b_h",
            keys=["PageUp"] + ["ArrowDown", "ArrowUp"] * 5, min_changed_pixels=0.002, file_browser=True,
        )
    finally:
        page.close()
    before, after = (_number(v) for v in result["value"])
    assert after == pytest.approx(before + 0.5)  # PageUp is five fine steps (the gait is fragile in b_h), the
    # arrow keys one step down and up again


def test_pose_panel_of_01_follows_the_stance_angle_slider(lab, browser, artifacts):
    page = browser.new_page()
    try:
        result = move_slider_and_check(
            page, lab, artifacts, notebook="01_kinematics.ipynb", panel_cell="pose_panel()", label="q1",
            keys=["PageDown"] * 3, min_changed_pixels=0.002,
        )
    finally:
        page.close()
    before, after = (_number(v) for v in result["value"])
    assert after < before  # PageDown steps the handle down: q1 decreased
    # the hip row of the read-out moved with q1 (the stance leg carries the hip)
    hip_before, hip_after = (re.search(r"hip \(x, z\)\s*\(([^)]*)\)", t).group(1) for t in result["text"])
    assert hip_before != hip_after


def test_robot_gallery_of_07_shows_the_run_the_target_slider_picks(lab, browser, artifacts):
    """Notebook 07's gallery of the robot's precomputed runs (the section on the robot across speeds): run as a
    student jumps to it (the imports, then its cell), the target slider moved one step down shows another run,
    its picture and read-out."""
    page = browser.new_page()
    try:
        with evidence(page, artifacts, "07_robot_gallery", lab):
            open_notebook(page, lab, "07_continuous_nmpc.ipynb")
            state = run_panel_cells(page, "gallery_panel(robot_sweep)")
            assert state["errors"] == []
            handle_row = slider(page, "v_target")
            cell = page.locator(".jp-Cell").filter(has=handle_row)
            assert cell.count() == 1
            handle_row.scroll_into_view_if_needed()
            value_before = handle_row.locator(".widget-readout").inner_text()
            _wait(page, lambda: readout_text(cell) and figure_bytes(cell), 60.0, "the gallery's read-out and figure")
            text_before, figure_before = readout_text(cell), figure_bytes(cell)
            assert figure_before and all(len(f) > 1000 for f in figure_before), "the gallery shows no figure"
            check_layout(cell)
            handle = handle_row.locator(".noUi-handle").first
            handle.focus()
            page.keyboard.press("ArrowDown")
            _wait(page, lambda: handle_row.locator(".widget-readout").inner_text() != value_before, 30.0,
                  "the target slider's value to move")
            value_after = handle_row.locator(".widget-readout").inner_text()

            def shown():
                figure = figure_bytes(cell)
                return figure if readout_text(cell) != text_before and figure and figure != figure_before else None

            _wait(page, shown, UPDATE_TIMEOUT, f"the gallery to show the run of {value_after} (was {value_before})")
            cell.screenshot(path=str(artifacts / "07_robot_gallery-after.png"))
            check_layout(cell)
            lab.shutdown_kernels()
    finally:
        page.close()
    assert _number(value_after) < _number(value_before)   # one step down: a slower target


# --- what needs no browser ----------------------------------------------------------------------------------

def test_the_lab_renders_a_notebook_as_jupyterlabs_default_does():
    from jupyterlab.commands import get_app_dir

    schema = Path(get_app_dir()) / "schemas" / "@jupyterlab" / "notebook-extension" / "tracker.json"
    assert json.loads(schema.read_text())["properties"]["windowingMode"]["default"] == STUDENT_WINDOWING


@pytest.mark.parametrize("ci, outcome", [("", pytest.skip.Exception), ("true", pytest.fail.Exception)])
def test_a_missing_browser_skips_locally_and_fails_in_ci(monkeypatch, ci, outcome):
    monkeypatch.setenv("CI", ci)
    monkeypatch.setattr(support, "chromium_path", lambda: None)
    with pytest.raises(outcome, match="chromium"):
        require_browser()


def test_drop_panel_of_07_follows_the_stiffness_slider(lab, browser, artifacts):
    page = browser.new_page()
    try:
        result = move_slider_and_check(
            page, lab, artifacts, notebook="07_continuous_nmpc.ipynb", panel_cell="drop_panel(", label="k [N/m]",
            keys=["PageUp", "PageUp", "PageUp"], min_changed_pixels=0.0005,
        )
    finally:
        page.close()
    before, after = (_number(v.split("k = ")[1]) for v in result["text"])
    assert after > before  # PageUp moves the handle up: the stiffness in the read-out grew
