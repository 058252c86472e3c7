"""The motors' mechanical work and the dimensionless cost of transport (beyond the report).

The report's "cost of transport" CoT = effort / d (eq. 14, :mod:`bipedlab.analysis.metrics`) ranks gaits, but it is
not the quantity usually called cost of transport: *effort* sums squared torques over the 1 ms samples
(units N·m/s per sample, it scales with 1/h), so CoT has units of N·m/(s·m) per sample and cannot be
compared with anything outside this simulation. The usual, dimensionless, **mechanical cost of transport**
is the energy the motors spend per unit weight and distance,

    c_mt = E / (m g d),    E = ∫ ( |u1 (dq1 - dq3)| + |u2 (dq2 - dq3)| ) dt,

with m = m1 + m2 + m3 the total mass [kg], g [m/s²], d the distance walked by the hip [m] and E [J] the
absolute mechanical work of the two hip motors: u1 acts between the torso and the stance leg, u2 between
the torso and the swing leg, so their joint rates are dq1 - dq3 and dq2 - dq3 (the power is
dq · B u, B of report eq. 4). Negative work (the motor braking) is counted as spent, as by motors without
energy recovery. E is integrated with the trapezoidal rule over each step's samples (the 1 ms grid plus
the event point), never across an impact. c_mt is ~0.05 for human walking (metabolic ~0.2–0.3) and
0.2–3 for powered walking robots.

**Energy books** (:func:`energy_balance`, beyond the report). Over step i, from its first sample to just
after the impact that ends it, the mechanical energy E = T + V (eq. 3, :mod:`bipedlab.three_link.dynamics`,
each step in its own stance-foot frame) changes by

    Delta E = W_motor + W_push + Delta V_clearance - Delta T_impact,

* W_motor = ∫ dq . B u dt (the hip motors' power P1 + P2, eq. 4), integrated over the step's samples;
* W_push = ∫ (J_p^T F) . dq dt = F . Delta r_p for a constant push force F on point p, exact: the point's
  displacement over the part of the push window that falls in the step (positions at the window's edges
  from the cubic Hermite interpolant of the samples, error O(h^4));
* Delta T_impact = T(q-, dq-) - T(q+, dq+) >= 0, the kinetic energy the plastic impact absorbs (eq. 5-8);
* Delta V_clearance = V(q+) - V(q-): the relabelling q+ = [q2-, q1-, q3-] puts the new stance foot, which
  the impact event catches about 1 cm *below* the ground (z_swf = -(0.01 cos q1 + 1e-4) m), back at z = 0,
  so every impact lifts the whole robot by -z_swf: an energy input of m g |z_swf| ≈ 2.9 J per impact of
  the course gaits, that of walking down a slope of atan(Delta V / (m g d)) for a step of length d.

Accuracy. The motor work uses the trapezoidal rule on the samples (the 1 ms grid plus the event point;
error h^2/12 ∫|P''| dt, about 1e-3 J per step of the PD gait). Given the walk's ``controller``, it uses
Simpson's rule instead, the law evaluated at each interval's midpoint on the cubic Hermite interpolant of
(q, dq) (error O(h^4)); an interval where the torque saturates inside (Simpson and trapezoid disagree by
more than :data:`REFINE_DISAGREEMENT`) is re-integrated on :data:`KINK_SUBSAMPLES` sub-intervals, and one
where the law *jumps* (the VMC hip gate of eq. 24 flips the hip torque at q1 = 0; by more than
:data:`TORQUE_JUMP` of the limit between samples) on :data:`JUMP_SUBSAMPLES`, error |Delta P| h / (2 * 256)
≈ 2e-4 J instead of the trapezoid's ≈ 0.1 J. What remains is the integrator's error on Delta E itself
(rtol 1e-5 of E ≈ 150 J): measured per step, the books close to 3e-4 J on the PD gait, 1.5e-3 J with a
30 N push, 1e-2 to 2e-2 J on the VMC gait (its stiff, switching law) and 7e-2 J in the step where the VMC gait falls
after a 100 N push. With the integrator at rtol = 1e-9, atol = 1e-10 they close to
:data:`BOOKS_TOLERANCE` = 1e-3 J on all of them (largest 8e-4 J), on both engines.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import integrate  # integrate.trapezoid: numpy.trapezoid is numpy >= 2 only, the lower bound is 1.26

from bipedlab.analysis.metrics import analyse
from bipedlab.controllers.base import torque_function
from bipedlab.params import BipedParams
from bipedlab.simulation.inputs import Push, push_table
from bipedlab.simulation.results import Solution, Step
from bipedlab.three_link.dynamics import kinetic_energy, potential_energy
from bipedlab.three_link.impact import impact_map
from bipedlab.three_link.kinematics import forward_kinematics
from bipedlab.three_link.rules import motor_powers

BOOKS_TOLERANCE = 1e-3
"""How closely the energy books close per step [J] with the controller given and the integrator at
rtol = 1e-9 (module docstring, "Accuracy"); at the course's rtol = 1e-5 the integrator's error dominates."""
TORQUE_JUMP = 0.2
"""A sample interval whose torque changes by more than this fraction of the torque limit is re-integrated
on the interpolated state when :func:`energy_balance` is given the controller [-]."""
REFINE_DISAGREEMENT = 1e-5
"""An interval where Simpson's and the trapezoidal rule differ by more than this [J] has a kink (a torque
saturating inside it) and is re-integrated with composite Simpson on KINK_SUBSAMPLES intervals."""
JUMP_SUBSAMPLES = 256
"""Trapezoid intervals for a sample interval whose torque jumps (module docstring, "Accuracy")."""
KINK_SUBSAMPLES = 32


@dataclass(frozen=True)
class MotorWork:
    """Work of the two hip motors over a walk [J].

    ``absolute`` = ∫ |P1| + |P2| dt (the E of c_mt), ``positive`` / ``negative`` the parts with the power
    P_i = u_i ω_i above / below zero (``negative`` <= 0), ``net`` = positive + negative.
    """

    absolute: float
    positive: float
    negative: float

    @property
    def net(self) -> float:
        return self.positive + self.negative


def motor_power(solution: Solution) -> np.ndarray:
    """(n, 2) power of each hip motor at every sample [W]: u1 (dq1 - dq3) and u2 (dq2 - dq3)."""
    _check(solution)
    return _step_power(solution.u, solution.dq)


def motor_work(solution: Solution) -> MotorWork:
    """The motors' mechanical work over the walk (trapezoidal rule within each step), from the metrics
    kernel of :mod:`bipedlab.analysis.metrics`."""
    _check(solution)
    metrics = analyse(solution)
    return MotorWork(metrics.mechanical_work, metrics.positive_work, metrics.negative_work)


def dimensionless_cost_of_transport(solution: Solution) -> float:
    """c_mt = E / (m g d) (module docstring): motor work per weight and distance, dimensionless.

    ``inf`` when the walker did not move forward (d <= 0), like the report's CoT.
    """
    _check(solution)
    return analyse(solution).dimensionless_cost_of_transport


def hermite_configuration(step: Step, t) -> tuple[np.ndarray, np.ndarray]:
    """(q, dq) at the times ``t`` (inside the step) from the cubic Hermite interpolant of the samples'
    q and dq: q is exact to O(h^4), and dq is the interpolant's derivative, so ∫ dq dt = Delta q exactly."""
    times = np.atleast_1d(np.asarray(t, dtype=float))
    k = np.clip(np.searchsorted(step.t, times, side="right") - 1, 0, len(step.t) - 2)
    span = (step.t[k + 1] - step.t[k])[:, None]
    s = (times[:, None] - step.t[k][:, None]) / span
    q0, q1, v0, v1 = step.q[k], step.q[k + 1], step.dq[k] * span, step.dq[k + 1] * span
    q = ((2 * s**3 - 3 * s**2 + 1) * q0 + (s**3 - 2 * s**2 + s) * v0 + (-2 * s**3 + 3 * s**2) * q1
         + (s**3 - s**2) * v1)
    dq = ((6 * s**2 - 6 * s) * q0 + (3 * s**2 - 4 * s + 1) * v0 + (-6 * s**2 + 6 * s) * q1
          + (3 * s**2 - 2 * s) * v1) / span
    return q, dq


def _step_power(u, dq) -> np.ndarray:
    """(n, 2) motor powers for torques u (n, 2) and rates dq (n, 3)."""
    return np.column_stack(motor_powers(u[:, 0], u[:, 1], dq[:, 0], dq[:, 1], dq[:, 2]))


def _step_motor_work(step: Step, torques, torque_limit: float) -> tuple[float, float]:
    """(net, positive) motor work of one step [J] (module docstring, "Accuracy"): the trapezoidal rule on
    the samples; given ``torques`` (the controller's saturated law x -> u), Simpson's rule with the law at
    each interval's midpoint instead, and the intervals with a kink or a jump re-integrated finer."""
    if len(step.t) < 2:
        return 0.0, 0.0
    power = _step_power(step.u, step.dq)
    dt = np.diff(step.t)
    if torques is None:
        net = 0.5 * (power[1:] + power[:-1]).sum(axis=1) * dt
        positive = 0.5 * (np.maximum(power[1:], 0) + np.maximum(power[:-1], 0)).sum(axis=1) * dt
        return float(net.sum()), float(positive.sum())
    mid_power = _law_power(step, 0.5 * (step.t[1:] + step.t[:-1]), torques)
    net = (power[1:] + 4 * mid_power + power[:-1]).sum(axis=1) * dt / 6
    positive = (np.maximum(power[1:], 0) + 4 * np.maximum(mid_power, 0)
                + np.maximum(power[:-1], 0)).sum(axis=1) * dt / 6
    trapezoid = 0.5 * (power[1:] + power[:-1]).sum(axis=1) * dt
    jumps = np.max(np.abs(np.diff(step.u, axis=0)), axis=1) > TORQUE_JUMP * torque_limit
    kinks = ~jumps & (np.abs(net - trapezoid) > REFINE_DISAGREEMENT)  # a torque saturating inside
    for k, points, rule in [(k, JUMP_SUBSAMPLES, "trapezoid") for k in np.flatnonzero(jumps)] + \
                           [(k, KINK_SUBSAMPLES, "simpson") for k in np.flatnonzero(kinks)]:
        times = np.linspace(step.t[k], step.t[k + 1], points + 1)
        fine = _law_power(step, times, torques)
        quadrature = integrate.trapezoid if rule == "trapezoid" else _composite_simpson
        net[k] = quadrature(fine.sum(axis=1), times)
        positive[k] = quadrature(np.maximum(fine, 0).sum(axis=1), times)
    return float(net.sum()), float(positive.sum())


def _composite_simpson(values, times) -> float:
    """Composite Simpson's rule on an even number of equal intervals."""
    h = times[1] - times[0]
    return float(h / 3 * (values[0] + values[-1] + 4 * values[1:-1:2].sum() + 2 * values[2:-1:2].sum()))


def _law_power(step: Step, times, torques) -> np.ndarray:
    """(n, 2) motor powers with the law evaluated on the Hermite-interpolated state at ``times``."""
    q, dq = hermite_configuration(step, times)
    u = np.array([torques(np.concatenate((qi, dqi))) for qi, dqi in zip(q, dq)])
    return _step_power(u, dq)


def _step_push_work(step: Step, pushes: tuple[Push, ...], params: BipedParams) -> float:
    """W_push = F . Delta r_p over the part of each push window inside the step [J] (exact for a force
    that is constant over its window; the point's positions from the Hermite interpolant)."""
    work = 0.0
    for push in pushes:
        start, end = max(push.start, step.t[0]), min(push.end, step.t[-1])
        if end <= start:
            continue
        q_edges, _ = hermite_configuration(step, [start, end])
        displacement = (getattr(forward_kinematics(q_edges[1], params), push.point)
                        - getattr(forward_kinematics(q_edges[0], params), push.point))
        work += float(np.dot(push.force, displacement))
    return work


def as_pushes(push) -> tuple[Push, ...]:
    """None, one Push or a sequence of Push as a tuple, checked as :func:`simulate` checks its ``push``."""
    push_table(push)  # the simulation's own TypeError for anything else
    return () if push is None else (push,) if isinstance(push, Push) else tuple(push)


@dataclass(frozen=True)
class EnergyBalance:
    """The energy books of a walk, per step [J] (module docstring, "Energy books").

    Each array has one entry per step of the Solution; a step that did not end in an impact (the last one
    of a fall, or of a walk that stood still) has no impact terms (zero) and ends at its last sample.

    Attributes
    ----------
    motor_work : ∫ (P1 + P2) dt over the step (net: braking counts negative).
    positive_motor_work : ∫ (max(P1, 0) + max(P2, 0)) dt, the motors' energy input.
    push_work : F . Delta r_p of the pushes acting in the step.
    clearance_gain : V(q+) - V(q-), the potential-energy jump of the relabelling at the impact.
    impact_loss : T(q-, dq-) - T(q+, dq+), the kinetic energy the impact absorbs.
    kinetic_change, potential_change : T and V just after the impact (or at the last sample) minus T and V at
        the step's first sample, each in its own stance-foot frame.
    step_length : x_swf at the impact [m] (NaN without an impact).
    weight : m g of the whole robot [N].
    """

    motor_work: np.ndarray
    positive_motor_work: np.ndarray
    push_work: np.ndarray
    clearance_gain: np.ndarray
    impact_loss: np.ndarray
    kinetic_change: np.ndarray
    potential_change: np.ndarray
    step_length: np.ndarray
    weight: float

    @property
    def energy_change(self) -> np.ndarray:
        """Delta E = Delta T + Delta V per step [J]."""
        return self.kinetic_change + self.potential_change

    @property
    def residual(self) -> np.ndarray:
        """motor + push + clearance - impact loss - Delta E per step [J]: zero when the books close."""
        return self.motor_work + self.push_work + self.clearance_gain - self.impact_loss - self.energy_change

    @property
    def max_residual(self) -> float:
        """The largest |residual| of any step [J]."""
        return float(np.max(np.abs(self.residual)))

    @property
    def total_motor_work(self) -> float:
        return float(np.sum(self.motor_work))

    @property
    def total_positive_motor_work(self) -> float:
        return float(np.sum(self.positive_motor_work))

    @property
    def total_push_work(self) -> float:
        return float(np.sum(self.push_work))

    @property
    def total_clearance_gain(self) -> float:
        return float(np.sum(self.clearance_gain))

    @property
    def total_impact_loss(self) -> float:
        return float(np.sum(self.impact_loss))

    @property
    def total_energy_change(self) -> float:
        return float(np.sum(self.energy_change))

    @property
    def num_impacts(self) -> int:
        return int(np.count_nonzero(np.isfinite(self.step_length)))

    @property
    def clearance_per_impact(self) -> float:
        """Mean clearance gain per impact [J] (NaN without an impact)."""
        return self.total_clearance_gain / self.num_impacts if self.num_impacts else math.nan

    @property
    def clearance_share(self) -> float:
        """Share of the energy input that the clearance supplies: clearance / (clearance + positive motor
        work + positive push work) [-]."""
        inputs = self.total_clearance_gain + self.total_positive_motor_work + max(self.total_push_work, 0.0)
        return self.total_clearance_gain / inputs if inputs > 0 else math.nan

    @property
    def equivalent_slope(self) -> float:
        """The downhill slope [rad] that would give the same energy: clearance = m g d tan(slope), summed over
        the impacts (d the step lengths; NaN when the impacts made no net progress)."""
        progress = float(np.nansum(self.step_length))
        if self.num_impacts == 0 or progress <= 0:
            return math.nan
        return math.atan(self.total_clearance_gain / (self.weight * progress))


def energy_balance(solution: Solution, *, controller=None, push=None) -> EnergyBalance:
    """The energy books of a walk, step by step (module docstring, "Energy books"; energies of eq. 3,
    motor power of eq. 4, impact of eq. 5-8).

    ``push``: the Push (or sequence) the walk was simulated with (a Solution does not record it); its work
    is a term of its own. ``controller``: the walk's controller, to re-integrate the intervals where its
    torque jumps (needed for laws with a switch, such as the VMC gate; without it the books of such a walk
    are off by about |Delta P| h / 2 per jump). Not for a walk under SampledControl (held torques are
    already exact on the samples).
    """
    _check(solution)
    pushes = as_pushes(push)
    p = solution.params
    torques = None
    if controller is not None:
        torques = torque_function(controller, p)  # the simulation's saturated law
    columns = {name: [] for name in ("motor", "positive", "push", "clearance", "impact", "kinetic", "potential",
                                     "length")}
    for step in solution.steps:
        motor, positive = _step_motor_work(step, torques, p.torque_limit)
        q_end, dq_end = step.q[-1], step.dq[-1]
        clearance = impact = 0.0
        if step.q_minus is not None:
            q_end, dq_end = impact_map(step.q_minus, step.dq_minus, p)
            clearance = potential_energy(q_end, p) - potential_energy(step.q_minus, p)
            impact = kinetic_energy(step.q_minus, step.dq_minus, p) - kinetic_energy(q_end, dq_end, p)
        columns["motor"].append(motor)
        columns["positive"].append(positive)
        columns["push"].append(_step_push_work(step, pushes, p))
        columns["clearance"].append(clearance)
        columns["impact"].append(impact)
        columns["kinetic"].append(kinetic_energy(q_end, dq_end, p) - kinetic_energy(step.q[0], step.dq[0], p))
        columns["potential"].append(potential_energy(q_end, p) - potential_energy(step.q[0], p))
        columns["length"].append(math.nan if step.length is None else step.length)
    array = {name: np.array(values, dtype=float) for name, values in columns.items()}
    return EnergyBalance(
        motor_work=array["motor"], positive_motor_work=array["positive"], push_work=array["push"],
        clearance_gain=array["clearance"], impact_loss=array["impact"], kinetic_change=array["kinetic"],
        potential_change=array["potential"], step_length=array["length"],
        weight=(p.m1 + p.m2 + p.m3) * p.g,
    )


def _check(solution) -> None:
    if not isinstance(solution, Solution):
        raise TypeError(f"expected a Solution from simulate(), got {type(solution).__name__}")


__all__ = [
    "BOOKS_TOLERANCE", "EnergyBalance", "MotorWork", "as_pushes", "dimensionless_cost_of_transport",
    "energy_balance", "hermite_configuration", "motor_power", "motor_work",
]
