"""Public names imported on first use (PEP 562), for a package's ``__init__``: ``bipedlab`` itself and
``bipedlab.controllers`` (a walk never imports sympy, matplotlib or the optimisers; the NMPC never imports numba
through the compiled laws)."""
from __future__ import annotations

import importlib
from typing import Callable


def lazy_exports(package: str, exports: dict[str, list[str]], namespace: dict,
                 subpackages: bool = False) -> tuple[Callable, Callable, list[str]]:
    """``(__getattr__, __dir__, __all__)`` for ``package``, whose ``exports`` map a module (relative to the
    package) to the public names it provides. A name is imported on first use and kept in ``namespace`` (the
    package's globals()). With ``subpackages``, an unknown name that is a subpackage (``bipedlab.three_link``)
    is imported too."""
    module_of = {name: module for module, names in exports.items() for name in names}

    def __getattr__(name: str):
        module = module_of.get(name)
        if module is not None:
            value = getattr(importlib.import_module(f".{module}", package), name)
            namespace[name] = value
            return value
        if subpackages:
            try:
                return importlib.import_module(f".{name}", package)
            except ModuleNotFoundError as error:
                if error.name != f"{package}.{name}":
                    raise
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__():
        return sorted(set(namespace) | set(module_of))

    return __getattr__, __dir__, sorted(module_of)
