"""The continuous model as CasADi functions (for CVODES and the NMPC), lambdified from the same sympy
expressions as the numpy back-end (:mod:`bipedlab.continuous.symbolic`, :mod:`bipedlab.continuous.contact`).
"""
from __future__ import annotations

from functools import cache

import numpy as np

from bipedlab.continuous.contact import symbolic_contact
from bipedlab.continuous.params import ContinuousParams, continuous_params
from bipedlab.continuous.state import NX, NW, full_input, full_state
from bipedlab.continuous.symbolic import INPUT_MATRIX, POINT_NAMES, lambdified, symbolic_model, symbolic_points, symbols


@cache
def _casadi_functions(smooth_eps: float | None):
    import casadi as ca

    # Abs named explicitly: the builtin abs() that lambdify prints fails on an SX in CasADi 3.6.0 (no __abs__)
    # each expression is derived inside its build function: only when the on-disk cache has no entry
    modules = [{"sin": ca.sin, "cos": ca.cos, "exp": ca.exp, "tanh": ca.tanh, "sqrt": ca.sqrt, "Abs": ca.fabs},
               "math"]

    def model_terms():
        sym = symbols()
        return symbolic_model(), sym.q, sym.dq, sym.model, sym.legs, sym.dlegs, sym.contact

    def mass_matrix():
        s, q, dq, model, *_ = model_terms()
        return (q, model), s.M.tolist()

    def bias():
        s, q, dq, model, *_ = model_terms()
        return (q, dq, model), list(s.C * dq + s.G)

    def contact():
        s, q, dq, model, legs, dlegs, contact_args = model_terms()
        return (q, dq, model, legs, dlegs, contact_args), list(symbolic_contact(smooth_eps).generalized)

    def points():
        s, q, dq, model, legs, *_ = model_terms()
        return (q, model, legs), [list(symbolic_points("com")[n]) for n in POINT_NAMES]

    contact_name = "casadi_contact" if smooth_eps is None else f"casadi_contact_smooth_{float(smooth_eps)!r}"
    return {
        "M": lambdified("casadi_M", mass_matrix, modules),
        "bias": lambdified("casadi_bias", bias, modules),
        "contact": lambdified(contact_name, contact, modules),
        "points": lambdified("casadi_points", points, modules),
    }


@cache
def casadi_dynamics(params: ContinuousParams | None = None, smooth_eps: float | None = None):
    """CasADi Function ``f(x[12], w[4]) -> x_dot[12]`` of the same model (SX, for integrators and NMPC).

    ``smooth_eps`` replaces every |a| of the contact law by sqrt(a^2 + eps^2) (a smooth predictor); the
    plant uses ``None`` (the report's law).
    """
    import casadi as ca

    p = continuous_params(params)
    lam = _casadi_functions(smooth_eps)
    x = ca.SX.sym("x", NX)
    w = ca.SX.sym("w", NW)
    q = [x[i] for i in range(5)]
    dq = [x[5 + i] for i in range(5)]
    legs = [x[10], x[11]]
    dl = [w[2], w[3]]
    margs = p.model_args()
    M = ca.blockcat(lam["M"](q, margs))
    bias = ca.vertcat(*lam["bias"](q, dq, margs))
    Qc = ca.vertcat(*lam["contact"](q, dq, margs, legs, dl, p.contact_args()))
    tau = ca.mtimes(ca.DM(INPUT_MATRIX), w[0:2]) + Qc - bias
    # M = blockdiag(m I2, M_qq) in centre-of-mass coordinates: invert the 3x3 block only.
    ddq_base = tau[0:2] / p.total_mass
    ddq_angles = ca.solve(M[2:5, 2:5], tau[2:5])
    xdot = ca.vertcat(dq[0], dq[1], dq[2], dq[3], dq[4], ddq_base, ddq_angles, w[2], w[3])
    return ca.Function("continuous_dynamics", [x, w], [xdot], ["x", "w"], ["xdot"])


def casadi_points(params: ContinuousParams | None = None):
    """CasADi Function ``points(x[12]) -> (8 x 2)`` positions of ``POINT_NAMES``."""
    import casadi as ca

    p = continuous_params(params)
    x = ca.SX.sym("x", NX)
    rows = _casadi_functions(None)["points"]([x[i] for i in range(5)], p.model_args(), [x[10], x[11]])
    return ca.Function("continuous_points", [x], [ca.blockcat(rows)], ["x"], ["points"])


def dynamics_jacobian(x, w=None, params: ContinuousParams | None = None) -> np.ndarray:
    """The exact Jacobian d x_dot / d x (12 x 12) at (x, w), by CasADi's algorithmic differentiation."""
    import casadi as ca

    p = continuous_params(params)
    f = casadi_dynamics(p)
    xs = ca.SX.sym("x", NX)
    ws = ca.SX.sym("w", NW)
    jac = ca.Function("dynamics_jacobian", [xs, ws], [ca.jacobian(f(xs, ws), xs)])
    return np.asarray(jac(full_state(x, p), full_input(w)), dtype=float)


def stiffness(x, w=None, params: ContinuousParams | None = None) -> float:
    """Largest |eigenvalue| [1/s] of the dynamics Jacobian at (x, w): the step-size limit of explicit
    integrators is of the order of (a few) / stiffness."""
    return float(np.max(np.abs(np.linalg.eigvals(dynamics_jacobian(x, w, params)))))
