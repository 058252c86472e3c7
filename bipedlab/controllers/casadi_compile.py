"""Compiled CasADi NLPs, cached on disk: the C code generation is paid once per machine, not per solver.

:func:`compiled_nlpsol` takes an NLP solver built from CasADi expressions, generates C code for the
functions the solver calls (objective, constraints, their derivatives, the Hessian of the Lagrangian:
``Function.generate_dependencies``), compiles it with the system C compiler into a shared library and
returns a solver that loads that library. The library is kept in a cache directory under a name keyed by a
hash of the generated source, the CasADi version and the compiler flags, so a second solver with the same
NLP (same horizon, model and contact constants; the cost weights and references are NLP parameters) loads
it in milliseconds. A build holds a lock on its key (a second process waits for the library instead of
compiling it again) and writes to a temporary name that it renames into place, so no reader ever sees a
half-written file.

Cache directory: ``$BIPEDLAB_CASADI_CACHE`` if set, else ``$XDG_CACHE_HOME/bipedlab/casadi``, else
``~/.cache/bipedlab/casadi`` (never inside the package). With no C compiler (``$CC``, else ``gcc``/``cc``)
:func:`compiled_nlpsol` returns ``None`` after a warning and the caller falls back to CasADi's virtual
machine.
"""
from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import subprocess
import tempfile
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

from bipedlab.config import cache_root

CACHE_ENV_VAR = "BIPEDLAB_CASADI_CACHE"
COMPILE_FLAGS = ("-O1", "-fPIC", "-shared")
"""gcc flags: -O1 compiles the generated code about twice as fast as -O2 and runs as fast here."""


def cache_dir() -> Path:
    """The directory of the compiled NLPs (created on demand; see the module docstring)."""
    if os.environ.get(CACHE_ENV_VAR):
        return Path(os.environ[CACHE_ENV_VAR]).expanduser()
    return cache_root() / "casadi"


def c_compiler() -> str | None:
    """The C compiler to use (``$CC``, else gcc, else cc), or None when there is none."""
    for name in (os.environ.get("CC"), "gcc", "cc"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


@dataclass(frozen=True)
class CompileInfo:
    """How a compiled NLP was obtained: ``library`` path, ``cached`` (found on disk), ``seconds`` spent
    compiling (0 when cached), ``generate_seconds`` spent generating the C code."""

    library: Path
    cached: bool
    seconds: float
    generate_seconds: float


def compiled_nlpsol(name: str, solver: str, nlp_solver, options: dict, *, tag: str = "nlp"):
    """A copy of ``nlp_solver`` (an ``nlpsol`` Function) whose NLP functions run as compiled C.

    ``solver`` and ``options`` are the plugin name and options of the returned solver (the same as for
    ``nlp_solver``, without ``expand``/``jit``). Returns ``(solver, CompileInfo)``, or ``(None, None)``
    with a warning when no C compiler is available, the cache directory cannot be written or compiling fails.
    """
    compiler = c_compiler()
    if compiler is None:
        warnings.warn("no C compiler found (set CC or install gcc): the NMPC runs uncompiled, several times "
                      "slower", RuntimeWarning, stacklevel=3)
        return None, None
    directory = cache_dir()
    try:
        directory.mkdir(parents=True, exist_ok=True)
        return _compiled(name, solver, nlp_solver, options, tag, compiler, directory)
    except OSError as exc:  # e.g. a read-only cache directory
        warnings.warn(f"cannot use the cache directory {directory} ({exc}; set {CACHE_ENV_VAR}): the NMPC runs "
                      "uncompiled", RuntimeWarning, stacklevel=3)
        return None, None


def _compiled(name, solver, nlp_solver, options, tag, compiler, directory):
    import casadi as ca

    start = time.perf_counter()
    with tempfile.TemporaryDirectory(dir=directory, prefix=".gen-") as tmp:
        source = Path(tmp) / f"{tag}.c"
        cwd = os.getcwd()
        try:  # generate_dependencies writes into the working directory
            os.chdir(tmp)
            nlp_solver.generate_dependencies(source.name)
        finally:
            os.chdir(cwd)
        text = source.read_bytes()
        generate_seconds = time.perf_counter() - start
        key = hashlib.sha256(text + ca.__version__.encode() + " ".join(COMPILE_FLAGS).encode()).hexdigest()[:16]
        library = directory / f"{tag}_{key}.so"
        seconds = 0.0
        # one build per key at a time: a second process (a notebook kernel beside the tests) waits for the
        # first one's library instead of compiling the same code again
        with open(directory / f".{tag}_{key}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            cached = library.exists()
            if not cached:
                start = time.perf_counter()
                partial = Path(tmp) / f"{tag}_{key}.so"
                run = subprocess.run([compiler, *COMPILE_FLAGS, str(source), "-o", str(partial), "-lm"],
                                     capture_output=True, text=True)
                if run.returncode != 0:
                    warnings.warn(f"compiling the NMPC's NLP failed ({compiler}): {run.stderr[-500:]}; it runs "
                                  "uncompiled", RuntimeWarning, stacklevel=4)
                    return None, None
                os.replace(partial, library)  # atomic: readers never see a half-written library
                seconds = time.perf_counter() - start
    return ca.nlpsol(name, solver, str(library), options), CompileInfo(library, cached, seconds, generate_seconds)
