"""The parameters of the continuous model: the biped, the link inertia model and the ground (report eq. 46-49)."""
from __future__ import annotations

from dataclasses import dataclass, fields, replace

from bipedlab.params import DEFAULT_PARAMS, BipedParams
from bipedlab.validation import choice, instance, real_number

INERTIA_MODELS = ("point", "rods")
DAMPER_MODELS = ("one_sided", "two_sided")
FRICTION_MODELS = ("report", "coulomb")
"""``"report"``: the tangential force is the damper of eq. 49 alone (any force, however light the load);
``"coulomb"``: the same damper limited to the friction cone |f_x| <= mu f_z (:mod:`bipedlab.continuous.contact`)."""
GROUND_CONSTANT_LIMITS = {"k": (1e5, "N/m"), "d_x": (1e8, "N s/m"), "d_z": (1e8, "N s/m"), "alpha": (1e5, "1/m"),
                          "beta": (1e5, "1/m"), "gamma": (1e5, "1/m"), "force_limit": (1e7, "N"),
                          "friction_coefficient": (10.0, "-"), "friction_smoothing": (100.0, "N")}
"""Largest accepted value and unit of each ground constant (the report's are 100 N/m, 1e4 and 1e5 N s/m,
1000 1/m, and our 5000 N): far above them, the plant's contact is too stiff for CVODES, and past k = 1e5 N/m
the saturated spring loses its precision in floating point (k e^40 z >> 2^52 force_limit)."""


@dataclass(frozen=True)
class ContinuousParams:
    """Parameters of the continuous model: the biped, the link inertia model and the ground (eq. 46-49).

    Attributes
    ----------
    biped : BipedParams
        Masses [kg], lengths [m], gravity [m/s^2] and torque limit [N m] of the hybrid model (shared).
    inertia : str
        ``"rods"`` (default, stated departure): each link is a uniform rod, I_i = m_i l_i^2 / 12 [kg m^2]
        about its mid-point. ``"point"``: the report's point masses on massless links (I_i = 0).
    k : float
        Ground spring constant of eq. 46 [N/m] (report: 100).
    d_x, d_z : float
        Horizontal and vertical ground damping [N s/m] (report: 1e4 and 1e5).
    alpha, beta, gamma : float
        Shape constants of the damper sigmoids and of the exponential spring [1/m] (report: 1000 each).
    force_limit : float
        Saturation of each ground-force component, |f| <= force_limit [N] (not in the report: our choice).
    damper : str
        ``"one_sided"`` (eq. 49, default: the vertical damper acts only while the foot moves down) or
        ``"two_sided"`` (eq. 46).
    friction : str
        ``"report"`` (default: the report's law, a horizontal damper without a Coulomb limit) or
        ``"coulomb"`` (the damper saturated smoothly at the friction cone, |f_x| <= mu f_z; the walking
        plant's law, :data:`COULOMB_PARAMS`).
    friction_coefficient : float
        mu of the friction cone [-] (0.8: rubber on dry concrete, as
        :data:`bipedlab.analysis.contact.RUBBER_ON_CONCRETE`); used by ``friction="coulomb"`` only.
    friction_smoothing : float
        delta [N] of the smooth saturation at the cone (:func:`bipedlab.continuous.contact.symbolic_ground_force`):
        the corner of the clip is rounded over about delta; it never leaves the cone, and inside it differs from
        the damper by a relative delta^2 / (2 (mu f_z)^2 - 2 f_x^2) at most.
    """

    biped: BipedParams = DEFAULT_PARAMS
    inertia: str = "rods"
    k: float = 100.0
    d_x: float = 1.0e4
    d_z: float = 1.0e5
    alpha: float = 1000.0
    beta: float = 1000.0
    gamma: float = 1000.0
    force_limit: float = 5000.0
    damper: str = "one_sided"
    friction: str = "report"
    friction_coefficient: float = 0.8
    friction_smoothing: float = 0.5

    def __post_init__(self) -> None:
        instance(self.biped, "ContinuousParams.biped", BipedParams)
        choice(self.inertia, "ContinuousParams.inertia", INERTIA_MODELS)
        choice(self.damper, "ContinuousParams.damper", DAMPER_MODELS)
        choice(self.friction, "ContinuousParams.friction", FRICTION_MODELS)
        for f in fields(self):
            if f.name in ("biped", "inertia", "damper", "friction"):
                continue
            number = real_number(getattr(self, f.name), f"ContinuousParams.{f.name}", above=0.0,
                                 high=GROUND_CONSTANT_LIMITS[f.name][0], unit=GROUND_CONSTANT_LIMITS[f.name][1])
            object.__setattr__(self, f.name, number)
        if self.force_limit <= self.weight:  # the saturated ground could not hold the robot up
            raise ValueError(f"ContinuousParams.force_limit must exceed the robot's weight m g = {self.weight:.4g} N "
                             f"(one foot must be able to carry it), got {self.force_limit!r}")

    @property
    def inertias(self) -> tuple[float, float, float]:
        """(I1, I2, I3) [kg m^2] about the link mid-points."""
        b = self.biped
        if self.inertia == "point":
            return (0.0, 0.0, 0.0)
        return (b.m1 * b.l1**2 / 12.0, b.m2 * b.l2**2 / 12.0, b.m3 * b.l3**2 / 12.0)

    @property
    def total_mass(self) -> float:
        return self.biped.m1 + self.biped.m2 + self.biped.m3

    @property
    def weight(self) -> float:
        """m g [N], the load the feet carry at rest."""
        return self.total_mass * self.biped.g

    @property
    def coulomb_limit(self) -> float | None:
        """mu of the floor's friction cone |f_x| <= mu f_z, or None when the floor has no Coulomb limit (the
        report's damper, ``friction="report"``)."""
        return self.friction_coefficient if self.friction == "coulomb" else None

    def model_args(self) -> tuple[float, ...]:
        """(m1, m2, m3, l1, l2, l3, g, I1, I2, I3): the argument order of the generated functions."""
        return self.biped.as_tuple() + self.inertias

    def contact_args(self) -> tuple[float, ...]:
        """(k, d_x, d_z, alpha, beta, gamma, force_limit, one_sided, mu, coulomb, friction_smoothing)."""
        return (self.k, self.d_x, self.d_z, self.alpha, self.beta, self.gamma, self.force_limit,
                1.0 if self.damper == "one_sided" else 0.0, self.friction_coefficient,
                1.0 if self.friction == "coulomb" else 0.0, self.friction_smoothing)

    def replace(self, **changes) -> "ContinuousParams":
        return replace(self, **changes)


DEFAULT_CONTINUOUS_PARAMS = ContinuousParams()
REPORT_PARAMS = ContinuousParams(inertia="point")
"""The report's model exactly: point masses (singular M when the links are parallel)."""
COULOMB_PARAMS = ContinuousParams(friction="coulomb")
"""The default model on a floor with a Coulomb limit (mu = 0.8): the plant of the walking NMPC."""


def continuous_params(params: ContinuousParams | None) -> ContinuousParams:
    """``params``, or the default parameters for None; a TypeError for anything else."""
    if params is None:
        return DEFAULT_CONTINUOUS_PARAMS
    return instance(params, "params", ContinuousParams)
