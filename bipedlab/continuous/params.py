"""The parameters of the continuous model: the biped, the link inertia model and the ground (report eq. 46-49)."""
from __future__ import annotations

from dataclasses import dataclass, fields, replace

from bipedlab.params import DEFAULT_PARAMS, BipedParams
from bipedlab.validation import real_number

INERTIA_MODELS = ("point", "rods")
DAMPER_MODELS = ("one_sided", "two_sided")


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

    def __post_init__(self) -> None:
        if not isinstance(self.biped, BipedParams):
            raise TypeError(f"ContinuousParams.biped must be a BipedParams, got {type(self.biped).__name__}")
        if self.inertia not in INERTIA_MODELS:
            raise ValueError(f"ContinuousParams.inertia must be one of {INERTIA_MODELS}, got {self.inertia!r}")
        if self.damper not in DAMPER_MODELS:
            raise ValueError(f"ContinuousParams.damper must be one of {DAMPER_MODELS}, got {self.damper!r}")
        for f in fields(self):
            if f.name in ("biped", "inertia", "damper"):
                continue
            value = getattr(self, f.name)
            number = real_number(value, f"ContinuousParams.{f.name}")
            if number <= 0.0:
                raise ValueError(f"ContinuousParams.{f.name} must be finite and positive, got {value!r}")
            object.__setattr__(self, f.name, number)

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

    def model_args(self) -> tuple[float, ...]:
        """(m1, m2, m3, l1, l2, l3, g, I1, I2, I3): the argument order of the generated functions."""
        return self.biped.as_tuple() + self.inertias

    def contact_args(self) -> tuple[float, ...]:
        """(k, d_x, d_z, alpha, beta, gamma, force_limit, one_sided)."""
        return (self.k, self.d_x, self.d_z, self.alpha, self.beta, self.gamma, self.force_limit,
                1.0 if self.damper == "one_sided" else 0.0)

    def replace(self, **changes) -> "ContinuousParams":
        return replace(self, **changes)


DEFAULT_CONTINUOUS_PARAMS = ContinuousParams()
REPORT_PARAMS = ContinuousParams(inertia="point")
"""The report's model exactly: point masses (singular M when the links are parallel)."""


def continuous_params(params: ContinuousParams | None) -> ContinuousParams:
    """``params``, or the default parameters for None; a TypeError for anything else."""
    if params is None:
        return DEFAULT_CONTINUOUS_PARAMS
    if not isinstance(params, ContinuousParams):
        raise TypeError(f"params must be a ContinuousParams, got {type(params).__name__}")
    return params
