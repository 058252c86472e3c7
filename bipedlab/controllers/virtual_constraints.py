"""The virtual-constraint PD controller (report eq. 13).

Two outputs that the controller drives to zero:

    y1 = q3 - alpha        (keep the torso at the lean angle alpha),    y1_dot = q3_dot
    y2 = -q2 - q1          (the swing leg mirrors the stance leg),       y2_dot = -q2_dot - q1_dot

    u1 = kP1 y1 + kD1 y1_dot,   u2 = kP2 y2 + kD2 y2_dot,   each clipped to +-torque_limit (30 N m).

Why u1 drives the torso and u2 the swing leg: with B = [[1, 0], [0, 1], [-1, -1]], u1 acts between the torso
and the stance leg and u2 between the torso and the swing leg. The stance leg is pinned to the ground
through the foot, so u1 mostly rotates the (lighter to turn) torso; u2 reacts against the torso and swings
the light swing leg. The signs are such that a positive error produces a restoring torque: with y1 > 0
(torso leaning too far forward) u1 > 0 pushes q3_ddot negative through the -1 of B's third row.

The law, :func:`virtual_constraint_law`, is the only place eq. 13 is written: both engines run it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from bipedlab.numba_cache import track_dependencies

track_dependencies(__file__, "three_link/rules.py", "controllers/base.py")

from bipedlab.three_link.rules import saturate
from bipedlab.controllers.base import Controller, compiled_law
from bipedlab.validation import real_number

COURSE_ALPHA = math.radians(10.4)
"""The course's torso lean target, 10.4 degrees [rad]."""


def virtual_constraint_outputs(q1, q2, q3, dq1, dq2, dq3, alpha):
    """(y1, y2, y1_dot, y2_dot) = (q3 - alpha, -q2 - q1, dq3, -dq2 - dq1): the constraints of eq. 13."""
    return q3 - alpha, -q2 - q1, dq3, -dq2 - dq1


_outputs_kernel = njit(cache=True, nogil=True, inline="always")(virtual_constraint_outputs)  # typed into the law


@compiled_law
def virtual_constraint_law(x, model, gains, u):
    """Report eq. 13. gains = [kp1, kp2, kd1, kd2, alpha, torque_limit] (VirtualConstraintPD's fields)."""
    kp1, kp2, kd1, kd2, alpha, limit = gains[0], gains[1], gains[2], gains[3], gains[4], gains[5]
    y1, y2, dy1, dy2 = _outputs_kernel(x[0], x[1], x[2], x[3], x[4], x[5], alpha)
    u[0] = saturate(kp1 * y1 + kd1 * dy1, limit)
    u[1] = saturate(kp2 * y2 + kd2 * dy2, limit)


@dataclass(frozen=True)
class VirtualConstraintPD(Controller):
    """PD control of the virtual constraints y1 = q3 - alpha, y2 = -q2 - q1 (report eq. 13).

    Attributes (in the order of :meth:`parameter_vector`)
    ----------
    kp1, kp2 : float
        Torso and swing-leg stiffness [N m / rad].
    kd1, kd2 : float
        Torso and swing-leg damping [N m s / rad].
    alpha : float
        Torso lean target [rad] (course default 10.4 degrees).
    torque_limit : float
        Clip of each torque [N m] (the model's own limit, BipedParams.torque_limit, applies as well).
    """

    kp1: float = 457.5
    kp2: float = 161.0
    kd1: float = 77.05
    kd2: float = 5.0
    alpha: float = COURSE_ALPHA
    torque_limit: float = 30.0

    law = virtual_constraint_law

    def validate(self) -> None:
        real_number(self.torque_limit, "VirtualConstraintPD.torque_limit", above=0.0, unit="N m")

    def outputs(self, q, dq):
        """(y, y_dot), each (2,): the virtual-constraint errors and their rates."""
        y1, y2, dy1, dy2 = virtual_constraint_outputs(*np.asarray(q, float), *np.asarray(dq, float), self.alpha)
        return np.array([y1, y2]), np.array([dy1, dy2])
