"""Options of an NMPC closed loop (:func:`bipedlab.controllers.nmpc.closed_loop`) beyond the plain run from rest.

* :class:`SensorNoise`: Gaussian noise on the state the controller sees (the plant is not noisy), seeded.
* :class:`ControllerState`: what an NMPC carries from one control interval to the next (its warm start, the
  committed input, a gait clock), as copies: :meth:`~bipedlab.controllers.nmpc.CollocationNMPC.state` takes
  it, :meth:`~bipedlab.controllers.nmpc.CollocationNMPC.restore` puts it back. The compiled solver itself
  is shared and stateless (each solve gets its warm start as an argument), so it is not part of it.
* :class:`ClosedLoopStart`: a run resumed from a snapshot (the time, the plant state and the controller's
  state at an interval boundary of an earlier run); the closed loop takes snapshots on request.

A run resumed from a snapshot of a noise-free run is the rest of that run, sample for sample: the plant
integration, the solver and the bookkeeping are deterministic functions of (t, x, controller state).
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field, fields

import numpy as np

from bipedlab.continuous.state import NX
from bipedlab.validation import instance, integer, real_number

MAX_SEED = 2**63 - 1

# The default standard deviations are those of a small robot's sensors, each stated with its source:
SENSOR_ANGLE_STD = 0.003
"""[rad] The link angles q1, q2, q3 (absolute, from the torso IMU's attitude plus the hip encoders): 0.17 deg,
the attitude error of a good MEMS IMU after fusion; the encoders themselves are far finer."""
SENSOR_RATE_STD = 0.03
"""[rad/s] The angular rates: a filtered encoder difference and the gyro (whose white noise alone,
0.005 deg/s/sqrt(Hz) over 500 Hz, is 0.002 rad/s); 0.03 rad/s is the differentiation's share."""
SENSOR_LENGTH_STD = 0.0005
"""[m] The leg lengths L1, L2: the position encoder of an electric cylinder (0.5 mm)."""
SENSOR_POSITION_STD = 0.0015
"""[m] The body position x_g, z_g, estimated from the stance leg's kinematics: a leg of 0.5 m times the
angle error 0.003 rad."""
SENSOR_VELOCITY_STD = 0.015
"""[m/s] The body velocity, from the stance leg's kinematics: 0.5 m times the rate error 0.03 rad/s."""

MAX_STD = {"angles": 0.5, "rates": 10.0, "lengths": 0.05, "position": 0.1, "velocity": 2.0}
"""Largest standard deviation accepted per group [rad, rad/s, m, m, m/s] (beyond, the noise is the signal)."""
UNITS = {"angles": "rad", "rates": "rad/s", "lengths": "m", "position": "m", "velocity": "m/s"}
GROUP_INDICES = {"position": (0, 1), "angles": (2, 3, 4), "velocity": (5, 6), "rates": (7, 8, 9),
                 "lengths": (10, 11)}
"""Which entries of x = [x_g, z_g, q1, q2, q3, x_g_dot, z_g_dot, q1_dot, q2_dot, q3_dot, L1, L2] each group
covers (:mod:`bipedlab.continuous.state`)."""


@dataclass(frozen=True)
class SensorNoise:
    """Zero-mean Gaussian noise on the state the controller sees at every solve, one independent draw per
    entry and solve from ``np.random.default_rng(seed)`` (the plant and the touchdown detection, a foot
    switch, see the true state). Standard deviations per group, defaults the :data:`SENSOR_ANGLE_STD` ...
    :data:`SENSOR_VELOCITY_STD` of this module: ``angles`` [rad] q1..q3, ``rates`` [rad/s] their rates,
    ``lengths`` [m] L1, L2, ``position`` [m] x_g, z_g, ``velocity`` [m/s] their rates. All zero: the
    controller sees the true state, and the run is the noise-free one."""

    angles: float = SENSOR_ANGLE_STD
    rates: float = SENSOR_RATE_STD
    lengths: float = SENSOR_LENGTH_STD
    position: float = SENSOR_POSITION_STD
    velocity: float = SENSOR_VELOCITY_STD
    seed: int = 0

    def __post_init__(self):
        for name, high in MAX_STD.items():
            value = real_number(getattr(self, name), f"SensorNoise {name} (a standard deviation)", low=0.0,
                                high=high, unit=UNITS[name])
            object.__setattr__(self, name, value)
        object.__setattr__(self, "seed", integer(self.seed, "SensorNoise seed", low=0, high=MAX_SEED))

    def std(self) -> np.ndarray:
        """The standard deviation of each of the 12 state entries."""
        sigma = np.zeros(NX)
        for name, indices in GROUP_INDICES.items():
            sigma[list(indices)] = getattr(self, name)
        return sigma

    def rng(self) -> np.random.Generator:
        """A fresh generator of this noise's draws (a run starts one)."""
        return np.random.default_rng(self.seed)

    def with_seed(self, seed: int) -> "SensorNoise":
        """The same standard deviations, another seed."""
        return SensorNoise(**{f.name: getattr(self, f.name) for f in fields(self) if f.name != "seed"}, seed=seed)


@dataclass(frozen=True)
class ControllerState:
    """An NMPC's state between two control intervals: ``controller`` the class name, ``values`` the named
    attributes (copies). Made by ``controller.state()``, put back by ``controller.restore(state)``."""

    controller: str
    values: dict = field(repr=False)

    @classmethod
    def of(cls, controller, names) -> "ControllerState":
        return cls(type(controller).__name__, {name: copy.deepcopy(getattr(controller, name)) for name in names})


@dataclass(frozen=True)
class ClosedLoopStart:
    """Where a closed loop resumes: the time ``t`` [s] (an interval boundary of the controller's grid, a
    multiple of its dt), the plant state ``x`` (12) and the ``controller_state`` (:class:`ControllerState`)
    at that boundary, before its solve. :func:`~bipedlab.controllers.nmpc.closed_loop` returns these as
    ``snapshots`` when asked (``snapshot_times``) and takes one as ``start``."""

    t: float
    x: np.ndarray = field(repr=False)
    controller_state: ControllerState = field(repr=False)

    def __post_init__(self):
        object.__setattr__(self, "t", real_number(self.t, "ClosedLoopStart t", low=0.0, unit="s"))
        x = np.array(self.x, dtype=float)
        if x.shape != (NX,) or not np.all(np.isfinite(x)):
            raise ValueError(f"ClosedLoopStart x must be 12 finite numbers [q, q_dot, L1, L2], got shape {x.shape}")
        x.setflags(write=False)
        object.__setattr__(self, "x", x)
        instance(self.controller_state, "ClosedLoopStart controller_state (a ControllerState)", ControllerState)


__all__ = ["ClosedLoopStart", "ControllerState", "SensorNoise"]
