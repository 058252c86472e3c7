"""The virtual-oscillator controller as a decision vector, and the cost of report eq. 29 on it
(sections 2.3.2-2.3.7).

Decision vector: the nine parameters of :class:`~bipedlab.controllers.vmc.VMCOscillators`, in its field
order (:data:`VMC_PARAMETER_NAMES`): b_h, b_s, b_t, q_target_1, q_target_2, q_target_3, sigma_swf, f_lift,
q1_lift_trigger. The walk starts from a fixed state (the course start by default).

Cost (eq. 29), minimised::

    f = w1 |v_target - v| + w2 CoT - w3 d + w4 l_step^2 + w5 f_step^2,     CoT = effort / d

with v the hip advance / time over the last ``velocity_window`` impacts (the whole walk with None), d the
distance, l_step = d / impacts (the report's step length for this gait) and f_step the mean of
1 / (step duration) (``frequency="mean"``, the report's reading) or impacts / s (``"rate"``). A negative w4 or
w5 maximises the step length or frequency. The corner cases of eq. 14 score the report's constant 10000
instead (:func:`bipedlab.optimization.scoring.corner_case`: a fall, no impact within 2 s, a diverged run, a
distance or velocity that is not positive, a non-finite value). Optionally every evaluation also has to
survive a push (re-optimising under the push, section 2.3.8): the cost is then that of the pushed walk,
which must make 10 impacts after the push, and the same controller must also walk all its steps without
the push. :func:`bipedlab.optimization.driver.optimize_vmc` minimises it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bipedlab.analysis.metrics import GaitMetrics
from bipedlab.controllers.vmc import VMCOscillators
from bipedlab.optimization.scoring import PENALTY, Evaluation, corner_case, scored
from bipedlab.params import BipedParams
from bipedlab.simulation.batch import simulate_many
from bipedlab.simulation.hybrid import COURSE_DQ0, COURSE_Q0
from bipedlab.simulation.inputs import Push
from bipedlab.simulation.results import StopReason
from bipedlab.validation import choice, instance, positive_int, real_number
from bipedlab.three_link.rules import COURSE_RULES, HybridRules

VMC_PARAMETER_NAMES = VMCOscillators.parameter_names()
"""The nine entries of the decision vector, in the order of VMCOscillators' fields."""


def vmc_bounds() -> list[tuple[float, float]]:
    """Bounds of the nine parameters: dampings 20-200 N s/rad (below about 20 the swing spring k_s is
    negative: k = b^2/(m l) - m g / 2), stance target 0-0.6 rad, swing target -0.6-0 rad, torso -0.2-0.3 rad,
    sigma_swf 0.03-0.4 rad, f_lift 0-200 N, lift trigger -0.5-0 rad."""
    return [(20.0, 200.0), (20.0, 200.0), (20.0, 200.0), (0.0, 0.6), (-0.6, 0.0), (-0.2, 0.3),
            (0.03, 0.4), (0.0, 200.0), (-0.5, 0.0)]


@dataclass(frozen=True)
class VMCObjective:
    """Eq. 29 as a picklable callable on the 9-vector of :data:`VMC_PARAMETER_NAMES` (see the module doc).

    Attributes: w1..w5 [-]; target_velocity [m/s]; num_steps per evaluation; velocity_window (impacts, or
    None for the whole walk); frequency "mean" or "rate"; q0, dq0 the start [rad, rad/s]; push an optional
    :class:`~bipedlab.Push` the walk must survive (:data:`~bipedlab.analysis.robustness.IMPACTS_AFTER_PUSH` impacts
    after it; num_steps must leave room for them; the unpushed walk must complete too); penalty; params;
    rules the :class:`~bipedlab.three_link.rules.HybridRules` of the walks (the course's, or
    :data:`~bipedlab.three_link.rules.LEVEL_GROUND_RULES`).
    """

    w1: float = 0.0
    w2: float = 0.0
    w3: float = 1.0
    w4: float = 0.0
    w5: float = 0.0
    target_velocity: float = 0.0
    num_steps: int = 20
    velocity_window: int | None = 10
    frequency: str = "mean"
    q0: tuple = COURSE_Q0
    dq0: tuple = COURSE_DQ0
    push: Push | None = None
    penalty: float = PENALTY
    params: BipedParams | None = None
    rules: HybridRules = COURSE_RULES

    def __post_init__(self) -> None:
        for name in ("w1", "w2", "w3", "w4", "w5", "target_velocity", "penalty"):
            object.__setattr__(self, name, real_number(getattr(self, name), f"VMCObjective.{name}"))
        object.__setattr__(self, "num_steps", positive_int(self.num_steps, "VMCObjective.num_steps"))
        if self.velocity_window is not None:  # None: the whole walk
            object.__setattr__(self, "velocity_window",
                               positive_int(self.velocity_window, "VMCObjective.velocity_window (or None)"))
        choice(self.frequency, "VMCObjective.frequency", ("mean", "rate"))
        if self.push is not None:
            instance(self.push, "VMCObjective.push (or None)", Push)
        instance(self.rules, "VMCObjective.rules", HybridRules)

    def controller(self, p) -> VMCOscillators:
        if isinstance(p, VMCOscillators):
            return p
        p = np.asarray(p, dtype=float).ravel()
        if p.shape != (len(VMC_PARAMETER_NAMES),):
            raise ValueError(f"p must have {len(VMC_PARAMETER_NAMES)} entries {VMC_PARAMETER_NAMES}, got {p.shape}")
        return VMCOscillators(*p.tolist())

    def velocity(self, metrics: GaitMetrics) -> float:
        """v of eq. 29: hip advance / time over the last ``velocity_window`` impacts (or the whole walk)."""
        if self.velocity_window is None:
            return metrics.average_velocity
        return metrics.window_velocity(self.velocity_window)

    def step_frequency(self, metrics: GaitMetrics) -> float:
        return metrics.mean_step_frequency if self.frequency == "mean" else metrics.impact_rate

    def reward(self, metrics: GaitMetrics) -> Evaluation:
        """Eq. 29 on given metrics, with the corner cases mapped to the penalty."""
        v = self.velocity(metrics)
        reason = corner_case(metrics, v, push_end=None if self.push is None else self.push.end)
        if reason is not None:
            return Evaluation(self.penalty, reason, metrics)
        value = (self.w1 * abs(self.target_velocity - v)
                 + (self.w2 * metrics.cost_of_transport if self.w2 else 0.0)
                 - self.w3 * metrics.distance
                 + self.w4 * metrics.distance_per_impact ** 2
                 + (self.w5 * self.step_frequency(metrics) ** 2 if self.w5 else 0.0))
        return scored(value, metrics, self.penalty)

    def evaluate_many(self, ps, workers: int = 1) -> list[Evaluation]:
        """Score many parameter vectors in one :func:`bipedlab.simulate_many` batch (compiled, threads)."""
        out: list[Evaluation | None] = [None] * len(ps)
        runnable = []
        for i, p in enumerate(ps):
            try:
                runnable.append((i, self.controller(p)))
            except (TypeError, ValueError) as exc:
                out[i] = Evaluation(self.penalty, f"invalid parameters: {exc}", None)
        if runnable:
            controllers = [c for _, c in runnable]
            if self.push is None:
                result = simulate_many(self.q0, self.dq0, controllers, self.num_steps, self.params,
                                       workers=max(1, int(workers)), metrics_only=True, rules=self.rules)
                for (i, _), metrics in zip(runnable, result.metrics):
                    out[i] = self.reward(metrics)
            else:  # each controller twice: with the push, and without it
                result = simulate_many(self.q0, self.dq0, [c for c in controllers for _ in (0, 1)], self.num_steps,
                                       self.params, workers=max(1, int(workers)), metrics_only=True,
                                       push=[self.push, None] * len(controllers), rules=self.rules)
                for k, (i, _) in enumerate(runnable):
                    pushed, free = result.metrics[2 * k], result.metrics[2 * k + 1]
                    if free.status is not StopReason.COMPLETED:
                        out[i] = Evaluation(self.penalty, "does not walk without the push", pushed)
                    else:
                        out[i] = self.reward(pushed)
        return out

    def evaluate(self, p) -> Evaluation:
        return self.evaluate_many([p], workers=1)[0]

    def __call__(self, p) -> float:
        return self.evaluate(p).value


__all__ = ["VMCObjective", "VMC_PARAMETER_NAMES", "vmc_bounds"]
