"""Model parameters of the three-link biped (docs/model.md, "Three-link biped")."""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from bipedlab.validation import instance, real_number

MASS_RANGE = (0.01, 1000.0)  # [kg]
LENGTH_RANGE = (0.01, 10.0)  # [m]
GRAVITY_RANGE = (0.1, 100.0)  # [m/s^2]
TORQUE_LIMIT_RANGE = (1e-3, 1e5)  # [N m]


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

    Accepted ranges (edges included; a value outside is a ValueError, a bool, a string or another
    non-number a TypeError, each naming the field and its range):

    * masses m1, m2, m3 in [0.01, 1000] kg: from a 10 g toy walker to a one-tonne machine. Below, the
      default gains act on a vanishing inertia and the swing phase becomes so stiff that the adaptive
      integrator crawls (m3 = 1e-9 hung; run time grows as 1/m3); 1e-300 divided by zero.
    * lengths l1, l2, l3 in [0.01, 10] m: a centimetre-sized model to a ten-metre giant. Zero-length links
      make the mass matrix singular; 1e-300 underflows the initial step size.
    * gravity g in [0.1, 100] m/s^2: from a small moon (Ceres 0.28) past Jupiter (24.8) with margin. Without
      gravity there is no walking problem, and g = 1e300 overflows the state.
    * torque_limit in [0.001, 1e+05] N m: a micro servo to a large industrial joint; it must be positive
      because it divides the effort metric (eq. 14).

    In-range but extreme combinations (say m3 = 0.01 kg with l3 = 0.01 m under the course gains) are valid
    and stiff: the integrator-step budget of :func:`bipedlab.simulate` ends them with a labelled status
    rather than hanging.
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
            low, high, unit = _RANGES[f.name]
            number = real_number(getattr(self, f.name), f"BipedParams.{f.name}", low=low, high=high, unit=unit)
            object.__setattr__(self, f.name, number)

    def as_array(self) -> np.ndarray:
        """(m1, m2, m3, l1, l2, l3, g, torque_limit) as float64: the ``model`` array of compiled code and of
        the controller laws (indices ``P_*`` in :mod:`bipedlab.three_link.rules`)."""
        return np.array([*self.as_tuple(), self.torque_limit], dtype=np.float64)

    def as_tuple(self) -> tuple[float, ...]:
        """(m1, m2, m3, l1, l2, l3, g): the argument order of the generated numeric functions."""
        return (self.m1, self.m2, self.m3, self.l1, self.l2, self.l3, self.g)


_RANGES = {
    **{name: (*MASS_RANGE, "kg") for name in ("m1", "m2", "m3")},
    **{name: (*LENGTH_RANGE, "m") for name in ("l1", "l2", "l3")},
    "g": (*GRAVITY_RANGE, "m/s^2"),
    "torque_limit": (*TORQUE_LIMIT_RANGE, "N m"),
}

DEFAULT_PARAMS = BipedParams()


def params_or_default(params: BipedParams | None) -> BipedParams:
    """``params``, or the course defaults for None; a TypeError for anything else."""
    if params is None:
        return DEFAULT_PARAMS
    return instance(params, "params", BipedParams)
