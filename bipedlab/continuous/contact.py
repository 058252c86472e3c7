"""The ground contact of the continuous model (report eq. 44-49): derived once with sympy, evaluated here
with numpy and lambdified for CasADi by :mod:`bipedlab.continuous.casadi_model` (the same expressions).

Ground reaction (eq. 46 and 49) on each foot, saturated component-wise at +-force_limit:
f_x = -d_x x_dot / (1 + e^{alpha z}),
f_z = -k e^{-beta z} z - d_z min(z_dot, 0) / (1 + e^{gamma z})   (eq. 49; eq. 46 uses z_dot instead),
applied through the foot Jacobians, Q_contact = sum_i J_i^T f_i (eq. 44). The foot velocity includes the
extension rate of the massless leg (section 3.3), r_foot_dot = J q_dot - L_dot e(q).

The saturation level is not given in the report; ``force_limit`` = 5000 N per component (about 16 body
weights) is our choice.

Coulomb friction (``ContinuousParams.friction = "coulomb"``, not in the report): the horizontal damper force
f_v = -d_x x_dot / (1 + e^{alpha z}) is clipped to the friction cone |f_x| <= mu N, N = max(f_z, 0), by the
smooth clip

    f_x = (sqrt((f_v + mu N)^2 + delta^2) - sqrt((f_v - mu N)^2 + delta^2)) / 2.

Why this form: s -> sqrt(s^2 + delta^2) is 1-Lipschitz, so |f_x| <= mu N exactly (never outside the cone, at
any state; a foot in the air, N = 0, gets f_x = 0); inside the cone it equals f_v up to a relative
delta^2 / (2 ((mu N)^2 - f_v^2)) (the report's law, to 1e-4 for delta = 0.5 N once mu N - |f_v| > 35 N);
and it is C-infinity in f_v and N for delta > 0, so CVODES integrates the onset of sliding without a kink
(a tanh saturation, mu N tanh(f_v / (mu N)), would also stay in the cone but bends the law 8 % already at
half the cone). ``"report"`` keeps the damper alone; both are one expression, switched by a parameter.
"""
from __future__ import annotations

import math
from functools import cache
from typing import NamedTuple

import numpy as np
import sympy as sp

from bipedlab.continuous.params import ContinuousParams, continuous_params
from bipedlab.continuous.state import NQ, full_state
from bipedlab.continuous.symbolic import direction, lambdified, symbolic_points, symbols
from bipedlab.lambdify_cache import cached_number
from bipedlab.validation import as_vector, real_number

SPRING_EXPONENT_CAP = 40
"""The exponent of e^{-beta z} is capped at this value (a depth of 40 / beta) so that it never overflows; the
force is saturated long before (k e^40 z >> force_limit), so the law is unchanged."""


class GroundForceLaw(NamedTuple):
    """The saturated ground force (f_x, f_z) on one point, and its variables (z, x_dot, z_dot)."""

    force: sp.Matrix
    variables: tuple


@cache
def symbolic_ground_force() -> GroundForceLaw:
    """The ground force (eq. 46/49) on a point at height z with velocity (x_dot, z_dot), saturated.

    min(z_dot, 0) = (z_dot - |z_dot|) / 2 and the saturation clip(f, -F, F) = (|f + F| - |f - F|) / 2 are
    written with |.| so that one expression serves numpy, CasADi and the smoothed predictor.
    1 / (1 + e^{a z}) is written as (1 - tanh(a z / 2)) / 2 (the same function, without overflow).
    """
    z, xd, zd = sp.symbols("z xdot zdot", real=True)
    k, d_x, d_z, alpha, beta, gamma, F, one_sided, mu, coulomb, delta = symbols().contact

    def sigmoid_below(a):  # 1 / (1 + exp(a z))
        return (1 - sp.tanh(a * z / 2)) / 2

    zd_damped = zd - one_sided * (zd + sp.Abs(zd)) / 2  # min(zd, 0) when one_sided = 1 (eq. 49)
    fx_damper = -d_x * sigmoid_below(alpha) * xd
    exponent = -beta * z
    exponent = (exponent + SPRING_EXPONENT_CAP - sp.Abs(exponent - SPRING_EXPONENT_CAP)) / 2  # min(., cap)
    fz = -k * sp.exp(exponent) * z - d_z * sigmoid_below(gamma) * zd_damped

    def saturate(f):
        return (sp.Abs(f + F) - sp.Abs(f - F)) / 2

    fz = saturate(fz)
    cone = mu * (fz + sp.Abs(fz)) / 2  # mu max(f_z, 0): the ground cannot pull, so no friction in the air
    fx_cone = (sp.sqrt((fx_damper + cone) ** 2 + delta**2) - sp.sqrt((fx_damper - cone) ** 2 + delta**2)) / 2
    fx = coulomb * fx_cone + (1 - coulomb) * fx_damper  # coulomb = 0: the report's law, exactly
    return GroundForceLaw(sp.Matrix([saturate(fx), fz]), (z, xd, zd))


class ContactForces(NamedTuple):
    """The generalised contact force Q (5 x 1, eq. 44) and the foot forces (2 x 2: rows foot 1, foot 2)."""

    generalized: sp.Matrix
    feet: sp.Matrix


def _smooth_abs(expr, eps):
    return expr.replace(sp.Abs, lambda a: sp.sqrt(a**2 + eps**2))


@cache
def symbolic_contact(smooth_eps: float | None = None) -> ContactForces:
    """Generalised contact force Q = sum_i J_i^T f_i (eq. 44, 47) and the two foot forces, as sympy.

    With ``smooth_eps`` every |a| is replaced by sqrt(a^2 + eps^2) (a C-infinity law for a predictor).
    """
    s = symbols()
    pts = symbolic_points("com")
    force, (z, xd, zd) = symbolic_ground_force()
    Q = sp.zeros(NQ, 1)
    forces = []
    for i, name in enumerate(("foot1", "foot2")):
        J = pts[name].jacobian(s.q)
        v = J * s.dq - s.dlegs[i] * direction(s.q[2 + i])
        # unevaluated: sympy's Abs would otherwise try to decide the sign of each (large) argument, which
        # takes minutes; the expressions are the same, and they are only ever printed (lambdified)
        with sp.evaluate(False):
            f = force.xreplace({z: pts[name][1], xd: v[0], zd: v[1]})
            if smooth_eps is not None:
                f = _smooth_abs(f, sp.Float(smooth_eps))
        forces.append(f)
        Q += J.T * f
    return ContactForces(Q, sp.Matrix.hstack(*forces).T)


@cache
def numpy_contact():
    """The numpy function (q, dq, model_args, legs, leg_rates, contact_args) -> ContactForces of arrays."""
    def build():
        s = symbols()
        return (s.q, s.dq, s.model, s.legs, s.dlegs, s.contact), tuple(symbolic_contact())

    f = lambdified("continuous_contact", build)

    def contact(q, dq, model_args, legs, leg_rates, contact_args) -> ContactForces:
        with np.errstate(over="ignore"):  # tanh of a large argument; the result is finite
            Q, feet = f(q, dq, model_args, legs, leg_rates, contact_args)
        return ContactForces(np.asarray(Q, dtype=float).reshape(NQ), np.asarray(feet, dtype=float))

    return contact


def friction_cone_rows(tangential, normal, mu, smoothing):
    """The two rows of the friction cone |f_x| <= mu N as constraints g <= 0: (f_x - mu N, -f_x - mu N), with
    N = (f_z + sqrt(f_z^2 + smoothing^2)) / 2 the smooth positive part of the normal force (the ground cannot
    pull: a soft law's spring attracts a foot just above z = 0, f_z < 0, and the rows would then ask for
    |f_x| < 0); for numbers, arrays or CasADi expressions (the plan's cone, ``plan_mu`` of
    :class:`bipedlab.controllers.nmpc.WalkingNMPC`). Both rows are <= 0 inside the cone; a foot in the air
    (f_x = 0, f_z <= 0) has both below zero, by mu N >= 0, so they never bind there."""
    positive = (normal + (normal * normal + smoothing * smoothing) ** 0.5) / 2
    return (tangential - mu * positive, -tangential - mu * positive)


def ground_forces(x, params: ContinuousParams | None = None, leg_rates=None) -> np.ndarray:
    """Ground force [N] on each foot, shape (2, 2) = [[fx1, fz1], [fx2, fz2]] (eq. 49 or 46, saturated).

    ``x`` is a state of length 10 ([q, dq], legs at l1, l2) or 12 ([q, dq, L1, L2]).
    """
    p = continuous_params(params)
    x = full_state(x, p)
    dl = np.zeros(2) if leg_rates is None else as_vector(leg_rates, 2, "leg_rates")
    return numpy_contact()(x[:5], x[5:10], p.model_args(), x[10:12], dl, p.contact_args()).feet


@cache
def _point_force():
    def build():
        force, variables = symbolic_ground_force()
        return (*variables, symbols().contact), force

    return lambdified("continuous_point_force", build)


def static_depth(load: float, params: ContinuousParams | None = None) -> float:
    """The depth d > 0 [m] at which a foot at rest carries ``load`` [N]: f_z(z = -d, 0, 0) = load, i.e.
    k e^{beta d} d = load (eq. 49).

    The root (scipy's brentq) is kept on disk beside the generated model code, keyed by the load, the contact
    constants, the model's sources and scipy's version (:func:`bipedlab.lambdify_cache.cached_number`): a
    process with a warm cache gets the same float without importing scipy.optimize, which took 0.5-1.3 s of
    every closed loop from standing (the start's depth is the first thing it computes)."""
    import scipy

    p = continuous_params(params)
    load = real_number(load, "load", above=0.0, unit="N")
    if load >= p.force_limit:
        raise ValueError(f"load {load} N exceeds the force_limit {p.force_limit} N")
    contact_args = p.contact_args()

    def root() -> float:
        from scipy.optimize import brentq

        force = _point_force()

        def residual(depth):
            return float(force(-depth, 0.0, 0.0, contact_args)[1, 0]) - load

        # bracket the root from a shallow depth down: past a few 1/beta the saturated spring k e^40 z can be
        # so much larger than force_limit that the clip (|f + F| - |f - F|) / 2 rounds to 0 in floating point
        deepest = 50.0 / p.beta
        high = 1.0 / p.beta
        while residual(high) <= 0.0 and high < deepest:
            high = min(2.0 * high, deepest)
        return brentq(residual, 0.0, high, xtol=1e-12)

    return cached_number("static_depth", (load, *contact_args), root, derived_in=__file__,
                         versions=f"scipy {scipy.__version__}")
