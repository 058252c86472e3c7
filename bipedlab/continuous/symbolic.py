"""The continuous five-coordinate biped derived with sympy (report section 3.2, eq. 30-45).

The robot is a free body: q = [x_g, z_g, q1, q2, q3] (eq. 30), the centre of mass and the three link
angles (same angle conventions as the hybrid model: measured from the vertical, positive from +z towards
+x; q1 and q2 are the foot->hip directions of legs 1 and 2, q3 the hip->tip direction of the torso). There
is no stance or swing leg: the ground is a force field acting on each foot (:mod:`bipedlab.continuous.contact`).

* Kinematics (eq. 31-35): mass points at the link mid-points, hip = centre of mass - Delta(q1, q2, q3),
  feet at hip - L_i e(q_i), torso tip at hip + l3 e(q3), e(a) = (sin a, cos a).
* Dynamics (eq. 37-42): T = sum 1/2 m_i |r_i_dot|^2 + 1/2 I_i q_i_dot^2, V = sum m_i g z_i, Lagrange's
  equations give M(q) q_ddot + C(q, q_dot) q_dot + G(q) = B u + Q_contact; B by virtual work (eq. 43),
  B = [[0, 0], [0, 0], [1, 0], [0, 1], [-1, -1]].

Departures from the report, each switchable:

* ``inertia="rods"`` (default) gives each link the inertia of a uniform rod about its centre, m l^2 / 12.
  With the report's point masses and massless links (``inertia="point"``) M(q) is singular whenever the
  three links are parallel (q1 = q2 = q3 mod pi, e.g. mid-stance with an upright torso): the massless hip can
  then move sideways while every mass stays put. See :func:`bipedlab.continuous.numeric.mass_matrix_determinant`.
* Leg lengths L1, L2 enter the foot positions only (report section 3.3, eq. 50: massless extensions); they
  are states of the simulation with rates as inputs, and equal l1, l2 unless a controller changes them.
* The report prints eq. 32 with m2 x2 twice and eq. 33 without the factor 1/2 of the mid-point masses, and
  eq. 37 without the 1/2 of the kinetic energy; the expressions here are derived (the tests check them).
* The report's printed M and G (section 3.2.2) are not in the coordinates of eq. 30: they are the matrices
  for the hip as the base, q = [x_h, z_h, q1, q2, q3], with every link direction reversed (q_i -> q_i + pi).
  In centre-of-mass coordinates M is block-diagonal and G = [0, m g, 0, 0, 0]. See
  :func:`symbolic_hip_base_matrices`.

Everything is derived here once; :mod:`bipedlab.continuous.numeric` (numpy) and
:mod:`bipedlab.continuous.casadi_model` (CasADi) lambdify the same expressions, so the simulation, the tests
and the NMPC predictor cannot disagree.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import NamedTuple

import numpy as np
import sympy as sp

from bipedlab.lambdify_cache import cached_lambdify
from bipedlab.validation import choice

POINT_NAMES = ("hip", "foot1", "foot2", "torso_tip", "mass1", "mass2", "mass3", "com")
JACOBIAN_POINTS = ("hip", "foot1", "foot2", "torso_tip")

INPUT_MATRIX = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]])
"""B of eq. 43: u1 acts between torso and leg 1, u2 between torso and leg 2."""
INPUT_MATRIX.setflags(write=False)


class ModelSymbols(NamedTuple):
    """The sympy symbols of every generated function, in their argument order."""

    q: sp.Matrix  # x_g, z_g, q1, q2, q3
    dq: sp.Matrix
    model: tuple  # m1, m2, m3, l1, l2, l3, g, I1, I2, I3 (ContinuousParams.model_args)
    legs: sp.Matrix  # L1, L2
    dlegs: sp.Matrix  # L1_dot, L2_dot
    contact: tuple  # k, d_x, d_z, alpha, beta, gamma, F_max, one_sided, mu, coulomb, delta (ContinuousParams.contact_args)


@cache
def symbols() -> ModelSymbols:
    """sympy symbols: q, dq (5 each), model parameters, leg lengths and rates, contact parameters."""
    return ModelSymbols(
        q=sp.Matrix(sp.symbols("x_g z_g q1 q2 q3", real=True)),
        dq=sp.Matrix(sp.symbols("dx_g dz_g dq1 dq2 dq3", real=True)),
        model=sp.symbols("m1 m2 m3 l1 l2 l3 g I1 I2 I3", nonnegative=True),
        legs=sp.Matrix(sp.symbols("L1 L2", positive=True)),
        dlegs=sp.Matrix(sp.symbols("dL1 dL2", real=True)),
        contact=sp.symbols("k d_x d_z alpha beta gamma F_max one_sided mu coulomb delta_friction", nonnegative=True),
    )


def direction(angle) -> sp.Matrix:
    """e(a) = (sin a, cos a): the unit vector of a link at angle a from the vertical (eq. 31)."""
    return sp.Matrix([sp.sin(angle), sp.cos(angle)])


def lambdified(name: str, build, modules="numpy"):
    """The function ``(args, expr) = build()`` lambdified with ``modules`` (common subexpressions evaluated
    once); the generated code is cached on disk under ``name`` (:mod:`bipedlab.lambdify_cache`), so a
    process with a warm cache never derives the model."""
    return cached_lambdify(name, build, modules, derived_in=Path(__file__).parent)


@cache
def symbolic_points(base: str = "com") -> dict[str, sp.Matrix]:
    """Positions of the hip, feet, torso tip, mass points and centre of mass (eq. 31-35, derived).

    ``base="com"``: the coordinates of eq. 30 (q[0:2] is the centre of mass). ``base="hip"``: q[0:2] is the
    hip (the coordinates in which the report's printed M and G are written, up to q_i -> q_i + pi).
    """
    s = symbols()
    q, legs = s.q, s.legs
    m1, m2, m3, l1, l2, l3 = s.model[:6]
    mass = m1 + m2 + m3
    base_point = sp.Matrix([q[0], q[1]])
    # eq. 33, derived: the mid-point masses give l_i / 2 (the report prints l_i).
    delta = (m3 * l3 / 2 * direction(q[4]) - m1 * l1 / 2 * direction(q[2]) - m2 * l2 / 2 * direction(q[3])) / mass
    hip = base_point - delta if choice(base, "base", ("com", "hip")) == "com" else base_point
    return {
        "hip": hip,
        "foot1": hip - legs[0] * direction(q[2]),
        "foot2": hip - legs[1] * direction(q[3]),
        "torso_tip": hip + l3 * direction(q[4]),
        "mass1": hip - l1 / 2 * direction(q[2]),
        "mass2": hip - l2 / 2 * direction(q[3]),
        "mass3": hip + l3 / 2 * direction(q[4]),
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
    s = symbols()
    q, dq = s.q, s.dq
    m = s.model[:3]
    g = s.model[6]
    inertia = s.model[7:10]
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
    """Derive T, V, M, C, G, B (eq. 37-43) in the centre-of-mass coordinates of eq. 30; cached (runs once)."""
    # imported here: the hybrid model's module imports numba, which a process with a warm cache never needs
    from bipedlab.three_link.dynamics import christoffel_coriolis

    s = symbols()
    q, dq = s.q, s.dq
    T, V = _lagrangian_terms("com")
    M = sp.hessian(T, dq).applyfunc(lambda e: sp.trigsimp(sp.expand(e)))
    C = christoffel_coriolis(M, q, dq)
    G = sp.Matrix([V]).jacobian(q).T.applyfunc(sp.simplify)
    B = sp.Matrix(INPUT_MATRIX.astype(int).tolist())
    return SymbolicContinuousModel(q=q, dq=dq, params=s.model, T=T, V=sp.simplify(V), M=M, C=C, G=G, B=B)


class HipBaseMatrices(NamedTuple):
    """M and G for q = [x_h, z_h, q1, q2, q3], the hip as the base."""

    M: object
    G: object


@cache
def symbolic_hip_base_matrices() -> HipBaseMatrices:
    """M and G with the hip as the base, q = [x_h, z_h, q1, q2, q3] (the report's printed matrices)."""
    s = symbols()
    T, V = _lagrangian_terms("hip")
    M = sp.hessian(T, s.dq).applyfunc(sp.simplify)
    G = sp.Matrix([V]).jacobian(s.q).T.applyfunc(sp.simplify)
    return HipBaseMatrices(M, G)
