"""The triple critically damped virtual-oscillator controller (report section 2, eq. 15-27).

Virtual model control: instead of designing the two hip torques directly, forces are designed on three key
points of the task space (eq. 15) q_task = [x_h, z_h, x_swf, z_swf, x_t, z_t] (hip, swing foot, torso tip)
and mapped to the torques by the principle of virtual work (eq. 18, 23)::

    tau = J(q)^T F,       u = B^+ tau = B^+ J(q)^T F,       F = [f_h, f_swf, f_t]  (6,)

with J the derived (6, 3) task-space Jacobian (report eq. 17 misses d z_t / d q3 = -l3 sin q3) and
B^+ = (B^T B)^-1 B^T = 1/3 [[2, -1, -1], [-1, 2, -1]] the pseudo-inverse of B = [[1, 0], [0, 1], [-1, -1]]
(:data:`B_PINV`, derived in :func:`input_pseudo_inverse`; B B^+ is the orthogonal projector onto the range of
B, the torques orthogonal to (1, 1, 1), and B^+ B = I).

Each key point carries a tangential spring-damper (eq. 19, 22) driven by one joint angle::

    s_h = k_h (q1 - q_target_1) + b_h dq1       f_h   = -s_h (cos q1, -sin q1)          (hip, eq. 22/24)
    s_s = k_s (q2 - q_target_2) + b_s dq2       f_swf = +s_s (cos q2, -sin q2)          (swing foot, eq. 22/25)
    s_t = k_t (q3 - q_target_3) + b_t dq3       f_t   = -s_t (cos q3, -sin q3)          (torso tip, eq. 22)

(cos q, -sin q) is the unit tangent of the point's circle about its joint, so each force gives the joint
the restoring torque -l_i s_i (eq. 19: |f_i| = tau_i / l_i = -k_i (q_i - q_target,i) - b_i dq_i).
Then the three refinements of sections 2.2.4-2.2.6:

* gate (eq. 24): f_h acts only while q1 < 0 (hip behind the stance foot: the first half of the step). The
  other sign (q1 > 0) makes the walker fall at once (notebook 06 and the tests show it): the spring would
  then act only once the hip is ahead of the foot, so nothing drives the hip over the stance foot;
* swing synchronisation (eq. 25): f_swf is scaled by sigma(q1) = 1 / (1 + exp(-q1 / (2 sigma_swf^2))),
  so the swing leg only swings once the stance leg is near vertical;
* lift (eq. 26): a vertical force f_lift on the swing foot, scaled by
  1 / (1 + exp((q1 - q1_lift_trigger) / (2 sigma_swf^2))), holds the swing foot up early in the step.

Critical damping (eq. 20, 21, 27). Each oscillator, alone and linearised, is
m_sys q'' + b_sys q' + k_sys (q - q_target) = 0 with m_sys = m (l/2)^2, b_sys = b l and
k_sys = k l - m g l/2 (hip and torso: inverted pendulums, gravity against the spring) or k l + m g l/2
(swing leg: a hanging pendulum). Critical damping, b_sys^2 - 4 m_sys k_sys = 0, gives k_sys = b^2 / m and
the spring constant of the law::

    k = b^2 / (m l) + s m g / 2,      s = +1 (hip, torso), -1 (swing foot)         (:func:`critical_stiffness`)

The report's table after eq. 28 prints exactly this k, (2 b^2 + g l m^2) / (2 l m) = b^2/(l m) + g m/2, but
labels it k_sys; k_sys itself is k l - s m g l/2 = b^2 / m.

The law, :func:`vmc_law`, is the only place eq. 18-27 is written; both engines run it. It clips each torque
to the model's limit (as the simulation does too).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit

from bipedlab.numba_cache import track_dependencies

track_dependencies(__file__, "three_link/rules.py", "three_link/kernels.py", "controllers/base.py")

from bipedlab.three_link.rules import (  # noqa: E402  (after the cache check)
    P_G, P_L1, P_L2, P_L3, P_M1, P_M2, P_M3, P_TORQUE_LIMIT, saturate,
)
from bipedlab.three_link.rules import INPUT_MATRIX  # noqa: E402  (B of eq. 4, defined once)
from bipedlab.three_link.kernels import task_jacobian  # noqa: E402
from bipedlab.params import BipedParams, params_or_default  # noqa: E402
from bipedlab.validation import as_vector, finite_result, real_number  # noqa: E402
from bipedlab.controllers.base import Controller, compiled_law  # noqa: E402

OSCILLATORS = ("hip", "swing foot", "torso tip")
"""The three oscillators, driven by q1, q2, q3 with the masses and lengths of links 1, 2, 3."""
GRAVITY_SIGN = (1.0, -1.0, 1.0)
"""s in k = b^2/(m l) + s m g / 2: +1 for the inverted pendulums (hip, torso), -1 for the hanging swing leg."""


def input_pseudo_inverse(B=INPUT_MATRIX) -> np.ndarray:
    """B^+ = (B^T B)^-1 B^T, the Moore-Penrose pseudo-inverse of a full-column-rank B (eq. 18).

    For B = [[1, 0], [0, 1], [-1, -1]]: B^T B = [[2, 1], [1, 2]], its inverse 1/3 [[2, -1], [-1, 2]], so
    B^+ = 1/3 [[2, -1, -1], [-1, 2, -1]].
    """
    B = np.asarray(B, dtype=float)
    return np.linalg.solve(B.T @ B, B.T)


B_PINV = input_pseudo_inverse()
"""1/3 [[2, -1, -1], [-1, 2, -1]]: u = B^+ tau (a constant of the compiled law, computed from B)."""


def critical_stiffness(b, m, l, g, gravity_sign):
    """Spring constant k [N/rad] that critically damps an oscillator of damping b [N s/rad] (eq. 27).

    m [kg], l [m]: the link's point mass (at mid-length) and length; gravity_sign +1 for an inverted
    pendulum (hip, torso), -1 for the hanging swing leg. k = b^2 / (m l) + gravity_sign m g / 2, from
    b_sys^2 = 4 m_sys k_sys with m_sys = m (l/2)^2, b_sys = b l, k_sys = k l - gravity_sign m g l / 2.
    """
    return b * b / (m * l) + gravity_sign * m * g / 2.0


def equivalent_oscillator(b, m, l, g, gravity_sign):
    """(m_sys [kg m^2], b_sys [N m s/rad], k_sys [N m/rad]) of eq. 21 at the critical k (report's table)."""
    k = critical_stiffness(b, m, l, g, gravity_sign)
    return m * (l / 2.0) ** 2, b * l, k * l - gravity_sign * m * g * l / 2.0


def sync_weight(q1, sigma_swf):
    """Eq. 25: 1 / (1 + exp(-q1 / (2 sigma_swf^2))), the swing oscillator's weight (about 1 once q1 > 0)."""
    return 1.0 / (1.0 + math.exp(min(-q1 / (2.0 * sigma_swf * sigma_swf), 700.0)))


def lift_weight(q1, q1_lift_trigger, sigma_swf):
    """Eq. 26: 1 / (1 + exp((q1 - q1_lift_trigger) / (2 sigma_swf^2))), the lift force's weight
    (about 1 while q1 < q1_lift_trigger)."""
    return 1.0 / (1.0 + math.exp(min((q1 - q1_lift_trigger) / (2.0 * sigma_swf * sigma_swf), 700.0)))


_compile = njit(cache=True, nogil=True)
critical_stiffness_kernel = _compile(critical_stiffness)
sync_weight_kernel = _compile(sync_weight)
lift_weight_kernel = _compile(lift_weight)

VARIANT_REPORT, VARIANT_OPPOSITE_GATE, VARIANT_NO_GATE, VARIANT_NO_SYNC = 0, 1, 2, 3
VARIANTS = ("eq. 18-27", "opposite gate sign (f_h while q1 > 0)", "no gate (f_h always)",
            "no swing synchronisation")
"""What each ``variant`` of :func:`vmc_forces` is; only 0 is the report's law."""

MAX_DAMPING = 1e4
"""[N s/rad] Largest damping b_h, b_s, b_t accepted (the optimiser's bounds are 20-200)."""
SIGMA_SWF_RANGE = (1e-3, 10.0)
"""[rad] Accepted sigma_swf (eq. 25-26): below 1e-3 the sigmoids are steps, and 2 sigma^2 underflows near 1e-160."""
MAX_LIFT_FORCE = 1e4
"""[N] Largest |f_lift| accepted (the optimiser's bounds are 0-200)."""

# indices of VMCOscillators.parameter_vector()
G_BH, G_BS, G_BT, G_QT1, G_QT2, G_QT3, G_SIGMA, G_FLIFT, G_QLIFT = range(9)


@njit(cache=True, nogil=True)
def vmc_forces(x, model, gains, variant, F):
    """The task-space force F = [f_h, f_swf, f_t] (6,) [N] of eq. 22-26 at the state x.

    ``variant`` selects the law (:data:`VARIANTS`): 0 is eq. 18-27 as printed, with eq. 24's gate (f_h acts
    while q1 < 0); the others each drop or flip one refinement, to show what it is for: 1 the opposite
    gate sign (f_h while q1 > 0), 2 no gate (f_h always), 3 no swing synchronisation (eq. 25's weight = 1).
    """
    q1, q2, q3, dq1, dq2, dq3 = x[0], x[1], x[2], x[3], x[4], x[5]
    m1, m2, m3 = model[P_M1], model[P_M2], model[P_M3]
    l1, l2, l3, g = model[P_L1], model[P_L2], model[P_L3], model[P_G]
    sigma = gains[G_SIGMA]
    k_h = critical_stiffness_kernel(gains[G_BH], m1, l1, g, 1.0)
    k_s = critical_stiffness_kernel(gains[G_BS], m2, l2, g, -1.0)
    k_t = critical_stiffness_kernel(gains[G_BT], m3, l3, g, 1.0)
    s_h = k_h * (q1 - gains[G_QT1]) + gains[G_BH] * dq1
    s_s = k_s * (q2 - gains[G_QT2]) + gains[G_BS] * dq2
    s_t = k_t * (q3 - gains[G_QT3]) + gains[G_BT] * dq3
    if variant == VARIANT_OPPOSITE_GATE:
        gate = 1.0 if q1 > 0.0 else 0.0
    elif variant == VARIANT_NO_GATE:
        gate = 1.0
    else:
        gate = 1.0 if q1 < 0.0 else 0.0
    w_sync = 1.0 if variant == VARIANT_NO_SYNC else sync_weight_kernel(q1, sigma)
    w_lift = lift_weight_kernel(q1, gains[G_QLIFT], sigma)
    F[0] = -gate * s_h * math.cos(q1)
    F[1] = gate * s_h * math.sin(q1)
    F[2] = w_sync * s_s * math.cos(q2)
    F[3] = -w_sync * s_s * math.sin(q2)
    F[4] = -s_t * math.cos(q3)
    F[5] = s_t * math.sin(q3)
    F[3] += w_lift * gains[G_FLIFT]


@njit(cache=True, nogil=True)
def vmc_torques(x, model, gains, variant, u):
    """u = B^+ J(q)^T F (eq. 23) before the torque clip, for the ``variant`` of :func:`vmc_forces`."""
    F = np.empty(6)
    J = np.empty((6, 3))
    vmc_forces(x, model, gains, variant, F)
    task_jacobian(x[:3], model, J)
    t1 = 0.0
    t2 = 0.0
    t3 = 0.0
    for i in range(6):
        t1 += J[i, 0] * F[i]
        t2 += J[i, 1] * F[i]
        t3 += J[i, 2] * F[i]
    u[0] = B_PINV[0, 0] * t1 + B_PINV[0, 1] * t2 + B_PINV[0, 2] * t3
    u[1] = B_PINV[1, 0] * t1 + B_PINV[1, 1] * t2 + B_PINV[1, 2] * t3


@njit(cache=True, nogil=True)
def _clipped(x, model, gains, variant, u):
    vmc_torques(x, model, gains, variant, u)
    limit = model[P_TORQUE_LIMIT]
    u[0] = saturate(u[0], limit)
    u[1] = saturate(u[1], limit)


@compiled_law
def vmc_law(x, model, gains, u):
    """Report eq. 18-27 with eq. 24's gate, each torque clipped to the model's limit.
    gains = VMCOscillators.parameter_vector()."""
    _clipped(x, model, gains, VARIANT_REPORT, u)


@compiled_law
def vmc_law_opposite_gate(x, model, gains, u):
    """:func:`vmc_law` with the gate of eq. 24 reversed (f_h acts while q1 > 0): the sign that falls."""
    _clipped(x, model, gains, VARIANT_OPPOSITE_GATE, u)


@compiled_law
def vmc_law_no_gate(x, model, gains, u):
    """:func:`vmc_law` without the gate of eq. 24 (f_h always acts): section 2.2.4's 'what goes wrong'."""
    _clipped(x, model, gains, VARIANT_NO_GATE, u)


@compiled_law
def vmc_law_no_sync(x, model, gains, u):
    """:func:`vmc_law` without the synchronisation of eq. 25 (the swing oscillator always fully on)."""
    _clipped(x, model, gains, VARIANT_NO_SYNC, u)


@dataclass(frozen=True)
class VMCOscillators(Controller):
    """Triple critically damped virtual oscillators (report section 2, eq. 18-27).

    The defaults are the report's optimised set (table of section 2.3.2, "maximum distance");
    :meth:`report_initial` gives its hand-tuned initial set. Spring constants are not parameters: each is
    the critical one for its damping (:func:`critical_stiffness`, eq. 27).

    Attributes (in the order of :meth:`parameter_vector`)
    ----------
    b_h, b_s, b_t : float
        Damping of the hip, swing-foot and torso-tip oscillators [N s/rad] (force per joint rate: the
        tangential force is b dq; the joint torque b l dq [N m s/rad]).
    q_target_1, q_target_2, q_target_3 : float
        Target angles of the stance leg, swing leg and torso [rad] (angles from the vertical).
    sigma_swf : float
        Width of the sigmoids of eq. 25-26 [rad] (their slope is 1 / (2 sigma_swf^2) per rad).
    f_lift : float
        Vertical lift force on the swing foot early in the step [N] (eq. 26).
    q1_lift_trigger : float
        Stance angle at which the lift force fades out [rad] (eq. 26).
    """

    b_h: float = 99.9994
    b_s: float = 99.9995
    b_t: float = 99.9993
    q_target_1: float = 0.3227
    q_target_2: float = -0.2674
    q_target_3: float = 0.0049
    sigma_swf: float = 0.1450
    f_lift: float = 99.9998
    q1_lift_trigger: float = -0.2187

    law = vmc_law
    variant: ClassVar[int] = VARIANT_REPORT

    def validate(self) -> None:
        # the ranges keep every force of eq. 22-26 finite for any finite state: k = b^2 / (m l) + ... stays
        # below about 1e8 N/rad, and 2 sigma_swf^2 >= 2e-6 rad^2 keeps the sigmoid slope of eq. 25-26 finite
        for name in ("b_h", "b_s", "b_t"):
            real_number(getattr(self, name), f"VMCOscillators.{name}", low=0.0, high=MAX_DAMPING, unit="N s/rad")
        for name in ("q_target_1", "q_target_2", "q_target_3", "q1_lift_trigger"):
            real_number(getattr(self, name), f"VMCOscillators.{name}", low=-math.pi, high=math.pi, unit="rad")
        real_number(self.sigma_swf, "VMCOscillators.sigma_swf", low=SIGMA_SWF_RANGE[0], high=SIGMA_SWF_RANGE[1],
                    unit="rad")
        real_number(self.f_lift, "VMCOscillators.f_lift", low=-MAX_LIFT_FORCE, high=MAX_LIFT_FORCE, unit="N")

    @classmethod
    def report_initial(cls) -> "VMCOscillators":
        """The report's hand-tuned initial set (section 2.3.2): b = 100, targets (pi/9, -pi/9, 0),
        sigma_swf = pi/18, f_lift = 100 N, q1_lift_trigger = -pi/12."""
        return cls(b_h=100.0, b_s=100.0, b_t=100.0, q_target_1=math.pi / 9, q_target_2=-math.pi / 9,
                   q_target_3=0.0, sigma_swf=math.pi / 18, f_lift=100.0, q1_lift_trigger=-math.pi / 12)

    def stiffnesses(self, params: BipedParams | None = None) -> tuple[float, float, float]:
        """(k_h, k_s, k_t) [N/rad], the critical spring constants of eq. 27 for these dampings."""
        p = params_or_default(params)
        return tuple(float(critical_stiffness(b, m, l, p.g, s)) for b, m, l, s in zip(
            (self.b_h, self.b_s, self.b_t), (p.m1, p.m2, p.m3), (p.l1, p.l2, p.l3), GRAVITY_SIGN))

    def task_forces(self, q, dq, params: BipedParams | None = None) -> np.ndarray:
        """F = [f_h, f_swf, f_t] (6,) [N], eq. 22-26, at the state (q, dq)."""
        x, model = _state_arrays(q, dq, params)
        F = np.zeros(6)
        vmc_forces(x, model, self.parameter_vector(), self.variant, F)
        return finite_result(F, "VMCOscillators.task_forces", q=q, dq=dq)

    def unclipped_torques(self, q, dq, params: BipedParams | None = None) -> np.ndarray:
        """u = B^+ J^T F (2,) [N m] before the torque clip (eq. 23)."""
        x, model = _state_arrays(q, dq, params)
        u = np.zeros(2)
        vmc_torques(x, model, self.parameter_vector(), self.variant, u)
        return finite_result(u, "VMCOscillators.unclipped_torques", q=q, dq=dq)


@dataclass(frozen=True)
class VMCOppositeGate(VMCOscillators):
    """:class:`VMCOscillators` with the gate of eq. 24 reversed (f_h while q1 > 0), to show that it falls."""

    law = vmc_law_opposite_gate
    variant: ClassVar[int] = VARIANT_OPPOSITE_GATE


@dataclass(frozen=True)
class VMCNoGate(VMCOscillators):
    """:class:`VMCOscillators` without the gate of eq. 24 (f_h always acts)."""

    law = vmc_law_no_gate
    variant: ClassVar[int] = VARIANT_NO_GATE


@dataclass(frozen=True)
class VMCNoSync(VMCOscillators):
    """:class:`VMCOscillators` without the swing synchronisation of eq. 25 (weight 1 throughout)."""

    law = vmc_law_no_sync
    variant: ClassVar[int] = VARIANT_NO_SYNC


def _state_arrays(q, dq, params):
    x = np.ascontiguousarray(np.concatenate((as_vector(q, 3, "q"), as_vector(dq, 3, "dq"))))
    return x, params_or_default(params).as_array()


__all__ = [
    "B_PINV", "GRAVITY_SIGN", "INPUT_MATRIX", "MAX_DAMPING", "MAX_LIFT_FORCE", "OSCILLATORS", "SIGMA_SWF_RANGE", "VARIANTS", "VMCNoGate", "VMCNoSync", "VMCOppositeGate", "VMCOscillators",
    "critical_stiffness", "equivalent_oscillator", "input_pseudo_inverse", "lift_weight", "sync_weight",
    "vmc_forces", "vmc_law", "vmc_law_no_gate", "vmc_law_no_sync", "vmc_law_opposite_gate", "vmc_torques",
]
