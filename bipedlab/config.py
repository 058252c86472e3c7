"""Run-time switches read from the environment.

``BIPEDLAB_FAST=1`` selects the *fast path* used by CI: notebooks and optimisers run the same code with
smaller budgets (fewer optimiser evaluations, fewer sweep points). Students get the full runs by default.
:func:`cache_root` is where the on-disk caches live (compiled NMPCs, generated model code);
:func:`default_workers` how many cores the parallel paths (batches, optimisers, grading) use by default.
"""
from __future__ import annotations

import os
from pathlib import Path

FAST_ENV_VAR = "BIPEDLAB_FAST"


def fast_mode() -> bool:
    """True when the ``BIPEDLAB_FAST`` environment variable is set to a true value (1, true, yes, on)."""
    return os.environ.get(FAST_ENV_VAR, "").strip().lower() in {"1", "true", "yes", "on"}


def budget(full: int, fast: int) -> int:
    """``full`` normally, ``fast`` when :func:`fast_mode` is on (same code path, smaller number)."""
    return fast if fast_mode() else full


def cache_root() -> Path:
    """``$XDG_CACHE_HOME/bipedlab``, else ``~/.cache/bipedlab``: the root of bipedlab's on-disk caches (never
    inside the package, which may be read-only)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "bipedlab"


def default_workers() -> int:
    """The number of cores this process may run on (its CPU affinity, so a container's limit counts)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)
