import numpy as np
import pytest

from bipedlab import COURSE_DQ0, COURSE_Q0, BipedParams, StopReason, VirtualConstraintPD, analyse, default_walk, simulate
from bipedlab.three_link.kinematics import step_length
from bipedlab.simulation.hybrid import SAMPLE_PERIOD, impact_event_value

P = BipedParams()
STEADY_SPEED = 0.87  # docs/model.md: the course default gait settles near 0.87 m/s


@pytest.fixture(scope="module")
def walk():
    return default_walk(num_steps=10, engine="scipy")


def test_default_controller_walks_ten_steps(walk):
    assert walk.status is StopReason.COMPLETED
    assert walk.num_impacts == 10 and not walk.fell
    assert analyse(walk).mean_velocity == pytest.approx(STEADY_SPEED, abs=0.01)


def test_first_step_is_a_short_pseudo_step(walk):
    assert 0.005 < walk.steps[0].duration < 0.1


def test_samples_are_on_the_1ms_grid_plus_the_event(walk):
    for step in walk.steps:
        grid = step.t[:-1] - step.t[0]
        np.testing.assert_allclose(grid, SAMPLE_PERIOD * np.arange(len(grid)), atol=1e-12)
        assert step.t[-1] == step.t_impact
        assert 0 < step.t[-1] - step.t[-2] <= SAMPLE_PERIOD + 1e-12
        np.testing.assert_array_equal(step.q[-1], step.q_minus)


def test_time_is_absolute_and_steps_join_at_impacts(walk):
    assert walk.t[0] == 0.0
    assert np.all(np.diff(walk.t) >= 0)
    for before, after in zip(walk.steps, walk.steps[1:]):
        assert after.t[0] == before.t_impact
        np.testing.assert_array_equal(after.q[0], before.q_minus[[1, 0, 2]])


def test_impacts_happen_on_the_event_surface(walk):
    for step in walk.steps:
        assert impact_event_value(step.q_minus) == pytest.approx(0.0, abs=1e-9)
        assert impact_event_value(step.q[0]) > 0  # never fires at the start of a step


def test_stance_foot_advances_by_the_step_lengths(walk):
    r0 = [s.r0 for s in walk.steps]
    lengths = [step_length(s.q_minus) for s in walk.steps]
    np.testing.assert_allclose(np.diff(r0), lengths[:-1], atol=1e-12)
    assert r0[0] == 0.0


def test_torques_respect_the_limit(walk):
    assert np.max(np.abs(walk.u)) <= P.torque_limit
    assert np.max(np.abs(walk.u)) == pytest.approx(P.torque_limit)  # the default gait saturates


def test_a_plain_python_controller_gives_the_same_walk(walk):
    pd = VirtualConstraintPD()

    def student_controller(q, dq):
        return pd(q, dq)

    mine = simulate(COURSE_Q0, COURSE_DQ0, student_controller, 10, engine="scipy")
    np.testing.assert_allclose(mine.impact_times, walk.impact_times, atol=1e-12)


def test_a_falling_walker_is_a_result_not_an_exception():
    sol = simulate([0.3, -0.3, 0.6], [0.0, 0.0, 0.0], None, 5)
    assert sol.status is StopReason.FELL and sol.fell
    assert "fell" in sol.message
    assert analyse(sol).fell


def test_standing_still_ends_the_run():
    sol = simulate([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], None, 3)
    assert sol.status is StopReason.STOOD_STILL
    assert sol.duration == pytest.approx(2.0)


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        (dict(q0=[np.nan, 0, 0]), ValueError, "q0"),
        (dict(q0=[True, False, 0.0]), TypeError, "q0"),
        (dict(dq0=[0, 0]), ValueError, "dq0"),
        (dict(num_steps=0), ValueError, r"num_steps must be an integer in \[1, \d+\], got 0"),
        (dict(num_steps=10**9), ValueError, r"num_steps must be an integer in \[1, \d+\]"),
        (dict(num_steps=2.5), TypeError, "num_steps must be an integer"),
        (dict(num_steps="2"), TypeError, "num_steps must be an integer"),
        (dict(num_steps=True), TypeError, "num_steps must be an integer"),
        (dict(controller="pd"), TypeError, "callable"),
        (dict(engine="matlab"), ValueError, r"engine must be one of \('auto', 'compiled', 'scipy'\)"),
        (dict(engine=None), TypeError, "engine must be one of"),
        (dict(rules="course"), TypeError, "rules must be a HybridRules"),
    ],
)
def test_bad_input_raises_clear_errors(kwargs, error, match):
    args = dict(q0=COURSE_Q0, dq0=COURSE_DQ0, controller=None, num_steps=2)
    args.update(kwargs)
    with pytest.raises(error, match=match):
        simulate(**args)


def test_a_controller_returning_nan_is_a_clear_error():
    with pytest.raises(ValueError, match="non-finite"):
        simulate(COURSE_Q0, COURSE_DQ0, lambda q, dq: np.array([np.nan, 0.0]), 2)


def test_other_parameters_change_the_walk(walk):
    longer_legs = BipedParams(l1=0.6, l2=0.6)
    sol = default_walk(num_steps=3, params=longer_legs)
    assert sol.params is longer_legs
    assert not np.allclose(sol.impact_times, walk.impact_times[:3])


def test_has_fallen_reads_the_leg_length_and_the_rules():
    from bipedlab import GROUND_FALL_RULES
    from bipedlab.three_link.rules import has_fallen

    # hip height l1 cos q1: cos 1.1 = 0.45 is below half the leg, cos 1.0 = 0.54 above
    assert has_fallen([1.1, -1.1, 0.0]) and not has_fallen([1.0, -1.0, 0.0])
    assert not has_fallen([1.1, -1.1, 0.0], P, GROUND_FALL_RULES)  # the hip is still above the ground
    assert has_fallen([0.1, -0.1, np.pi / 2]) and not has_fallen([0.1, -0.1, 1.5])
    with pytest.raises(TypeError, match="params"):
        has_fallen([0.1, -0.1, 0.0], P.as_array())


def test_each_steps_hip_velocity_is_the_one_the_metrics_average(walk):
    np.testing.assert_array_equal(np.concatenate([s.hip_velocity for s in walk.steps]), walk.hip_velocity)
    means = [np.mean(s.hip_velocity) for s in walk.steps]
    np.testing.assert_allclose(means, analyse(walk).step_mean_velocities, rtol=1e-12)
    last = walk.steps[-1]
    assert last.hip_velocity[0] == pytest.approx(P.l1 * np.cos(last.q[0, 0]) * last.dq[0, 0], rel=1e-15)
