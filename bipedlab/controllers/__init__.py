"""Controllers: frozen dataclasses of parameters, each with one compiled law that both engines run.

Any Python callable ``controller(q, dq) -> u`` (two hip torques [N m]) also works; it runs on the scipy
engine. See :mod:`bipedlab.controllers.base` for how to add a compiled controller.
"""
from bipedlab.controllers.base import Controller, LAW_SIGNATURE, compiled_law, compiled_law_of, is_compiled_law, passive_law
from bipedlab.controllers.virtual_constraints import COURSE_ALPHA, VirtualConstraintPD, virtual_constraint_law


def __getattr__(name: str):
    # the VMC controller is imported on first use (a script that walks the PD gait never needs it)
    if name in ("VMCOscillators", "vmc_law"):
        from bipedlab.controllers import vmc

        return getattr(vmc, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "COURSE_ALPHA",
    "Controller",
    "LAW_SIGNATURE",
    "VMCOscillators",
    "VirtualConstraintPD",
    "compiled_law",
    "compiled_law_of",
    "is_compiled_law",
    "passive_law",
    "virtual_constraint_law",
    "vmc_law",
]
