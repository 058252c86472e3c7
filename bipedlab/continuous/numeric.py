"""The continuous model evaluated with numpy: kinematics, M, C, G, energies and the state derivative
(report eq. 31-48), lambdified from the sympy derivation of :mod:`bipedlab.continuous.symbolic`."""
from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Callable

import numpy as np
import sympy as sp

from bipedlab.continuous.contact import numpy_contact
from bipedlab.continuous.params import ContinuousParams, continuous_params
from bipedlab.continuous.state import NQ, NX, full_input, full_state
from bipedlab.continuous.symbolic import (
    INPUT_MATRIX, JACOBIAN_POINTS, POINT_NAMES, HipBaseMatrices, lambdified, symbolic_hip_base_matrices,
    symbolic_model, symbolic_points, symbols)
from bipedlab.validation import as_rows, as_vector, choice


@dataclass(frozen=True)
class NumpyModel:
    """The numpy functions of the model; arguments q, dq (5 each), model_args (ContinuousParams.model_args),
    legs (2)."""

    points: Callable  # (q, model_args, legs) -> (8, 2) positions of POINT_NAMES
    jacobians: Callable  # (q, model_args, legs) -> [(2, 5)] of JACOBIAN_POINTS
    M: Callable  # (q, model_args)
    C: Callable  # (q, dq, model_args)
    G: Callable  # (q, model_args)
    T: Callable  # (q, dq, model_args)
    V: Callable  # (q, model_args)
    M_bias: Callable  # (q, dq, model_args) -> (M, C dq + G)
    M_hip: Callable  # (q, model_args)
    G_hip: Callable  # (q, model_args)


def _model_terms():
    s = symbolic_model()
    sym = symbols()
    return s, sym.q, sym.dq, sym.model, sym.legs


def _point_terms():
    sym = symbols()
    return symbolic_points("com"), sym.q, sym.model, sym.legs


@cache
def numpy_model() -> NumpyModel:
    """Lambdify the model once per process (cached; the generated code also on disk: each expression is
    derived inside its build function, only when the disk cache has no entry)."""
    def model_function(name, args_and_expr):
        def build():
            s, q, dq, model, legs = _model_terms()
            return args_and_expr(s, q, dq, model)
        return lambdified(f"continuous_{name}", build)

    def hip_function(name):
        def build():
            hip_base = symbolic_hip_base_matrices()
            sym = symbols()
            return (sym.q, sym.model), getattr(hip_base, name)
        return lambdified(f"continuous_{name}_hip", build)

    def points():
        pts, q, model, legs = _point_terms()
        return (q, model, legs), sp.Matrix.hstack(*[pts[n] for n in POINT_NAMES]).T

    def jacobians():
        pts, q, model, legs = _point_terms()
        return (q, model, legs), [pts[n].jacobian(q) for n in JACOBIAN_POINTS]

    return NumpyModel(
        points=lambdified("continuous_points", points),
        jacobians=lambdified("continuous_jacobians", jacobians),
        M=model_function("M", lambda s, q, dq, model: ((q, model), s.M)),
        C=model_function("C", lambda s, q, dq, model: ((q, dq, model), s.C)),
        G=model_function("G", lambda s, q, dq, model: ((q, model), s.G)),
        T=model_function("T", lambda s, q, dq, model: ((q, dq, model), s.T)),
        V=model_function("V", lambda s, q, dq, model: ((q, model), s.V)),
        M_bias=model_function("M_bias", lambda s, q, dq, model: ((q, dq, model), (s.M, s.C * dq + s.G))),
        M_hip=hip_function("M"),
        G_hip=hip_function("G"),
    )


def _q(q):
    return as_vector(q, NQ, "q")


def _legs(legs, p: ContinuousParams):
    if legs is None:
        return np.array([p.biped.l1, p.biped.l2])
    return as_vector(legs, 2, "legs")


def mass_matrix(q, params: ContinuousParams | None = None) -> np.ndarray:
    """M(q) of eq. 40 in the coordinates of eq. 30 [kg, kg m, kg m^2]; block-diagonal (mass, M_qq)."""
    p = continuous_params(params)
    return np.asarray(numpy_model().M(_q(q), p.model_args()), dtype=float)


def mass_matrix_determinant(q, params: ContinuousParams | None = None) -> float:
    """det M(q); zero for point masses (``inertia="point"``) when the three links are parallel."""
    return float(np.linalg.det(mass_matrix(q, params)))


def coriolis_matrix(q, dq, params: ContinuousParams | None = None) -> np.ndarray:
    """C(q, dq) of eq. 40 (Christoffel form, M_dot - 2C skew-symmetric)."""
    p = continuous_params(params)
    return np.asarray(numpy_model().C(_q(q), as_vector(dq, NQ, "dq"), p.model_args()), dtype=float)


def gravity_vector(q, params: ContinuousParams | None = None) -> np.ndarray:
    """G(q) = dV/dq [N, N m]; [0, m g, 0, 0, 0] in centre-of-mass coordinates."""
    p = continuous_params(params)
    return np.asarray(numpy_model().G(_q(q), p.model_args()), dtype=float).reshape(NQ)


def hip_base_matrices(q, params: ContinuousParams | None = None) -> HipBaseMatrices:
    """(M, G) for q = [x_h, z_h, q1, q2, q3], the hip as the base; the report's printed M and G are these
    evaluated at the link angles + pi (every link direction reversed)."""
    p = continuous_params(params)
    n = numpy_model()
    q = _q(q)
    return HipBaseMatrices(np.asarray(n.M_hip(q, p.model_args()), dtype=float),
                           np.asarray(n.G_hip(q, p.model_args()), dtype=float).reshape(NQ))


def kinetic_energy(q, dq, params: ContinuousParams | None = None) -> float:
    """T [J] of eq. 37 (with the 1/2 the report omits)."""
    p = continuous_params(params)
    return float(numpy_model().T(_q(q), as_vector(dq, NQ, "dq"), p.model_args()))


def potential_energy(q, params: ContinuousParams | None = None) -> float:
    """V = sum m_i g z_i [J] (eq. 38)."""
    p = continuous_params(params)
    return float(numpy_model().V(_q(q), p.model_args()))


def total_energy(q, dq, params: ContinuousParams | None = None) -> float:
    """T + V [J] (no energy is stored in the ground: the contact law has no potential)."""
    return kinetic_energy(q, dq, params) + potential_energy(q, params)


@dataclass(frozen=True)
class ContinuousPoints:
    """Positions [m] of the named points (each shape (2,) = (x, z)) of one configuration."""

    hip: np.ndarray
    foot1: np.ndarray
    foot2: np.ndarray
    torso_tip: np.ndarray
    mass1: np.ndarray
    mass2: np.ndarray
    mass3: np.ndarray
    com: np.ndarray


def forward_kinematics(q, params: ContinuousParams | None = None, legs=None) -> ContinuousPoints:
    """Eq. 31-35 (derived): the points for q = [x_g, z_g, q1, q2, q3] and leg lengths ``legs`` (default
    l1, l2)."""
    p = continuous_params(params)
    arr = np.asarray(numpy_model().points(_q(q), p.model_args(), _legs(legs, p)), dtype=float)
    return ContinuousPoints(**{name: arr[i] for i, name in enumerate(POINT_NAMES)})


def points_of_samples(x, params: ContinuousParams | None = None) -> np.ndarray:
    """(n, 8, 2) the positions [m] of POINT_NAMES at the states ``x`` (n, 12), the leg lengths from each
    state: the function of :func:`forward_kinematics` called once on the columns of ``x`` instead of once
    per sample (it is element-wise, so numpy gives the same numbers; a test holds them equal to the last bit),
    for the samples of a run (the gait clock, the step count)."""
    p = continuous_params(params)
    x = as_rows(x, NX, "x (the samples, rows [q, q_dot, L1, L2])")
    columns = np.ascontiguousarray(x.T)
    arr = np.asarray(numpy_model().points(columns[:5], p.model_args(), columns[10:12]), dtype=float)
    return np.moveaxis(arr.reshape(len(POINT_NAMES), 2, len(x)), -1, 0)


def point_jacobian(point: str, q, params: ContinuousParams | None = None, legs=None) -> np.ndarray:
    """d(point)/dq, shape (2, 5), for point in ``JACOBIAN_POINTS`` (the rows of the report's J, eq. 44)."""
    choice(point, "point", JACOBIAN_POINTS)
    p = continuous_params(params)
    jac = numpy_model().jacobians(_q(q), p.model_args(), _legs(legs, p))
    return np.asarray(jac[JACOBIAN_POINTS.index(point)], dtype=float)


def _rhs(p: ContinuousParams):
    m_bias = numpy_model().M_bias
    contact = numpy_contact()
    margs = p.model_args()
    cargs = p.contact_args()

    def rhs(t, x, w):
        q = x[:5]
        dq = x[5:10]
        M, bias = m_bias(q, dq, margs)
        Q = contact(q, dq, margs, x[10:12], w[2:4], cargs).generalized
        tau = INPUT_MATRIX @ w[:2] + Q - np.asarray(bias, dtype=float).reshape(5)
        ddq = np.linalg.solve(np.asarray(M, dtype=float), tau)
        return np.concatenate((dq, ddq, w[2:4]))

    return rhs


def state_derivative(x, w=None, params: ContinuousParams | None = None) -> np.ndarray:
    """x_dot for x = [q, dq, L1, L2] and w = [u1, u2, L1_dot, L2_dot] (eq. 48 plus the leg rates).

    The torques are used as given (limits are the caller's); ``w`` may also be the two torques only.
    """
    p = continuous_params(params)
    return _rhs(p)(0.0, full_state(x, p), full_input(w))


def numpy_rhs(params: ContinuousParams | None = None, w=None) -> Callable[[float, np.ndarray], np.ndarray]:
    """f(t, x) with the input ``w`` held (for the explicit steppers of :mod:`bipedlab.course.integrators`)."""
    p = continuous_params(params)
    w = full_input(w)
    rhs = _rhs(p)
    return lambda t, x: rhs(t, x, w)
