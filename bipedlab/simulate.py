"""Hybrid simulation of the walking biped: swing phases joined by impacts (the course's solve loop).

Per step (CONVENTIONS.md, "Hybrid simulation"): integrate the swing-phase model (eq. 4) from the
post-impact state on the output grid t0 + k h (h = 1 ms, at most 2 s) with an adaptive Runge-Kutta 4(5)
at rtol = 1e-5, atol = 1e-6 (the MATLAB ode45 defaults); stop on the impact event

    z_swf + 0.01 cos q1 + 0.0001 = 0, decreasing only       (a "virtual ground clearance" that lets the
                                                             knee-less swing foot pass mid-swing),

append the event point to the step's samples, apply the impact map (eq. 5-8), advance the global
stance-foot position r0 by the step length x_swf and go on. Time is absolute across steps.

A run ends when all steps are done, when the walker falls (hip at or below the ground, or the torso past
horizontal: a *result*, reported in :attr:`Solution.status`), or when no impact comes within 2 s (the
walker stood still, or fell slowly: the status says which).

Two engines compute this loop: :func:`_simulate_scipy` below (``scipy.integrate.solve_ivp``, the reference,
``engine="scipy"``) and the compiled replica of it in :mod:`bipedlab.engine` (numba; used by default for
the package's controllers, see ``bipedlab/_engine_hook.py``). They take the same integrator steps and agree
to round-off; a controller written in Python always runs on the scipy path.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy.integrate import solve_ivp

from ._validate import as_vector, params_or_default
from .dynamics import swing_rhs
from .impact import impact_map
from .kinematics import hip_velocity, step_length
from .params import BipedParams

SAMPLE_PERIOD = 1e-3  # h [s]
MAX_STEP_DURATION = 2.0  # [s]
RTOL, ATOL = 1e-5, 1e-6
CLEARANCE_COS, CLEARANCE_CONST = 0.01, 1e-4
FALL_HIP_HEIGHT = 0.0  # [m]
TORSO_FALL_ANGLE = np.pi / 2  # [rad]

COURSE_Q0 = (np.pi / 9, -np.pi / 9, 0.0)
"""Course initial configuration [rad]: on the ground (q2 = -q1), so step 1 is a short pseudo-step."""
COURSE_DQ0 = (0.0, 0.0, 8.0)
"""Course initial velocities [rad/s]: the torso swings forward at 8 rad/s."""


class StopReason(str, enum.Enum):
    """Why a simulation ended."""

    COMPLETED = "completed"  # all requested steps were taken
    FELL = "fell"  # hip at or below the ground, or torso past horizontal
    STOOD_STILL = "stood still"  # no impact within 2 s and no fall
    DIVERGED = "diverged"  # the integrator failed (e.g. a controller that blows the state up)


def impact_event_value(q, params: BipedParams | None = None):
    """The impact event function z_swf + 0.01 cos q1 + 0.0001 [m] (zero at impact, crossed downwards)."""
    p = params_or_default(params)
    q = np.asarray(q, dtype=float)
    z_swf = p.l1 * np.cos(q[..., 0]) - p.l2 * np.cos(q[..., 1])
    return z_swf + CLEARANCE_COS * np.cos(q[..., 0]) + CLEARANCE_CONST


def has_fallen(q, params: BipedParams | None = None) -> bool:
    """True when the hip is at or below FALL_HIP_HEIGHT or the torso has tipped past horizontal."""
    p = params_or_default(params)
    return bool(p.l1 * np.cos(q[0]) <= FALL_HIP_HEIGHT or abs(q[2]) >= TORSO_FALL_ANGLE)


@dataclass(frozen=True)
class Step:
    """One swing phase. Arrays are per sample: the 1 ms grid from the step's start plus the event point.

    Attributes
    ----------
    t : (n,) absolute time [s]
    q, dq : (n, 3) joint angles [rad] and rates [rad/s] (stance-foot frame of this step)
    u : (n, 2) hip torques applied [N m] (after the torque limit)
    r0 : global x of this step's stance foot [m]
    t_impact : time of the impact that ends the step [s], or None if the step did not end in an impact
    q_minus, dq_minus : pre-impact state (the event point), or None
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    u: np.ndarray
    r0: float
    t_impact: float | None = None
    q_minus: np.ndarray | None = None
    dq_minus: np.ndarray | None = None

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def length(self) -> float | None:
        """Step length x_swf at impact [m] (None when the step did not end in an impact)."""
        return None if self.q_minus is None else float(step_length(self.q_minus, self._params))

    _params: BipedParams = field(default=None, repr=False, compare=False)


@dataclass(frozen=True)
class Solution:
    """Result of :func:`simulate`: the steps taken and why the run ended.

    The concatenated arrays (``t``, ``q``, ``dq``, ``u``, ``r0``) run over every sample of every step.
    ``num_impacts`` counts completed steps (each ended in an impact).
    """

    steps: tuple[Step, ...]
    status: StopReason
    message: str
    params: BipedParams

    @cached_property
    def t(self) -> np.ndarray:
        return np.concatenate([s.t for s in self.steps])

    @cached_property
    def q(self) -> np.ndarray:
        return np.concatenate([s.q for s in self.steps])

    @cached_property
    def dq(self) -> np.ndarray:
        return np.concatenate([s.dq for s in self.steps])

    @cached_property
    def u(self) -> np.ndarray:
        return np.concatenate([s.u for s in self.steps])

    @cached_property
    def r0(self) -> np.ndarray:
        """Global stance-foot x for every sample [m]."""
        return np.concatenate([np.full(len(s.t), s.r0) for s in self.steps])

    @cached_property
    def hip_x(self) -> np.ndarray:
        """Global hip x = r0 + l1 sin q1 for every sample [m]."""
        return self.r0 + self.params.l1 * np.sin(self.q[:, 0])

    @cached_property
    def hip_velocity(self) -> np.ndarray:
        """Forward hip velocity l1 cos q1 dq1 for every sample [m/s]."""
        return hip_velocity(self.q, self.dq, self.params)

    @property
    def num_impacts(self) -> int:
        return sum(s.t_impact is not None for s in self.steps)

    @property
    def fell(self) -> bool:
        return self.status is StopReason.FELL

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def impact_times(self) -> np.ndarray:
        return np.array([s.t_impact for s in self.steps if s.t_impact is not None])


def no_impact_stop(step_number: int, last_q, params: BipedParams) -> tuple[StopReason, str]:
    """Status and message when step ``step_number`` saw no impact within MAX_STEP_DURATION (both engines)."""
    fallen = has_fallen(last_q, params)
    return (
        StopReason.FELL if fallen else StopReason.STOOD_STILL,
        f"no impact within {MAX_STEP_DURATION:g} s in step {step_number}" + (" (fell)" if fallen else " (stood still)"),
    )


def fall_stop(step_number: int, t_event: float, event_index: int) -> tuple[StopReason, str]:
    """Status and message for a fall event (index 1: hip down, 2: torso down; both engines)."""
    what = "hip reached the ground" if event_index == 1 else "torso tipped past horizontal"
    return StopReason.FELL, f"fell in step {step_number} at t = {t_event:.3f} s: {what}"


def _check_controller(controller):
    if controller is not None and not callable(controller):
        raise TypeError(f"controller must be callable as controller(q, dq) -> u, got {type(controller).__name__}")


def _torques(controller, q, dq, limit) -> np.ndarray:
    if controller is None:
        return np.zeros((len(q), 2))
    u = np.array([np.asarray(controller(qi, dqi), dtype=float) for qi, dqi in zip(q, dq)]).reshape(len(q), 2)
    return np.clip(u, -limit, limit)


def _guarded(controller):
    """Wrap a user controller so a wrong shape or a NaN torque is a clear error, not a silent NaN state."""
    if controller is None:
        return None

    def guarded(q, dq):
        u = np.asarray(controller(q, dq), dtype=float)
        if u.shape != (2,):
            raise ValueError(f"controller must return 2 torques, got shape {u.shape}")
        if not np.all(np.isfinite(u)):
            raise ValueError(f"controller returned non-finite torques {u.tolist()} at q={q.tolist()}")
        return u

    return guarded


def simulate(
    q0,
    dq0,
    controller=None,
    num_steps: int = 10,
    params: BipedParams | None = None,
    *,
    engine: str = "auto",
) -> Solution:
    """Simulate ``num_steps`` steps of the hybrid model from (q0, dq0) [rad, rad/s].

    ``controller(q, dq) -> u`` returns the two hip torques [N m] (clipped to +-params.torque_limit); None
    is the passive walker. ``engine``: "scipy" integrates with ``scipy.integrate.solve_ivp`` (RK45);
    "compiled" uses the machine-code integrator of :mod:`bipedlab.engine` (numba; the same RK45 steps,
    dense output and event location, so the results agree with scipy's to round-off) and raises a
    ValueError for a controller it cannot run; "auto" (the default) takes the compiled path for the
    package's controllers (None, :class:`~bipedlab.controllers.VirtualConstraintPD`) and scipy for any
    other Python callable.
    """
    p = params_or_default(params)
    q0 = as_vector(q0, 3, "q0")
    dq0 = as_vector(dq0, 3, "dq0")
    _check_controller(controller)
    if isinstance(num_steps, bool) or not isinstance(num_steps, (int, np.integer)) or num_steps < 1:
        raise ValueError(f"num_steps must be a positive integer, got {num_steps!r}")
    if engine not in ("auto", "scipy", "compiled"):
        raise ValueError(f"engine must be 'auto', 'scipy' or 'compiled', got {engine!r}")
    if has_fallen(q0, p):
        raise ValueError(f"the initial state has already fallen (q0 = {q0.tolist()})")
    if engine in ("auto", "compiled"):
        from . import _engine_hook

        solution = _engine_hook.try_compiled(q0, dq0, controller, int(num_steps), p, required=engine == "compiled")
        if solution is not None:
            return solution
    return _simulate_scipy(q0, dq0, controller, int(num_steps), p)


def _simulate_scipy(q0, dq0, controller, num_steps, p: BipedParams) -> Solution:
    rhs = swing_rhs(p, _guarded(controller))
    l1, l2 = p.l1, p.l2

    def impact(t, x):
        return l1 * np.cos(x[0]) - l2 * np.cos(x[1]) + CLEARANCE_COS * np.cos(x[0]) + CLEARANCE_CONST

    impact.terminal, impact.direction = True, -1

    def hip_down(t, x):
        return l1 * np.cos(x[0]) - FALL_HIP_HEIGHT

    def torso_down(t, x):
        return TORSO_FALL_ANGLE - abs(x[2])

    hip_down.terminal = torso_down.terminal = True
    hip_down.direction = torso_down.direction = -1

    steps: list[Step] = []
    t0, q, dq, r0 = 0.0, q0, dq0, 0.0
    status, message = StopReason.COMPLETED, f"completed {num_steps} steps"
    for k in range(num_steps):
        grid = t0 + SAMPLE_PERIOD * np.arange(int(round(MAX_STEP_DURATION / SAMPLE_PERIOD)) + 1)
        sol = solve_ivp(
            rhs, (t0, grid[-1]), np.concatenate((q, dq)), method="RK45", t_eval=grid,
            events=(impact, hip_down, torso_down), rtol=RTOL, atol=ATOL,
        )
        t, x = sol.t, sol.y.T
        if sol.status == -1:
            steps.append(Step(t, x[:, :3], x[:, 3:], _torques(controller, x[:, :3], x[:, 3:], p.torque_limit), r0, _params=p))
            status, message = StopReason.DIVERGED, f"integration failed in step {k + 1}: {sol.message}"
            break
        fired = [i for i, te in enumerate(sol.t_events) if len(te)]
        if fired:
            which = fired[0]
            t_event, x_event = sol.t_events[which][0], sol.y_events[which][0]
            if len(t) == 0 or t[-1] < t_event:
                t, x = np.append(t, t_event), np.vstack((x, x_event))
        qs, dqs = x[:, :3], x[:, 3:]
        u = _torques(controller, qs, dqs, p.torque_limit)
        if not fired:
            steps.append(Step(t, qs, dqs, u, r0, _params=p))
            status, message = no_impact_stop(k + 1, qs[-1], p)
            break
        if which != 0:
            steps.append(Step(t, qs, dqs, u, r0, _params=p))
            status, message = fall_stop(k + 1, t_event, which)
            break
        q_minus, dq_minus = x_event[:3], x_event[3:]
        steps.append(Step(t, qs, dqs, u, r0, t_impact=float(t_event), q_minus=q_minus, dq_minus=dq_minus, _params=p))
        r0 += float(step_length(q_minus, p))
        q, dq = impact_map(q_minus, dq_minus, p)
        t0 = float(t_event)
    return Solution(steps=tuple(steps), status=status, message=message, params=p)


def default_walk(num_steps: int = 10, params: BipedParams | None = None, **kwargs) -> Solution:
    """The course's default gait: :class:`VirtualConstraintPD` with the course gains from
    (COURSE_Q0, COURSE_DQ0); walks at about 0.87 m/s."""
    from .controllers import VirtualConstraintPD

    return simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), num_steps, params, **kwargs)
