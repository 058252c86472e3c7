"""The eq. 29 cost and the VMC optimiser (report sections 2.3.2-2.3.7)."""
import dataclasses

import numpy as np
import pytest

from bipedlab import analyse, simulate, COURSE_DQ0, COURSE_Q0
from bipedlab.controllers.vmc import VMCOscillators
from bipedlab.optimization.driver import optimize_vmc
from bipedlab.optimization.pd_objective import GaitObjective
from bipedlab.optimization.scoring import PENALTY
from bipedlab.optimization.vmc_objective import VMC_PARAMETER_NAMES, VMCObjective, vmc_bounds
from bipedlab.simulation.inputs import Push
from bipedlab.simulation.results import StopReason


def test_cost_is_eq_29_on_the_metrics():
    objective = VMCObjective(w1=1.0, w2=0.01, w3=0.5, w4=2.0, w5=0.001, target_velocity=0.8, num_steps=20)
    m = analyse(simulate(COURSE_Q0, COURSE_DQ0, VMCOscillators(), 20))
    expected = (abs(0.8 - m.window_velocity(10)) + 0.01 * m.effort / m.distance - 0.5 * m.distance
                + 2.0 * (m.distance / m.num_steps) ** 2 + 0.001 * m.mean_step_frequency ** 2)
    evaluation = objective.evaluate(VMCOscillators())
    assert evaluation.reason == "ok"
    assert evaluation.value == pytest.approx(expected, rel=1e-9)
    assert objective(VMCOscillators().parameter_vector()) == evaluation.value


def test_falls_and_bad_vectors_score_the_penalty():
    objective = VMCObjective(num_steps=10)
    falls = VMCOscillators(b_h=20.0, b_s=20.0, b_t=20.0, q_target_3=0.3)
    assert simulate(COURSE_Q0, COURSE_DQ0, falls, 10).fell
    assert objective.evaluate(falls).value == PENALTY
    assert objective.evaluate(np.zeros(9)).value == PENALTY  # sigma_swf = 0 is not a controller
    with pytest.raises(ValueError, match="9 entries"):
        objective.controller(np.zeros(8))
    with pytest.raises(ValueError, match="frequency"):
        VMCObjective(frequency="median")
    with pytest.raises(TypeError, match="push"):
        VMCObjective(push=(100.0, 0.0))


def test_push_requirement():
    push = Push((400.0, 0.0), start=0.8)
    pushed = VMCObjective(num_steps=30, push=push).evaluate(VMCOscillators())
    assert pushed.value == PENALTY and pushed.reason in ("fell", "did not survive the push")
    # too few steps to see 10 impacts after the push: not survived, even without a fall
    short = VMCObjective(num_steps=8, push=Push((20.0, 0.0), start=0.8)).evaluate(VMCOscillators())
    assert short.reason == "did not survive the push"
    # a controller that walks only while pushed does not count as robust to the push
    helped = VMCOscillators(f_lift=0.0)  # falls in step 10 on its own
    assert simulate(COURSE_Q0, COURSE_DQ0, helped, 12).fell
    pushed_only = VMCObjective(num_steps=12, push=Push((0.0, 0.0), start=0.1)).evaluate(helped)
    assert pushed_only.value == PENALTY and pushed_only.reason == "does not walk without the push"
    assert VMCObjective(num_steps=30, push=Push((20.0, 0.0), start=0.8)).evaluate(VMCOscillators()).reason == "ok"


def test_bounds_contain_the_report_sets():
    lower, upper = np.array(vmc_bounds()).T
    assert len(lower) == len(VMC_PARAMETER_NAMES)
    for c in (VMCOscillators(), VMCOscillators.report_initial()):
        assert np.all((lower <= c.parameter_vector()) & (c.parameter_vector() <= upper))


def test_velocity_target_within_5_mm_per_s_in_400_evaluations():
    objective = VMCObjective(w1=1.0, w3=0.0, target_velocity=0.6, num_steps=20)
    result = optimize_vmc(objective, "multi-start", max_evaluations=400, workers=2, progress=False, seed=0)
    assert result.evaluations <= 400
    assert abs(result.metrics.window_velocity(10) - 0.6) < 0.005
    assert result.best_value == pytest.approx(abs(result.metrics.window_velocity(10) - 0.6))


@pytest.mark.parametrize("method", ["nelder-mead", "differential-evolution", "multi-start"])
def test_budget_seed_and_start(method):
    objective = VMCObjective(num_steps=8)
    kwargs = dict(max_evaluations=30, workers=1, progress=False, seed=3)
    first = optimize_vmc(objective, method, **kwargs)
    again = optimize_vmc(objective, method, **kwargs)
    assert first.evaluations <= 30 and first.stop_reason == "budget exhausted"
    np.testing.assert_array_equal(first.x, again.x)
    assert first.best_value <= objective(VMCOscillators())  # x0 (the report's set) is always scored
    with pytest.raises(ValueError, match="method"):
        optimize_vmc(objective, "globalsearch-ish", **kwargs)
    with pytest.raises(ValueError, match="unknown parameter"):
        optimize_vmc(objective, method, free=["k_h"], **kwargs)


@pytest.fixture(scope="module")
def vmc_walk_metrics():
    return analyse(simulate(COURSE_Q0, COURSE_DQ0, VMCOscillators(), 12))


@pytest.mark.parametrize("status, reason", [
    (StopReason.FELL, "fell"), (StopReason.STOOD_STILL, "no impact"), (StopReason.DIVERGED, "diverged"),
    (StopReason.BUDGET, "integrator budget ran out"),
])
def test_both_objectives_score_an_unfinished_walk_alike(vmc_walk_metrics, status, reason):
    bad = dataclasses.replace(vmc_walk_metrics, status=status, fell=status is StopReason.FELL)
    for objective in (GaitObjective(w1=1.0, target_velocity=0.4), VMCObjective(w3=1.0)):
        evaluation = objective.reward(bad)
        assert (evaluation.value, evaluation.reason) == (10000.0, reason), type(objective).__name__


def test_both_objectives_score_walking_backwards_alike(vmc_walk_metrics):
    assert vmc_walk_metrics.status is StopReason.COMPLETED and vmc_walk_metrics.distance > 0
    backwards = dataclasses.replace(vmc_walk_metrics, distance=-0.3)
    # forward_steps_only, a rule of eq. 14's objective alone, would refuse this walk's scuffs behind the stance foot
    for objective in (GaitObjective(w1=0.0, w3=1.0, forward_steps_only=False), VMCObjective(w3=1.0)):
        assert objective.reward(backwards).reason == "walked backwards", type(objective).__name__
        assert objective.reward(vmc_walk_metrics).reason == "ok", type(objective).__name__
