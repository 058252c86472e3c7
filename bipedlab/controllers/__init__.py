"""Controllers: frozen dataclasses of parameters, each with one compiled law that both engines run.

Any Python callable ``controller(q, dq) -> u`` (two hip torques [N m]) also works; it runs on the scipy
engine. See :mod:`bipedlab.controllers.base` for how to add a compiled controller.

The names are imported on first use (PEP 562): the compiled laws import numba, which the NMPC
(:mod:`bipedlab.controllers.nmpc`, on the continuous model) never needs, and a script that walks the PD
gait never needs the VMC.
"""
from bipedlab.lazy_exports import lazy_exports

_EXPORTS = {
    "base": ["Controller", "LAW_SIGNATURE", "compiled_law", "compiled_law_of", "is_compiled_law", "passive_law"],
    "virtual_constraints": ["COURSE_ALPHA", "VirtualConstraintPD", "virtual_constraint_law"],
    "vmc": ["VMCOscillators", "vmc_law"],
}
"""module (relative to bipedlab.controllers) -> the public names it provides."""

__getattr__, __dir__, __all__ = lazy_exports(__name__, _EXPORTS, globals())
