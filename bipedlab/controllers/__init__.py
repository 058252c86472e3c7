"""Controllers: frozen dataclasses of parameters, each with one compiled law that both engines run.

Any Python callable ``controller(q, dq) -> u`` (two hip torques [N m]) also works; it runs on the scipy
engine. See :mod:`bipedlab.controllers.base` for how to add a compiled controller.

The names are imported on first use (PEP 562): the compiled laws import numba, which the NMPC
(:mod:`bipedlab.controllers.nmpc`, on the continuous model) never needs, and a script that walks the PD
gait never needs the VMC.
"""
import importlib

_EXPORTS = {
    "base": ["Controller", "LAW_SIGNATURE", "compiled_law", "compiled_law_of", "is_compiled_law", "passive_law"],
    "virtual_constraints": ["COURSE_ALPHA", "VirtualConstraintPD", "virtual_constraint_law"],
    "vmc": ["VMCOscillators", "vmc_law"],
}
"""module (relative to bipedlab.controllers) -> the public names it provides."""

_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}


def __getattr__(name: str):
    module = _MODULE_OF.get(name)
    if module is not None:
        value = getattr(importlib.import_module(f".{module}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_MODULE_OF))


__all__ = sorted(_MODULE_OF)
