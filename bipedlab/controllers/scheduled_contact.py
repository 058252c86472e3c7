"""The contact-scheduled predictor of the walking NMPC (``WalkingNMPC(contact="scheduled")``): a foot on the
ground is a constraint of the dynamics, not a spring.

The plant's contact (eq. 44-49) is a stiff soft law: a plan through it has to find its forces through the
stiffness (a few millimetres of depth decide hundreds of newtons), which makes the NLP slow and fragile. The
standard walking-MPC formulation schedules the contact instead: each stage of the horizon knows from the
gait clock which foot is down (``contact`` flags c_i in {0, 1}, per-stage parameters of the NLP), and

* a foot in contact (c_i = 1) is held: its acceleration is a_i = -BAUMGARTE_RATE v_i (a Baumgarte term on
  its velocity, so a foot that lands moving is brought to rest within a few 1 / BAUMGARTE_RATE), and the
  ground force f_i (f_x, f_z) on it is whatever holds it;
* a foot in the air (c_i = 0) carries no force.

The dynamics are eq. 42 with the contact force of eq. 44 written with unknown forces,
M(q) q_ddot = B u - (C(q, q_dot) q_dot + G(q)) + J^T f (J = [J_1; J_2], the foot Jacobians of eq. 47), solved
with the constraint rows c_i (J_i q_ddot + a0_i + BAUMGARTE_RATE v_i) = 0 and (1 - c_i) f_i = 0. The foot's
velocity v_i = J_i q_dot - L_dot_i e(q_i) includes the rate of the massless telescoping leg (section 3.3),
and a0_i is its acceleration at q_ddot = 0 (with the leg rates' change L_ddot: 0 when the rate is held over
an interval, the drive's response otherwise, ``leg_rate_hold`` of WalkingNMPC). Eliminating
q_ddot (a Schur complement, M^-1 from the block structure of M in centre-of-mass coordinates) leaves a 4 x 4
system for f: (diag(c) J M^-1 J^T + diag(1 - c)) f = -diag(c) (J M^-1 tau + a0 + BAUMGARTE_RATE v), solved
symbolically inside the collocation interval by 2 x 2 blocks in closed form. (What made the NLP's Hessian
about six times as costly per iteration as the soft predictor's was not that solve: a closed-form solve
instead of ``casadi.solve``'s symbolic QR changed nothing measurable; the path rows evaluating the predictor
a second time at the end point did, and the NLP's interval takes the common subexpressions out,
``casadi.cse``: 2.5 times cheaper.) M, C q_dot + G, the feet and their Jacobians
come from the same sympy derivation as the plant (:func:`bipedlab.continuous.casadi_model.casadi_inertia`,
:func:`~bipedlab.continuous.casadi_model.casadi_points`, CasADi's differentiation of the foot positions); the
leg force is :func:`bipedlab.continuous.actuator.leg_force_of`.

The plant keeps its soft contact, Coulomb floor and yielding legs: the difference between a held foot in the
plan and a soft foot in the plant is the model error a real MPC faces.
"""
from __future__ import annotations

from functools import cache
from typing import NamedTuple

import numpy as np

from bipedlab.continuous.actuator import casadi_leg_force_law
from bipedlab.continuous.casadi_model import casadi_inertia, casadi_points
from bipedlab.continuous.params import ContinuousParams, continuous_params
from bipedlab.continuous.state import NW, NX, full_input, full_state
from bipedlab.continuous.symbolic import INPUT_MATRIX
from bipedlab.continuous.touchdown import FEET
from bipedlab.validation import as_vector, real_number

CONTACT_MODES = ("soft", "scheduled")
"""The predictors of :class:`bipedlab.controllers.nmpc.WalkingNMPC` (``contact``): "soft", a softened copy of
the plant's contact law (the first formulation), and "scheduled", this module's held feet."""
BAUMGARTE_RATE = 50.0
"""[1/s] The rate at which a held foot's velocity is brought to zero (a_i = -BAUMGARTE_RATE v_i): a foot that
lands moving stops within about 1 / 50 s = 20 ms, one control interval (the implicit collocation of a
25 ms interval divides its velocity by 1 + 50 * 0.025 = 2.25 per interval)."""
BAUMGARTE_RANGE = (0.0, 1e4)
"""[1/s] Accepted Baumgarte rates."""
HELD_CONE_SMOOTHING = 1.0
"""[N] The rounding of the plan's friction cone on a held foot (``smoothing`` of
:func:`bipedlab.continuous.contact.friction_cone_rows`): its f_z >= 0 is a row of its own, so the cone only
needs to be smooth where f_z = 0, and no wider (the soft predictor's 10 N let an unloaded held foot pull
sideways by 3.5 N)."""


class HeldFootForces(NamedTuple):
    """The scheduled predictor at one state: ``x_dot`` (12), the ground ``forces`` (2, 2) [N] (rows foot 1
    and foot 2, columns f_x, f_z), the ``leg_forces`` (2) [N] along each leg, the feet's ``heights`` (2)
    [m] and ``velocities`` (2, 2) [m/s] (rows the feet, columns x, z; the leg rates included)."""

    x_dot: np.ndarray
    forces: np.ndarray
    leg_forces: np.ndarray
    heights: np.ndarray
    velocities: np.ndarray


def _inverse_2x2(a):
    """The inverse of a 2 x 2 CasADi matrix by its adjugate (a closed form: its derivatives, which the NLP's
    Hessian needs, are far cheaper than those of a symbolic QR factorisation)."""
    import casadi as ca

    det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    return ca.vertcat(ca.horzcat(a[1, 1], -a[0, 1]), ca.horzcat(-a[1, 0], a[0, 0])) / det


def _block_solve(a, b):
    """Solve the 4 x 4 system a f = b of the contact forces by 2 x 2 blocks (the feet): the Schur complement
    of the first foot's block, each 2 x 2 inverse in closed form. Every block to invert is invertible for any
    contact flags: a foot in the air has the identity block and no coupling, a held foot its block of
    J M^-1 J^T (positive definite), and both held the Schur complement of that (positive definite while the
    legs are not parallel)."""
    import casadi as ca

    a11, a12, a21, a22 = a[0:2, 0:2], a[0:2, 2:4], a[2:4, 0:2], a[2:4, 2:4]
    inv11 = _inverse_2x2(a11)
    f2 = ca.mtimes(_inverse_2x2(a22 - ca.mtimes(a21, ca.mtimes(inv11, a12))),
                   b[2:4] - ca.mtimes(a21, ca.mtimes(inv11, b[0:2])))
    f1 = ca.mtimes(inv11, b[0:2] - ca.mtimes(a12, f2))
    return ca.vertcat(f1, f2)


@cache
def scheduled_dynamics(params: ContinuousParams | None = None, baumgarte_rate: float = BAUMGARTE_RATE):
    """CasADi Function ``(x[12], w[4], contact[2], leg_acceleration[2]) -> (x_dot[12], forces (2 x 2), leg[2],
    heights[2], velocities (2 x 2))``: the
    held-foot dynamics of the module docstring, ``contact`` the flags of foot 1 and foot 2 (1: held, 0: in
    the air; at least one 1, and a 0/1 value: the flags select, they do not blend); ``leg_acceleration``
    [m/s^2] the rate of change of the leg rates, L_ddot (0 for a rate held over the interval; a leg drive's
    lag or ramp, :func:`bipedlab.continuous.actuator.leg_rate_change`, changes it), which moves a held foot
    too: its acceleration has the term -L_ddot e(q), so the drift a0 includes it."""
    import casadi as ca

    p = continuous_params(params)
    rate = real_number(baumgarte_rate, "baumgarte_rate", low=BAUMGARTE_RANGE[0], high=BAUMGARTE_RANGE[1],
                       unit="1/s")
    x, w, contact = ca.SX.sym("x", NX), ca.SX.sym("w", NW), ca.SX.sym("contact", 2)
    leg_acceleration = ca.SX.sym("leg_acceleration", 2)
    M, bias = casadi_inertia(p)(x)
    points = casadi_points(p)(x)
    tau = ca.mtimes(ca.DM(INPUT_MATRIX), w[0:2]) - bias
    # d/dt of the position-level states with q_ddot = 0: (q_dot, 0, L_dot); L_dot is the held input
    position_rates = ca.vertcat(x[5:10], ca.DM.zeros(5), w[2:4])
    jacobians, velocities, drifts, heights = [], [], [], []
    for row in FEET:  # the feet among the points (the touchdown rule's rows)
        foot = points[row, :].T
        jac = ca.jacobian(foot, x)  # (2 x 12): columns q and the leg lengths
        velocity = ca.mtimes(jac, position_rates)  # J q_dot - L_dot e(q): the leg rate moves the foot
        jacobians.append(jac[:, 0:5])
        velocities.append(velocity)
        # the acceleration at q_ddot = 0, with the leg rates changing at leg_acceleration (-L_ddot e(q))
        drifts.append(ca.mtimes(ca.jacobian(velocity, x), position_rates) + ca.mtimes(jac[:, 10:12], leg_acceleration))
        heights.append(foot[1])
    J = ca.vertcat(*jacobians)
    # M = blockdiag(m I2, M_qq) in the centre-of-mass coordinates of eq. 30 (symbolic.py): invert the 3 x 3
    total_mass = M[0, 0]

    def inverse_mass_times(b):
        return ca.vertcat(b[0:2, :] / total_mass, ca.solve(M[2:5, 2:5], b[2:5, :]))

    inverse_mass_jt = inverse_mass_times(J.T)
    free_acceleration = inverse_mass_times(tau)
    held = ca.vertcat(contact[0], contact[0], contact[1], contact[1])
    schur = ca.diag(held) @ ca.mtimes(J, inverse_mass_jt) + ca.diag(1 - held)
    rhs = -held * (ca.mtimes(J, free_acceleration) + ca.vertcat(*drifts) + rate * ca.vertcat(*velocities))
    f = _block_solve(schur, rhs)  # (f_x1, f_z1, f_x2, f_z2)
    ddq = free_acceleration + ca.mtimes(inverse_mass_jt, f)
    x_dot = ca.vertcat(x[5:10], ddq, w[2:4])
    forces = ca.horzcat(f[0:2], f[2:4]).T
    law = casadi_leg_force_law()
    legs = ca.vertcat(law(f[0:2], x[2]), law(f[2:4], x[3]))
    return ca.Function("scheduled_dynamics", [x, w, contact, leg_acceleration],
                       [x_dot, forces, legs, ca.vertcat(*heights), ca.horzcat(*velocities).T],
                       ["x", "w", "contact", "leg_acceleration"],
                       ["x_dot", "forces", "leg_forces", "heights", "velocities"])


def held_foot_forces(x, w, contact, params: ContinuousParams | None = None,
                     baumgarte_rate: float = BAUMGARTE_RATE, leg_acceleration=None) -> HeldFootForces:
    """:class:`HeldFootForces` of the scheduled predictor at state ``x`` (12, or 10 with the rest lengths),
    input ``w`` (4, or the two torques), ``contact`` flags (2: 1 held, 0 in the air, not both 0) and
    ``leg_acceleration`` (2) [m/s^2], the leg rates' change (default 0: held rates)."""
    p = continuous_params(params)
    flags = as_vector(contact, 2, "contact")
    if not np.all((flags == 0.0) | (flags == 1.0)) or not flags.any():
        raise ValueError(f"contact must be two flags in {{0, 1}} with at least one foot held, got {flags}")
    change = np.zeros(2) if leg_acceleration is None else as_vector(leg_acceleration, 2, "leg_acceleration")
    out = scheduled_dynamics(p, float(baumgarte_rate))(full_state(x, p), full_input(w), flags, change)
    return HeldFootForces(*(np.asarray(v, dtype=float).squeeze() for v in out))
