"""sympy -> numeric functions, with the code sympy generates kept on disk between processes.

Deriving the continuous model with sympy and lambdifying it (report eq. 30-49, :mod:`bipedlab.continuous`)
costs 10-20 s of CPU, and every process that touches the model paid it: a notebook kernel, a test run, each
worker of a study. :func:`cached_lambdify` keeps the Python source that ``sympy.lambdify`` generates in a
cache directory under a key made of the function's name, the modules it is evaluated with, the sympy
version and a hash of the sources that derive it. A later process with the same key executes that text in
the namespace lambdify itself would use, and derives nothing. The text is the one lambdify generated, so a
cached function is the lambdified function; any edit of a deriving source changes the key, and the
expression is derived afresh (tests compare a fresh derivation with the cached one).

Cache directory: ``$BIPEDLAB_LAMBDIFY_CACHE`` if set, else ``<cache root>/lambdify``
(:func:`bipedlab.config.cache_root`: ``$XDG_CACHE_HOME/bipedlab``, else ``~/.cache/bipedlab``).
``BIPEDLAB_LAMBDIFY_CACHE=off`` derives every time. An unreadable or unwritable cache only costs the time.
"""
from __future__ import annotations

import hashlib
import inspect
from functools import cache
from pathlib import Path
from typing import Callable

from bipedlab import config

CACHE_ENV_VAR = "BIPEDLAB_LAMBDIFY_CACHE"


def cache_dir() -> Path | None:
    """The directory of the cached generated code (see the module docstring); None when switched off."""
    return config.cache_dir(CACHE_ENV_VAR, "lambdify")


@cache
def source_digest(package_dir: str) -> str:
    """sha256 of the ``*.py`` files of ``package_dir`` and of this module: what a cache key depends on."""
    digest = hashlib.sha256()
    for path in sorted(Path(package_dir).glob("*.py")) + [Path(__file__)]:
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


_NAMESPACES: dict[str, dict] = {}
"""The namespace of each modules spec, built once per process (a dozen functions share two specs)."""


def _namespace(spec: str, modules) -> dict:
    import sympy as sp

    # the globals lambdify builds for these modules (a trivial function: no derivation, but tens of ms)
    if spec not in _NAMESPACES:
        _NAMESPACES[spec] = dict(sp.lambdify((), 0, modules).__globals__)
    return dict(_NAMESPACES[spec])


def cached_lambdify(name: str, build: Callable[[], tuple], modules, *, derived_in: str, cse: bool = True):
    """``sympy.lambdify(args, expr, modules, cse=cse)`` for ``(args, expr) = build()``, cached on disk.

    ``name`` names the function uniquely among those derived in the package folder ``derived_in`` (a path,
    or a module's ``__file__`` for its folder; the folder's sources are part of the key). ``build`` is
    called only when the cache has no entry. ``modules`` is lambdify's argument; a dict in it enters the key
    by its names and the modules of its values. The cache is trusted as Python's own ``__pycache__`` is: it
    lives in the user's cache directory and is executed.
    """
    import sympy as sp

    directory = cache_dir()
    folder = Path(derived_in)
    folder = folder.parent if folder.is_file() else folder
    path = None
    if directory is not None:
        spec = repr([sorted((k, getattr(v, "__module__", type(v).__module__)) for k, v in m.items())
                     if isinstance(m, dict) else m for m in (modules if isinstance(modules, list) else [modules])])
        key = hashlib.sha256("\0".join((name, spec, str(cse), sp.__version__, source_digest(str(folder))))
                             .encode()).hexdigest()[:20]
        path = directory / f"{name}-{key}.py"
        try:
            text = path.read_text()
        except OSError:
            text = None
        if text is not None:
            namespace = _namespace(spec, modules)
            try:
                exec(compile(text, str(path), "exec"), namespace)
                return namespace["_lambdifygenerated"]
            except Exception:  # noqa: BLE001 - a damaged entry is rebuilt below
                pass
    args, expr = build()
    function = sp.lambdify(args, expr, modules, cse=cse)
    if path is not None:
        text = inspect.getsource(function)
        try:
            config.write_atomically(path, lambda temporary: temporary.write_text(text))
        except OSError:
            pass
    return function


def cached_number(name: str, inputs, compute: Callable[[], float], *, derived_in: str, versions: str = "") -> float:
    """``compute()``, a float that depends only on the numbers ``inputs``, the sources of the package folder
    ``derived_in`` and ``versions`` (the libraries it calls), kept on disk beside the generated code under a
    key made of them: for a number whose computation imports a slow module (the standing robot's foot depth,
    a root by scipy.optimize, whose import costs 0.5-1 s of a process). The entry is ``repr`` of the float,
    which reads back to the same float; an unreadable or unwritable entry only costs the computation."""
    directory = cache_dir()
    path = None
    if directory is not None:
        folder = Path(derived_in)
        folder = folder.parent if folder.is_file() else folder
        text = "\0".join((name, repr(tuple(float(v) for v in inputs)), versions, source_digest(str(folder))))
        path = directory / f"{name}-{hashlib.sha256(text.encode()).hexdigest()[:20]}.txt"
        try:
            return float(path.read_text())
        except (OSError, ValueError):
            pass
    value = float(compute())
    if path is not None:
        try:
            config.write_atomically(path, lambda temporary: temporary.write_text(repr(value)))
        except OSError:
            pass
    return value


__all__ = ["CACHE_ENV_VAR", "cache_dir", "cached_lambdify", "cached_number", "source_digest"]
