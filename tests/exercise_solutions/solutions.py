"""Reference solutions and typical wrong answers, keyed by exercise (see ``tests/test_exercises.py``)."""
from __future__ import annotations

import math

import numpy as np
import sympy as sp

from bipedlab import VirtualConstraintPD

L1, L2, L3 = 0.5, 0.5, 0.35
M1, M2, M3, G0 = 7.0, 7.0, 17.0, 9.81
ALPHA = math.radians(10.4)

# --- 01 kinematics ---------------------------------------------------------------------------------------
q1, q2, q3, l1, l2, l3 = sp.symbols("q1 q2 q3 l1 l2 l3")
z_t = l1 * sp.cos(q1) + l3 * sp.cos(q3)


def z_swf(q):
    return L1 * math.cos(q[0]) - L2 * math.cos(q[1])


def z_swf_plus(q):  # wrong: the swing leg added
    return L1 * math.cos(q[0]) + L2 * math.cos(q[1])


half = math.asin(0.15 / L1)  # the legs span 0.3 m: sin(q1) = 0.15 / l1

# --- 02 dynamics ---------------------------------------------------------------------------------------------


def V(q):
    hip_z = L1 * math.cos(q[0])
    return G0 * (M1 * hip_z / 2 + M2 * (hip_z - L2 / 2 * math.cos(q[1])) + M3 * (hip_z + L3 / 2 * math.cos(q[2])))


def V_full_lengths(q):  # wrong: the masses at the ends of the links
    hip_z = L1 * math.cos(q[0])
    return G0 * (M1 * hip_z + M2 * (hip_z - L2 * math.cos(q[1])) + M3 * (hip_z + L3 * math.cos(q[2])))


def G(q):
    return np.array([-G0 * (M1 / 2 + M2 + M3) * L1 * math.sin(q[0]),
                     G0 * M2 * L2 / 2 * math.sin(q[1]),
                     -G0 * M3 * L3 / 2 * math.sin(q[2])])


def G_flipped(q):  # wrong: the sign of the report's eq. 2
    return -G(q)


# --- 03 impact ---------------------------------------------------------------------------------------------


def _loss(a):
    from bipedlab import kinetic_energy_loss  # the student may use the package's loss: the exercise is the search

    return kinetic_energy_loss([a, -a, math.pi / 10], [1.0, 0.0, 0.0])


def max_loss_alpha():
    grid = np.linspace(0.01, math.pi / 2 - 0.01, 2001)
    a = grid[np.argmax([_loss(x) for x in grid])]
    from scipy.optimize import minimize_scalar

    return minimize_scalar(lambda x: -_loss(x), bracket=(a - 0.01, a, a + 0.01), tol=1e-12).x


# --- 04 integrators ---------------------------------------------------------------------------------------------


def semi_implicit_step(f, t, x, dt):
    n = len(x) // 2
    v = x[n:] + dt * f(t, x)[n:]
    return np.concatenate([x[:n] + dt * v, v])


def explicit_step(f, t, x, dt):  # wrong: explicit Euler
    return x + dt * f(t, x)


def rk4_order():
    from bipedlab.course.integrators import Oscillator, integrate, rk4

    osc = Oscillator()
    errors = [abs(integrate(rk4, osc.rhs, osc.x0, dt, 5.0).x[-1, 0] - osc.exact(5.0)[0]) for dt in (0.05, 0.025)]
    return math.log2(errors[0] / errors[1])


# --- 05 virtual constraints ---------------------------------------------------------------------------------------------


def y(q):
    return np.array([q[2] - ALPHA, -q[1] - q[0]])


def y_wrong(q):  # wrong: y2 = q2 - q1
    return np.array([q[2] - ALPHA, q[1] - q[0]])


def reward_by_hand():
    from bipedlab import analyse, default_walk

    m = analyse(default_walk())
    return abs(0.4 - m.mean_velocity) + 0.5 * m.effort / m.distance


def steps_to_shrink():
    from bipedlab.analysis.limit_cycle import limit_cycle

    rho = max(abs(limit_cycle().eigenvalues))
    n = 1
    while rho**n > 1e-3:
        n += 1
    return n


# --- 06 virtual model control ---------------------------------------------------------------------------------------------


B_MATRIX = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]])


def pseudo_inverse():
    return np.linalg.inv(B_MATRIX.T @ B_MATRIX) @ B_MATRIX.T


VMC_Q, VMC_DQ = np.array([0.1, -0.25, 0.2]), np.array([0.5, 1.0, -1.0])


def vmc_torque():
    from bipedlab.controllers.vmc import VMCOscillators
    from bipedlab.three_link.kinematics import task_space_jacobian

    F = VMCOscillators().task_forces(VMC_Q, VMC_DQ)
    return pseudo_inverse() @ task_space_jacobian(VMC_Q).T @ F


def vmc_torque_without_pinv():  # wrong: J^T F, first two entries
    from bipedlab.controllers.vmc import VMCOscillators
    from bipedlab.three_link.kinematics import task_space_jacobian

    return (task_space_jacobian(VMC_Q).T @ VMCOscillators().task_forces(VMC_Q, VMC_DQ))[:2]


def pd_push_by_bisection():
    from bipedlab import COURSE_DQ0, COURSE_Q0, Push, default_walk, simulate
    from bipedlab.analysis.robustness import step_midpoint

    onset = step_midpoint(default_walk(5), 5)

    def survived(force):
        run = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 40, push=Push((force, 0.0), start=onset))
        return int(np.sum(run.impact_times > onset + 0.2)) >= 10

    lo, hi = 0.0, 20.0
    while survived(hi):  # march up in 20 N steps to the first failure, then bisect
        lo, hi = hi, hi + 20.0
    while hi - lo > 1.0:
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if survived(mid) else (lo, mid)
    return lo


# --- 07 continuous model ---------------------------------------------------------------------------------------------


def contact_force(z, xdot, zdot):
    k, d_x, d_z, a = 100.0, 1e4, 1e5, 1000.0
    fx = -d_x * xdot / (1 + math.exp(a * z))
    fz = -k * math.exp(-a * z) * z - d_z * min(zdot, 0.0) / (1 + math.exp(a * z))
    return np.clip([fx, fz], -5000.0, 5000.0)


def contact_force_unsaturated(z, xdot, zdot):  # wrong: no saturation
    k, d_x, d_z, a = 100.0, 1e4, 1e5, 1000.0
    return np.array([-d_x * xdot / (1 + math.exp(a * z)),
                     -k * math.exp(-a * z) * z - d_z * min(zdot, 0.0) / (1 + math.exp(a * z))])


def contact_force_two_sided(z, xdot, zdot):  # wrong: eq. 46's damper, also while the foot rises
    k, d_x, d_z, a = 100.0, 1e4, 1e5, 1000.0
    return np.clip([-d_x * xdot / (1 + math.exp(a * z)),
                    -k * math.exp(-a * z) * z - d_z * zdot / (1 + math.exp(a * z))], -5000.0, 5000.0)


def rk4_step_limit():
    from bipedlab.course.integrators import stability_limit
    from bipedlab import continuous as cm

    x = cm.standing_state(q_legs=0.15)
    x[6] = -0.01
    eig = np.linalg.eigvals(cm.dynamics_jacobian(x))
    return stability_limit("rk4", complex(eig[np.argmax(np.abs(eig))]))


def euler_step_limit():  # wrong: explicit Euler's 2 / |lambda|
    from bipedlab import continuous as cm

    x = cm.standing_state(q_legs=0.15)
    x[6] = -0.01
    return 2.0 / np.max(np.abs(np.linalg.eigvals(cm.dynamics_jacobian(x))))


REFERENCE = {
    "01.jacobian_entry": sp.diff(z_t, q3),
    "01.swing_foot_height": z_swf,
    "01.double_support_ik": [half, -half, 0.0],
    "02.mass_matrix_entry": (M1 / 4 + M2 + M3) * L1**2,
    "02.potential_energy": V,
    "02.gravity_vector": G,
    "03.clearance_vs_step_length": "shrink",  # the catch depth 0.01 cos q1- shrinks as q1- grows
    "03.loss_at_double_speed": "same",  # eq. 8 is linear in dq-: T+ / T- does not depend on the speed
    "03.max_loss_alpha": max_loss_alpha,
    "04.semi_implicit_euler": semi_implicit_step,
    "04.euler_limit_vs_stiffness": 0.5,  # dt < 2 sigma / |lambda|^2 = d / k: halves when k doubles
    "04.rk4_order": rk4_order,
    "05.outputs": y,
    "05.reward": reward_by_hand,
    "05.tune_for_half_metre": VirtualConstraintPD(alpha=0.03),
    "05.limit_cycle_steps": steps_to_shrink,
    "05.where_the_clearance_goes": "impact loss",  # Delta E = 0 per period: loss = motor work + clearance
    "06.sample_period": 5,
    "06.vmc_torque": vmc_torque,
    "06.pd_push": pd_push_by_bisection,
    "06.push_friction": "yes",
    "07.contact_force": contact_force,
    "07.rk4_step_limit": rk4_step_limit,
    "07.ground_step_limit_factors": [1.0, 0.5],  # the damper sets the fastest rate, lambda ~ -d_z / m
    "07.first_gait_on_coulomb_floor": "falls",  # it drew |f_x| / f_z = 3.2 from the report's floor, mu = 0.8
}
"""The right answer per exercise; a zero-argument function stands for the value it computes."""

WRONG = {
    "01.jacobian_entry": [sp.Integer(0), -sp.diff(z_t, q3), lambda q: L3 * math.cos(q[2])],
    "01.swing_foot_height": [z_swf_plus],
    "01.double_support_ik": [[-half, half, 0.0], [half, half, 0.0]],
    "02.mass_matrix_entry": [M1 * (L1 / 2) ** 2, (M1 + M2 + M3) * L1**2],
    "02.potential_energy": [V_full_lengths],
    "02.gravity_vector": [G_flipped],
    "03.clearance_vs_step_length": ["grow", "same", " Shrinks", 2.88],
    "03.loss_at_double_speed": ["larger", "smaller", "half", 0.279],
    "03.max_loss_alpha": [math.pi / 4, 0.85, 0.3254, 45.6],
    "04.semi_implicit_euler": [explicit_step],
    "04.euler_limit_vs_stiffness": [1 / math.sqrt(2), 2.0, 1.0, 0.25],
    "04.rk4_order": [5.0, 2.0],
    "05.outputs": [y_wrong],
    "05.reward": [0.47, abs(0.4 - 0.87)],
    "05.tune_for_half_metre": [VirtualConstraintPD(), VirtualConstraintPD(alpha=0.4), "fast"],
    "05.limit_cycle_steps": [5, 3.5],
    "05.where_the_clearance_goes": ["motor work", "equal", "clearance"],
    "06.sample_period": [1, 20, 50, 0.005, 10],
    "06.vmc_torque": [vmc_torque_without_pinv, [30.0, 30.0]],
    "06.pd_push": [98.0, -44.0, 20.0],
    "06.push_friction": ["no", True],
    "07.contact_force": [contact_force_unsaturated, contact_force_two_sided],
    "07.ground_step_limit_factors": [[1 / math.sqrt(2), 1 / math.sqrt(2)], [0.5, 1.0], [1.0, 1.0], [0.5, 0.25]],
    "07.rk4_step_limit": [euler_step_limit, 1.0 / 7696.0],
    "07.first_gait_on_coulomb_floor": ["walks", "slips", 0.8],
}
"""Typical wrong answers per exercise (each must be judged wrong)."""
