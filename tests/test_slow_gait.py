"""Table 1 at 0.05 m/s: the constrained objective (hip height, step duration) and the stored slow gait."""
from __future__ import annotations

import numpy as np
import pytest

import bipedlab
from bipedlab.optimize import PENALTY, ConstrainedGaitObjective, GaitObjective, GaitParameters, lowest_hip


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
    search = bipedlab.optimize.find_slow_gait(0.4, start=start, global_evaluations=0, local_evaluations=40,
                                              progress=False)
    assert search.global_result is None and search.result.evaluations <= 40
    assert search.result.best_value <= search.result.start_value < PENALTY
    assert search.lowest_hip >= 0.25 and search.longest_step < 1.5
    assert search.metrics.num_steps == 10


def test_find_slow_gait_rejects_a_negative_budget():
    with pytest.raises(ValueError, match="global_evaluations"):
        bipedlab.optimize.find_slow_gait(global_evaluations=-1)
