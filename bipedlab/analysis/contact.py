"""Contact feasibility of the pinned stance foot (beyond the report).

The hybrid model (report eq. 4-8) pins the stance foot to the ground: it never lifts and never slips, and
at an impact the old stance foot leaves the ground without an impulse. A floor can only push, and only
within its friction cone, so those assumptions hold only while the forces they need are ones a floor can
give. This module computes them from the pinned model itself.

**Stance phase.** The only external forces are gravity, the ground reaction F on the stance foot and any
push F_push, so Newton's law for the whole robot (centre of mass r_c, total mass m) gives

    F = m a_c - m g_vec - F_push,     g_vec = (0, -g),     a_c = J_c(q) ddq + (d/dt J_c) dq,

with r_c = sum m_i r_i / m over the three mid-link point masses (:mod:`bipedlab.three_link.kinematics`),
J_c its Jacobian and ddq from the swing-phase dynamics (eq. 4, :func:`~bipedlab.three_link.dynamics.
forward_dynamics_kernel`, with the stored torques and the push's J_p^T F_push) at every sample. The pinned
foot is feasible while F_z > 0 (the floor pushes) and |F_x| / F_z <= mu (no slip; mu ≈ 0.8 for rubber on
concrete, :data:`RUBBER_ON_CONCRETE`).

**Impact.** The ground's impulse on the new stance foot is the jump of the total momentum,
I = m (v_c+ - v_c-), with (q+, dq+) from the impact map (eq. 5-8); the old stance foot, now the swing foot,
leaves with velocity J_swf(q+) dq+. The impact is admissible when I_z > 0 (the floor pushes, it cannot
pull) and the old foot's vertical velocity is >= 0 (it lifts off instead of sinking into the floor).
The tests check both against independent routes: a finite difference of the centre-of-mass velocity along
the samples, and the impulsive impact of the floating 5-DOF model (:func:`~bipedlab.three_link.impact.
impulsive_impact`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from bipedlab.analysis.energetics import as_pushes
from bipedlab.params import BipedParams
from bipedlab.simulation.inputs import push_is_active
from bipedlab.simulation.results import Solution
from bipedlab.three_link.dynamics import MASS_POINTS, forward_dynamics_kernel
from bipedlab.three_link.impact import impact_map
from bipedlab.three_link.kinematics import point_jacobian, point_velocities, symbolic_points, symbols
from bipedlab.params import params_or_default
from bipedlab.validation import as_vector

RUBBER_ON_CONCRETE = 0.8
"""Friction coefficient mu of rubber on dry concrete (about 0.6-0.85 in handbooks) [-]."""


@cache
def _centre_of_mass_functions():
    """Lambdified v_c(q, dq) = J_c dq and a_c(q, dq, ddq) = J_c ddq + (d/dt J_c) dq, derived from the
    point masses of the kinematics (one derivation per process)."""
    q, dq, par = symbols()
    masses = dict(zip(MASS_POINTS, par[:3]))
    points = symbolic_points()
    centre = sum((masses[name] * points[name] for name in MASS_POINTS), sp.zeros(2, 1)) / sum(par[:3])
    velocity = centre.jacobian(q) * dq
    ddq = sp.Matrix(sp.symbols("ddq1 ddq2 ddq3", real=True))
    acceleration = centre.jacobian(q) * ddq + velocity.jacobian(q) * dq
    return (sp.lambdify((q, dq, par), velocity, "numpy", cse=True),
            sp.lambdify((q, dq, ddq, par), acceleration, "numpy", cse=True))


def centre_of_mass_velocity(q, dq, params: BipedParams | None = None) -> np.ndarray:
    """v_c = J_c(q) dq [m/s], (x, z) in the stance-foot frame."""
    p = params_or_default(params)
    velocity, _ = _centre_of_mass_functions()
    return np.asarray(velocity(as_vector(q, 3, "q"), as_vector(dq, 3, "dq"), p.as_tuple()), dtype=float).reshape(2)


def centre_of_mass_acceleration(q, dq, ddq, params: BipedParams | None = None) -> np.ndarray:
    """a_c = J_c(q) ddq + (d/dt J_c) dq [m/s^2], (x, z)."""
    p = params_or_default(params)
    _, acceleration = _centre_of_mass_functions()
    return np.asarray(acceleration(as_vector(q, 3, "q"), as_vector(dq, 3, "dq"), as_vector(ddq, 3, "ddq"),
                                   p.as_tuple()), dtype=float).reshape(2)


def stance_foot_force(q, dq, u=None, params: BipedParams | None = None, *, push_force=(0.0, 0.0),
                      push_point: str = "hip") -> np.ndarray:
    """The ground reaction (F_x, F_z) [N] on the pinned stance foot at the state (q, dq) with hip torques
    ``u`` [N m] (default zero) and an external force ``push_force`` [N] on ``push_point``:
    F = m a_c - m g_vec - F_push (module docstring)."""
    p = params_or_default(params)
    q, dq = as_vector(q, 3, "q"), as_vector(dq, 3, "dq")
    u = np.zeros(2) if u is None else as_vector(u, 2, "u")
    push_force = as_vector(push_force, 2, "push_force")
    tau_push = point_jacobian(push_point, q, p).T @ push_force if np.any(push_force) else None
    ddq = forward_dynamics_kernel(np.concatenate((q, dq)), u, tau_push, p.as_array())
    mass = p.m1 + p.m2 + p.m3
    return mass * centre_of_mass_acceleration(q, dq, ddq, p) + np.array([0.0, mass * p.g]) - push_force


@dataclass(frozen=True)
class ImpactContact:
    """What the impact asks of the floor: the ground's impulse on the new stance foot I [N s] and the old
    stance foot's velocity just after [m/s], each (x, z)."""

    impulse: np.ndarray
    old_foot_velocity: np.ndarray

    @property
    def pushes(self) -> bool:
        """The floor pushes (I_z > 0); a pull would need a glued foot."""
        return bool(self.impulse[1] > 0)

    @property
    def old_foot_lifts(self) -> bool:
        """The old stance foot leaves the ground (vertical velocity >= 0) instead of sinking into it."""
        return bool(self.old_foot_velocity[1] >= 0)

    @property
    def admissible(self) -> bool:
        return self.pushes and self.old_foot_lifts


def impact_contact(q_minus, dq_minus, params: BipedParams | None = None) -> ImpactContact:
    """The impulse and the old foot's lift-off velocity of the impact at (q-, dq-) (module docstring)."""
    p = params_or_default(params)
    q_plus, dq_plus = impact_map(q_minus, dq_minus, p)
    mass = p.m1 + p.m2 + p.m3
    impulse = mass * (centre_of_mass_velocity(q_plus, dq_plus, p) - centre_of_mass_velocity(q_minus, dq_minus, p))
    return ImpactContact(impulse=impulse, old_foot_velocity=point_velocities(q_plus, dq_plus, p).swing_foot)


@dataclass(frozen=True)
class ContactReport:
    """The forces the pinned stance foot needs along a walk (:func:`contact_feasibility`).

    Attributes
    ----------
    t : (n,) sample times [s] (every sample of the Solution)
    step_index : (n,) the step each sample belongs to (0-based)
    force : (n, 2) ground reaction (F_x, F_z) on the stance foot [N]
    impact_times : (k,) [s]
    impact_step : (k,) the step each impact ends
    impulse : (k, 2) the ground's impulse on the new stance foot at each impact [N s]
    old_foot_velocity : (k, 2) the old stance foot's velocity just after each impact [m/s]
    """

    t: np.ndarray
    step_index: np.ndarray
    force: np.ndarray
    impact_times: np.ndarray
    impact_step: np.ndarray
    impulse: np.ndarray
    old_foot_velocity: np.ndarray

    @property
    def min_normal_force(self) -> float:
        """The smallest F_z of the walk [N]: the foot stays down only while it is > 0."""
        return float(np.min(self.force[:, 1]))

    @property
    def friction_ratio(self) -> np.ndarray:
        """|F_x| / F_z per sample [-] (inf where F_z <= 0: no friction holds a foot the floor does not push)."""
        fz = self.force[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(fz > 0, np.abs(self.force[:, 0]) / np.where(fz > 0, fz, 1.0), math.inf)

    @property
    def peak_friction_ratio(self) -> float:
        """max |F_x| / F_z: the friction coefficient a floor needs so that the stance foot never slips [-]."""
        return float(np.max(self.friction_ratio))

    @property
    def impulse_pushes(self) -> np.ndarray:
        """(k,) bool: the floor's impulse pushes (I_z > 0) at each impact."""
        return self.impulse[:, 1] > 0

    @property
    def old_foot_lifts(self) -> np.ndarray:
        """(k,) bool: the old stance foot leaves the ground (v_z >= 0) at each impact."""
        return self.old_foot_velocity[:, 1] >= 0

    @property
    def admissible_impacts(self) -> np.ndarray:
        """(k,) bool: the impact pushes and the old foot lifts off."""
        return self.impulse_pushes & self.old_foot_lifts

    @property
    def all_impacts_admissible(self) -> bool:
        return bool(np.all(self.admissible_impacts))

    def from_step(self, first: int) -> "ContactReport":
        """The report restricted to the steps ``first``, ``first + 1``, ... (0-based) and their impacts; e.g.
        ``from_step(1)`` leaves out the course's first, pseudo step (a start from double support with the
        torso swinging at 8 rad/s, not part of the gait)."""
        num_steps = int(self.step_index[-1]) + 1
        if isinstance(first, bool) or not isinstance(first, (int, np.integer)):
            raise TypeError(f"first must be a step index (int), got {first!r}")
        if not 0 <= first < num_steps:
            raise ValueError(f"first must be in [0, {num_steps - 1}] (the walk's steps), got {first!r}")
        samples, impacts = self.step_index >= first, self.impact_step >= first
        return ContactReport(t=self.t[samples], step_index=self.step_index[samples], force=self.force[samples],
                             impact_times=self.impact_times[impacts], impact_step=self.impact_step[impacts],
                             impulse=self.impulse[impacts], old_foot_velocity=self.old_foot_velocity[impacts])

    def feasible(self, friction: float = RUBBER_ON_CONCRETE) -> bool:
        """True when a floor of friction coefficient ``friction`` holds the walk as the model assumes: F_z > 0
        throughout, |F_x| / F_z <= friction, and every impact admissible."""
        if isinstance(friction, bool) or not isinstance(friction, (int, float, np.integer, np.floating)):
            raise TypeError(f"friction must be a real number, got {friction!r}")
        if not 0 <= friction < math.inf:
            raise ValueError(f"friction must be a finite coefficient >= 0, got {friction!r}")
        return bool(self.min_normal_force > 0 and self.peak_friction_ratio <= friction
                    and self.all_impacts_admissible)


def active_push_force(pushes, t: float, point: str) -> np.ndarray:
    """The sum of the forces of the pushes on ``point`` active at time t (start <= t < end, as the engines
    apply them) [N]."""
    force = np.zeros(2)
    for push in pushes:
        if push.point == point and push_is_active(push.start, push.end, t):
            force += push.force
    return force


def contact_feasibility(solution: Solution, *, push=None) -> ContactReport:
    """The stance-foot force at every sample and the impulses of every impact of a walk (module docstring).

    ``push``: the Push (or sequence) the walk was simulated with (a Solution does not record it).
    """
    if not isinstance(solution, Solution):
        raise TypeError(f"contact_feasibility expects a Solution from simulate(), got {type(solution).__name__}")
    pushes = as_pushes(push)
    points = sorted({p.point for p in pushes})
    p = solution.params
    mass, model = p.m1 + p.m2 + p.m3, p.as_array()
    _, acceleration = _centre_of_mass_functions()
    weight = np.array([0.0, mass * p.g])
    forces = np.empty((len(solution.t), 2))
    for i, (t, q, dq, u) in enumerate(zip(solution.t, solution.q, solution.dq, solution.u)):
        tau_push, push_total = None, np.zeros(2)
        for point in points:
            f = active_push_force(pushes, t, point)
            if np.any(f):
                tau = point_jacobian(point, q, p).T @ f
                tau_push = tau if tau_push is None else tau_push + tau
                push_total += f
        ddq = forward_dynamics_kernel(np.concatenate((q, dq)), u, tau_push, model)
        a_c = np.asarray(acceleration(q, dq, ddq, p.as_tuple()), dtype=float).reshape(2)
        forces[i] = mass * a_c + weight - push_total
    impacts = [(i, s.t_impact, impact_contact(s.q_minus, s.dq_minus, p))
               for i, s in enumerate(solution.steps) if s.q_minus is not None]
    return ContactReport(
        t=solution.t.copy(),
        step_index=np.repeat(np.arange(len(solution.steps)), np.diff(solution.step_bounds)),
        force=forces,
        impact_times=np.array([t for _, t, _ in impacts], dtype=float),
        impact_step=np.array([i for i, _, _ in impacts], dtype=np.int64),
        impulse=np.array([c.impulse for _, _, c in impacts], dtype=float).reshape(len(impacts), 2),
        old_foot_velocity=np.array([c.old_foot_velocity for _, _, c in impacts], dtype=float).reshape(len(impacts), 2),
    )


__all__ = [
    "ContactReport", "ImpactContact", "RUBBER_ON_CONCRETE", "active_push_force", "centre_of_mass_acceleration",
    "centre_of_mass_velocity", "contact_feasibility", "impact_contact", "stance_foot_force",
]
