"""The three-link biped's simulation rules, stated once (docs/model.md, "Hybrid simulation").

Everything a simulation of the pinned-stance model decides besides the equations of motion lives here:

* :class:`HybridRules`: the numbers (output grid h, 2 s per step, RK45 tolerances, the virtual ground
  clearance of the impact event, the fall rule, the integrator budget), passed to compiled code as an
  array (:meth:`HybridRules.as_array`, indices ``R_*``), never copied into it;
* the formulas, each written once as a plain function of scalars or numpy arrays and compiled from that
  same source for the machine-code engine (the ``*_kernel`` names):

  - impact event  z_swf + c_cos cos q1 + c_0, crossed downwards  (c_cos = 0.01, c_0 = 1e-4 m on the
    course; 0 and 0 on level ground, :data:`LEVEL_GROUND_RULES`);
  - touchdown     a crossing counts only with the swing foot ahead of the stance foot by the minimum step
    length, x_swf >= min_step_length (-inf on the course: every crossing counts); an earlier crossing is
    ignored, the foot passes through the ground (:func:`touchdown_admissible`);
  - fall rule     z_hip < f l1 (f = 1/2: the hip below half the leg length), or |q3| past pi/2;
  - torque clip   |u_i| <= u_max;
  - from the sympy derivation, printed into :mod:`bipedlab.three_link.kernels` and imported here: the
    swing-foot height z_swf, the hip height and global x, the hip velocity, the step length x_swf at an
    impact state, and the motor power P_i = u_i (B^T dq)_i from the input matrix B of eq. 4
    (:data:`INPUT_MATRIX`).

The dynamics (M, C dq + G, B u, the impact momenta, the task-space Jacobian) come from the sympy
derivation in :mod:`bipedlab.three_link.dynamics`, :mod:`bipedlab.three_link.impact` and :mod:`bipedlab.three_link.kinematics`, printed into
:mod:`bipedlab.three_link.kernels` by :mod:`bipedlab.three_link.codegen`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from bipedlab.params import BipedParams, params_or_default
from bipedlab.three_link.kernels import hip_height, hip_velocity, hip_x, motor_powers, step_length, swing_foot_height
from bipedlab.validation import positive_int, real_number

# Indices of HybridRules.as_array(): what compiled code reads.
R_SAMPLE_PERIOD, R_MAX_STEP_DURATION, R_RTOL, R_ATOL = 0, 1, 2, 3
R_CLEARANCE_COS, R_CLEARANCE_CONST, R_FALL_HIP_FRACTION, R_TORSO_FALL_ANGLE, R_MAX_INTEGRATOR_STEPS = 4, 5, 6, 7, 8
R_MIN_STEP_LENGTH = 9

# Indices of BipedParams.as_array().
P_M1, P_M2, P_M3, P_L1, P_L2, P_L3, P_G, P_TORQUE_LIMIT = range(8)

INPUT_MATRIX = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]])
"""B of eq. 4 (tau = B u): u1 acts between torso and stance leg, u2 between torso and swing leg. The one
statement of it: the sympy model, the generated ``input_torques`` kernel and :func:`motor_powers` read it."""
INPUT_MATRIX.setflags(write=False)

EVENT_IMPACT, EVENT_HIP_DOWN, EVENT_TORSO_DOWN, EVENT_REARM = 0, 1, 2, 3
EVENT_NAMES = ("impact", "hip below the fall height", "torso tipped past horizontal", "foot back above the ground")
REARM_HEIGHT = 1e-6
"""After a crossing that is no touchdown, both engines seek EVENT_REARM, the impact event minus this height
[m] crossed *upwards* (the foot, passed through the ground, back above it), and only then the impact event
downwards again. 1 um, far above the root finder's residual (~1e-17 m): the new downward search starts
robustly above zero, so a crossing right after it is never missed by the sign of a round-off."""


MAX_SAMPLES_PER_STEP = 1e7
"""Largest output grid of one step, max_step_duration / sample_period (the arrays of a step fit in memory)."""
RULE_RANGES = {
    **{name: {"above": 0.0, "unit": "s"} for name in ("sample_period", "max_step_duration")},
    **{name: {"above": 0.0} for name in ("rtol", "atol")},
    "fall_hip_fraction": {"low": 0.0, "below": 1.0},
    "torso_fall_angle": {"above": 0.0, "unit": "rad"},
    "min_step_length": {"below": math.inf, "unit": "m", "finite": False},  # -inf: no requirement
}
"""Accepted range of each real-valued field of :class:`HybridRules` (none given: any finite number)."""


@dataclass(frozen=True)
class HybridRules:
    """The rules of the hybrid simulation (docs/model.md, "Hybrid simulation").

    Attributes
    ----------
    sample_period : float
        h, the output grid t0 + k h of each step [s] (1 ms); also the effort metric's sample spacing.
    max_step_duration : float
        A step with no impact within this time ends the run (stood still, or fell) [s].
    rtol, atol : float
        Tolerances of the adaptive RK45 (MATLAB ode45's defaults 1e-5, 1e-6) [-], [state units].
    clearance_cos, clearance_const : float
        The impact event is z_swf + clearance_cos cos q1 + clearance_const = 0, crossed downwards [m]:
        a "virtual ground clearance" that lets the knee-less swing foot pass mid-swing. It fires with the
        foot about 1 cm below the ground, and the relabelling q+ = [q2-, q1-, q3-] puts the new stance
        foot back at z = 0: each course impact lifts the robot by about 1 cm (2.88 J on the default PD
        gait). 0 and 0 on :data:`LEVEL_GROUND_RULES`: the impact at z_swf = 0 exactly.
    fall_hip_fraction : float
        The walker has fallen when the hip height drops below this fraction of the stance-leg length,
        z_hip < fall_hip_fraction * l1 [-]. 0.5 is the rule of the course (decided 2026-12-14); 0.0 is
        the earlier "hip at the ground" rule (:data:`GROUND_FALL_RULES`), which let a "splits" gait with
        the hip at 0.13 m count as walking.
    torso_fall_angle : float
        Fallen when |q3| reaches this angle [rad] (pi/2: the torso past horizontal).
    max_integrator_steps : int
        Budget of accepted + rejected integrator steps per swing phase; exhausting it ends the run with
        StopReason.BUDGET (a stiff or exploding model, instead of a frozen kernel). The course gait takes
        about 100 per step.
    min_step_length : float
        A downward crossing of the impact event is a touchdown only with the swing foot ahead of the
        stance foot by at least this much, x_swf >= min_step_length [m]; an earlier crossing is ignored
        and the foot passes through the ground (the compass-gait convention of the literature, e.g.
        Garcia et al. 1998, "The simplest walking model", which ignores the mid-swing scuff of a
        knee-less leg). The engines integrate on from an ignored crossing and arm the impact event again
        once the foot is back above it (:func:`touchdown_admissible`). -inf (the course rules): every
        crossing counts, backward impacts included, as in the report.

    Accepted values (:data:`RULE_RANGES`): h, the step duration, the tolerances and the torso angle positive;
    fall_hip_fraction in [0, 1); the clearances any finite length; min_step_length a length or -inf;
    max_integrator_steps a positive integer; at most :data:`MAX_SAMPLES_PER_STEP` samples per step. A value
    outside is a ValueError, a bool, a string or another non-number a TypeError, each naming the field and
    its range.
    """

    sample_period: float = 1e-3
    max_step_duration: float = 2.0
    rtol: float = 1e-5
    atol: float = 1e-6
    clearance_cos: float = 0.01
    clearance_const: float = 1e-4
    fall_hip_fraction: float = 0.5
    torso_fall_angle: float = math.pi / 2
    max_integrator_steps: int = 10_000
    min_step_length: float = -math.inf

    def __post_init__(self) -> None:
        for f in fields(self):
            label, value = f"HybridRules.{f.name}", getattr(self, f.name)
            if f.type == "int":  # by the annotation (a string here): a count such as max_integrator_steps
                checked = positive_int(value, label)
            else:  # the clearances may be any finite length, the fall fraction is a fraction of l1
                checked = real_number(value, label, **RULE_RANGES.get(f.name, {}))
            object.__setattr__(self, f.name, checked)
        samples_per_step = self.max_step_duration / self.sample_period
        if samples_per_step > MAX_SAMPLES_PER_STEP:
            raise ValueError(f"HybridRules.max_step_duration / HybridRules.sample_period must be at most "
                             f"{MAX_SAMPLES_PER_STEP:g} samples per step, got {samples_per_step:g}")

    @property
    def grid_points(self) -> int:
        """Samples of the output grid in a full step: t0 + k h for k = 0 .. max_step_duration / h."""
        return int(round(self.max_step_duration / self.sample_period)) + 1

    def as_array(self) -> np.ndarray:
        """The rules in the order of the ``R_*`` indices (what compiled code reads)."""
        return np.array([getattr(self, f.name) for f in fields(self)], dtype=np.float64)


COURSE_RULES = HybridRules()
"""The rules of the course model (fall: hip below l1 / 2 or torso past horizontal)."""
GROUND_FALL_RULES = HybridRules(fall_hip_fraction=0.0)
"""The earlier fall rule (hip at the ground), kept for comparison."""
LEVEL_GROUND_STEP_LENGTH = 0.05
"""The minimum step length of :data:`LEVEL_GROUND_RULES` [m]: 5 cm, a tenth of the leg length, longer than
the mid-swing scuffs (the foot passes under the stance foot at x_swf ~ 0) and shorter than any stride of
the course gaits (0.2-0.4 m)."""
LEVEL_GROUND_RULES = HybridRules(clearance_cos=0.0, clearance_const=0.0, min_step_length=LEVEL_GROUND_STEP_LENGTH)
"""Level ground: the impact at z_swf = 0 exactly, crossed downwards, with the swing foot at least
:data:`LEVEL_GROUND_STEP_LENGTH` ahead (compass-gait convention); the relabelling gains no potential energy.
Otherwise the course rules (fall rule, grid, tolerances)."""


# ------------------------------------------------------------------ formulas (numpy and numba, one source)
# The kinematic ones (swing_foot_height, hip_height, hip_x, hip_velocity, step_length, motor_powers) are
# printed from the sympy derivation into the generated kernels module; the rules combine them here.

def impact_event(q1, q2, l1, l2, clearance_cos, clearance_const):
    """z_swf + clearance_cos cos q1 + clearance_const [m]: zero at impact, crossed downwards."""
    return swing_foot_height(q1, q2, l1, l2) + clearance_cos * np.cos(q1) + clearance_const


def touchdown_admissible(q1, q2, l1, l2, min_step_length):
    """True when a downward crossing of the impact event at (q1, q2) is a touchdown: the swing foot ahead
    of the stance foot by at least min_step_length, x_swf >= min_step_length (always, for -inf)."""
    return step_length(q1, q2, l1, l2) >= min_step_length


def hip_fall_margin(q1, l1, fall_hip_fraction):
    """z_hip - fall_hip_fraction l1 [m]: negative once the walker has fallen."""
    return hip_height(q1, l1) - fall_hip_fraction * l1


def torso_fall_margin(q3, torso_fall_angle):
    """torso_fall_angle - |q3| [rad]: negative once the torso has tipped over."""
    return torso_fall_angle - np.abs(q3)


def saturate(value, limit):
    """value clipped to [-limit, limit] (NaN stays NaN, as Python's min/max would not guarantee)."""
    if value < -limit:
        return -limit
    if value > limit:
        return limit
    return value


_compile = njit(cache=True, nogil=True, inline="always")  # small formulas: typed into the caller, no separate library
impact_event_kernel = _compile(impact_event)
touchdown_admissible_kernel = _compile(touchdown_admissible)
hip_fall_margin_kernel = _compile(hip_fall_margin)
torso_fall_margin_kernel = _compile(torso_fall_margin)
step_length_kernel = _compile(step_length)
hip_velocity_kernel = _compile(hip_velocity)
hip_x_kernel = _compile(hip_x)
motor_powers_kernel = _compile(motor_powers)
saturate = _compile(saturate)


@njit(cache=True, nogil=True)
def event_value(which, x, model, rules):
    """The event functions of a swing phase (all terminal): EVENT_IMPACT, EVENT_HIP_DOWN and
    EVENT_TORSO_DOWN crossed downwards; EVENT_REARM (in place of EVENT_IMPACT after a crossing that is no
    touchdown, see :data:`REARM_HEIGHT`) crossed upwards."""
    if which == EVENT_IMPACT or which == EVENT_REARM:
        value = impact_event_kernel(x[0], x[1], model[P_L1], model[P_L2], rules[R_CLEARANCE_COS],
                                    rules[R_CLEARANCE_CONST])
        return value if which == EVENT_IMPACT else value - REARM_HEIGHT
    if which == EVENT_HIP_DOWN:
        return hip_fall_margin_kernel(x[0], model[P_L1], rules[R_FALL_HIP_FRACTION])
    return torso_fall_margin_kernel(x[2], rules[R_TORSO_FALL_ANGLE])


@njit(cache=True, nogil=True)
def is_touchdown(x, model, rules):
    """:func:`touchdown_admissible` at the state x of an impact-event crossing (what both engines ask)."""
    return touchdown_admissible_kernel(x[0], x[1], model[P_L1], model[P_L2], rules[R_MIN_STEP_LENGTH])


def has_fallen(q, params: BipedParams | None = None, rules: HybridRules = COURSE_RULES) -> bool:
    """True when configuration q [rad] is past the fall rule: hip below ``rules.fall_hip_fraction * l1`` or
    torso tipped over (``|q3| >= rules.torso_fall_angle``)."""
    q = np.asarray(q, dtype=float)
    return bool(hip_fall_margin(q[0], params_or_default(params).l1, rules.fall_hip_fraction) < 0
                or torso_fall_margin(q[2], rules.torso_fall_angle) <= 0)


__all__ = [
    "COURSE_RULES", "EVENT_NAMES", "GROUND_FALL_RULES", "HybridRules", "INPUT_MATRIX", "LEVEL_GROUND_RULES",
    "LEVEL_GROUND_STEP_LENGTH", "REARM_HEIGHT", "event_value", "has_fallen", "hip_fall_margin", "hip_velocity", "hip_x",
    "impact_event", "is_touchdown", "motor_powers", "saturate", "step_length", "swing_foot_height",
    "torso_fall_margin", "touchdown_admissible",
]
