"""Keep numba's on-disk cache honest across files.

numba (``cache=True``) keys a function's cached machine code on the stamp of *its own* source file only. A
compiled function that calls into another file (the engine calls the rule formulas of
:mod:`bipedlab.three_link.rules` and the generated kernels; a controller law calls ``saturate``) would keep
running the old code after an edit of that other file. :func:`track_dependencies`, called at the top of
such a module, hashes the files it depends on and, when they changed since the last import, touches the
module's own file so that numba recompiles it (once) instead of loading stale code.

(Controller laws themselves are called by the engine through a function pointer, not inlined, so editing
a law never needs this: the law's own file changes.)
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

PACKAGE = Path(__file__).parent


def track_dependencies(module_file: str, *relative_paths: str) -> None:
    """Touch ``module_file`` when any of the package files ``relative_paths`` changed since the last call."""
    module = Path(module_file)
    digest = hashlib.sha256()
    for rel in relative_paths:
        digest.update(rel.encode())
        digest.update((PACKAGE / rel).read_bytes())
    stamp = module.parent / "__pycache__" / f"{module.stem}.dependencies"
    try:
        if stamp.exists() and stamp.read_text() == digest.hexdigest():
            return
        stamp.parent.mkdir(exist_ok=True)
        os.utime(module)
        stamp.write_text(digest.hexdigest())
    except OSError:  # a read-only installation: nothing can be stale that nobody could edit
        pass
