"""Lagrangian dynamics of the stance-pinned three-link biped (report eq. 1-4).

T = sum_i 1/2 m_i |r_i_dot|^2 and V = sum_i m_i g z_i over the three mid-link point masses give, through
Lagrange's equations (eq. 3), the swing-phase model of eq. 4

    M(q) q_ddot + C(q, q_dot) q_dot + G(q) = B u,    B = [[1, 0], [0, 1], [-1, -1]],

where u1 acts between torso and stance leg and u2 between torso and swing leg (virtual work
dW = u1 (dq1 - dq3) + u2 (dq2 - dq3)). M is the Hessian of T in q_dot, C is built from the Christoffel
symbols of M (so that M_dot - 2C is skew-symmetric) and G = dV/dq.

Departure from the report: eq. 2 prints q_ddot = M^-1 (tau - C q_dot + G + F); the signs of G (and F) are
wrong. From eq. 1 it is q_ddot = M^-1 (tau - C q_dot - G - F), which is what :func:`forward_dynamics`
computes and what the energy-conservation tests confirm.

The derivation runs once per process (cached) and is turned into numeric functions with
``sympy.lambdify(..., cse=True)``; nothing is re-derived per call.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from bipedlab.lambdify_cache import cached_lambdify
from bipedlab.validation import as_vector, finite_result
from bipedlab.params import params_or_default
from bipedlab.controllers.base import torque_function
from bipedlab.three_link.kinematics import symbolic_points
from bipedlab.three_link.kinematics import symbols
from bipedlab.three_link.rules import INPUT_MATRIX
from bipedlab.params import BipedParams

MASS_POINTS = ("stance_mass", "swing_mass", "torso_mass")


@dataclass(frozen=True)
class SymbolicModel:
    """The swing-phase model as sympy expressions (for display and for code generation).

    ``q``, ``dq``: generalised coordinates and velocities; ``params``: (m1, m2, m3, l1, l2, l3, g);
    ``T``, ``V``: kinetic and potential energy; ``M``, ``C``, ``G``, ``B``: the matrices of eq. 4;
    ``ddq``: not stored (solve M ddq = B u - C dq - G numerically).
    """

    q: sp.Matrix
    dq: sp.Matrix
    params: tuple
    T: sp.Expr
    V: sp.Expr
    M: sp.Matrix
    C: sp.Matrix
    G: sp.Matrix
    B: sp.Matrix


def christoffel_coriolis(M: sp.Matrix, q: sp.Matrix, dq: sp.Matrix) -> sp.Matrix:
    """C_ij = sum_k 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) dq_k: the choice with M_dot - 2C skew."""
    n = M.shape[0]
    C = sp.zeros(n, n)
    for i in range(n):
        for j in range(n):
            C[i, j] = sp.simplify(
                sum(
                    sp.Rational(1, 2) * (M[i, j].diff(q[k]) + M[i, k].diff(q[j]) - M[j, k].diff(q[i])) * dq[k]
                    for k in range(n)
                )
            )
    return C


@cache
def symbolic_model() -> SymbolicModel:
    """Derive T, V, M, C, G, B from the Lagrangian (eq. 3); cached, so it runs once per process."""
    q, dq, par = symbols()
    m = par[:3]
    g = par[6]
    pts = symbolic_points()
    T = sp.Integer(0)
    V = sp.Integer(0)
    for mass, name in zip(m, MASS_POINTS):
        velocity = pts[name].jacobian(q) * dq
        T += sp.Rational(1, 2) * mass * (velocity.T * velocity)[0, 0]
        V += mass * g * pts[name][1]
    T = sp.simplify(T)
    M = sp.simplify(sp.hessian(T, dq))
    C = christoffel_coriolis(M, q, dq)
    G = sp.simplify(sp.Matrix([V]).jacobian(q).T)
    B = sp.Matrix(INPUT_MATRIX.astype(int).tolist())
    return SymbolicModel(q=q, dq=dq, params=par, T=T, V=sp.simplify(V), M=M, C=C, G=G, B=B)


@cache
def _numeric():
    # the model is derived inside build(): only when the on-disk cache has no entry (lambdify_cache)
    def function(name, args_and_expr):
        def build():
            s = symbolic_model()
            return args_and_expr(s, (s.q, s.params), (s.q, s.dq, s.params))
        return cached_lambdify(f"three_link_{name}", build, "numpy", derived_in=__file__)

    return {
        "M": function("M", lambda s, args_q, args_qdq: (args_q, s.M)),
        "C": function("C", lambda s, args_q, args_qdq: (args_qdq, s.C)),
        "G": function("G", lambda s, args_q, args_qdq: (args_q, s.G)),
        "T": function("T", lambda s, args_q, args_qdq: (args_qdq, s.T)),
        "V": function("V", lambda s, args_q, args_qdq: (args_q, s.V)),
        # M and the bias C dq + G together: one call per right-hand-side evaluation.
        "M_bias": function("M_bias", lambda s, args_q, args_qdq: (args_qdq, (s.M, s.C * s.dq + s.G))),
    }


def mass_matrix(q, params: BipedParams | None = None) -> np.ndarray:
    """M(q) of eq. 4 [kg m^2], symmetric positive definite."""
    p = params_or_default(params)
    return np.asarray(_numeric()["M"](as_vector(q, 3, "q"), p.as_tuple()), dtype=float)


def coriolis_matrix(q, dq, params: BipedParams | None = None) -> np.ndarray:
    """C(q, dq) of eq. 4 [kg m^2/s] (Christoffel form)."""
    p = params_or_default(params)
    q, dq = as_vector(q, 3, "q"), as_vector(dq, 3, "dq")
    with np.errstate(all="ignore"):
        C = np.asarray(_numeric()["C"](q, dq, p.as_tuple()), dtype=float)
    return finite_result(C, "coriolis_matrix", q=q, dq=dq)


def gravity_vector(q, params: BipedParams | None = None) -> np.ndarray:
    """G(q) = dV/dq of eq. 4 [N m], shape (3,)."""
    p = params_or_default(params)
    return np.asarray(_numeric()["G"](as_vector(q, 3, "q"), p.as_tuple()), dtype=float).reshape(3)


def input_matrix(params: BipedParams | None = None) -> np.ndarray:
    """B of eq. 4 (dimensionless); u1 acts between torso and stance leg, u2 between torso and swing leg."""
    params_or_default(params)
    return INPUT_MATRIX.copy()


def kinetic_energy(q, dq, params: BipedParams | None = None) -> float:
    """T(q, dq) [J]."""
    p = params_or_default(params)
    q, dq = as_vector(q, 3, "q"), as_vector(dq, 3, "dq")
    with np.errstate(all="ignore"):
        T = float(_numeric()["T"](q, dq, p.as_tuple()))
    return finite_result(T, "kinetic_energy", q=q, dq=dq)


def potential_energy(q, params: BipedParams | None = None) -> float:
    """V(q) [J], zero at z = 0 (ground level of the stance foot)."""
    p = params_or_default(params)
    return float(_numeric()["V"](as_vector(q, 3, "q"), p.as_tuple()))


def total_energy(q, dq, params: BipedParams | None = None) -> float:
    """T + V [J]; conserved in the passive (u = 0) swing phase."""
    return kinetic_energy(q, dq, params) + potential_energy(q, params)


def forward_dynamics(q, dq, u=None, params: BipedParams | None = None) -> np.ndarray:
    """q_ddot [rad/s^2] from M q_ddot = B u - C q_dot - G (eq. 4; the report's eq. 2 has the signs wrong).

    ``u`` is the pair of hip torques [N m] (default zero: the passive swing). It is used as given: the
    torque limit is applied by the simulation.
    """
    p = params_or_default(params)
    q = as_vector(q, 3, "q")
    dq = as_vector(dq, 3, "dq")
    u = np.zeros(2) if u is None else as_vector(u, 2, "u")
    with np.errstate(all="ignore"):  # an overflow is reported below, as an error
        ddq = forward_dynamics_kernel(np.concatenate((q, dq)), u, None, p.as_array())
    return finite_result(ddq, "forward_dynamics", q=q, dq=dq, u=u)


def forward_dynamics_kernel(x, u, tau_extra, model) -> np.ndarray:
    """q_ddot for the state x = [q, dq] and torques u, plus optional extra generalised forces ``tau_extra``
    (e.g. a push, J^T F), with ``model`` = BipedParams.as_array(); no input checks (the scipy engine's
    right-hand side)."""
    M, bias = _numeric()["M_bias"](x[:3], x[3:], model[:7])
    tau = INPUT_MATRIX @ u - np.asarray(bias, dtype=float).reshape(3)
    if tau_extra is not None:
        tau = tau + tau_extra
    return np.linalg.solve(np.asarray(M, dtype=float), tau)


def swing_rhs(params: BipedParams | None = None, controller=None):
    """The first-order right-hand side f(t, x) for x = [q, dq], with an optional ``controller(q, dq) -> u``
    (torques saturated at ``params.torque_limit``, as in a simulation). No per-call input checks: it is an
    integrator's hot loop."""
    p = params_or_default(params)
    model = p.as_array()
    if controller is None:
        return lambda t, x: np.concatenate((x[3:], forward_dynamics_kernel(x, np.zeros(2), None, model)))
    torques = torque_function(controller, p)
    return lambda t, x: np.concatenate((x[3:], forward_dynamics_kernel(x, torques(x), None, model)))
