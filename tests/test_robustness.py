"""Push thresholds, gait cycles and noise tolerance (report sections 2.3.8-2.3.9) on small cases."""
import numpy as np
import pytest

from bipedlab import COURSE_DQ0, COURSE_Q0, StopReason, VirtualConstraintPD, simulate
from bipedlab.controllers.vmc import VMCOscillators
from bipedlab.analysis.robustness import (
    IMPACTS_AFTER_PUSH,
    gait_cycle,
    noise_tolerance,
    push_threshold,
    step_midpoint,
)
from bipedlab.simulation.inputs import Push, SampledControl

VMC = VMCOscillators()


@pytest.fixture(scope="module")
def walk():
    return simulate(COURSE_Q0, COURSE_DQ0, VMC, 60)


def test_vmc_gait_repeats_every_three_impacts(walk):
    cycle = gait_cycle(walk, after_time=3.0)
    assert cycle.impacts == 3 and cycle.mismatch < 1e-3
    assert cycle.start_time >= 3.0
    assert 0.3 < cycle.duration < 0.5
    # the chosen cycle: three impacts from start_time, and the next three take as long (settled)
    k = cycle.start_step
    assert walk.steps[k].t[0] == pytest.approx(cycle.start_time)
    assert walk.steps[k + 2].t_impact - walk.steps[k].t[0] == pytest.approx(cycle.duration, abs=1e-9)
    assert walk.steps[k + 5].t_impact - walk.steps[k + 3].t[0] == pytest.approx(cycle.duration, abs=5e-3)
    # the periodic state itself is the fixed point of the three-impact return map (tests/test_limit_cycle.py)


def test_gait_cycle_errors(walk):
    with pytest.raises(ValueError, match="no period"):
        gait_cycle(simulate(COURSE_Q0, COURSE_DQ0, VMC, 4))
    with pytest.raises(TypeError, match="Solution"):
        gait_cycle("walk")
    with pytest.raises(ValueError, match="step"):
        step_midpoint(walk, 0)
    assert walk.steps[4].t[0] < step_midpoint(walk, 5) < walk.steps[4].t_impact


def _survived(force, onset, steps=60):
    run = simulate(COURSE_Q0, COURSE_DQ0, VMC, steps, push=Push((force, 0.0), onset))
    return int(np.sum(run.impact_times > onset + 0.2)) >= IMPACTS_AFTER_PUSH


def test_push_threshold_brackets_survival(walk):
    onset = step_midpoint(walk, 5)
    result = push_threshold(VMC, +1, onset=onset, max_force=300.0, tol=4.0, grid=7, workers=1)
    lo, hi = result.bracket
    assert 0 < lo < hi <= lo + 4.0 and result.threshold == lo and not result.capped
    assert _survived(lo, onset) and not _survived(hi, onset)
    np.testing.assert_array_equal(result.grid_survived, [_survived(f, onset) for f in result.grid_forces])
    pull = push_threshold(VMC, -1, onset=onset, max_force=60.0, tol=4.0, grid=4, workers=1)
    assert pull.threshold <= 0 and np.all(pull.grid_forces <= 0)


def test_push_threshold_flags_non_monotone_survival(walk):
    # pulls at this onset: survived up to about 125 N, lost in between, survived again from about 170 N
    result = push_threshold(VMC, -1, onset=step_midpoint(walk, 5), max_force=200.0, tol=5.0, grid=41, workers=1)
    assert not result.monotone
    assert abs(result.largest_survived_on_grid) > abs(result.threshold)


def test_push_threshold_errors(walk):
    with pytest.raises(ValueError, match="direction"):
        push_threshold(VMC, 0, onset=1.0)
    with pytest.raises(ValueError, match="onset"):
        push_threshold(VMC, 1, onset=-1.0)
    with pytest.raises(ValueError, match="max_force"):
        push_threshold(VMC, 1, onset=1.0, max_force=0.0)
    with pytest.raises(ValueError, match="without a push"):
        push_threshold(VirtualConstraintPD(kp1=0.0, kd1=0.0), 1, onset=0.5)


@pytest.mark.slow
def test_noise_tolerance_small_case_is_reproducible_and_consistent():
    kwargs = dict(coordinates=("q3",), sigma_max=(1.0,) * 6, grid=5, refine=2, seeds=3, required=2, num_steps=8,
                  workers=1)
    first = noise_tolerance(VMC, **kwargs)
    second = noise_tolerance(VMC, **kwargs)
    np.testing.assert_array_equal(first.sigma, second.sigma)
    np.testing.assert_array_equal(first.walking, second.walking)
    sigma = float(first.sigma[0])
    grid, walking = first.grid[0], first.walking[0]
    assert np.all(walking[grid <= sigma] >= 2)  # every grid sigma up to the answer passes
    assert not first.capped[0] and sigma < 1.0
    runs = [simulate(COURSE_Q0, COURSE_DQ0, VMC, 8, sampling=SampledControl.with_noise("q3", sigma, seed=s))
            for s in range(3)]
    assert sum(r.status is StopReason.COMPLETED for r in runs) >= 2


def test_sampled_control_without_noise_still_walks():
    run = simulate(COURSE_Q0, COURSE_DQ0, VMC, 20, sampling=SampledControl(period=1e-3))
    assert run.status is StopReason.COMPLETED


def test_noise_tolerance_errors():
    with pytest.raises(ValueError, match="required"):
        noise_tolerance(VMC, seeds=3, required=4)
    with pytest.raises(ValueError, match="coordinates"):
        noise_tolerance(VMC, coordinates=("x",))
    with pytest.raises(ValueError, match="sigma_max"):
        noise_tolerance(VMC, sigma_max=0.0)


# --- level ground (rules=) -----------------------------------------------------------------------------------


def test_push_threshold_on_level_ground():
    from bipedlab.optimization.level_ground import LEVEL_GROUND_VMC
    from bipedlab.three_link.rules import LEVEL_GROUND_RULES

    # the set re-optimised on level ground walks there (slowly: 0.8 s per step) and falls in 3 s on the course
    # rules, so the same push study survives on one and cannot even start on the other
    level_walk = simulate(COURSE_Q0, COURSE_DQ0, LEVEL_GROUND_VMC, 20, rules=LEVEL_GROUND_RULES)
    onset = step_midpoint(level_walk, 5)
    kwargs = dict(onset=onset, max_force=100.0, tol=15.0, grid=3, workers=1)
    result = push_threshold(LEVEL_GROUND_VMC, +1, rules=LEVEL_GROUND_RULES, **kwargs)
    assert 50.0 <= result.threshold < 100.0 and result.bracket[1] - result.bracket[0] <= 15.0  # 72 N measured
    with pytest.raises(ValueError, match="even without a push"):
        push_threshold(LEVEL_GROUND_VMC, +1, **kwargs)


def test_noise_tolerance_on_level_ground():
    from bipedlab.three_link.rules import LEVEL_GROUND_RULES

    # the course PD gait walks 20 steps on the course rules and falls in its 19th on level ground
    kwargs = dict(coordinates=("q3",), grid=2, refine=0, seeds=2, required=2, sigma_max=0.01, workers=1)
    assert noise_tolerance(VirtualConstraintPD(), **kwargs).sigma[0] == 0.01
    level = noise_tolerance(VirtualConstraintPD(), rules=LEVEL_GROUND_RULES, **kwargs)
    assert level.sigma[0] == 0.0 and level.walking[0, 0] == 0  # already the smallest sigma fails
