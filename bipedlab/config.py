"""Run-time switches read from the environment, and where the on-disk caches live.

``BIPEDLAB_FAST=1`` selects the *fast path* used by CI: notebooks and optimisers run the same code with
smaller budgets (fewer optimiser evaluations, fewer sweep points). Students get the full runs by default.
:func:`cache_root` is where the on-disk caches live (compiled NMPCs, serialised CasADi model functions,
generated model code); :func:`cache_dir` is the one rule by which each cache picks its directory (or is
switched off) and :func:`write_atomically` the one way an entry is written, so no reader ever sees half a file.
:func:`default_workers` is how many cores the parallel paths (batches, optimisers, grading) use by default.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Callable

FAST_ENV_VAR = "BIPEDLAB_FAST"
PANEL_VIEW_ENV_VAR = "BIPEDLAB_PANEL_VIEW"
"""How the live panels of 05 and 06 show their figure: ``canvas`` (drawn in the front end), ``png``, or unset
(:func:`panel_view` chooses)."""
CASADI_CACHE_ENV_VAR = "BIPEDLAB_CASADI_CACHE"
"""Directory of the compiled NLPs and the serialised CasADi model functions (``off``: no disk cache)."""


def fast_mode() -> bool:
    """True when the ``BIPEDLAB_FAST`` environment variable is set to a true value (1, true, yes, on)."""
    return os.environ.get(FAST_ENV_VAR, "").strip().lower() in {"1", "true", "yes", "on"}


def panel_view() -> str:
    """How a live panel shows its figure: "canvas" (the moving parts drawn in the front end,
    :mod:`bipedlab.widgets.canvas_view`) or "png" (an ``Image`` of the Agg picture). ``BIPEDLAB_PANEL_VIEW``
    chooses; unset, it is "png" where nothing will look at the panel live (``MPLBACKEND=Agg``: headless
    runs and tests) and "canvas" otherwise (a kernel sets MPLBACKEND to its inline backend). The course
    site's build sets "png": the site shows the panels' static figures."""
    chosen = os.environ.get(PANEL_VIEW_ENV_VAR, "").strip().lower()
    if chosen in {"canvas", "png"}:
        return chosen
    if chosen:
        raise ValueError(f"{PANEL_VIEW_ENV_VAR} must be 'canvas', 'png' or unset, got {chosen!r}")
    return "png" if os.environ.get("MPLBACKEND", "").strip().lower() == "agg" else "canvas"


def budget(full: int, fast: int) -> int:
    """``full`` normally, ``fast`` when :func:`fast_mode` is on (same code path, smaller number)."""
    return fast if fast_mode() else full


def cache_root() -> Path:
    """``$XDG_CACHE_HOME/bipedlab``, else ``~/.cache/bipedlab``: the root of bipedlab's on-disk caches (never
    inside the package, which may be read-only)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "bipedlab"


def cache_dir(env_var: str, name: str) -> Path | None:
    """The directory of one cache: ``$<env_var>`` if set, else ``<cache root>/<name>``; None when ``$<env_var>``
    is ``off`` (the cache is switched off: everything is built in the process)."""
    chosen = os.environ.get(env_var, "").strip()
    if chosen.lower() == "off":
        return None
    return Path(chosen).expanduser() if chosen else cache_root() / name


def write_atomically(path: Path, write: Callable[[Path], None]) -> None:
    """Create ``path`` by ``write(temporary path)`` in the same directory, then rename it into place: a reader
    sees the old entry, no entry or the whole new one, never a half-written file, and two processes writing
    the same key write the same content. Raises OSError when the directory cannot be written."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=path.suffix)
    os.close(handle)
    try:
        write(Path(temporary))
        os.replace(temporary, path)
    except BaseException:
        try:
            os.unlink(temporary)
        except OSError:
            pass
        raise


def default_workers() -> int:
    """The number of cores this process may run on (its CPU affinity, so a container's limit counts)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)
