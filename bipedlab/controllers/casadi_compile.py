"""Compiled CasADi NLPs, cached on disk: the C code generation is paid once per machine, not per solver.

:func:`compiled_nlpsol` takes an NLP (CasADi expressions), generates C code for the functions a solver calls
(objective, constraints, their derivatives, the Hessian of the Lagrangian: ``Function.generate_dependencies``),
compiles it with the system C compiler into a shared library and returns a solver that loads that library.
The library is kept in a cache directory under a name keyed by a hash of the NLP itself (CasADi's
serialisation of the function z, p -> (f, g): the expressions, hence every constant baked into them), the
solver plugin, the CasADi version and the compiler flags. The key is computed without generating any code,
so a second solver with the same NLP (same horizon, model and contact constants; the cost weights and
references are NLP parameters) loads the library in milliseconds; the code is generated only when the key
misses. A build holds a lock on its key (a second process waits for the library instead of compiling it
again) and writes to a temporary name that it renames into place, so no reader ever sees a half-written file.

Cache directory: ``$BIPEDLAB_CASADI_CACHE`` if set, else ``$XDG_CACHE_HOME/bipedlab/casadi``, else
``~/.cache/bipedlab/casadi`` (never inside the package; :func:`bipedlab.config.cache_dir`); the serialised
model functions of :mod:`bipedlab.continuous.casadi_model` live there too. With no C compiler (``$CC``, else
``gcc``/``cc``), a cache switched ``off`` or one that cannot be written, :func:`compiled_nlpsol` returns
``None`` after a warning and the caller falls back to CasADi's virtual machine.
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

from bipedlab import config

CACHE_ENV_VAR = config.CASADI_CACHE_ENV_VAR
COMPILE_FLAGS = ("-O1", "-fPIC", "-shared")
"""gcc flags: -O1 compiles the generated code about twice as fast as -O2 and runs as fast here."""
OPTIMISED_COMPILE_FLAGS = ("-O3", "-march=native", "-fPIC", "-shared")
"""gcc flags of an NLP whose solves must be as fast as they can (``compiled_nlpsol(..., flags=...)``, the
NMPC's ``optimised_code``): -O3 and the instructions of this machine's CPU (vectorised), so the key of such a
library includes the CPU's identity (:func:`cpu_identity`: a cache restored on another machine, as CI's is,
builds its own instead of running instructions its CPU may lack). Replayed on the NLPs of the robot (WalkingNMPC's defaults) at
0.5 m/s (the same iterations): 0.89 of the CPU time of the -O1 library, its Hessian and Jacobian evaluations
0.72 (-O3 alone: 0.97 and 0.92); it compiles in about 105 s (2 cores, loaded; ``benchmarks/bench_rti.py --replay``)."""
NATIVE_FLAG = "-march=native"


def cpu_identity() -> str:
    """The CPU's model and instruction-set flags (the first processor of /proc/cpuinfo; the machine type where
    there is none): what code compiled with ``-march=native`` depends on."""
    import platform

    try:
        with open("/proc/cpuinfo") as info:
            lines = [line.strip() for line in info.read().split("\n\n")[0].splitlines()]
        fields = [line for line in lines if line.startswith(("model name", "flags", "Features", "CPU part"))]
        if fields:
            return "\n".join(fields)
    except OSError:
        pass
    return platform.machine() + platform.processor()


def cache_dir() -> Path | None:
    """The directory of the compiled NLPs (created on demand; see the module docstring); None when off."""
    return config.cache_dir(CACHE_ENV_VAR, "casadi")


def c_compiler() -> str | None:
    """The C compiler to use (``$CC``, else gcc, else cc), or None when there is none."""
    for name in (os.environ.get("CC"), "gcc", "cc"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


@dataclass(frozen=True)
class CompileInfo:
    """How a compiled NLP was obtained: ``library`` path, ``cached`` (found on disk), ``seconds`` spent
    compiling (0 when cached), ``generate_seconds`` spent generating the C code (0 when cached),
    ``key_seconds`` spent hashing the NLP."""

    library: Path
    cached: bool
    seconds: float
    generate_seconds: float
    key_seconds: float


def nlp_key(nlp: dict, solver: str, flags: tuple = COMPILE_FLAGS) -> str:
    """The cache key of an NLP ``{"x", "p", "f", "g"}`` for the plugin ``solver``: a hash of CasADi's
    serialisation of z, p -> (f, g), the plugin, the CasADi version and the compiler ``flags`` (with
    ``-march=native``, the CPU's identity too)."""
    import casadi as ca

    empty = type(nlp["x"])(0, 1)
    function = ca.Function("nlp", [nlp["x"], nlp.get("p", empty)], [nlp["f"], nlp.get("g", empty)])
    parts = [function.serialize(), solver, ca.__version__, " ".join(flags)]
    if NATIVE_FLAG in flags:  # the code depends on the CPU it was compiled for
        parts.append(cpu_identity())
    text = "\0".join(parts)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def compiled_nlpsol(name: str, solver: str, nlp: dict, options: dict, *, tag: str = "nlp",
                    flags: tuple = COMPILE_FLAGS):
    """A solver of ``nlp`` (a dict ``{"x", "p", "f", "g"}`` of CasADi expressions, as for ``nlpsol``) whose
    NLP functions run as compiled C.

    ``solver`` and ``options`` are the plugin name and options of the returned solver (without
    ``expand``/``jit``; the options are not part of the compiled code); ``flags`` the C compiler's
    (:data:`COMPILE_FLAGS`, or :data:`OPTIMISED_COMPILE_FLAGS`; part of the key). Returns ``(solver, CompileInfo)``,
    or ``(None, None)`` with a warning when no C compiler is available, the cache is switched off or its
    directory cannot be written, or compiling fails.
    """
    compiler = c_compiler()
    if compiler is None:
        warnings.warn("no C compiler found (set CC or install gcc): the NMPC runs uncompiled, several times "
                      "slower", RuntimeWarning, stacklevel=3)
        return None, None
    directory = cache_dir()
    if directory is None:
        warnings.warn(f"{CACHE_ENV_VAR}=off: no compiled NLP is kept, the NMPC runs uncompiled", RuntimeWarning,
                      stacklevel=3)
        return None, None
    try:
        directory.mkdir(parents=True, exist_ok=True)
        return _compiled(name, solver, nlp, options, tag, compiler, directory, tuple(flags))
    except OSError as exc:  # e.g. a read-only cache directory
        warnings.warn(f"cannot use the cache directory {directory} ({exc}; set {CACHE_ENV_VAR}): the NMPC runs "
                      "uncompiled", RuntimeWarning, stacklevel=3)
        return None, None


def _compiled(name, solver, nlp, options, tag, compiler, directory, flags):
    import casadi as ca

    start = time.perf_counter()
    key = nlp_key(nlp, solver, flags)
    key_seconds = time.perf_counter() - start
    library = directory / f"{tag}_{key}.so"
    seconds = generate_seconds = 0.0
    cached = library.exists()
    if not cached:
        # one build per key at a time: a second process (a notebook kernel beside the tests) waits for the
        # first one's library instead of compiling the same code again
        with open(directory / f".{tag}_{key}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            cached = library.exists()
            if not cached:
                generate_seconds, seconds = _generate_and_compile(solver, nlp, options, tag, compiler, library,
                                                                  flags)
                if seconds is None:
                    return None, None
    return (ca.nlpsol(name, solver, str(library), options),
            CompileInfo(library, cached, seconds, generate_seconds, key_seconds))


def _generate_and_compile(solver, nlp, options, tag, compiler, library, flags):
    """Generate the C code of the solver's NLP functions and compile it into ``library`` (atomically).
    Returns (generate seconds, compile seconds), compile seconds None when the compiler failed."""
    import casadi as ca

    start = time.perf_counter()
    plain = ca.nlpsol(f"{tag}_codegen", solver, nlp, dict(options))
    with tempfile.TemporaryDirectory(dir=library.parent, prefix=".gen-") as tmp:
        source = Path(tmp) / f"{tag}.c"
        cwd = os.getcwd()
        try:  # generate_dependencies writes into the working directory
            os.chdir(tmp)
            plain.generate_dependencies(source.name)
        finally:
            os.chdir(cwd)
        generate_seconds = time.perf_counter() - start
        start = time.perf_counter()
        failure = []

        def compile_into(partial):
            run = subprocess.run([compiler, *flags, str(source), "-o", str(partial), "-lm"],
                                 capture_output=True, text=True)
            if run.returncode != 0:
                failure.append(run.stderr[-500:])
                raise OSError("the C compiler failed")

        try:
            config.write_atomically(library, compile_into)  # readers never see a half-written library
        except OSError:
            if not failure:
                raise
            warnings.warn(f"compiling the NMPC's NLP failed ({compiler}): {failure[0]}; it runs uncompiled",
                          RuntimeWarning, stacklevel=5)
            return generate_seconds, None
    return generate_seconds, time.perf_counter() - start
