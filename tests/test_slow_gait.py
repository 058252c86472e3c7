"""Table 1 at 0.05 m/s: the constrained objective (hip height, step duration) and the stored slow gait."""
from __future__ import annotations

import numpy as np
import pytest

import bipedlab
from bipedlab import GROUND_FALL_RULES, BipedParams, HybridRules
from bipedlab.optimization.pd_objective import GaitObjective, GaitParameters
from bipedlab.optimization.scoring import PENALTY
from bipedlab.optimization.table1 import ConstrainedGaitObjective, find_slow_gait, lowest_hip


def test_lowest_hip_is_the_minimum_over_the_samples():
    walk = bipedlab.default_walk(3)
    assert lowest_hip(walk) == pytest.approx(np.min(0.5 * np.cos(walk.q[:, 0])))
    assert 0.45 < lowest_hip(walk) < 0.5


def test_constraints_add_corner_cases_and_change_nothing_else():
    p = GaitParameters().to_vector()
    plain = GaitObjective(w1=1, target_velocity=0.4, num_steps=3)
    same = ConstrainedGaitObjective(w1=1, target_velocity=0.4, num_steps=3)  # hip >= 0.25 m: the course gait passes
    assert same.evaluate(p).reason == "ok" and same(p) == plain(p)
    high = ConstrainedGaitObjective(w1=1, target_velocity=0.4, num_steps=3, min_hip_height=0.49)
    assert high.evaluate(p).reason == "hip too low" and high(p) == PENALTY
    short = ConstrainedGaitObjective(w1=1, target_velocity=0.4, num_steps=3, max_step_duration=0.3)
    assert short.evaluate(p).reason == "step too long" and short(p) == PENALTY
    tiny = ConstrainedGaitObjective(w1=1, target_velocity=0.4, num_steps=3, min_step_length=0.31)  # steps are 0.30-0.34 m
    assert tiny.evaluate(p).reason == "step too short" and tiny(p) == PENALTY
    # a batch scores each candidate on its own
    fallen = GaitParameters(kp1=0, kd1=0, kp2=0, kd2=0, dq0=(0, 0, 10)).to_vector()
    reasons = [e.reason for e in high.evaluate_many([p, fallen, p])]
    assert reasons[0] == reasons[2] == "hip too low" and reasons[1] != "ok"


def test_find_slow_gait_local_stage_from_a_start():
    start = GaitParameters()  # the course gait: walks at 0.87 m/s, so Nelder-Mead can only improve on it
    search = find_slow_gait(0.4, start=start, global_evaluations=0, local_evaluations=40, progress=False)
    assert search.global_result is None and search.result.evaluations <= 40
    assert search.result.best_value <= search.result.start_value < PENALTY
    assert search.lowest_hip >= 0.25 and search.longest_step < 1.9
    assert search.metrics.num_steps == 10


def test_find_slow_gait_rejects_a_negative_budget():
    with pytest.raises(ValueError, match="global_evaluations"):
        find_slow_gait(global_evaluations=-1)


def test_stored_slow_gait_obeys_the_rules():
    from bipedlab.optimization.table1 import SLOW_GAIT, SLOW_GAIT_START

    solution = SLOW_GAIT.simulate(10)
    m = bipedlab.analyse(solution)
    assert m.status is bipedlab.StopReason.COMPLETED and m.num_steps == 10
    assert lowest_hip(solution) >= 0.25  # valid under both fall rules (hip <= 0, hip < l1 / 2)
    assert np.max(np.abs(solution.q[:, 2])) < np.pi / 2
    assert np.all(m.step_lengths >= 0.05) and np.max(m.step_durations) <= 1.9 + 1e-6
    # the slowest last step found with forward steps of >= 5 cm: 0.061 m/s, 1.16 m in 13.5 s (TABLE1_SLOW_GAIT,
    # below, reaches 0.05 m/s with backward steps)
    assert m.mean_velocity == pytest.approx(0.0613, abs=2e-3)
    assert m.distance == pytest.approx(1.156, abs=0.01) and m.duration == pytest.approx(13.52, abs=0.05)
    objective = ConstrainedGaitObjective(w1=1, target_velocity=0.05, max_step_duration=1.9, min_step_length=0.05)
    assert objective(SLOW_GAIT.to_vector()) < objective(SLOW_GAIT_START.to_vector()) < PENALTY


REPORT_ROW_005 = dict(velocity=0.05, effort=3165, cot=2865, distance=1.1047, duration=5.71)  # Table 1, 0.05 m/s


def test_table1_slow_gait_meets_the_report_row():
    from bipedlab.optimization.table1 import TABLE1_RULES, TABLE1_SLOW_GAIT

    gait = TABLE1_SLOW_GAIT.on_ground()  # both feet on the ground at the start, as the objective starts it
    solution = gait.simulate(10)
    m = bipedlab.analyse(solution)
    # the report's rules, re-simulated: 10 steps, none of 2 s (nor of the 1.9 s margin), no fall
    assert m.status is bipedlab.StopReason.COMPLETED and m.num_steps == 10
    assert np.max(m.step_durations) < 1.9
    assert lowest_hip(solution) >= 0.25 and np.max(np.abs(solution.q[:, 2])) < np.pi / 2
    assert m.distance > 0 and m.step_mean_velocities[-1] > 0
    # the row: the last step's mean velocity to +-0.005 m/s, d to +-0.02 m, t_f to +-0.05 s
    assert m.mean_velocity == pytest.approx(REPORT_ROW_005["velocity"], abs=0.005)
    assert m.distance == pytest.approx(REPORT_ROW_005["distance"], abs=0.02)
    assert m.duration == pytest.approx(REPORT_ROW_005["duration"], abs=0.05)
    # effort and CoT are by-products of the reward: of the report's order (within 20 %), not reproduced
    assert m.effort == pytest.approx(REPORT_ROW_005["effort"], rel=0.2)
    assert m.cost_of_transport == pytest.approx(REPORT_ROW_005["cot"], rel=0.2)
    # what it takes: steps 5, 7 and 9 land behind the stance foot. The report's rules allow that; bipedlab's
    # default objective (forward steps only) does not, and the rocking steps are long, not scuffs (>= 5 cm)
    assert np.flatnonzero(m.step_lengths < 0).tolist() == [4, 6, 8]
    assert np.all(np.abs(m.step_lengths) >= 0.05)
    report_rules = ConstrainedGaitObjective(**TABLE1_RULES)
    assert report_rules.evaluate(gait.to_vector()).reason == "ok"
    forward_only = ConstrainedGaitObjective(**{**TABLE1_RULES, "forward_steps_only": True})
    assert forward_only.evaluate(gait.to_vector()).reason == "walked backwards"


def test_the_hip_limit_is_the_objectives_own_fall_rule():
    # l1 = 0.5 m for the course legs: the course rule (hip below l1 / 2) gives 0.25 m, the ground rule 0
    assert ConstrainedGaitObjective().hip_limit() == pytest.approx(0.25)
    assert ConstrainedGaitObjective(rules=GROUND_FALL_RULES).hip_limit() == 0.0
    assert ConstrainedGaitObjective(rules=HybridRules(fall_hip_fraction=0.3)).hip_limit() == pytest.approx(0.15)
    assert ConstrainedGaitObjective(params=BipedParams(l1=0.8)).hip_limit() == pytest.approx(0.4)
    assert ConstrainedGaitObjective(rules=GROUND_FALL_RULES, min_hip_height=0.2).hip_limit() == 0.2
