"""bipedlab.analysis.contact: the ground reaction and the impact impulses the pinned stance foot needs."""
import numpy as np
import pytest

import bipedlab
from bipedlab import Push, VMCOscillators, simulate
from bipedlab.analysis.contact import (RUBBER_ON_CONCRETE, contact_feasibility, impact_contact,
                                       stance_foot_force)
from bipedlab.simulation.hybrid import COURSE_DQ0, COURSE_Q0
from bipedlab.three_link.dynamics import MASS_POINTS
from bipedlab.three_link.impact import impulsive_impact
from bipedlab.three_link.kinematics import point_velocities

PUSH = Push((100.0, 0.0), start=1.0, duration=0.2)


@pytest.fixture(scope="module")
def pd_walk():
    return bipedlab.default_walk(num_steps=6)


@pytest.fixture(scope="module")
def pushed_vmc():
    return simulate(COURSE_Q0, COURSE_DQ0, VMCOscillators(), 8, push=PUSH)


def momentum_velocity(q, dq, p):
    """Centre-of-mass velocity from the package's point velocities (a second route to J_c dq)."""
    v = point_velocities(q, dq, p)
    masses = {"stance_mass": p.m1, "swing_mass": p.m2, "torso_mass": p.m3}
    return sum(masses[n] * getattr(v, n) for n in MASS_POINTS) / (p.m1 + p.m2 + p.m3)


def finite_difference_force(step, p, push=None, stride=2):
    """F = m a_c + (0, m g) - F_push with a_c the central difference of the CoM velocity over the samples."""
    velocity = np.array([momentum_velocity(q, dq, p) for q, dq in zip(step.q, step.dq)])
    mass = p.m1 + p.m2 + p.m3
    index = np.arange(stride, len(step.t) - 1 - stride)
    # where the torque bends or jumps (saturation, the VMC gate) a difference over 2 stride ms cannot follow
    bend = np.abs(step.u[index + stride] - 2 * step.u[index] + step.u[index - stride]).max(axis=1)
    index = index[bend < 0.2]
    span = step.t[index + stride] - step.t[index - stride]
    a = (velocity[index + stride] - velocity[index - stride]) / span[:, None]
    force = mass * a + np.array([0.0, mass * p.g])
    if push is not None:
        force -= np.outer((step.t[index] >= push.start) & (step.t[index] < push.end), push.force)
    return index, force


def test_standing_still_upright_the_floor_carries_the_weight():
    p = bipedlab.BipedParams()
    force = stance_foot_force([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], params=p)
    np.testing.assert_allclose(force, [0.0, (p.m1 + p.m2 + p.m3) * p.g], atol=1e-9)


def test_a_push_on_a_robot_at_rest_is_levered_by_the_floor():
    # upright, at rest, no torques, 100 N forward at the hip: the free hinges carry only axial (vertical)
    # forces into the swing leg and the torso, so only the stance leg's mass m1 at l1 / 2 moves at first:
    # F l1 = m1 (l1 / 2)^2 alpha gives m a_c = m1 alpha l1 / 2 = 2 F, so the floor adds F forward
    p = bipedlab.BipedParams()
    force = stance_foot_force([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], params=p, push_force=(100.0, 0.0))
    np.testing.assert_allclose(force, [100.0, (p.m1 + p.m2 + p.m3) * p.g], atol=1e-9)


def test_the_force_matches_a_finite_difference_of_the_momentum(pd_walk):
    p = pd_walk.params
    report = contact_feasibility(pd_walk)
    for k, step in enumerate(pd_walk.steps[1:4], start=1):
        index, expected = finite_difference_force(step, p)
        assert len(index) > 0.8 * len(step.t)  # most of the step is compared
        computed = report.force[report.step_index == k][index]
        np.testing.assert_allclose(computed, expected, atol=1.0)  # [N], against forces of ~250 N


def test_the_push_enters_the_force(pushed_vmc):
    p = pushed_vmc.params
    report = contact_feasibility(pushed_vmc, push=PUSH)
    unaware = contact_feasibility(pushed_vmc)
    checked = 0
    for k, step in enumerate(pushed_vmc.steps):
        if step.t[0] < PUSH.end and step.t[-1] > PUSH.start and len(step.t) > 20:
            index, expected = finite_difference_force(step, p, PUSH)
            inside = (step.t[index] > PUSH.start + 0.003) & (step.t[index] < PUSH.end - 0.003)
            computed = report.force[report.step_index == k][index]
            np.testing.assert_allclose(computed[inside], expected[inside], atol=2.0)
            checked += inside.sum()
    assert checked > 100
    assert np.max(np.abs(report.force - unaware.force)) > 20.0  # without the push the force is wrong


def test_the_impulse_and_lift_off_match_the_floating_model(pd_walk):
    p = pd_walk.params
    for step in pd_walk.steps:
        ours = impact_contact(step.q_minus, step.dq_minus, p)
        floating = impulsive_impact(step.q_minus, step.dq_minus, p)
        np.testing.assert_allclose(ours.impulse, floating.ground_impulse, atol=1e-9)
        np.testing.assert_allclose(ours.old_foot_velocity, floating.old_stance_foot_velocity, atol=1e-9)


def test_the_pd_gait_keeps_its_foot_down_but_its_impacts_drive_the_old_foot_into_the_floor(pd_walk):
    gait = contact_feasibility(pd_walk).from_step(1)
    assert gait.min_normal_force > 150.0
    assert gait.peak_friction_ratio < RUBBER_ON_CONCRETE
    assert gait.impulse_pushes.all()
    assert not gait.old_foot_lifts[1:].any()  # steady impacts: the old foot would sink (v_z < 0)
    assert not gait.feasible()


def test_the_vmc_gait_needs_the_floor_to_pull():
    walk = simulate(COURSE_Q0, COURSE_DQ0, VMCOscillators(), 10)
    gait = contact_feasibility(walk).from_step(1)
    assert gait.min_normal_force < 0 and gait.peak_friction_ratio == np.inf and not gait.feasible(10.0)


def test_from_step_and_feasible_refuse_bad_input(pd_walk):
    report = contact_feasibility(pd_walk)
    with pytest.raises(ValueError, match="first"):
        report.from_step(len(pd_walk.steps))
    with pytest.raises(TypeError, match="first"):
        report.from_step(1.0)
    with pytest.raises(ValueError, match="friction"):
        report.feasible(-0.1)
    with pytest.raises(TypeError, match="friction"):
        report.feasible("0.8")
    with pytest.raises(TypeError, match="Solution"):
        contact_feasibility(pd_walk.q)
    with pytest.raises(TypeError, match="push"):
        contact_feasibility(pd_walk, push=[1.0])
