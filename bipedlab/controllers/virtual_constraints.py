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
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

COURSE_ALPHA = 0.181514  # 10.4 degrees [rad]


@dataclass(frozen=True)
class VirtualConstraintPD:
    """PD control of the virtual constraints y1 = q3 - alpha, y2 = -q2 - q1 (report eq. 13).

    Attributes
    ----------
    kp1, kd1 : float
        Torso gains [N m / rad], [N m s / rad].
    kp2, kd2 : float
        Swing-leg gains [N m / rad], [N m s / rad].
    alpha : float
        Torso lean target [rad] (course default 10.4 degrees).
    torque_limit : float
        Clip of each torque [N m].
    """

    kp1: float = 457.5
    kp2: float = 161.0
    kd1: float = 77.05
    kd2: float = 5.0
    alpha: float = COURSE_ALPHA
    torque_limit: float = 30.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = float(getattr(self, f.name))
            if not math.isfinite(value):
                raise ValueError(f"VirtualConstraintPD.{f.name} must be finite, got {value!r}")
            object.__setattr__(self, f.name, value)
        if self.torque_limit <= 0:
            raise ValueError(f"VirtualConstraintPD.torque_limit must be positive, got {self.torque_limit!r}")

    def outputs(self, q, dq) -> tuple[np.ndarray, np.ndarray]:
        """(y, y_dot), each (2,): the virtual-constraint errors and their rates."""
        y = np.array([q[2] - self.alpha, -q[1] - q[0]])
        dy = np.array([dq[2], -dq[1] - dq[0]])
        return y, dy

    def __call__(self, q, dq) -> np.ndarray:
        """Hip torques u = [u1, u2] [N m], clipped."""
        u1 = self.kp1 * (q[2] - self.alpha) + self.kd1 * dq[2]
        u2 = self.kp2 * (-q[1] - q[0]) + self.kd2 * (-dq[1] - dq[0])
        limit = self.torque_limit
        return np.array([min(max(u1, -limit), limit), min(max(u2, -limit), limit)])

    def parameter_vector(self) -> np.ndarray:
        """[kp1, kp2, kd1, kd2, alpha, torque_limit]: the numbers a compiled engine needs."""
        return np.array([self.kp1, self.kp2, self.kd1, self.kd2, self.alpha, self.torque_limit])
