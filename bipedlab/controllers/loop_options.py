"""Options of an NMPC closed loop (:func:`bipedlab.controllers.nmpc.closed_loop`) beyond the plain run from rest.

* :class:`SensorNoise`: Gaussian noise on the state the controller sees (the plant is not noisy), seeded; drawn
  independently per state entry (``model="independent"``, the default) or through the stance leg's kinematics
  (``model="stance kinematics"``: the body's position and velocity derived from the noisy angles, lengths and
  rates with the stance foot as the anchor, as a robot's leg odometry derives them).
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
from bipedlab.validation import as_vector, choice, instance, integer, real_number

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


NOISE_MODELS = ("independent", "stance kinematics")
"""How :class:`SensorNoise` makes the state the controller sees: every entry drawn independently, or the
angles, rates and leg lengths drawn and the body's position and velocity derived from them through the stance
leg (:func:`stance_kinematics_state`)."""
DERIVED_GROUPS = ("position", "velocity")
"""The groups that ``model="stance kinematics"`` derives instead of drawing."""


@dataclass(frozen=True)
class SensorNoise:
    """Zero-mean Gaussian noise on the state the controller sees at every solve, from
    ``np.random.default_rng(seed)`` (the plant and the touchdown detection, a foot switch, see the true state).
    Standard deviations per group, defaults the :data:`SENSOR_ANGLE_STD` ... :data:`SENSOR_VELOCITY_STD` of
    this module: ``angles`` [rad] q1..q3, ``rates`` [rad/s] their rates, ``lengths`` [m] L1, L2, ``position``
    [m] x_g, z_g, ``velocity`` [m/s] their rates. All zero: the controller sees the true state, and the run is
    the noise-free one.

    ``model`` (:data:`NOISE_MODELS`): "independent" (the default, every stored run's): one independent draw
    per entry and solve. "stance kinematics": the angles, rates and leg lengths are drawn as in the
    independent model (the same draws of the same seed), and the body's position and velocity are not drawn
    but derived from them (:func:`stance_kinematics_state`): a robot estimates its base from the foot that
    stands on the floor, through the noisy joint readings, as the docstrings of :data:`SENSOR_POSITION_STD`
    and :data:`SENSOR_VELOCITY_STD` say their errors come about. ``position`` and ``velocity`` are then None
    (derived; giving them is a ValueError); with the independent model None means their defaults."""

    angles: float = SENSOR_ANGLE_STD
    rates: float = SENSOR_RATE_STD
    lengths: float = SENSOR_LENGTH_STD
    position: float | None = None
    velocity: float | None = None
    seed: int = 0
    model: str = "independent"

    def __post_init__(self):
        object.__setattr__(self, "model", choice(self.model, "SensorNoise model", NOISE_MODELS))
        derived = self.model == "stance kinematics"
        for name, default in (("position", SENSOR_POSITION_STD), ("velocity", SENSOR_VELOCITY_STD)):
            if derived and getattr(self, name) is not None:
                raise ValueError(f"SensorNoise {name} is derived from the stance leg's kinematics with "
                                 f"model='stance kinematics' (from the angles, lengths and rates): leave it None, "
                                 f"got {getattr(self, name)!r}")
            if not derived and getattr(self, name) is None:
                object.__setattr__(self, name, default)
        for name, high in MAX_STD.items():
            if derived and name in DERIVED_GROUPS:
                continue
            value = real_number(getattr(self, name), f"SensorNoise {name} (a standard deviation)", low=0.0,
                                high=high, unit=UNITS[name])
            object.__setattr__(self, name, value)
        object.__setattr__(self, "seed", integer(self.seed, "SensorNoise seed", low=0, high=MAX_SEED))

    def std(self) -> np.ndarray:
        """The standard deviation of each of the 12 state entries' independent draw (with ``model="stance
        kinematics"`` 0 for the position and velocity, which are derived, not drawn)."""
        sigma = np.zeros(NX)
        for name, indices in GROUP_INDICES.items():
            sigma[list(indices)] = getattr(self, name) or 0.0
        return sigma

    def rng(self) -> np.random.Generator:
        """A fresh generator of this noise's draws (a run starts one)."""
        return np.random.default_rng(self.seed)

    def with_seed(self, seed: int) -> "SensorNoise":
        """The same standard deviations and model, another seed."""
        return SensorNoise(**{f.name: getattr(self, f.name) for f in fields(self) if f.name != "seed"}, seed=seed)

    def seen_state(self, x, rng: np.random.Generator, forces, leg_rates, params) -> np.ndarray:
        """The state the controller sees at the true state ``x`` (12), with the next draw of ``rng`` (this
        noise's :meth:`rng`): x + rng.normal(0, std) with the independent model; with "stance kinematics"
        the same draw's angles, rates and lengths, and the position and velocity of
        :func:`stance_kinematics_state` anchored at the foot that carries the larger normal force in
        ``forces`` (2, 2) [N] (the true ground forces at x: a foot switch), the leg drives' rates
        ``leg_rates`` (2) [m/s] at x, the model ``params`` (ContinuousParams)."""
        drawn = x + rng.normal(0.0, self.std())
        if self.model == "independent":
            return drawn
        return stance_kinematics_state(x, drawn, stance_foot(forces, x, params), leg_rates, params)


def stance_foot(forces, x, params) -> int:
    """The foot (0 or 1) a leg odometry anchors at: the one with the larger normal force in ``forces`` (2, 2)
    [N]; on a tie (both in the air) the lower one at ``x``."""
    from bipedlab.continuous.numeric import forward_kinematics

    normal = np.asarray(forces, dtype=float)[:, 1]
    if normal[0] != normal[1]:
        return int(np.argmax(normal))
    points = forward_kinematics(x[:5], params, x[10:12])
    return 0 if points.foot1[1] <= points.foot2[1] else 1


def stance_kinematics_state(x, drawn, stance: int, leg_rates, params) -> np.ndarray:
    """The state a leg odometry sees: the angles, angular rates and leg lengths of ``drawn`` (12, the true
    state ``x`` (12) plus the sensors' errors), and the body's position and velocity that put the ``stance``
    foot (0 or 1) where it truly is and moving as it truly moves, through the drawn readings.

    The model's kinematics (:func:`~bipedlab.continuous.numeric.forward_kinematics`,
    :func:`~bipedlab.continuous.numeric.point_jacobian`; eq. 31-35): the foot is at p_f = c + r(q_a, L) with c
    = (x_g, z_g) the centre of mass and q_a the three angles (d p_f / d c = I), and moves at v_f = c_dot +
    J_a(q_a, L) q_a_dot - L_dot e(q_s) (e(a) = (sin a, cos a), ``leg_rates`` [m/s] the drives' L_dot). So
    c_seen = p_f - r(q_a_seen, L_seen) and c_dot_seen = v_f - J_a(q_a_seen, L_seen) q_a_dot_seen + L_dot
    e(q_s_seen), p_f and v_f those of the true state: the errors of the position and velocity are those of the
    angles, lengths and rates seen through the stance leg (about L delta_q: 1.5 mm and 15 mm/s for a 0.5 m leg,
    3 mrad and 0.03 rad/s). With ``drawn`` = ``x`` it returns ``x``."""
    from bipedlab.continuous.numeric import forward_kinematics, point_jacobian

    x = as_vector(x, NX, "x (the true state)")
    seen = as_vector(drawn, NX, "drawn (the state with the drawn errors)").copy()
    stance = integer(stance, "stance (the anchor foot)", low=0, high=1)
    rates = as_vector(leg_rates, 2, "leg_rates")
    name = f"foot{stance + 1}"

    def foot(state):  # the foot's position and velocity at state with its leg rate
        point = getattr(forward_kinematics(state[:5], params, state[10:12]), name)
        jacobian = point_jacobian(name, state[:5], params, state[10:12])
        angle = state[2 + stance]
        return point, jacobian, jacobian @ state[5:10] - rates[stance] * np.array([np.sin(angle), np.cos(angle)])

    true_point, _, true_velocity = foot(x)
    seen[0:2], seen[5:7] = x[0:2], x[5:7]  # the true body first: the seen foot's offset from it
    seen_point, _, seen_velocity = foot(seen)
    seen[0:2] += true_point - seen_point  # (p_f moves one for one with c)
    seen[5:7] += true_velocity - seen_velocity  # (v_f moves one for one with c_dot: J[:, 0:2] = I)
    return seen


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


__all__ = ["ClosedLoopStart", "ControllerState", "DERIVED_GROUPS", "NOISE_MODELS", "SensorNoise", "stance_foot",
           "stance_kinematics_state"]
