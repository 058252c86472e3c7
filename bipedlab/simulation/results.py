"""What a simulation returns: :class:`Solution` (a tuple of :class:`Step`), and why it ended."""
from __future__ import annotations

import enum
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from bipedlab.three_link import rules as three_link
from bipedlab.params import BipedParams
from bipedlab.simulation.status import (
    STATUS_BUDGET, STATUS_COMPLETED, STATUS_FAILED, STATUS_NO_IMPACT,
)


class StopReason(str, enum.Enum):
    """Why a simulation ended."""

    COMPLETED = "completed"  # all requested steps were taken
    FELL = "fell"  # the fall rule fired (hip below l1 / 2, or torso past horizontal)
    STOOD_STILL = "stood still"  # no impact within the step's time and no fall
    DIVERGED = "diverged"  # the integrator failed (step size underflow, non-finite state)
    BUDGET = "budget"  # the integrator-step budget of a swing phase ran out (a stiff or exploding model)


@dataclass(frozen=True)
class Step:
    """One swing phase. Arrays are per sample: the 1 ms grid from the step's start plus the event point.

    Attributes
    ----------
    t : (n,) absolute time [s]
    q, dq : (n, 3) joint angles [rad] and rates [rad/s] (stance-foot frame of this step)
    u : (n, 2) hip torques applied [N m] (after the torque limit; held values under sampled control)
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
    _params: BipedParams = field(default=None, repr=False, compare=False)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def hip_velocity(self) -> np.ndarray:
        """Forward hip velocity l1 cos q1 dq1 for every sample of the step [m/s]."""
        return three_link.hip_velocity(self.q[:, 0], self.dq[:, 0], self._params.l1)

    @property
    def length(self) -> float | None:
        """Step length x_swf at impact [m] (None when the step did not end in an impact)."""
        if self.q_minus is None:
            return None
        return float(three_link.step_length(self.q_minus[0], self.q_minus[1], self._params.l1, self._params.l2))


@dataclass(frozen=True)
class Solution:
    """Result of :func:`bipedlab.simulate`: the steps taken and why the run ended.

    The concatenated arrays (``t``, ``q``, ``dq``, ``u``, ``r0``) run over every sample of every step.
    ``num_impacts`` counts completed steps (each ended in an impact). ``step_bounds`` gives the first
    sample of each step (and the end) in those arrays.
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
    def step_bounds(self) -> np.ndarray:
        return np.concatenate(([0], np.cumsum([len(s.t) for s in self.steps]))).astype(np.int64)

    @cached_property
    def step_r0(self) -> np.ndarray:
        """Global stance-foot x of each step [m]."""
        return np.array([s.r0 for s in self.steps], dtype=float)

    @cached_property
    def r0(self) -> np.ndarray:
        """Global stance-foot x for every sample [m]."""
        return np.repeat(self.step_r0, np.diff(self.step_bounds))

    @cached_property
    def hip_x(self) -> np.ndarray:
        """Global hip x = r0 + l1 sin q1 for every sample [m]."""
        return three_link.hip_x(self.r0, self.q[:, 0], self.params.l1)

    @cached_property
    def hip_velocity(self) -> np.ndarray:
        """Forward hip velocity l1 cos q1 dq1 for every sample [m/s]."""
        return three_link.hip_velocity(self.q[:, 0], self.dq[:, 0], self.params.l1)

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


@dataclass(frozen=True)
class EngineRun:
    """The raw result both engines produce (arrays over all samples), before it becomes a Solution.

    T (n,), X (n, 6) = [q, dq], U (n, 2); bounds (k + 1,) the first sample of each step and the end;
    r0s (k,) the global stance-foot x of each step; status one of the ``STATUS_*`` codes of
    :mod:`bipedlab.simulation.status`; which the event that ended a fall; t_event its time;
    num_steps_stored k.
    """

    T: np.ndarray
    X: np.ndarray
    U: np.ndarray
    bounds: np.ndarray
    r0s: np.ndarray
    status: int
    which: int
    t_event: float
    num_steps_stored: int

    @classmethod
    def from_buffers(cls, buffers) -> "EngineRun":
        """The filled part of the compiled engine's buffers (a
        :class:`~bipedlab.simulation.compiled_engine.RunBuffers`), as views: valid until the buffers are
        reused (:meth:`owned` copies them)."""
        n, k = int(buffers.num_samples), int(buffers.num_steps_stored)
        return cls(T=buffers.T[:n], X=buffers.X[:n], U=buffers.U[:n], bounds=buffers.bounds[: k + 1],
                   r0s=buffers.r0s[:k], status=int(buffers.status), which=int(buffers.which),
                   t_event=float(buffers.t_event), num_steps_stored=k)

    def owned(self) -> "EngineRun":
        """A copy whose arrays belong to it alone."""
        return replace(self, T=self.T.copy(), X=self.X.copy(), U=self.U.copy(), bounds=self.bounds.copy(),
                       r0s=self.r0s.copy())

    @property
    def num_impacts(self) -> int:
        return self.num_steps_stored if self.status == STATUS_COMPLETED else self.num_steps_stored - 1

    def stop(self, num_steps: int, params: BipedParams, rules: three_link.HybridRules) -> tuple[StopReason, str]:
        """(StopReason, message), worded the same for both engines."""
        k = self.num_steps_stored
        if self.status == STATUS_COMPLETED:
            return StopReason.COMPLETED, f"completed {num_steps} steps"
        if self.status == STATUS_FAILED:
            return StopReason.DIVERGED, (
                f"integration failed in step {k} at t = {self.last_time():.6g} s: the step size underflowed "
                "or the state is not finite (an exploding controller or an extreme model)")
        if self.status == STATUS_BUDGET:
            return StopReason.BUDGET, (
                f"step {k} used up its budget of {rules.max_integrator_steps} integrator steps "
                f"(HybridRules.max_integrator_steps) by t = {self.last_time():.6g} s: the model is very stiff "
                "or the motion explodes")
        if self.status == STATUS_NO_IMPACT:
            fallen = three_link.has_fallen(self.X[-1, :3], params, rules)
            return (StopReason.FELL if fallen else StopReason.STOOD_STILL,
                    f"no impact within {rules.max_step_duration:g} s in step {k}"
                    + (" (fell)" if fallen else " (stood still)"))
        return StopReason.FELL, f"fell in step {k} at t = {self.t_event:.3f} s: {three_link.EVENT_NAMES[self.which]}"

    def last_time(self) -> float:
        """The time of the last sample [s] (0 when there is none)."""
        return float(self.T[-1]) if len(self.T) else 0.0

    def to_solution(self, num_steps: int, params: BipedParams, rules: three_link.HybridRules) -> Solution:
        impacts = self.num_impacts
        steps = []
        for i in range(self.num_steps_stored):
            a, b = int(self.bounds[i]), int(self.bounds[i + 1])
            x = self.X[a:b]
            ended_in_impact = i < impacts
            steps.append(Step(
                t=self.T[a:b], q=x[:, :3], dq=x[:, 3:], u=self.U[a:b], r0=float(self.r0s[i]),
                t_impact=float(self.T[b - 1]) if ended_in_impact else None,
                q_minus=x[-1, :3].copy() if ended_in_impact else None,
                dq_minus=x[-1, 3:].copy() if ended_in_impact else None,
                _params=params,
            ))
        stop, message = self.stop(num_steps, params, rules)
        return Solution(steps=tuple(steps), status=stop, message=message, params=params)
