"""Controllers: callables ``controller(q, dq) -> u`` returning the two hip torques [N m]."""
from .virtual_constraints import COURSE_ALPHA, VirtualConstraintPD

__all__ = ["COURSE_ALPHA", "VirtualConstraintPD"]
