"""Gaits re-optimised on level ground (:data:`~bipedlab.three_link.rules.LEVEL_GROUND_RULES`), beside the course's.

On the course rules every impact fires with the swing foot about 1 cm below the ground and the relabelling
lifts the robot back to z = 0: each step gains potential energy (docs/model.md, "Hybrid simulation"). On
level ground the impact is at z_swf = 0 exactly with the foot at least 5 cm ahead, and the course gaits
change: the default PD gait accelerates and falls in its 19th step, the report's optimised VMC set falls in
its third. The two searches here re-optimise them with the package's optimisers, seeded:

* :func:`pd_level_ground_objective`: report eq. 14 with w1 = 1 at the course default's 0.87 m/s, over
  20 steps (twice the report's 10: a 10-step run would accept the default's accelerating gait, which
  falls at step 19), Nelder-Mead (the course's fminsearch) from the course gait;
* :func:`vmc_level_ground_objective`: report eq. 29 as in section 2.3.2 ("maximum distance", 20 steps),
  multi-start from the report's set;
* :func:`search_table1`: the rows of the report's Table 1 (eq. 14 with w = (1, 0, 0) at each of
  :data:`TABLE1_TARGETS`, 10 steps, from the course gait, as notebook 05 section 2.1: Nelder-Mead, or
  differential evolution with the course gait in its population), under any rules:
  benchmarks/search_level_ground.py runs both methods on the course rules and on level ground, beside
  each other, with one budget and one seed per method.

benchmarks/search_level_ground.py runs :func:`search_level_ground` and stores what it found in
docs/results/level_ground.json; :data:`LEVEL_GROUND_PD_GAIT` and :data:`LEVEL_GROUND_VMC` are those
results, for notebooks to re-simulate (tests/test_level_ground.py checks that they walk).
"""
from __future__ import annotations

from typing import NamedTuple

from bipedlab.controllers.vmc import VMCOscillators
from bipedlab.optimization.driver import OptimizationResult, VMCOptimizationResult, optimize_gait, optimize_vmc
from bipedlab.optimization.pd_objective import GaitObjective, GaitParameters
from bipedlab.optimization.vmc_objective import VMCObjective
from bipedlab.three_link.rules import LEVEL_GROUND_RULES, HybridRules
from bipedlab.validation import choice

DEFAULT_GAIT_VELOCITY = 0.87
"""The course default gait's mean velocity under the course rules [m/s] (docs/model.md): the PD target."""
SEARCH_STEPS = 20
"""Steps per evaluation of both searches."""
SEED = 0
PD_EVALUATIONS, VMC_EVALUATIONS = 2000, 3000
"""Budgets of the stored searches (a few minutes on one core together)."""
TABLE1_TARGETS = (0.05, 0.2, 0.4, 0.6)
"""The target velocities of the report's Table 1 [m/s]."""
TABLE1_STEPS = 10
"""Steps per evaluation of a Table 1 row (the report's)."""
TABLE1_EVALUATIONS = {"nelder-mead": 4000, "differential-evolution": 8000}
"""Budget of each stored Table 1 row per method (notebook 05's full budgets)."""


def pd_level_ground_objective() -> GaitObjective:
    """Eq. 14, |0.87 m/s - v| over 20 steps, on level ground (forward steps only, both feet on the ground
    at the start)."""
    return GaitObjective(w1=1.0, target_velocity=DEFAULT_GAIT_VELOCITY, num_steps=SEARCH_STEPS,
                         rules=LEVEL_GROUND_RULES)


def vmc_level_ground_objective() -> VMCObjective:
    """Eq. 29 with the weights of section 2.3.2 (maximise the distance of a 20-step walk), on level ground."""
    return VMCObjective(num_steps=SEARCH_STEPS, rules=LEVEL_GROUND_RULES)


def table1_objective(target_velocity: float, rules: HybridRules = LEVEL_GROUND_RULES) -> GaitObjective:
    """A row of Table 1: eq. 14 with w = (1, 0, 0), |target - v| over 10 steps, under ``rules``."""
    return GaitObjective(w1=1.0, target_velocity=target_velocity, num_steps=TABLE1_STEPS, rules=rules)


def search_table1(rules: HybridRules = LEVEL_GROUND_RULES, method: str = "nelder-mead",
                  evaluations: int | None = None, seed: int = SEED, targets=TABLE1_TARGETS, workers: int = 1,
                  progress: bool = False) -> tuple[OptimizationResult, ...]:
    """The rows of Table 1 under ``rules``: for each target velocity of ``targets``, ``method`` ("nelder-mead",
    the course's fminsearch, or "differential-evolution") on :func:`table1_objective` from the course gait,
    ``evaluations`` at most (default :data:`TABLE1_EVALUATIONS` of the method)."""
    method = choice(method, "method", tuple(TABLE1_EVALUATIONS))
    evaluations = TABLE1_EVALUATIONS[method] if evaluations is None else evaluations
    return tuple(optimize_gait(table1_objective(target, rules), method, GaitParameters(), seed=seed,
                               max_evaluations=evaluations, workers=workers, progress=progress)
                 for target in targets)


class LevelGroundSearch(NamedTuple):
    """What :func:`search_level_ground` found: the PD search (its ``best`` a GaitParameters) and the VMC
    search (its ``best`` a VMCOscillators)."""

    pd: OptimizationResult
    vmc: VMCOptimizationResult


def search_level_ground(pd_evaluations: int = PD_EVALUATIONS, vmc_evaluations: int = VMC_EVALUATIONS,
                        seed: int = SEED, progress: bool = False) -> LevelGroundSearch:
    """Re-optimise the course default PD gait and the report's VMC set on level ground (see the module
    doc), with these budgets of objective evaluations."""
    pd = optimize_gait(pd_level_ground_objective(), "nelder-mead", GaitParameters(), seed=seed,
                       max_evaluations=pd_evaluations, progress=progress)
    vmc = optimize_vmc(vmc_level_ground_objective(), "multi-start", VMCOscillators(), seed=seed,
                       max_evaluations=vmc_evaluations, progress=progress)
    return LevelGroundSearch(pd, vmc)


LEVEL_GROUND_PD_GAIT = GaitParameters(
    q0=(0.3536009899214596, -0.3536009899214596, 0.004011433713969278),
    dq0=(0.07513856968068477, 0.11169540904766692, 8.101590054777992),
    alpha=0.18418974115090292, kp1=540.0109259091723, kd1=77.53954641771729, kp2=160.21901002741828,
    kd2=3.6168687625045646)
"""The default PD gait re-optimised on level ground (:func:`pd_level_ground_objective`; Nelder-Mead from
the course gait, converged after 1435 evaluations, docs/results/level_ground.json): 20 steps, 0.870 m/s on
the last, 4.12 m, steps of 0.18-0.22 m after the first (the course gait on the course rules: 0.30-0.34 m)."""

LEVEL_GROUND_VMC = VMCOscillators(
    b_h=131.48895966269964, b_s=132.34401167002835, b_t=132.1401154520172, q_target_1=0.02512253262273875,
    q_target_2=-0.4074536024961494, q_target_3=0.2896037307476951, sigma_swf=0.1342463446960115,
    f_lift=159.8805962916983, q1_lift_trigger=-0.1786489157413648)
"""The report's VMC set re-optimised on level ground (:func:`vmc_level_ground_objective`; multi-start,
3000 evaluations, docs/results/level_ground.json): 20 forward steps of 0.39-0.41 m, 7.56 m (the report's
set falls in its 3rd step there)."""


__all__ = [
    "DEFAULT_GAIT_VELOCITY", "LEVEL_GROUND_PD_GAIT", "LEVEL_GROUND_VMC", "LevelGroundSearch", "SEARCH_STEPS",
    "TABLE1_EVALUATIONS", "TABLE1_STEPS", "TABLE1_TARGETS", "pd_level_ground_objective", "search_level_ground",
    "search_table1", "table1_objective", "vmc_level_ground_objective",
]
