"""The continuous model as CasADi functions (for CVODES and the NMPC), lambdified from the same sympy
expressions as the numpy back-end (:mod:`bipedlab.continuous.symbolic`, :mod:`bipedlab.continuous.contact`).

Converting the sympy expressions into CasADi expressions costs seconds of CPU in every process, so the
converted functions are kept on disk, next to the compiled NLPs (``$BIPEDLAB_CASADI_CACHE``, else
``<cache root>/casadi``, :func:`bipedlab.config.cache_dir`), as CasADi's own serialisation
(``Function.save`` / ``Function.load``). The model parameters (masses, lengths, inertias, the contact
constants) are symbolic inputs of the stored functions, so one file serves every ContinuousParams and the
key holds only what changes the expressions: the kind of function, the smoothing of the contact law, the
CasADi version and a hash of the sources that derive the model (:func:`bipedlab.lambdify_cache.source_digest`
of this folder). A warm process loads them in milliseconds and imports no sympy for them; a damaged entry is
rebuilt, and a switched-off (``off``) or unwritable cache only costs the time.
"""
from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np

from bipedlab import config
from bipedlab.continuous.params import DEFAULT_CONTINUOUS_PARAMS, ContinuousParams, continuous_params
from bipedlab.continuous.state import NX, NW, full_input, full_state

MODEL_FUNCTIONS = ("dynamics", "points", "forces", "inertia")
"""The CasADi model functions kept on disk: ``dynamics(x, w, model_args, contact_args) -> x_dot``,
``inertia(x, model_args) -> (M (5 x 5), bias (5))`` the mass matrix and C(q, q_dot) q_dot + G(q) of eq. 42
without the contact (for a predictor that holds a foot instead of a soft contact law),
``points(x, model_args) -> (8 x 2)`` positions of :data:`bipedlab.continuous.symbolic.POINT_NAMES` and
``forces(x, w, model_args, contact_args) -> (2 x 2)`` the ground force on each foot (rows foot 1, foot 2;
the report's law, as :func:`bipedlab.continuous.contact.ground_forces`)."""
N_MODEL_ARGS = len(DEFAULT_CONTINUOUS_PARAMS.model_args())
N_CONTACT_ARGS = len(DEFAULT_CONTINUOUS_PARAMS.contact_args())


def casadi_modules() -> list:
    """The namespace lambdify prints the sympy model against for CasADi symbols (every CasADi back-end uses it).
    Abs is named explicitly: the builtin abs() that lambdify prints fails on an SX in CasADi 3.6.0 (no __abs__)."""
    import casadi as ca

    return [{"sin": ca.sin, "cos": ca.cos, "exp": ca.exp, "tanh": ca.tanh, "sqrt": ca.sqrt, "Abs": ca.fabs}, "math"]


def _lambdified_model(smooth_eps: float | None):
    """The sympy model lambdified for CasADi symbols (its generated code cached by the lambdify cache)."""
    from bipedlab.continuous.contact import symbolic_contact
    from bipedlab.continuous.symbolic import POINT_NAMES, lambdified, symbolic_model, symbolic_points, symbols

    # each expression is derived inside its build function: only when the lambdify cache has no entry
    modules = casadi_modules()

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

    def feet():
        s, q, dq, model, legs, dlegs, contact_args = model_terms()
        return (q, dq, model, legs, dlegs, contact_args), symbolic_contact(None).feet.tolist()

    def points():
        s, q, dq, model, legs, *_ = model_terms()
        return (q, model, legs), [list(symbolic_points("com")[n]) for n in POINT_NAMES]

    contact_name = "casadi_contact" if smooth_eps is None else f"casadi_contact_smooth_{float(smooth_eps)!r}"
    return {
        "M": lambdified("casadi_M", mass_matrix, modules),
        "bias": lambdified("casadi_bias", bias, modules),
        "contact": lambdified(contact_name, contact, modules),
        "points": lambdified("casadi_points", points, modules),
        "feet": lambdified("casadi_feet", feet, modules),
    }


def build_model_function(kind: str, smooth_eps: float | None):
    """Convert the sympy model into the CasADi function ``kind`` (one of :data:`MODEL_FUNCTIONS`), its
    parameters symbolic. What a warm disk cache saves (:func:`model_function`)."""
    import casadi as ca

    from bipedlab.continuous.symbolic import INPUT_MATRIX

    lam = _lambdified_model(smooth_eps if kind == "dynamics" else None)
    x = ca.SX.sym("x", NX)
    margs_sym = ca.SX.sym("model_args", N_MODEL_ARGS)
    q = [x[i] for i in range(5)]
    margs = [margs_sym[i] for i in range(N_MODEL_ARGS)]
    if kind == "points":
        rows = lam["points"](q, margs, [x[10], x[11]])
        return ca.Function("continuous_points", [x, margs_sym], [ca.blockcat(rows)], ["x", "model_args"],
                           ["points"])
    dq = [x[5 + i] for i in range(5)]
    if kind == "inertia":
        return ca.Function("continuous_inertia", [x, margs_sym], [ca.blockcat(lam["M"](q, margs)),
                                                                  ca.vertcat(*lam["bias"](q, dq, margs))],
                           ["x", "model_args"], ["M", "bias"])
    w = ca.SX.sym("w", NW)
    cargs_sym = ca.SX.sym("contact_args", N_CONTACT_ARGS)
    if kind == "forces":
        rows = lam["feet"](q, dq, margs, [x[10], x[11]], [w[2], w[3]], [cargs_sym[i] for i in range(N_CONTACT_ARGS)])
        return ca.Function("ground_forces_of_params", [x, w, margs_sym, cargs_sym], [ca.blockcat(rows)],
                           ["x", "w", "model_args", "contact_args"], ["forces"])
    M = ca.blockcat(lam["M"](q, margs))
    bias = ca.vertcat(*lam["bias"](q, dq, margs))
    Qc = ca.vertcat(*lam["contact"](q, dq, margs, [x[10], x[11]], [w[2], w[3]],
                                    [cargs_sym[i] for i in range(N_CONTACT_ARGS)]))
    tau = ca.mtimes(ca.DM(INPUT_MATRIX), w[0:2]) + Qc - bias
    # M = blockdiag(m I2, M_qq) in centre-of-mass coordinates: invert the 3x3 block only.
    total_mass = margs[0] + margs[1] + margs[2]
    ddq_base = tau[0:2] / total_mass
    ddq_angles = ca.solve(M[2:5, 2:5], tau[2:5])
    xdot = ca.vertcat(*dq, ddq_base, ddq_angles, w[2], w[3])
    return ca.Function("continuous_dynamics_of_params", [x, w, margs_sym, cargs_sym], [xdot],
                       ["x", "w", "model_args", "contact_args"], ["xdot"])


def model_function_path(kind: str, smooth_eps: float | None) -> Path | None:
    """The file of the stored function ``kind`` (None when the cache is switched off)."""
    import hashlib

    import casadi as ca

    from bipedlab.lambdify_cache import source_digest

    directory = config.cache_dir(config.CASADI_CACHE_ENV_VAR, "casadi")
    if directory is None:
        return None
    eps = "exact" if smooth_eps is None or kind != "dynamics" else repr(float(smooth_eps))
    key = hashlib.sha256("\0".join((kind, eps, ca.__version__, source_digest(str(Path(__file__).parent))))
                         .encode()).hexdigest()[:20]
    return directory / f"model_{kind}_{key}.casadi"


@cache
def model_function(kind: str, smooth_eps: float | None = None):
    """The CasADi model function ``kind`` (:data:`MODEL_FUNCTIONS`), from the disk cache when it holds it,
    else converted from sympy (:func:`build_model_function`) and stored."""
    import casadi as ca

    if kind not in MODEL_FUNCTIONS:
        raise ValueError(f"kind must be one of {MODEL_FUNCTIONS}, got {kind!r}")
    path = model_function_path(kind, smooth_eps)
    if path is not None and path.is_file():
        try:
            return ca.Function.load(str(path))
        except RuntimeError:  # a damaged or truncated entry is rebuilt below
            pass
    function = build_model_function(kind, smooth_eps)
    if path is not None:
        try:
            config.write_atomically(path, lambda temporary: function.save(str(temporary)))
        except (OSError, RuntimeError):  # an unwritable cache only costs the time
            pass
    return function


@cache
def casadi_dynamics(params: ContinuousParams | None = None, smooth_eps: float | None = None):
    """CasADi Function ``f(x[12], w[4]) -> x_dot[12]`` of the same model (SX, for integrators and NMPC).

    ``smooth_eps`` replaces every |a| of the contact law by sqrt(a^2 + eps^2) (a smooth predictor); the
    plant uses ``None`` (the report's law). The parameters of ``params`` are substituted into the stored
    function of :func:`model_function` (CasADi folds the constants).
    """
    import casadi as ca

    p = continuous_params(params)
    x = ca.SX.sym("x", NX)
    w = ca.SX.sym("w", NW)
    xdot = model_function("dynamics", smooth_eps)(x, w, ca.DM(p.model_args()), ca.DM(p.contact_args()))
    return ca.Function("continuous_dynamics", [x, w], [xdot], ["x", "w"], ["xdot"])


@cache
def casadi_inertia(params: ContinuousParams | None = None):
    """CasADi Function ``inertia(x[12]) -> (M (5 x 5), bias (5))``: the mass matrix M(q) and
    C(q, q_dot) q_dot + G(q) of eq. 42 (the contact-free part of the dynamics, M q_ddot + bias = B u + Q)."""
    import casadi as ca

    p = continuous_params(params)
    x = ca.SX.sym("x", NX)
    M, bias = model_function("inertia")(x, ca.DM(p.model_args()))
    return ca.Function("continuous_inertia", [x], [M, bias], ["x"], ["M", "bias"])


def casadi_points(params: ContinuousParams | None = None):
    """CasADi Function ``points(x[12]) -> (8 x 2)`` positions of ``POINT_NAMES``."""
    import casadi as ca

    p = continuous_params(params)
    x = ca.SX.sym("x", NX)
    points = model_function("points")(x, ca.DM(p.model_args()))
    return ca.Function("continuous_points", [x], [points], ["x"], ["points"])


@cache
def casadi_ground_forces(params: ContinuousParams | None = None):
    """CasADi Function ``forces(x[12], w[4]) -> (2 x 2)``: the ground force [N] on each foot, rows foot 1 and
    foot 2, columns f_x, f_z (the report's law with the leg rates w[2:4]; the numbers of
    :func:`bipedlab.continuous.contact.ground_forces`, evaluated without Python per sample: ``.map(n)``)."""
    import casadi as ca

    p = continuous_params(params)
    x = ca.SX.sym("x", NX)
    w = ca.SX.sym("w", NW)
    forces = model_function("forces")(x, w, ca.DM(p.model_args()), ca.DM(p.contact_args()))
    return ca.Function("ground_forces", [x, w], [forces], ["x", "w"], ["forces"])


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
