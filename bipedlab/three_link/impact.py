"""The impact map: what happens when the swing foot hits the ground (report eq. 5-8).

The impact is instantaneous and plastic: the swing foot sticks, the old stance foot leaves without an
impulse, the configuration does not change and the legs are relabelled (eq. 5):

    q+ = [q2-, q1-, q3-]     (index 1 is always the stance leg; energy-consistent because m1 = m2).

The velocities follow from three angular momenta that neither the ground impulse (at the impact point)
nor the hip reaction (at the hip) can change:

    (a) the whole robot about the impact point (the swing foot before, the new stance foot after),
    (b) the old stance leg about the hip (it becomes the new swing leg),
    (c) the torso about the hip,

each H = sum m (r - r_ref) x r_dot with the planar cross product a x b = a_x b_z - a_z b_x. They are
linear in the velocities, H- = A-(q-) dq- and H+ = A+(q+) dq+, so dq+ = (A+)^-1 A- dq- (eq. 8).

Departure from the report: eq. 6-7 print the same sum over all three masses for H_a, H_b and H_c (and mix
up the + and - superscripts); only (a) sums over all masses, (b) is the stance leg alone and (c) the torso
alone, each about its own reference point. The tests hold this map against an independent second route,
:func:`impulsive_impact` (the rigid-body impulsive impact of the floating 5-DOF model), and check that
kinetic energy is never gained and the report's 27.9 % loss is reproduced.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from bipedlab.lambdify_cache import cached_lambdify
from bipedlab.validation import as_vector, finite_result
from bipedlab.params import params_or_default
from bipedlab.three_link.dynamics import MASS_POINTS
from bipedlab.three_link.dynamics import kinetic_energy
from bipedlab.three_link.kinematics import symbolic_points
from bipedlab.three_link.kinematics import symbols
from bipedlab.params import BipedParams

RELABEL = np.array([[0, 1, 0], [1, 0, 0], [0, 0, 1]], dtype=float)
"""Leg swap of eq. 5: q+ = RELABEL @ q- (its own inverse)."""


def _cross(a: sp.Matrix, b: sp.Matrix):
    return a[0] * b[1] - a[1] * b[0]


@cache
def symbolic_momentum_matrices() -> tuple[sp.Matrix, sp.Matrix]:
    """(A-(q), A+(q)) as sympy: H- = A-(q-) dq- and H+ = A+(q+) dq+ for the momenta (a), (b), (c)."""
    q, dq, par = symbols()
    m = dict(zip(MASS_POINTS, par[:3]))
    pts = symbolic_points()
    vel = {name: pts[name].jacobian(q) * dq for name in MASS_POINTS}

    def momentum(names, ref):
        return sum(m[n] * _cross(pts[n] - ref, vel[n]) for n in names)

    foot, hip, origin = pts["swing_foot"], pts["hip"], sp.zeros(2, 1)
    before = sp.Matrix([
        momentum(MASS_POINTS, foot),  # (a) about the impact point
        momentum(["stance_mass"], hip),  # (b) the old stance leg about the hip
        momentum(["torso_mass"], hip),  # (c) the torso about the hip
    ])
    after = sp.Matrix([
        momentum(MASS_POINTS, origin),  # (a) about the new stance foot
        momentum(["swing_mass"], hip),  # (b) the old stance leg is now the swing leg
        momentum(["torso_mass"], hip),
    ])
    return sp.simplify(before.jacobian(dq)), sp.simplify(after.jacobian(dq))


@cache
def _numeric():
    # the momentum matrices are derived inside build(): only when the on-disk cache has no entry
    def function(name, expression):
        def build():
            q, _, par = symbols()
            return (q, par), expression()
        return cached_lambdify(f"three_link_impact_{name}", build, "numpy", derived_in=__file__)

    return {
        "A_minus": function("A_minus", lambda: symbolic_momentum_matrices()[0]),
        "A_plus": function("A_plus", lambda: symbolic_momentum_matrices()[1]),
        "De": function("De", lambda: _symbolic_floating_model()[0]),
        "E": function("E", lambda: _symbolic_floating_model()[1]),
    }


def momentum_matrices(q_minus, params: BipedParams | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Numeric (A-(q-), A+(q+)) of eq. 8 at the pre-impact configuration q-."""
    p = params_or_default(params)
    q_minus = as_vector(q_minus, 3, "q_minus")
    fn = _numeric()
    A_minus = np.asarray(fn["A_minus"](q_minus, p.as_tuple()), dtype=float)
    A_plus = np.asarray(fn["A_plus"](RELABEL @ q_minus, p.as_tuple()), dtype=float)
    return A_minus, A_plus


def impact_map(q_minus, dq_minus, params: BipedParams | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(q+, dq+) from the pre-impact state: leg relabelling (eq. 5) and momentum balance (eq. 6-8)."""
    q_minus = as_vector(q_minus, 3, "q_minus")
    dq_minus = as_vector(dq_minus, 3, "dq_minus")
    A_minus, A_plus = momentum_matrices(q_minus, params)
    with np.errstate(all="ignore"):
        dq_plus = np.linalg.solve(A_plus, A_minus @ dq_minus)
    return RELABEL @ q_minus, finite_result(dq_plus, "impact_map", q_minus=q_minus, dq_minus=dq_minus)


@dataclass(frozen=True)
class ImpactResult:
    """Outcome of an impact: post-impact state, energies [J] and the impulse on the swing foot [N s]."""

    q_plus: np.ndarray
    dq_plus: np.ndarray
    kinetic_energy_before: float
    kinetic_energy_after: float
    ground_impulse: np.ndarray | None = None
    old_stance_foot_velocity: np.ndarray | None = None

    @property
    def energy_loss_fraction(self) -> float:
        """Fraction of the kinetic energy lost, 1 - T+/T- (0 when T- = 0)."""
        if self.kinetic_energy_before == 0.0:
            return 0.0
        return 1.0 - self.kinetic_energy_after / self.kinetic_energy_before


def kinetic_energy_loss(q_minus, dq_minus, params: BipedParams | None = None) -> float:
    """Fraction of kinetic energy lost in the impact (report question 2: 27.9 % at the course state)."""
    p = params_or_default(params)
    q_plus, dq_plus = impact_map(q_minus, dq_minus, p)
    before = kinetic_energy(q_minus, dq_minus, p)
    after = kinetic_energy(q_plus, dq_plus, p)
    return 0.0 if before == 0.0 else 1.0 - after / before


@cache
def _symbolic_floating_model():
    """Mass matrix De of the floating model (stance foot at (x, z) free) and the swing-foot Jacobian E."""
    q, _, par = symbols()
    m = dict(zip(MASS_POINTS, par[:3]))
    x, z, dx, dz = sp.symbols("x z dx dz", real=True)
    qe = sp.Matrix([x, z, *q])
    dqe = sp.Matrix([dx, dz, *sp.symbols("dq1 dq2 dq3", real=True)])
    base = sp.Matrix([x, z])
    pts = symbolic_points()
    T = sum(
        sp.Rational(1, 2) * m[n] * ((base + pts[n]).jacobian(qe) * dqe).dot((base + pts[n]).jacobian(qe) * dqe)
        for n in MASS_POINTS
    )
    De = sp.simplify(sp.hessian(T, dqe))
    E = sp.simplify((base + pts["swing_foot"]).jacobian(qe))
    return De, E


def impulsive_impact(q_minus, dq_minus, params: BipedParams | None = None) -> ImpactResult:
    """Second, independent route: the rigid-body impulsive impact of the floating 5-DOF model.

    The stance foot is freed (coordinates [x, z, q1, q2, q3]), the swing foot receives the impulse F that
    brings it to rest:  [De  -E^T; E  0] [dqe+; F] = [De dqe-; 0],  dqe- = [0, 0, dq-]. Relabelling the legs
    of the result gives dq+; the old stance foot's velocity is returned so one can check that it lifts off.
    """
    p = params_or_default(params)
    q_minus = as_vector(q_minus, 3, "q_minus")
    dq_minus = as_vector(dq_minus, 3, "dq_minus")
    fn = _numeric()
    De = np.asarray(fn["De"](q_minus, p.as_tuple()), dtype=float)
    E = np.asarray(fn["E"](q_minus, p.as_tuple()), dtype=float)
    dqe_minus = np.concatenate(([0.0, 0.0], dq_minus))
    kkt = np.block([[De, -E.T], [E, np.zeros((2, 2))]])
    with np.errstate(all="ignore"):
        solution = np.linalg.solve(kkt, np.concatenate((De @ dqe_minus, np.zeros(2))))
    finite_result(solution, "impulsive_impact", q_minus=q_minus, dq_minus=dq_minus)
    dqe_plus, impulse = solution[:5], solution[5:]
    q_plus = RELABEL @ q_minus
    dq_plus = RELABEL @ dqe_plus[2:]
    return ImpactResult(
        q_plus=q_plus,
        dq_plus=dq_plus,
        kinetic_energy_before=kinetic_energy(q_minus, dq_minus, p),
        kinetic_energy_after=kinetic_energy(q_plus, dq_plus, p),
        ground_impulse=impulse,
        old_stance_foot_velocity=dqe_plus[:2].copy(),
    )
