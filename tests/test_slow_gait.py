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
    # a batch scores each candidate on its own
    fallen = GaitParameters(kp1=0, kd1=0, kp2=0, kd2=0, dq0=(0, 0, 10)).to_vector()
    reasons = [e.reason for e in high.evaluate_many([p, fallen, p])]
    assert reasons[0] == reasons[2] == "hip too low" and reasons[1] != "ok"
