"""The Table 1 study: gaits of eq. 14 at a slow target velocity (0.05 m/s), and the rules they obey.

The report's Table 1 optimises the reward of eq. 14 with w = (1, 0, 0) for target velocities down to
0.05 m/s. At that speed the unconstrained optimum exploits the rules' gaps (gaits that do the splits, tap
dance or stop just short of the 2 s rule), so the study adds corner cases to the reward
(:class:`ConstrainedGaitObjective`), searches with both stages of the driver (:func:`find_slow_gait`) and
stores what it found: :data:`SLOW_GAIT` under bipedlab's rules (forward steps of 5 cm or more), and
:data:`TABLE1_SLOW_GAIT` under the report's own (:data:`TABLE1_RULES`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from bipedlab.analysis.metrics import GaitMetrics
from bipedlab.optimization.driver import OptimizationResult, optimize_gait
from bipedlab.optimization.pd_objective import GaitObjective, GaitParameters
from bipedlab.optimization.scoring import Evaluation
from bipedlab.params import BipedParams
from bipedlab.simulation.batch import simulate_many
from bipedlab.simulation.hybrid import Solution


def lowest_hip(solution: Solution) -> float:
    """The lowest hip height l1 cos q1 over every sample of a walk [m]."""
    return float(np.min(solution.params.l1 * np.cos(solution.q[:, 0])))


@dataclass(frozen=True)
class ConstrainedGaitObjective(GaitObjective):
    """The reward of eq. 14 (:class:`GaitObjective`) with three more corner cases that score the penalty:

    * the hip drops below ``min_hip_height`` [m] at any sample (reason "hip too low"; default None: the
      height of the objective's own fall rule, ``rules.fall_hip_fraction * l1`` = 0.25 m for the course
      rules and legs, which makes a gait valid under both fall rules, "hip at the ground" and "hip below
      half the leg length", and excludes the "splits" gaits of notebook 05, section 2.4; 0 switches the
      check off);
    * a step lasts longer than ``max_step_duration`` [s] (reason "step too long"; None: only the 2 s rule
      of the simulator). A margin below 2 s keeps a search away from gaits that just make the 2 s rule;
    * a step is shorter than ``min_step_length`` [m] (reason "step too short"; default 0: any forward step).
      Without it a search for a slow last step finds "tap dancing": the swing foot grazing the virtual
      clearance every few tens of milliseconds, centimetre steps that go nowhere.

    The hip check re-simulates the candidates that pass every other test (one more batch of
    :func:`bipedlab.simulation.batch.simulate_many`, keeping the trajectories).
    """

    min_hip_height: float | None = None
    max_step_duration: float | None = None
    min_step_length: float = 0.0

    def hip_limit(self) -> float:
        """The lowest hip height allowed [m] (``min_hip_height``, or the fall height of ``rules`` when it is None)."""
        if self.min_hip_height is None:
            return self.rules.fall_hip_fraction * (self.params or BipedParams()).l1
        return float(self.min_hip_height)

    def evaluate_many(self, ps, workers: int = 1) -> list[Evaluation]:
        evaluations = super().evaluate_many(ps, workers)
        ok = []
        for i, e in enumerate(evaluations):
            if e.reason != "ok":
                continue
            if self.max_step_duration is not None and np.any(e.metrics.step_durations > self.max_step_duration):
                evaluations[i] = Evaluation(self.penalty, "step too long", e.metrics)
            elif self.min_step_length > 0 and np.any(e.metrics.step_lengths < self.min_step_length):
                evaluations[i] = Evaluation(self.penalty, "step too short", e.metrics)
            else:
                ok.append(i)
        limit = self.hip_limit()
        if ok and limit > 0:
            gaits = [self.gait(ps[i]) for i in ok]
            result = simulate_many(
                np.array([g.q0 for g in gaits]), np.array([g.dq0 for g in gaits]),
                [g.controller() for g in gaits], self.num_steps, self.params, workers=max(1, int(workers)),
                rules=self.rules,
            )
            for i, solution in zip(ok, result.solutions):
                if lowest_hip(solution) < limit:
                    evaluations[i] = Evaluation(self.penalty, "hip too low", evaluations[i].metrics)
        return evaluations


@dataclass
class SlowGaitSearch:
    """What :func:`find_slow_gait` found: the final (local) result, the global stage (None when skipped),
    the objective both used, and the checks of the best walk (lowest hip [m], longest step [s])."""

    result: OptimizationResult
    global_result: OptimizationResult | None
    objective: ConstrainedGaitObjective
    lowest_hip: float
    longest_step: float

    @property
    def best(self) -> GaitParameters:
        return self.result.best

    @property
    def metrics(self) -> GaitMetrics | None:
        return self.result.metrics

    def solution(self) -> Solution:
        return self.result.solution()


def find_slow_gait(
    target_velocity: float = 0.05,
    start: GaitParameters | Sequence[float] | None = None,
    *,
    global_evaluations: int = 60000,
    local_evaluations: int = 3000,
    seed: int | None = 0,
    popsize: int = 15,
    free: Sequence[str] | None = None,
    max_step_duration: float | None = 1.9,
    min_step_length: float = 0.05,
    min_hip_height: float | None = None,
    on_ground: bool = True,
    workers: int = 1,
    progress: bool = True,
    options: dict[str, Any] | None = None,
) -> SlowGaitSearch:
    """A 10-step gait whose last step walks at ``target_velocity`` (report Table 1, w = (1, 0, 0)).

    Two stages on the eq. 14 reward with w = (1, 0, 0), as :class:`ConstrainedGaitObjective` (hip never
    below ``min_hip_height``, default l1 / 2, no step longer than ``max_step_duration`` (default 1.9 s, a
    margin under the 2 s rule) or shorter than ``min_step_length``): a global search, differential evolution
    over the decision space of :func:`~bipedlab.optimization.pd_objective.default_bounds` *including the
    initial state* (``global_evaluations``, ``popsize``, ``seed``; ``start`` is one member of its first
    population), then Nelder-Mead from its best (``local_evaluations``). ``global_evaluations=0`` skips the
    global stage: Nelder-Mead starts at ``start`` (e.g. a stored result, to verify and polish it). ``free``
    as in :func:`~bipedlab.optimization.driver.optimize_gait`; ``options`` go to the global stage's scipy
    optimiser (e.g. ``{"strategy": "rand1bin"}``).
    """
    if isinstance(global_evaluations, bool) or int(global_evaluations) < 0:
        raise ValueError(f"global_evaluations must be a non-negative integer, got {global_evaluations!r}")
    objective = ConstrainedGaitObjective(
        w1=1.0, target_velocity=float(target_velocity), num_steps=10, on_ground=on_ground,
        min_hip_height=min_hip_height, max_step_duration=max_step_duration, min_step_length=min_step_length,
    )
    x0 = GaitParameters() if start is None else start
    global_result = None
    if int(global_evaluations) > 0:
        global_result = optimize_gait(objective, "differential-evolution", x0=x0, free=free, seed=seed,
                                      max_evaluations=int(global_evaluations), popsize=popsize, workers=workers,
                                      progress=progress, options=options)
        x0 = global_result.best
    result = optimize_gait(objective, "nelder-mead", x0=x0, free=free, max_evaluations=local_evaluations,
                           workers=workers, progress=progress)
    solution = result.solution()
    durations = [s.duration for s in solution.steps]
    return SlowGaitSearch(result=result, global_result=global_result, objective=objective,
                          lowest_hip=lowest_hip(solution), longest_step=float(max(durations)))


SLOW_GAIT_START = GaitParameters.from_vector([
    0.05473397593178625, -0.05473397593178625, -0.06795627857430699, -1.5502773284548488, -4.552117656161205,
    4.599659735003829, -0.2678789801988728, 114.1218801510787, 34.740807708227486, 5.6704571745646035,
    3.6053572915893,
])
"""A slow start for Table 1 at 0.05 m/s: the best of a global search over the whole decision space,
initial state included, under the default rules of :func:`find_slow_gait`:
``find_slow_gait(0.05, global_evaluations=200000, seed=30).global_result.best`` (differential evolution,
200000 evaluations, about 7 minutes on one core; stored so that notebook 05 need not rerun it). That call
reproduces this vector and :data:`SLOW_GAIT` exactly (checked: 400 s).
Slow steps of 12 cm that take 1.3-1.9 s; the last one walks at 0.062 m/s."""

SLOW_GAIT = GaitParameters.from_vector([
    0.054725657462909964, -0.054725657462909964, -0.06795322724496437, -1.550129826537706, -4.552409428282098,
    4.599946770675523, -0.26790281943080335, 114.11409901177971, 34.743637882943986, 5.670320505386875,
    3.6056974626634406,
])
"""Nelder-Mead from :data:`SLOW_GAIT_START` under the same rules (the local stage of that call; 2239
evaluations, converged): the slowest last step we found that obeys them, 0.061 m/s. Under the report's rules
alone (backward steps allowed, no minimum step length) :data:`TABLE1_SLOW_GAIT` reaches 0.05 m/s."""


TABLE1_SLOW_GAIT = GaitParameters.from_vector([
    0.34922617991373606, 0.21497996892466292, -0.2324192404660529, 7.743582891200544, 9.167268090179716,
    -9.599789482299117, -0.03543977395083656, 889.6968796492309, 73.33251620332477, 197.1654150863679,
    7.089199975887922,
])
"""Table 1 at 0.05 m/s under the report's rules: the last step of the 10-step walk averages 0.0503 m/s.

The rules it obeys (:data:`TABLE1_RULES`, checked in tests/test_slow_gait.py by re-simulation): both feet on the
ground at the start (q2_0 is replaced by -q1_0), no step of 1.9 s or more (a margin under the 2 s rule; its
longest step takes 0.91 s), the hip never below l1 / 2 and the torso never past horizontal, a forward distance
and a forward last step. After a first impact at 3 ms (the start is almost a touchdown) it walks three steps
of 34-38 cm, then rocks: steps 5, 7 and 9 land *behind* the stance foot (-0.33 m), so the walker ends 1.11 m
ahead after 5.72 s (report: 1.10 m, 5.71 s), in the report's words "starts far too fast, stops and
oscillates to fit the velocity at the last frame". The default objective forbids such backward steps
(``GaitObjective.forward_steps_only``, a bipedlab rule, not the report's); it also has none shorter than
5 cm (:func:`find_slow_gait`'s ``min_step_length``).

Found by differential evolution over :func:`~bipedlab.optimization.pd_objective.default_bounds` (initial
state included) on ``ConstrainedGaitObjective(**TABLE1_RULES)``, plus a steering term
0.02 (|t_f - 5.71 s| + |d - 1.1047 m|) towards the report's row among the many gaits with f ~ 0 (the row's d and t_f, used as a search aid only;
``benchmarks/search_table1_slow_gait.py``, seed 51, 50000 evaluations, about 3 minutes)."""

TABLE1_RULES = dict(w1=1.0, target_velocity=0.05, num_steps=10, max_step_duration=1.9, min_step_length=0.0,
                    forward_steps_only=False)
"""The arguments of :class:`ConstrainedGaitObjective` for :data:`TABLE1_SLOW_GAIT`: eq. 14 with w = (1, 0, 0) and
target 0.05 m/s, the report's rules (2 s with a 0.1 s margin, fall = hip below l1 / 2 or torso past horizontal,
forward distance and last step), and no bipedlab rule on top (no minimum step length, backward steps
allowed)."""


__all__ = ["SLOW_GAIT", "SLOW_GAIT_START", "TABLE1_RULES", "TABLE1_SLOW_GAIT", "ConstrainedGaitObjective",
           "SlowGaitSearch", "find_slow_gait", "lowest_hip"]
