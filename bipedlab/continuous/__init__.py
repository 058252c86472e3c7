"""The continuous 5-DOF model of notebook 07: the free robot with soft ground contact (report section 3).

One module per concept, each importable on its own:

* :mod:`~bipedlab.continuous.params`: :class:`ContinuousParams` (biped, inertia model, ground constants);
* :mod:`~bipedlab.continuous.state`: the state and input layout x = [q, dq, L1, L2], w = [u1, u2, L1_dot, L2_dot];
* :mod:`~bipedlab.continuous.symbolic`: the sympy derivation, kinematics, M, C, G, B (eq. 30-43);
* :mod:`~bipedlab.continuous.contact`: the ground force law (eq. 44-49), symbolic, numpy, static depth;
* :mod:`~bipedlab.continuous.numeric`: the numpy back-end (kinematics, M, C, G, energies, x_dot);
* :mod:`~bipedlab.continuous.casadi_model`: the CasADi back-end (dynamics, points, exact Jacobian, stiffness);
* :mod:`~bipedlab.continuous.plant`: the CVODES plant, :func:`simulate_continuous`, the standing start, the
  fall rule;
* :mod:`~bipedlab.continuous.touchdown`: the touchdown rule and the step count;
* :mod:`~bipedlab.continuous.drawing`: stick figures on matplotlib axes.

The names below are the model's public API in one namespace (``from bipedlab import continuous as cm``, as
notebook 07 reads it); each is defined in the module listed above.
"""
from bipedlab.continuous.casadi_model import casadi_dynamics, casadi_points, dynamics_jacobian, stiffness
from bipedlab.continuous.contact import ground_forces, static_depth, symbolic_contact, symbolic_ground_force
from bipedlab.continuous.drawing import draw, draw_frames
from bipedlab.continuous.numeric import (
    ContinuousPoints, coriolis_matrix, forward_kinematics, gravity_vector, hip_base_matrices, kinetic_energy,
    mass_matrix, mass_matrix_determinant, numpy_rhs, point_jacobian, potential_energy, state_derivative,
    total_energy)
from bipedlab.continuous.params import DEFAULT_CONTINUOUS_PARAMS, REPORT_PARAMS, ContinuousParams
from bipedlab.continuous.plant import ContinuousSolution, Plant, has_fallen, simulate_continuous, standing_state
from bipedlab.continuous.state import NQ, NW, NX
from bipedlab.continuous.symbolic import (
    INPUT_MATRIX, JACOBIAN_POINTS, POINT_NAMES, symbolic_hip_base_matrices, symbolic_model, symbolic_points,
    symbols)

__all__ = [
    "ContinuousParams", "ContinuousPoints", "ContinuousSolution", "DEFAULT_CONTINUOUS_PARAMS", "INPUT_MATRIX",
    "JACOBIAN_POINTS", "NQ", "NW", "NX", "POINT_NAMES", "Plant", "REPORT_PARAMS", "casadi_dynamics",
    "casadi_points", "coriolis_matrix", "draw", "draw_frames", "dynamics_jacobian", "forward_kinematics",
    "gravity_vector", "ground_forces", "has_fallen", "hip_base_matrices", "kinetic_energy", "mass_matrix",
    "mass_matrix_determinant", "numpy_rhs", "point_jacobian", "potential_energy", "simulate_continuous",
    "standing_state", "state_derivative", "static_depth", "stiffness", "symbolic_contact",
    "symbolic_ground_force", "symbolic_hip_base_matrices", "symbolic_model", "symbolic_points", "symbols",
    "total_energy",
]
