import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bipedlab import (
    BipedParams,
    forward_kinematics,
    impact_map,
    impulsive_impact,
    kinetic_energy,
    kinetic_energy_loss,
    point_velocities,
    potential_energy,
)

P = BipedParams()
REPORT_Q = np.array([np.pi / 6, -np.pi / 6, np.pi / 10])
REPORT_DQ = np.array([1.0, 0.2, 0.0])
REPORT_LOSS_PERCENT = 27.9  # report, Impact Map question 2 (given to 0.1 %)

half_angle = st.floats(0.02, 0.7)
torso = st.floats(-0.8, 0.8)
rate = st.floats(-6.0, 6.0)
pre_impact = st.tuples(half_angle, torso, rate, rate, rate).map(
    lambda v: (np.array([v[0], -v[0], v[1]]), np.array(v[2:]))
)


def cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def absolute_mass_velocities(q, dq, foot_velocity=np.zeros(2)):
    v = point_velocities(q, dq)
    return [foot_velocity + v.stance_mass, foot_velocity + v.swing_mass, foot_velocity + v.torso_mass]


def test_report_energy_loss_is_reproduced():
    assert 100 * kinetic_energy_loss(REPORT_Q, REPORT_DQ) == pytest.approx(REPORT_LOSS_PERCENT, abs=0.05)


def test_configuration_is_relabelled():
    q_plus, _ = impact_map(REPORT_Q, REPORT_DQ)
    np.testing.assert_array_equal(q_plus, REPORT_Q[[1, 0, 2]])


@given(pre_impact)
def test_angular_momentum_about_the_impact_point_is_conserved(state):
    q_m, dq_m = state
    q_p, dq_p = impact_map(q_m, dq_m)
    masses = (P.m1, P.m2, P.m3)
    before_pts = forward_kinematics(q_m)
    foot = before_pts.swing_foot
    r_before = [before_pts.stance_mass, before_pts.swing_mass, before_pts.torso_mass]
    v_before = absolute_mass_velocities(q_m, dq_m)
    H_before = sum(m * cross(r - foot, v) for m, r, v in zip(masses, r_before, v_before))
    after_pts = forward_kinematics(q_p)  # the new stance foot is the origin of the new frame
    r_after = [after_pts.stance_mass, after_pts.swing_mass, after_pts.torso_mass]
    v_after = absolute_mass_velocities(q_p, dq_p)
    H_after = sum(m * cross(r, v) for m, r, v in zip(masses, r_after, v_after))
    assert H_after == pytest.approx(H_before, rel=1e-10, abs=1e-10)
    # the configuration did not move: the old stance mass is the new swing mass, and so on
    np.testing.assert_allclose(r_after[1], r_before[0] - foot, atol=1e-12)
    np.testing.assert_allclose(r_after[0], r_before[1] - foot, atol=1e-12)


@given(pre_impact)
def test_kinetic_energy_is_never_gained_and_potential_unchanged(state):
    q_m, dq_m = state
    q_p, dq_p = impact_map(q_m, dq_m)
    assert kinetic_energy(q_p, dq_p) <= kinetic_energy(q_m, dq_m) * (1 + 1e-12) + 1e-12
    assert potential_energy(q_p) == pytest.approx(potential_energy(q_m), rel=1e-12, abs=1e-12)


@given(pre_impact)
def test_the_two_impact_routes_agree(state):
    q_m, dq_m = state
    q1, dq1 = impact_map(q_m, dq_m)
    second = impulsive_impact(q_m, dq_m)
    np.testing.assert_allclose(second.q_plus, q1, atol=1e-12)
    np.testing.assert_allclose(second.dq_plus, dq1, rtol=1e-9, atol=1e-9)


@given(pre_impact)
def test_new_stance_foot_is_at_rest_and_mass_velocities_match_the_floating_model(state):
    """Route 2's absolute velocities (old stance foot free) equal route 1's (new stance foot pinned)."""
    q_m, dq_m = state
    q_p, dq_p = impact_map(q_m, dq_m)
    r = impulsive_impact(q_m, dq_m)
    # floating model after impact, in the old labelling: base = old stance foot
    dq_old_labels = dq_p[[1, 0, 2]]
    v_float = point_velocities(q_m, dq_old_labels)
    base = r.old_stance_foot_velocity
    np.testing.assert_allclose(base + v_float.swing_foot, 0.0, atol=1e-9)  # impact foot sticks
    pinned = point_velocities(q_p, dq_p)  # new frame: the new stance foot is pinned
    np.testing.assert_allclose(base + v_float.stance_mass, pinned.swing_mass, atol=1e-9)
    np.testing.assert_allclose(base + v_float.swing_mass, pinned.stance_mass, atol=1e-9)
    np.testing.assert_allclose(base + v_float.torso_mass, pinned.torso_mass, atol=1e-9)
    np.testing.assert_allclose(base + v_float.hip, pinned.hip, atol=1e-9)


def test_no_motion_no_loss():
    assert kinetic_energy_loss([0.3, -0.3, 0.1], [0.0, 0.0, 0.0]) == 0.0


def test_loss_grows_with_step_angle_over_walking_angles():
    # Report Impact Map question 3 (Figure 4): with the torso upright no angle means no loss, and the loss
    # grows with the half inter-leg angle alpha over walking angles. (It peaks near alpha = 0.75 rad and
    # falls beyond: the report's "the larger the angle, the greater the loss" holds only up to there.)
    assert kinetic_energy_loss([0.0, 0.0, 0.0], REPORT_DQ) == pytest.approx(0.0, abs=1e-12)
    losses = [kinetic_energy_loss([a, -a, 0.0], REPORT_DQ) for a in np.linspace(0.0, 0.7, 30)]
    assert np.all(np.diff(losses) > 0)


def test_bad_input_raises():
    with pytest.raises(ValueError, match="dq_minus"):
        impact_map(REPORT_Q, [np.nan, 0, 0])
    with pytest.raises(ValueError, match="q_minus"):
        impact_map([0.1, 0.2], REPORT_DQ)
