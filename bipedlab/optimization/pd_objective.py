"""The virtual-constraint gait as a decision vector, and the reward of report eq. 14 on it.

Decision vector (the report's order, section "Introduction of a first controller", after eq. 13)::

    p = [q0 (3), dq0 (3), alpha, kP1, kD1, kP2, kD2]
         index 0-2  3-5    6      7    8    9    10     (11 numbers)

Note that :class:`~bipedlab.VirtualConstraintPD` takes its gains as keywords in a different order
(kp1, kp2, kd1, kd2, alpha); :class:`GaitParameters` converts between the two.

Reward (report eq. 14), minimised::

    f(p) = w1 |xdot_target - xbar_dot| + w2 CoT - w3 d

with xbar_dot the mean hip velocity over the last step, CoT = effort / d and d the distance walked
(definitions in :mod:`bipedlab.analysis.metrics`). A run that falls, walks backwards, stands still (no impact
within 2 s), diverges, or cannot be simulated at all scores the report's large constant
:data:`~bipedlab.optimization.scoring.PENALTY` = 10000 instead (the corner cases shared with eq. 29 are in
:mod:`bipedlab.optimization.scoring`). :func:`bipedlab.optimization.driver.optimize_gait` minimises it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple, Sequence

import numpy as np

from bipedlab.analysis.metrics import GaitMetrics, analyse
from bipedlab.controllers import VirtualConstraintPD
from bipedlab.optimization.scoring import PENALTY, Evaluation, corner_case, scored
from bipedlab.params import BipedParams
from bipedlab.simulation.batch import simulate_many
from bipedlab.simulation.hybrid import COURSE_DQ0, COURSE_Q0, Solution, simulate
from bipedlab.three_link.rules import has_fallen
from bipedlab.three_link.rules import COURSE_RULES, HybridRules
from bipedlab.validation import positive_int, real_number

_COURSE_PD = VirtualConstraintPD()  # the course gains, defined once in the controller

PARAMETER_NAMES = ("q1_0", "q2_0", "q3_0", "dq1_0", "dq2_0", "dq3_0", "alpha", "kp1", "kd1", "kp2", "kd2")
"""Names of the 11 entries of p, in the report's order (q0 and dq0 are three entries each)."""

ANGLE_LIMIT = math.pi / 4  # |angles| below 45 degrees keep the start (and the torso lean) upright
RATE_LIMIT = 10.0  # [rad/s]; the course start has the torso at 8 rad/s
KP_MAX, KD_MAX = 1000.0, 150.0  # about twice the course gains: beyond that the torque clip dominates


@dataclass(frozen=True)
class GaitParameters:
    """The decision vector p of report eq. 14: initial state and controller parameters.

    Units: angles [rad], rates [rad/s], kP [N m/rad], kD [N m s/rad]. The defaults are the course's
    (docs/model.md): q0 = [pi/9, -pi/9, 0], dq0 = [0, 0, 8], alpha = 10.4 deg, kP1 = 457.5, kD1 = 77.05,
    kP2 = 161, kD2 = 5.
    """

    q0: tuple[float, float, float] = COURSE_Q0
    dq0: tuple[float, float, float] = COURSE_DQ0
    alpha: float = _COURSE_PD.alpha
    kp1: float = _COURSE_PD.kp1
    kd1: float = _COURSE_PD.kd1
    kp2: float = _COURSE_PD.kp2
    kd2: float = _COURSE_PD.kd2

    def __post_init__(self) -> None:
        for name in ("q0", "dq0"):
            value = getattr(self, name)
            try:
                items = None if isinstance(value, (str, bytes)) else list(value)
            except TypeError:
                items = None
            if items is None:
                raise TypeError(f"GaitParameters.{name} must be a sequence of 3 real numbers, got {value!r}")
            if len(items) != 3:
                raise ValueError(f"GaitParameters.{name} must have 3 entries, got {len(items)}: {value!r}")
            object.__setattr__(self, name, tuple(
                real_number(v, f"GaitParameters.{name}[{i}]") for i, v in enumerate(items)))
        for name in ("alpha", "kp1", "kd1", "kp2", "kd2"):
            object.__setattr__(self, name, real_number(getattr(self, name), f"GaitParameters.{name}"))

    def to_vector(self) -> np.ndarray:
        """p = [q0, dq0, alpha, kP1, kD1, kP2, kD2] (11 numbers, the report's order)."""
        return np.array([*self.q0, *self.dq0, self.alpha, self.kp1, self.kd1, self.kp2, self.kd2])

    @classmethod
    def from_vector(cls, p: Sequence[float], name: str = "p") -> "GaitParameters":
        """Inverse of :meth:`to_vector`; ``name`` is the argument named in the error of a bad ``p``."""
        if isinstance(p, (str, bytes)) or (isinstance(p, np.ndarray) and p.dtype.kind not in "iuf"):
            raise TypeError(f"{name} must be a sequence of {len(PARAMETER_NAMES)} real numbers, got {p!r}")
        try:
            p = np.asarray(p, dtype=float).ravel()
        except (TypeError, ValueError):
            raise TypeError(f"{name} must be a sequence of {len(PARAMETER_NAMES)} real numbers, got {p!r}") from None
        if p.shape != (len(PARAMETER_NAMES),):
            raise ValueError(f"{name} must have {len(PARAMETER_NAMES)} entries {PARAMETER_NAMES}, got {p.shape}")
        bad = [f"{name}[{i}] ({n}) = {v}" for i, (n, v) in enumerate(zip(PARAMETER_NAMES, p)) if not np.isfinite(v)]
        if bad:
            raise ValueError(f"{name} must be finite: {', '.join(bad)}")
        return cls(tuple(p[0:3]), tuple(p[3:6]), *p[6:11])

    def on_ground(self) -> "GaitParameters":
        """The same parameters with q2 = -q1: both feet on the ground at the start, as the course's q0."""
        return replace(self, q0=(self.q0[0], -self.q0[0], self.q0[2]))

    def controller(self) -> VirtualConstraintPD:
        """The eq. 13 controller with these gains."""
        return VirtualConstraintPD(kp1=self.kp1, kp2=self.kp2, kd1=self.kd1, kd2=self.kd2, alpha=self.alpha)

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q0, dq0) as arrays."""
        return np.array(self.q0), np.array(self.dq0)

    def simulate(self, num_steps: int = 10, params: BipedParams | None = None,
                 rules: HybridRules = COURSE_RULES) -> Solution:
        """Simulate this gait (see :func:`bipedlab.simulate`)."""
        q0, dq0 = self.initial_state()
        return simulate(q0, dq0, self.controller(), num_steps, params, rules=rules)

    def as_dict(self) -> dict[str, float]:
        return dict(zip(PARAMETER_NAMES, self.to_vector().tolist()))


def default_bounds() -> list[tuple[float, float]]:
    """Bounds on p that keep the gait physical: |angles| <= pi/4, |rates| <= 10 rad/s, gains >= 0.

    The stance angle q1_0 is kept positive (hip ahead of the stance foot, as at the end of a step);
    q2_0 is free within +-pi/4 (it is overridden by -q1_0 when the objective starts on the ground).
    Upper gain bounds are about twice the course gains, beyond which the 30 N m clip saturates anyway.
    """
    a, r = ANGLE_LIMIT, RATE_LIMIT
    return [
        (0.0, a), (-a, a), (-a, a),  # q0
        (-r, r), (-r, r), (-r, r),  # dq0
        (-a, a),  # alpha
        (0.0, KP_MAX), (0.0, KD_MAX), (0.0, KP_MAX), (0.0, KD_MAX),  # kP1, kD1, kP2, kD2
    ]


# ---------------------------------------------------------------------------------------------------------
# the reward


class _Candidate(NamedTuple):
    """One p of a batch that can be simulated: its place in the batch, its start and its controller."""

    index: int
    q0: np.ndarray
    dq0: np.ndarray
    controller: VirtualConstraintPD


@dataclass(frozen=True)
class GaitObjective:
    """The reward of report eq. 14, f = w1 |xdot_target - xbar_dot| + w2 CoT - w3 d, as a picklable callable.

    ``objective(p)`` takes the 11-vector p of :class:`GaitParameters` and returns f, or :data:`PENALTY`
    for the corner cases (:func:`~bipedlab.optimization.scoring.corner_case`: a fall, walking backwards,
    no impact within 2 s, a diverged run; and an impossible simulation or a non-finite value). "Walking
    backwards" is a distance or last-step mean velocity that is not positive and, with
    ``forward_steps_only`` (default), any step that lands behind the stance foot (step length <= 0). With
    ``on_ground=True`` (the default, as the course's q0) the start has both feet on the ground: p's q2_0 is
    ignored and replaced by -q1_0.
    """

    w1: float = 1.0
    w2: float = 0.0
    w3: float = 0.0
    target_velocity: float = 0.0  # xdot_target [m/s]
    num_steps: int = 10  # the report's runs are 10 steps (docs/model.md)
    on_ground: bool = True
    forward_steps_only: bool = True
    penalty: float = PENALTY
    params: BipedParams | None = None
    rules: HybridRules = COURSE_RULES  # the fall rule etc.; GROUND_FALL_RULES is the earlier hip-at-ground rule

    def __post_init__(self) -> None:
        # a NaN weight or target, or num_steps = 0, would make every evaluation the penalty: the optimiser
        # would then "optimise" a constant and return the start with best_value = 10000
        for name in ("w1", "w2", "w3", "target_velocity", "penalty"):
            object.__setattr__(self, name, real_number(getattr(self, name), f"GaitObjective.{name}"))
        object.__setattr__(self, "num_steps", positive_int(self.num_steps, "GaitObjective.num_steps"))
        for name in ("on_ground", "forward_steps_only"):
            value = getattr(self, name)
            if not isinstance(value, (bool, np.bool_)):
                raise TypeError(f"GaitObjective.{name} must be True or False, got {value!r}")
            object.__setattr__(self, name, bool(value))
        if self.params is not None and not isinstance(self.params, BipedParams):
            raise TypeError(f"GaitObjective.params must be a BipedParams or None, got {type(self.params).__name__}")

    def gait(self, p) -> GaitParameters:
        g = p if isinstance(p, GaitParameters) else GaitParameters.from_vector(p)
        return g.on_ground() if self.on_ground else g

    def reward(self, metrics: GaitMetrics) -> Evaluation:
        """Eq. 14 on given metrics, with the corner cases mapped to the penalty."""
        reason = corner_case(metrics, metrics.mean_velocity)
        if reason is None and self.forward_steps_only and np.any(np.asarray(metrics.step_lengths) <= 0):
            # a foot landing behind the hip's stance foot is a backward step: without this, a shuffle
            # back and forth meets a velocity target on the last step while going nowhere
            reason = "walked backwards"
        if reason is not None:
            return Evaluation(self.penalty, reason, metrics)
        value = (
            self.w1 * abs(self.target_velocity - metrics.mean_velocity)
            + (self.w2 * metrics.cost_of_transport if self.w2 else 0.0)
            - self.w3 * metrics.distance
        )
        return scored(value, metrics, self.penalty)

    def evaluate(self, p) -> Evaluation:
        """Simulate p and score it (a simulation that raises, e.g. a start that has already fallen, is a
        corner case too: an optimiser must be able to probe anywhere inside the bounds)."""
        return self.evaluate_many([p], workers=1)[0]

    def evaluate_many(self, ps, workers: int = 1) -> list[Evaluation]:
        """Score many p at once with :func:`bipedlab.simulation.batch.simulate_many` (compiled engine, threads).

        A batch that raises is redone one :func:`~bipedlab.simulate` at a time, to score the offending
        candidate. Single evaluations take the same route, so a batch and a one-by-one (pool, Dask)
        evaluation give bit-identical metrics."""
        workers = positive_int(workers, "workers")
        gaits = [self.gait(p) for p in ps]
        out: list[Evaluation | None] = [None] * len(gaits)
        runnable: list[_Candidate] = []
        for i, g in enumerate(gaits):
            try:
                controller = g.controller()
                q0, dq0 = g.initial_state()
                if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(dq0))):
                    raise ValueError("non-finite initial state")
                if has_fallen(q0, self.params, self.rules):
                    raise ValueError(f"the initial state has already fallen (q0 = {q0.tolist()})")
            except ValueError as exc:
                out[i] = Evaluation(self.penalty, f"simulation failed: {exc}", None)
                continue
            runnable.append(_Candidate(i, q0, dq0, controller))
        if not runnable:
            return out
        try:
            result = simulate_many(
                np.array([c.q0 for c in runnable]), np.array([c.dq0 for c in runnable]),
                [c.controller for c in runnable], self.num_steps, self.params,
                workers=workers, metrics_only=True, rules=self.rules,
            )
        except (ValueError, ArithmeticError, np.linalg.LinAlgError):
            # one run at a time, to find and score the offending candidate
            for c in runnable:
                try:
                    solution = simulate(c.q0, c.dq0, c.controller, self.num_steps, self.params, rules=self.rules)
                except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
                    out[c.index] = Evaluation(self.penalty, f"simulation failed: {exc}", None)
                else:
                    out[c.index] = self.reward(analyse(solution))
        else:
            for c, metrics in zip(runnable, result.metrics):
                out[c.index] = self.reward(metrics)
        return out

    def evaluate_solution(self, solution: Solution) -> Evaluation:
        """Score an existing simulation."""
        return self.reward(analyse(solution))

    def __call__(self, p) -> float:
        return self.evaluate(p).value


__all__ = ["ANGLE_LIMIT", "KD_MAX", "KP_MAX", "PARAMETER_NAMES", "RATE_LIMIT", "GaitObjective", "GaitParameters",
           "default_bounds"]
