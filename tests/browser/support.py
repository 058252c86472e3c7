"""What the browser tests share: is this CI, where is Debian's chromium, and the skip / fail rule."""
from __future__ import annotations

import os
import shutil

import pytest

CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]


def in_ci() -> bool:
    """True when ``CI`` is set to a true value (there a missing browser is an error, not a skip)."""
    return os.environ.get("CI", "").strip().lower() in {"true", "1", "yes"}


def chromium_path() -> str | None:
    for candidate in (os.environ.get("BIPEDLAB_CHROMIUM"), shutil.which("chromium"), "/usr/bin/chromium"):
        if candidate and os.path.isfile(candidate) and os.access(candidate, os.X_OK):
            return candidate
    return None


def require_browser() -> str:
    """The chromium binary; skip (locally) or fail (in CI) with the reason when something is missing."""
    missing = []
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        missing.append("playwright (python -m pip install -r environment.txt)")
    chromium = chromium_path()
    if chromium is None:
        missing.append("Debian's chromium at /usr/bin/chromium (apt-get install -y chromium)")
    if missing:
        reason = "browser test needs " + " and ".join(missing)
        if in_ci():
            pytest.fail(reason + " -- CI=true, so this is an error (.ci/run installs both)")
        pytest.skip(reason)
    return chromium


PANEL_REPORTS: list[str] = []
"""What each panel test measured (latencies, drag counts), one block per panel: conftest.py prints them in
pytest's terminal summary, so CI's log shows the figures even when every test passes."""
