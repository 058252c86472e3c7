"""Model parameters of the three-link biped (docs/model.md, "Three-link biped")."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np


@dataclass(frozen=True)
class BipedParams:
    """Physical parameters of the three-link planar biped; the course defaults.

    Attributes
    ----------
    m1, m2, m3 : float
        Point masses of the stance leg, swing leg and torso [kg], each at the mid-point of its link.
        The impact relabelling q+ = [q2-, q1-, q3-] is energy-consistent only when m1 == m2.
    l1, l2, l3 : float
        Lengths of the stance leg, swing leg and torso [m].
    g : float
        Gravitational acceleration [m/s^2].
    torque_limit : float
        Saturation of each hip torque, |u_i| <= torque_limit [N m]; also the U_max of the effort metric
        (report eq. 14).
    """

    m1: float = 7.0
    m2: float = 7.0
    m3: float = 17.0
    l1: float = 0.5
    l2: float = 0.5
    l3: float = 0.35
    g: float = 9.81
    torque_limit: float = 30.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"BipedParams.{f.name} must be a real number, got {value!r}") from None
            if not math.isfinite(number) or number <= 0.0:
                raise ValueError(f"BipedParams.{f.name} must be finite and positive, got {value!r}")
            object.__setattr__(self, f.name, number)

    def as_array(self) -> np.ndarray:
        """(m1, m2, m3, l1, l2, l3, g, torque_limit) as float64: the ``model`` array of compiled code and of
        the controller laws (indices ``P_*`` in :mod:`bipedlab.models.three_link`)."""
        return np.array([*self.as_tuple(), self.torque_limit], dtype=np.float64)

    def as_tuple(self) -> tuple[float, ...]:
        """(m1, m2, m3, l1, l2, l3, g): the argument order of the generated numeric functions."""
        return (self.m1, self.m2, self.m3, self.l1, self.l2, self.l3, self.g)


DEFAULT_PARAMS = BipedParams()
