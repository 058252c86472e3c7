"""Inputs of a simulation beyond the initial state and the controller: pushes and sampled control.

Both engines take them as data (:func:`push_table`, :meth:`SampledControl.as_array`), so a push or a noise
draw is the same number on either path.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from bipedlab.numba_cache import track_dependencies

track_dependencies(__file__, "three_link/kernels.py")

from bipedlab.three_link.kernels import task_jacobian  # noqa: E402  (after the cache check)
from bipedlab.validation import as_vector, choice, instance, integer, real_number  # noqa: E402

PUSH_POINTS = ("hip", "swing_foot", "torso_tip")
"""Points a push can act on, in the row order of the task-space Jacobian's (x, z) pairs."""

STATE_NAMES = ("q1", "q2", "q3", "dq1", "dq2", "dq3")
"""The coordinates of the state x = [q, dq] of the three-link model, in order (rad, rad/s)."""
Q1, Q2, Q3, DQ1, DQ2, DQ3 = range(len(STATE_NAMES))
"""Indices of the state's coordinates (x[Q1] = q1, ...)."""

PUSH_START, PUSH_END, PUSH_POINT, PUSH_FORCE_X, PUSH_FORCE_Z = range(5)
"""Columns of a row of :func:`push_table`."""

MAX_PUSH_FORCE = 1e5
"""[N] Largest |F_x|, |F_z| of a push (about 300 body weights: far past anything the walker survives)."""
MAX_PUSH_DURATION = 100.0
"""[s] Longest push."""
SAMPLE_PERIOD_RANGE = (1e-6, 0.1)
"""[s] Accepted sample periods of :class:`SampledControl` (1 MHz to 10 Hz)."""
MAX_NOISE_STD = 1e3
"""[rad, rad/s] Largest noise standard deviation of a state coordinate (the draws stay finite)."""


@dataclass(frozen=True)
class Push:
    """An external force on a point of the robot over a time window; enters as tau = J_point(q)^T F.

    Attributes
    ----------
    force : (float, float)
        (F_x, F_z) [N] in the ground frame (x forward, z up). A push forwards is F_x > 0, a pull F_x < 0.
    start : float
        Absolute simulation time at which the force starts [s].
    duration : float
        How long it acts [s] (report section 2.3.8: 0.2 s).
    point : str
        "hip", "swing_foot" or "torso_tip".
    """

    force: tuple[float, float]
    start: float
    duration: float = 0.2
    point: str = "hip"

    def __post_init__(self) -> None:
        try:
            fx, fz = self.force
        except (TypeError, ValueError):
            raise TypeError(f"Push.force must be a pair (F_x, F_z) in newtons, got {self.force!r}") from None
        force = tuple(real_number(f, f"Push.force[{i}]", low=-MAX_PUSH_FORCE, high=MAX_PUSH_FORCE, unit="N")
                      for i, f in enumerate((fx, fz)))
        object.__setattr__(self, "force", force)
        object.__setattr__(self, "start", real_number(self.start, "Push.start", low=0.0, unit="s"))
        object.__setattr__(self, "duration", real_number(self.duration, "Push.duration", above=0.0,
                                                         high=MAX_PUSH_DURATION, unit="s"))
        choice(self.point, "Push.point", PUSH_POINTS)

    @property
    def end(self) -> float:
        return self.start + self.duration


def push_table(push) -> np.ndarray:
    """Rows [start, end, point index, F_x, F_z] (columns ``PUSH_*``) for None, one Push or a sequence of
    Push (shape (n, 5))."""
    if push is None:
        return np.zeros((0, 5))
    pushes = [push] if isinstance(push, Push) else list(push) if isinstance(push, (list, tuple)) else None
    if pushes is None or not all(isinstance(p, Push) for p in pushes):
        raise TypeError(f"push must be None, a bipedlab.Push or a sequence of Push, got {push!r}")
    return np.array([[p.start, p.end, PUSH_POINTS.index(p.point), *p.force] for p in pushes],
                    dtype=np.float64).reshape(len(pushes), 5)


def pushes_after(pushes: np.ndarray, end_time: float) -> list[float]:
    """Start times [s] of the rows of a :func:`push_table` that start at or after ``end_time`` (they never act
    in a walk that ends then)."""
    return [float(row[PUSH_START]) for row in pushes if row[PUSH_START] >= end_time]


def push_is_active(start, end, t):
    """The one rule of when a push acts: over start <= t < end [s]."""
    return start <= t < end


push_is_active_kernel = njit(cache=True, nogil=True, inline="always")(push_is_active)


@njit(cache=True, nogil=True)
def add_push_torques(t, x, model, pushes, J, tau):
    """tau += J_p(q)^T F for every push row active at time t (start <= t < end), J_p the (x, z) rows of
    the task-space Jacobian (report eq. 17) of the pushed point, x = [q, dq], model =
    BipedParams.as_array(). J (6, 3) is workspace, computed only when a push is active. Both engines call
    this one function."""
    have_jacobian = False
    for k in range(pushes.shape[0]):
        if push_is_active_kernel(pushes[k, PUSH_START], pushes[k, PUSH_END], t):
            if not have_jacobian:
                task_jacobian(x, model, J)
                have_jacobian = True
            row = 2 * int(pushes[k, PUSH_POINT])
            for i in range(3):
                tau[i] += J[row, i] * pushes[k, PUSH_FORCE_X] + J[row + 1, i] * pushes[k, PUSH_FORCE_Z]


@dataclass(frozen=True)
class SampledControl:
    """Sampled control: the controller is evaluated every ``period`` seconds and its torques held (zero-order
    hold), optionally on a noisy measurement.

    The sample clock starts at t = 0 and restarts at every impact (the controller sees each post-impact
    state at once). Sensor noise: each sample adds an independent Gaussian draw N(0, noise_std[j]) to
    coordinate j of the measured state (q1, q2, q3 [rad], dq1, dq2, dq3 [rad/s]); the draws come from a
    counter-based generator keyed by (seed, sample number, coordinate), so they are reproducible and
    identical on both engines. The state the robot integrates is never noisy.

    Attributes
    ----------
    period : float
        Sample period [s] (default 1 ms: 1 kHz).
    noise_std : tuple of 6 floats
        Standard deviation of the noise on each state coordinate [rad, rad/s]; zeros = no noise.
    seed : int
        Seed of the noise draws.
    """

    period: float = 1e-3
    noise_std: tuple = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    seed: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "period", real_number(self.period, "SampledControl.period", low=SAMPLE_PERIOD_RANGE[0],
                                                       high=SAMPLE_PERIOD_RANGE[1], unit="s"))
        std = as_vector(self.noise_std, len(STATE_NAMES), f"SampledControl.noise_std {STATE_NAMES}")
        std = tuple(real_number(s, f"SampledControl.noise_std[{i}]", low=0.0, high=MAX_NOISE_STD)
                    for i, s in enumerate(std))
        object.__setattr__(self, "noise_std", std)
        # the noise generator keys on the seed as a float64 (exact up to 2^53)
        object.__setattr__(self, "seed", integer(self.seed, "SampledControl.seed", low=0, high=2**53 - 1))

    @classmethod
    def with_noise(cls, coordinate: str, std: float, seed: int = 0, period: float = 1e-3) -> "SampledControl":
        """Noise of standard deviation ``std`` on one coordinate ("q1" ... "dq3"), none on the others."""
        choice(coordinate, "coordinate", STATE_NAMES)
        noise = [0.0] * 6
        noise[STATE_NAMES.index(coordinate)] = std
        return cls(period=period, noise_std=tuple(noise), seed=seed)

    def as_array(self) -> np.ndarray:
        """[period, seed, std_1 .. std_6] (what the engines read; the seed is exact below 2**53)."""
        return np.array([self.period, float(self.seed), *self.noise_std], dtype=np.float64)


CONTINUOUS = np.zeros(8)
"""The sampling array of continuous control (period 0: the law is evaluated at every right-hand side)."""


@njit(cache=True, nogil=True)
def _splitmix64(z):
    z = (z + np.uint64(0x9E3779B97F4A7C15))
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(cache=True, nogil=True)
def noise_draw(seed, sample, coordinate):
    """A standard normal draw keyed by (seed, sample number, state coordinate): counter-based (splitmix64
    hashing, then Box-Muller), so either engine, in any order, gets the same number."""
    key = np.uint64(seed) * np.uint64(0x100000001B3) + np.uint64(sample) * np.uint64(8) + np.uint64(coordinate)
    a = _splitmix64(key)
    b = _splitmix64(a)
    u1 = (float(a >> np.uint64(11)) + 1.0) * (1.0 / 9007199254740992.0)  # (0, 1]
    u2 = float(b >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@njit(cache=True, nogil=True)
def measure(x, sampling, sample, out):
    """out = x plus the sensor noise of sample number ``sample`` (sampling = SampledControl.as_array())."""
    seed = np.int64(sampling[1])
    for j in range(6):
        std = sampling[2 + j]
        out[j] = x[j] + std * noise_draw(seed, sample, j) if std > 0 else x[j]


def sampling_array(sampling) -> np.ndarray:
    if sampling is None:
        return CONTINUOUS
    return instance(sampling, "sampling (or None: continuous control)", SampledControl).as_array()
