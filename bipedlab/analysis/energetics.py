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
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bipedlab.analysis.metrics import analyse
from bipedlab.three_link.rules import motor_powers
from bipedlab.simulation.hybrid import Solution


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
    dq, u = solution.dq, solution.u
    return np.column_stack(motor_powers(u[:, 0], u[:, 1], dq[:, 0], dq[:, 1], dq[:, 2]))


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


def _check(solution) -> None:
    if not isinstance(solution, Solution):
        raise TypeError(f"expected a Solution from simulate(), got {type(solution).__name__}")


__all__ = ["MotorWork", "dimensionless_cost_of_transport", "motor_power", "motor_work"]
