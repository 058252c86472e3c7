"""The continuous five-coordinate biped with soft ground contact (report section 3.2, eq. 30-49).

The robot is a free body: q = [x_g, z_g, q1, q2, q3] (eq. 30), the centre of mass and the three link
angles (same angle conventions as the hybrid model: measured from the vertical, positive from +z towards
+x; q1 and q2 are the foot->hip directions of legs 1 and 2, q3 the hip->tip direction of the torso). There
is no stance or swing leg: the ground is a force field acting on each foot.

* Kinematics (eq. 31-35): mass points at the link mid-points, hip = centre of mass - Delta(q1, q2, q3),
  feet at hip - L_i e(q_i), torso tip at hip + l3 e(q3), e(a) = (sin a, cos a).
* Dynamics (eq. 37-42): T = sum 1/2 m_i |r_i_dot|^2 + 1/2 I_i q_i_dot^2, V = sum m_i g z_i, Lagrange's
  equations give M(q) q_ddot + C(q, q_dot) q_dot + G(q) = B u + Q_contact; B by virtual work (eq. 43),
  B = [[0, 0], [0, 0], [1, 0], [0, 1], [-1, -1]].
* Ground reaction (eq. 46 and 49) on each foot, saturated component-wise at +-force_limit:
  f_x = -d_x x_dot / (1 + e^{alpha z}),
  f_z = -k e^{-beta z} z - d_z min(z_dot, 0) / (1 + e^{gamma z})   (eq. 49; eq. 46 uses z_dot instead),
  applied through the foot Jacobians, Q_contact = sum_i J_i^T f_i (eq. 44).

Departures from the report, each switchable:

* ``inertia="rods"`` (default) gives each link the inertia of a uniform rod about its centre, m l^2 / 12.
  With the report's point masses and massless links (``inertia="point"``) M(q) is singular whenever the
  three links are parallel (q1 = q2 = q3 mod pi, e.g. mid-stance with an upright torso): the massless hip can
  then move sideways while every mass stays put. See :func:`mass_matrix_determinant`.
* Leg lengths L1, L2 enter the foot positions only (report section 3.3, eq. 50: massless extensions); they
  are states of the simulation with rates as inputs, and equal l1, l2 unless a controller changes them.
  The foot velocity includes the extension rate, r_foot_dot = J q_dot - L_dot e(q).
* The report prints eq. 32 with m2 x2 twice and eq. 33 without the factor 1/2 of the mid-point masses, and
  eq. 37 without the 1/2 of the kinetic energy; the expressions here are derived (the tests check them).
* The report's printed M and G (section 3.2.2) are not in the coordinates of eq. 30: they are the matrices
  for the hip as the base, q = [x_h, z_h, q1, q2, q3], with every link direction reversed (q_i -> q_i + pi).
  In centre-of-mass coordinates M is block-diagonal and G = [0, m g, 0, 0, 0]. See
  :func:`hip_base_matrices`.
* The saturation level is not given in the report; ``force_limit`` = 5000 N per component (about 16 body
  weights) is our choice.

Everything is derived once with sympy and turned into numeric functions with ``sympy.lambdify(...,
cse=True)``, both for numpy and for CasADi (the same expressions), so the simulation, the tests and the
NMPC predictor cannot disagree.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from functools import cache
from typing import Callable

import numpy as np
import sympy as sp

from bipedlab.validation import as_vector, real_number
from bipedlab.three_link.dynamics import christoffel_coriolis
from bipedlab.params import DEFAULT_PARAMS, BipedParams

NQ = 5
NX = 12  # [q (5), q_dot (5), L1, L2]
NW = 4  # [u1, u2, L1_dot, L2_dot]
COORDINATES = ("x_g", "z_g", "q1", "q2", "q3")
POINT_NAMES = ("hip", "foot1", "foot2", "torso_tip", "mass1", "mass2", "mass3", "com")
JACOBIAN_POINTS = ("hip", "foot1", "foot2", "torso_tip")
INERTIA_MODELS = ("point", "rods")
DAMPER_MODELS = ("one_sided", "two_sided")

INPUT_MATRIX = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]])
INPUT_MATRIX.setflags(write=False)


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


def _params(params) -> ContinuousParams:
    if params is None:
        return DEFAULT_CONTINUOUS_PARAMS
    if not isinstance(params, ContinuousParams):
        raise TypeError(f"params must be a ContinuousParams, got {type(params).__name__}")
    return params


# --------------------------------------------------------------------------------------------- symbols
@cache
def symbols():
    """sympy symbols: q, dq (5 each), model parameters, leg lengths and rates, contact parameters."""
    q = sp.Matrix(sp.symbols("x_g z_g q1 q2 q3", real=True))
    dq = sp.Matrix(sp.symbols("dx_g dz_g dq1 dq2 dq3", real=True))
    model = sp.symbols("m1 m2 m3 l1 l2 l3 g I1 I2 I3", nonnegative=True)
    legs = sp.Matrix(sp.symbols("L1 L2", positive=True))
    dlegs = sp.Matrix(sp.symbols("dL1 dL2", real=True))
    contact = sp.symbols("k d_x d_z alpha beta gamma F_max one_sided", nonnegative=True)
    return q, dq, model, legs, dlegs, contact


def _e(angle):
    return sp.Matrix([sp.sin(angle), sp.cos(angle)])


@cache
def symbolic_points(base: str = "com") -> dict[str, sp.Matrix]:
    """Positions of the hip, feet, torso tip, mass points and centre of mass (eq. 31-35, derived).

    ``base="com"``: the coordinates of eq. 30 (q[0:2] is the centre of mass). ``base="hip"``: q[0:2] is the
    hip (the coordinates in which the report's printed M and G are written, up to q_i -> q_i + pi).
    """
    q, _, (m1, m2, m3, l1, l2, l3, _, _, _, _), legs, _, _ = symbols()
    mass = m1 + m2 + m3
    base_point = sp.Matrix([q[0], q[1]])
    # eq. 33, derived: the mid-point masses give l_i / 2 (the report prints l_i).
    delta = (m3 * l3 / 2 * _e(q[4]) - m1 * l1 / 2 * _e(q[2]) - m2 * l2 / 2 * _e(q[3])) / mass
    if base == "com":
        hip = base_point - delta
    elif base == "hip":
        hip = base_point
    else:
        raise ValueError(f"base must be 'com' or 'hip', got {base!r}")
    return {
        "hip": hip,
        "foot1": hip - legs[0] * _e(q[2]),
        "foot2": hip - legs[1] * _e(q[3]),
        "torso_tip": hip + l3 * _e(q[4]),
        "mass1": hip - l1 / 2 * _e(q[2]),
        "mass2": hip - l2 / 2 * _e(q[3]),
        "mass3": hip + l3 / 2 * _e(q[4]),
        "com": hip + delta,
    }


@dataclass(frozen=True)
class SymbolicContinuousModel:
    """The continuous model as sympy expressions: T, V, M, C, G, B (eq. 37-43)."""

    q: sp.Matrix
    dq: sp.Matrix
    params: tuple
    T: sp.Expr
    V: sp.Expr
    M: sp.Matrix
    C: sp.Matrix
    G: sp.Matrix
    B: sp.Matrix


def _lagrangian_terms(base: str):
    q, dq, model, _, _, _ = symbols()
    m = model[:3]
    g = model[6]
    inertia = model[7:10]
    pts = symbolic_points(base)
    T = sp.Integer(0)
    V = sp.Integer(0)
    for i, name in enumerate(("mass1", "mass2", "mass3")):
        v = pts[name].jacobian(q) * dq
        T += sp.Rational(1, 2) * m[i] * (v.T * v)[0, 0] + sp.Rational(1, 2) * inertia[i] * dq[2 + i] ** 2
        V += m[i] * g * pts[name][1]
    return T, V


@cache
def symbolic_model() -> SymbolicContinuousModel:
    """Derive T, V, M, C, G, B in the centre-of-mass coordinates of eq. 30; cached (runs once)."""
    q, dq, model, _, _, _ = symbols()
    T, V = _lagrangian_terms("com")
    M = sp.hessian(T, dq).applyfunc(lambda e: sp.trigsimp(sp.expand(e)))
    C = christoffel_coriolis(M, q, dq)
    G = sp.Matrix([V]).jacobian(q).T.applyfunc(sp.simplify)
    B = sp.Matrix(INPUT_MATRIX.astype(int).tolist())
    return SymbolicContinuousModel(q=q, dq=dq, params=model, T=T, V=sp.simplify(V), M=M, C=C, G=G, B=B)


@cache
def symbolic_hip_base_matrices() -> tuple[sp.Matrix, sp.Matrix]:
    """M and G with the hip as the base, q = [x_h, z_h, q1, q2, q3] (the report's printed matrices)."""
    q, dq, _, _, _, _ = symbols()
    T, V = _lagrangian_terms("hip")
    M = sp.hessian(T, dq).applyfunc(sp.simplify)
    G = sp.Matrix([V]).jacobian(q).T.applyfunc(sp.simplify)
    return M, G


def _smooth_abs(expr, eps):
    return expr.replace(sp.Abs, lambda a: sp.sqrt(a**2 + eps**2))


@cache
def symbolic_ground_force() -> tuple[sp.Matrix, tuple]:
    """The ground force (eq. 46/49) on a point at height z with velocity (x_dot, z_dot), saturated.

    min(z_dot, 0) = (z_dot - |z_dot|) / 2 and the saturation clip(f, -F, F) = (|f + F| - |f - F|) / 2 are
    written with |.| so that one expression serves numpy, CasADi and the smoothed predictor.
    1 / (1 + e^{a z}) is written as (1 - tanh(a z / 2)) / 2 (the same function, without overflow).
    """
    z, xd, zd = sp.symbols("z xdot zdot", real=True)
    k, d_x, d_z, alpha, beta, gamma, F, one_sided = symbols()[5]

    def sigmoid_below(a):  # 1 / (1 + exp(a z))
        return (1 - sp.tanh(a * z / 2)) / 2

    zd_damped = zd - one_sided * (zd + sp.Abs(zd)) / 2  # min(zd, 0) when one_sided = 1 (eq. 49)
    fx = -d_x * sigmoid_below(alpha) * xd
    # e^{-beta z}, with its exponent capped at 40 (a depth of 40 / beta) so that it never overflows; the
    # force is saturated long before (k e^40 z >> force_limit), so the law is unchanged.
    exponent = -beta * z
    exponent = (exponent + 40 - sp.Abs(exponent - 40)) / 2
    fz = -k * sp.exp(exponent) * z - d_z * sigmoid_below(gamma) * zd_damped

    def saturate(f):
        return (sp.Abs(f + F) - sp.Abs(f - F)) / 2

    return sp.Matrix([saturate(fx), saturate(fz)]), (z, xd, zd)


@cache
def symbolic_contact(smooth_eps: float | None = None):
    """Generalised contact force Q = sum_i J_i^T f_i (eq. 44, 47) and the two foot forces, as sympy.

    With ``smooth_eps`` every |a| is replaced by sqrt(a^2 + eps^2) (a C-infinity law for a predictor).
    """
    q, dq, model, legs, dlegs, contact = symbols()
    pts = symbolic_points("com")
    force, (z, xd, zd) = symbolic_ground_force()
    Q = sp.zeros(NQ, 1)
    forces = []
    for i, name in enumerate(("foot1", "foot2")):
        J = pts[name].jacobian(q)
        v = J * dq - dlegs[i] * _e(q[2 + i])
        f = force.subs({z: pts[name][1], xd: v[0], zd: v[1]}, simultaneous=True)
        if smooth_eps is not None:
            f = _smooth_abs(f, sp.Float(smooth_eps))
        forces.append(f)
        Q += J.T * f
    return Q, sp.Matrix.hstack(*forces).T


# -------------------------------------------------------------------------------------- numeric (numpy)
@cache
def _numeric():
    s = symbolic_model()
    q, dq, model, legs, dlegs, contact = symbols()
    pts = symbolic_points("com")
    Q, forces = symbolic_contact()
    point_matrix = sp.Matrix.hstack(*[pts[n] for n in POINT_NAMES]).T
    jacobians = [pts[n].jacobian(q) for n in JACOBIAN_POINTS]
    a_q = (q, model, legs)
    a_qdq = (q, dq, model)
    Mh, Gh = symbolic_hip_base_matrices()

    def lam(args, expr):
        return sp.lambdify(args, expr, "numpy", cse=True)

    return {
        "points": lam(a_q, point_matrix),
        "jacobians": lam(a_q, jacobians),
        "M": lam((q, model), s.M),
        "C": lam(a_qdq, s.C),
        "G": lam((q, model), s.G),
        "T": lam(a_qdq, s.T),
        "V": lam((q, model), s.V),
        "M_bias": lam(a_qdq, (s.M, s.C * dq + s.G)),
        "contact": lam((q, dq, model, legs, dlegs, contact), (Q, forces)),
        "M_hip": lam((q, model), Mh),
        "G_hip": lam((q, model), Gh),
    }


def _q(q):
    return as_vector(q, NQ, "q")


def _legs(legs, p: ContinuousParams):
    if legs is None:
        return np.array([p.biped.l1, p.biped.l2])
    return as_vector(legs, 2, "legs")


def mass_matrix(q, params: ContinuousParams | None = None) -> np.ndarray:
    """M(q) of eq. 40 in the coordinates of eq. 30 [kg, kg m, kg m^2]; block-diagonal (mass, M_qq)."""
    p = _params(params)
    return np.asarray(_numeric()["M"](_q(q), p.model_args()), dtype=float)


def mass_matrix_determinant(q, params: ContinuousParams | None = None) -> float:
    """det M(q); zero for point masses (``inertia="point"``) when the three links are parallel."""
    return float(np.linalg.det(mass_matrix(q, params)))


def coriolis_matrix(q, dq, params: ContinuousParams | None = None) -> np.ndarray:
    """C(q, dq) of eq. 40 (Christoffel form, M_dot - 2C skew-symmetric)."""
    p = _params(params)
    return np.asarray(_numeric()["C"](_q(q), as_vector(dq, NQ, "dq"), p.model_args()), dtype=float)


def gravity_vector(q, params: ContinuousParams | None = None) -> np.ndarray:
    """G(q) = dV/dq [N, N m]; [0, m g, 0, 0, 0] in centre-of-mass coordinates."""
    p = _params(params)
    return np.asarray(_numeric()["G"](_q(q), p.model_args()), dtype=float).reshape(NQ)


def input_matrix() -> np.ndarray:
    """B of eq. 43: u1 acts between torso and leg 1, u2 between torso and leg 2."""
    return INPUT_MATRIX.copy()


def hip_base_matrices(q, params: ContinuousParams | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(M, G) for q = [x_h, z_h, q1, q2, q3], the hip as the base; the report's printed M and G are these
    evaluated at the link angles + pi (every link direction reversed)."""
    p = _params(params)
    n = _numeric()
    q = _q(q)
    return (np.asarray(n["M_hip"](q, p.model_args()), dtype=float),
            np.asarray(n["G_hip"](q, p.model_args()), dtype=float).reshape(NQ))


def kinetic_energy(q, dq, params: ContinuousParams | None = None) -> float:
    p = _params(params)
    return float(_numeric()["T"](_q(q), as_vector(dq, NQ, "dq"), p.model_args()))


def potential_energy(q, params: ContinuousParams | None = None) -> float:
    p = _params(params)
    return float(_numeric()["V"](_q(q), p.model_args()))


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
    p = _params(params)
    arr = np.asarray(_numeric()["points"](_q(q), p.model_args(), _legs(legs, p)), dtype=float)
    return ContinuousPoints(**{name: arr[i] for i, name in enumerate(POINT_NAMES)})


def point_jacobian(point: str, q, params: ContinuousParams | None = None, legs=None) -> np.ndarray:
    """d(point)/dq, shape (2, 5), for point in ``JACOBIAN_POINTS`` (the rows of the report's J, eq. 44)."""
    if point not in JACOBIAN_POINTS:
        raise ValueError(f"point must be one of {JACOBIAN_POINTS}, got {point!r}")
    p = _params(params)
    jac = _numeric()["jacobians"](_q(q), p.model_args(), _legs(legs, p))
    return np.asarray(jac[JACOBIAN_POINTS.index(point)], dtype=float)


def ground_forces(x, params: ContinuousParams | None = None, leg_rates=None) -> np.ndarray:
    """Ground force [N] on each foot, shape (2, 2) = [[fx1, fz1], [fx2, fz2]] (eq. 49 or 46, saturated).

    ``x`` is a state of length 10 ([q, dq], legs at l1, l2) or 12 ([q, dq, L1, L2]).
    """
    p = _params(params)
    x = _state(x, p)
    dl = np.zeros(2) if leg_rates is None else as_vector(leg_rates, 2, "leg_rates")
    with np.errstate(over="ignore"):
        _, forces = _numeric()["contact"](x[:5], x[5:10], p.model_args(), x[10:12], dl, p.contact_args())
    return np.asarray(forces, dtype=float)


def _state(x, p: ContinuousParams) -> np.ndarray:
    arr = np.asarray(x, dtype=float) if not isinstance(x, np.ndarray) else x.astype(float)
    if arr.shape == (10,):
        arr = np.concatenate((arr, [p.biped.l1, p.biped.l2]))
    return as_vector(arr, NX, "x")


def state_derivative(x, w=None, params: ContinuousParams | None = None) -> np.ndarray:
    """x_dot for x = [q, dq, L1, L2] and w = [u1, u2, L1_dot, L2_dot] (eq. 48 plus the leg rates).

    The torques are used as given (limits are the caller's); ``w`` may also be the two torques only.
    """
    p = _params(params)
    x = _state(x, p)
    w = _input(w)
    return _rhs_numpy(p)(0.0, x, w)


def _input(w) -> np.ndarray:
    if w is None:
        return np.zeros(NW)
    w = np.asarray(w, dtype=float)
    if w.shape == (2,):
        w = np.concatenate((w, [0.0, 0.0]))
    return as_vector(w, NW, "w")


def _rhs_numpy(p: ContinuousParams):
    n = _numeric()
    m_bias = n["M_bias"]
    contact = n["contact"]
    margs = p.model_args()
    cargs = p.contact_args()

    def rhs(t, x, w):
        q = x[:5]
        dq = x[5:10]
        M, bias = m_bias(q, dq, margs)
        with np.errstate(over="ignore"):
            Q, _ = contact(q, dq, margs, x[10:12], w[2:4], cargs)
        tau = INPUT_MATRIX @ w[:2] + np.asarray(Q, dtype=float).reshape(5) - np.asarray(bias, dtype=float).reshape(5)
        ddq = np.linalg.solve(np.asarray(M, dtype=float), tau)
        return np.concatenate((dq, ddq, w[2:4]))

    return rhs


def numpy_rhs(params: ContinuousParams | None = None, w=None) -> Callable[[float, np.ndarray], np.ndarray]:
    """f(t, x) with the input ``w`` held (for the explicit steppers of :mod:`bipedlab.course.integrators`)."""
    p = _params(params)
    w = _input(w)
    rhs = _rhs_numpy(p)
    return lambda t, x: rhs(t, x, w)


# ------------------------------------------------------------------------------------------- CasADi
_CASADI_MATH = None


def _casadi():
    global _CASADI_MATH
    import casadi as ca

    if _CASADI_MATH is None:
        _CASADI_MATH = {"sin": ca.sin, "cos": ca.cos, "exp": ca.exp, "tanh": ca.tanh, "sqrt": ca.sqrt}
    return ca


@cache
def _casadi_lambdas(smooth_eps: float | None):
    ca = _casadi()
    s = symbolic_model()
    q, dq, model, legs, dlegs, contact = symbols()
    Q, forces = symbolic_contact(smooth_eps)
    modules = [_CASADI_MATH, "math"]
    lam = lambda args, expr: sp.lambdify(args, expr, modules, cse=True)  # noqa: E731
    return {
        "M": lam((q, model), s.M.tolist()),
        "bias": lam((q, dq, model), list(s.C * dq + s.G)),
        "contact": lam((q, dq, model, legs, dlegs, contact), list(Q)),
        "forces": lam((q, dq, model, legs, dlegs, contact), forces.tolist()),
        "points": lam((q, model, legs), [list(symbolic_points("com")[n]) for n in POINT_NAMES]),
    }


@cache
def casadi_dynamics(params: ContinuousParams | None = None, smooth_eps: float | None = None):
    """CasADi Function ``f(x[12], w[4]) -> x_dot[12]`` of the same model (SX, for integrators and NMPC).

    ``smooth_eps`` replaces every |a| of the contact law by sqrt(a^2 + eps^2) (a smooth predictor); the
    plant uses ``None`` (the report's law).
    """
    ca = _casadi()
    p = _params(params)
    lam = _casadi_lambdas(smooth_eps)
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
    ca = _casadi()
    p = _params(params)
    x = ca.SX.sym("x", NX)
    rows = _casadi_lambdas(None)["points"]([x[i] for i in range(5)], p.model_args(), [x[10], x[11]])
    return ca.Function("continuous_points", [x], [ca.blockcat(rows)], ["x"], ["points"])


def casadi_ground_forces(params: ContinuousParams | None = None, smooth_eps: float | None = None):
    """CasADi Function ``forces(x[12], w[4]) -> (2 x 2)`` ground forces on the feet."""
    ca = _casadi()
    p = _params(params)
    x = ca.SX.sym("x", NX)
    w = ca.SX.sym("w", NW)
    rows = _casadi_lambdas(smooth_eps)["forces"]([x[i] for i in range(5)], [x[5 + i] for i in range(5)],
                                                 p.model_args(), [x[10], x[11]], [w[2], w[3]], p.contact_args())
    return ca.Function("ground_forces", [x, w], [ca.blockcat(rows)], ["x", "w"], ["forces"])


def dynamics_jacobian(x, w=None, params: ContinuousParams | None = None) -> np.ndarray:
    """The exact Jacobian d x_dot / d x (12 x 12) at (x, w), by CasADi's algorithmic differentiation."""
    ca = _casadi()
    p = _params(params)
    f = casadi_dynamics(p)
    xs = ca.SX.sym("x", NX)
    ws = ca.SX.sym("w", NW)
    jac = ca.Function("dynamics_jacobian", [xs, ws], [ca.jacobian(f(xs, ws), xs)])
    return np.asarray(jac(_state(x, p), _input(w)), dtype=float)


def stiffness(x, w=None, params: ContinuousParams | None = None) -> float:
    """Largest |eigenvalue| [1/s] of the dynamics Jacobian at (x, w): the step-size limit of explicit
    integrators is of the order of (a few) / stiffness."""
    return float(np.max(np.abs(np.linalg.eigvals(dynamics_jacobian(x, w, params)))))


# ------------------------------------------------------------------------------------------ simulation
class Plant:
    """The continuous model integrated with CasADi's CVODES (implicit BDF, adaptive, exact Jacobian by
    algorithmic differentiation) over one interval of length ``interval`` [s] with the input held,
    returning ``samples`` equally spaced states (the last at the end of the interval)."""

    def __init__(self, params: ContinuousParams | None = None, interval: float = 0.02, samples: int = 20,
                 rtol: float = 1e-6, atol: float = 1e-8):
        ca = _casadi()
        if not (isinstance(interval, (int, float)) and math.isfinite(interval) and interval > 0):
            raise ValueError(f"interval must be a positive number of seconds, got {interval!r}")
        if not (isinstance(samples, int) and samples >= 1):
            raise ValueError(f"samples must be a positive integer, got {samples!r}")
        self.params = _params(params)
        self.interval = float(interval)
        self.samples = samples
        f = casadi_dynamics(self.params)
        x = ca.SX.sym("x", NX)
        w = ca.SX.sym("w", NW)
        grid = np.linspace(0.0, self.interval, samples + 1)[1:]
        self._integrator = ca.integrator("plant", "cvodes", {"x": x, "p": w, "ode": f(x, w)}, 0.0, grid,
                                         {"abstol": atol, "reltol": rtol, "max_num_steps": 200000})

    def step(self, x, w) -> np.ndarray:
        """States at the ``samples`` grid points of the next interval, shape (samples, 12)."""
        out = self._integrator(x0=_state(x, self.params), p=_input(w))
        return np.asarray(out["xf"], dtype=float).T


@dataclass(frozen=True)
class ContinuousSolution:
    """A run of the continuous model: times ``t`` [s], states ``x`` (n, 12) = [q, dq, L1, L2] and the inputs
    ``w`` (n, 4) = [u1, u2, L1_dot, L2_dot] applied over the interval ending at each sample (w[0] = 0)."""

    t: np.ndarray
    x: np.ndarray
    w: np.ndarray
    params: ContinuousParams = field(repr=False)

    @property
    def q(self) -> np.ndarray:
        return self.x[:, :5]

    @property
    def dq(self) -> np.ndarray:
        return self.x[:, 5:10]

    def points(self) -> dict[str, np.ndarray]:
        """Every named point over time, each of shape (n, 2)."""
        f = _numeric()["points"]
        margs = self.params.model_args()
        arr = np.array([np.asarray(f(xk[:5], margs, xk[10:12]), dtype=float) for xk in self.x])
        return {name: arr[:, i, :] for i, name in enumerate(POINT_NAMES)}

    def forces(self) -> np.ndarray:
        """Ground forces (n, 2, 2) on the feet."""
        return np.array([ground_forces(xk, self.params, wk[2:4]) for xk, wk in zip(self.x, self.w)])

    def energy(self) -> np.ndarray:
        return np.array([total_energy(xk[:5], xk[5:10], self.params) for xk in self.x])


def has_fallen(x, params: ContinuousParams | None = None) -> bool:
    """The fall rule of the hybrid model: hip below half the leg length, or the torso past horizontal."""
    p = _params(params)
    pts = forward_kinematics(_state(x, p)[:5], p)
    return bool(pts.hip[1] < p.biped.l1 / 2 or pts.torso_tip[1] < pts.hip[1])


def simulate_continuous(x0, controller: Callable | None = None, duration: float = 1.0,
                        params: ContinuousParams | None = None, control_period: float = 1e-3,
                        rtol: float = 1e-6, atol: float = 1e-8) -> ContinuousSolution:
    """Simulate the continuous model from ``x0`` (length 10 or 12) for ``duration`` [s].

    ``controller(t, x) -> w`` (two torques [N m], or torques and two leg-length rates [m/s]) is sampled every
    ``control_period`` [s] and held in between (zero-order hold); torques are clipped to +-torque_limit.
    ``None`` is the passive robot. The states are returned at every ``control_period``. Integration: CVODES
    (:class:`Plant`), implicit and adaptive, because the contact law is stiff (see :func:`stiffness`).
    """
    p = _params(params)
    x = _state(x0, p)
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")
    if controller is not None and not callable(controller):
        raise TypeError(f"controller must be callable (t, x) -> w or None, got {type(controller).__name__}")
    n = int(round(duration / control_period))
    if n < 1:
        raise ValueError(f"duration must be at least one control_period ({control_period} s), got {duration}")
    limit = p.biped.torque_limit
    if controller is None:
        plant = Plant(p, interval=n * control_period, samples=n, rtol=rtol, atol=atol)
        xs = plant.step(x, np.zeros(NW))
        ws = np.zeros((n, NW))
    else:
        plant = Plant(p, interval=control_period, samples=1, rtol=rtol, atol=atol)
        xs = np.empty((n, NX))
        ws = np.empty((n, NW))
        for i in range(n):
            w = _input(controller(i * control_period, x.copy()))
            w[:2] = np.clip(w[:2], -limit, limit)
            x = plant.step(x, w)[-1]
            xs[i] = x
            ws[i] = w
    t = np.arange(n + 1) * control_period
    return ContinuousSolution(t=t, x=np.vstack((_state(x0, p), xs)), w=np.vstack((np.zeros(NW), ws)), params=p)


def static_depth(load: float, params: ContinuousParams | None = None) -> float:
    """The depth d > 0 [m] at which a foot at rest carries ``load`` [N]: k e^{beta d} d = load (eq. 49)."""
    from scipy.optimize import brentq

    p = _params(params)
    if not (math.isfinite(load) and load > 0):
        raise ValueError(f"load must be a positive number of newtons, got {load!r}")

    def residual(depth):
        return min(p.k * math.exp(p.beta * depth) * depth, p.force_limit) - load

    if load >= p.force_limit:
        raise ValueError(f"load {load} N exceeds the force_limit {p.force_limit} N")
    return brentq(residual, 0.0, 1.0 / p.beta * 50.0, xtol=1e-12)


def standing_state(params: ContinuousParams | None = None, q_legs: float = 0.0, x_g: float = 0.0,
                   settle: bool = True, q_torso: float = 0.0) -> np.ndarray:
    """A standing state [q, dq, L1, L2] at rest: legs at +-q_legs [rad], torso at q_torso, feet on the ground.

    With ``settle`` each foot sits at the depth where the spring carries its share of the weight
    (:func:`static_depth`; shares from the horizontal lever arms about the centre of mass); otherwise the
    feet touch z = 0.
    """
    p = _params(params)
    b = p.biped
    q = np.array([0.0, 0.0, q_legs, -q_legs, q_torso])
    pts = forward_kinematics(q, p)
    q[0] = x_g - (pts.foot1[0] + pts.foot2[0]) / 2
    q[1] = -min(pts.foot1[1], pts.foot2[1])
    if settle:
        pts = forward_kinematics(q, p)
        weight = p.total_mass * b.g
        span = pts.foot2[0] - pts.foot1[0]
        share1 = 0.5 if abs(span) < 1e-12 else float(np.clip((pts.foot2[0] - pts.com[0]) / span, 0.0, 1.0))
        share = max(share1, 1.0 - share1)
        q[1] -= static_depth(share * weight, p)
    return np.concatenate((q, np.zeros(5), [b.l1, b.l2]))


LEG_STYLES = ("-", "--")
"""Line styles of legs 1 and 2 in :func:`draw` (the poses' colour is time in :func:`draw_frames`)."""


def draw(ax, x, params: ContinuousParams | None = None, color: str = "tab:blue", alpha: float = 1.0,
         label: str | None = None):
    """Draw the robot of state ``x`` (length 10 or 12) on matplotlib axes: legs 1 (solid) and 2 (dashed),
    torso, masses."""
    p = _params(params)
    x = _state(x, p)
    pts = forward_kinematics(x[:5], p, x[10:12])
    for foot, style in zip((pts.foot1, pts.foot2), LEG_STYLES):
        ax.plot([pts.hip[0], foot[0]], [pts.hip[1], foot[1]], style, color=color, alpha=alpha, lw=2)
    ax.plot([pts.hip[0], pts.torso_tip[0]], [pts.hip[1], pts.torso_tip[1]], "-", color=color, alpha=alpha,
            lw=3, label=label)
    masses = np.array([pts.mass1, pts.mass2, pts.mass3])
    ax.plot(masses[:, 0], masses[:, 1], "o", color=color, alpha=alpha, ms=5)


def draw_frames(ax, t, x, params: ContinuousParams | None = None, every: float = 0.1, cmap: str = "viridis"):
    """Snapshots of a run every ``every`` seconds, coloured by time, with the ground line, a colour bar of
    time and a key of the legs' line styles."""
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    from bipedlab.viz import time_colorbar

    t = np.asarray(t)
    idx = np.unique(np.searchsorted(t, np.arange(t[0], t[-1] + 1e-9, every)).clip(0, len(t) - 1))
    colors = plt.get_cmap(cmap)(np.linspace(0, 1, len(idx)))
    for i, col in zip(idx, colors):
        draw(ax, x[i], params, color=col, alpha=0.8)
    ax.axhline(0.0, color="k", lw=1)
    pts = [forward_kinematics(_state(x[i], _params(params))[:5], params) for i in (idx[0], idx[-1])]
    lo = min(pt.hip[0] for pt in pts) - 0.6
    hi = max(pt.hip[0] for pt in pts) + 0.6
    ax.set_xlim(lo, hi)
    ax.set_ylim(-0.05, 1.0)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    time_colorbar(ax, t[idx[0]], t[idx[-1]], cmap)
    key = [Line2D([], [], color="0.35", ls=style, lw=2, label=f"leg {i + 1}") for i, style in enumerate(LEG_STYLES)]
    ax.legend(handles=key + [Line2D([], [], color="0.35", lw=3, label="torso")], loc="upper right", fontsize=8,
              ncol=3, framealpha=0.9)
