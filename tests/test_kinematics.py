import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from bipedlab import BipedParams, UnreachableError, forward_kinematics, inverse_kinematics
from bipedlab.three_link.kinematics import (
    POINT_NAMES,
    hip_velocity,
    point_jacobian,
    point_velocities,
    positions_of_samples,
    step_length,
    swing_foot_height,
    task_space_jacobian,
)

P = BipedParams()
angle = st.floats(-1.2, 1.2)
configs = st.tuples(angle, angle, angle).map(np.array)


def e(a):
    return np.array([np.sin(a), np.cos(a)])


def test_positions_match_the_conventions():
    q = np.array([0.3, -0.25, 0.1])
    pts = forward_kinematics(q)
    hip = P.l1 * e(q[0])
    np.testing.assert_allclose(pts.hip, hip)
    np.testing.assert_allclose(pts.swing_foot, hip - P.l2 * e(q[1]))
    np.testing.assert_allclose(pts.torso_tip, hip + P.l3 * e(q[2]))
    np.testing.assert_allclose(pts.stance_mass, P.l1 / 2 * e(q[0]))
    np.testing.assert_allclose(pts.swing_mass, hip - P.l2 / 2 * e(q[1]))
    np.testing.assert_allclose(pts.torso_mass, hip + P.l3 / 2 * e(q[2]))
    assert swing_foot_height(q) == pytest.approx(pts.swing_foot[1])
    assert step_length(q) == pytest.approx(pts.swing_foot[0])


def test_swing_foot_on_the_ground_in_double_support_and_mid_swing():
    for a in (0.1, 0.35):
        assert swing_foot_height([a, -a, 0.0]) == pytest.approx(0.0, abs=1e-15)
        assert swing_foot_height([a, a, 0.0]) == pytest.approx(0.0, abs=1e-15)


@given(configs)
def test_point_jacobians_against_finite_differences(q):
    eps = 1e-6
    for name in POINT_NAMES:
        J = point_jacobian(name, q)
        fd = np.column_stack([
            (getattr(forward_kinematics(q + eps * ei), name) - getattr(forward_kinematics(q - eps * ei), name)) / (2 * eps)
            for ei in np.eye(3)
        ])
        np.testing.assert_allclose(J, fd, atol=1e-8)


@given(configs)
def test_task_space_jacobian_against_finite_differences(q):
    def task(qq):
        pts = forward_kinematics(qq)
        return np.concatenate((pts.hip, pts.swing_foot, pts.torso_tip))

    eps = 1e-6
    fd = np.column_stack([(task(q + eps * ei) - task(q - eps * ei)) / (2 * eps) for ei in np.eye(3)])
    np.testing.assert_allclose(task_space_jacobian(q), fd, atol=1e-8)


@given(configs, st.tuples(angle, angle, angle).map(np.array))
def test_velocities_are_the_time_derivative_of_positions(q, dq):
    dt = 1e-6
    v = point_velocities(q, dq)
    for name in POINT_NAMES:
        fd = (getattr(forward_kinematics(q + dt * dq), name) - getattr(forward_kinematics(q - dt * dq), name)) / (2 * dt)
        np.testing.assert_allclose(getattr(v, name), fd, atol=1e-8)
    assert hip_velocity(q, dq) == pytest.approx(v.hip[0], abs=1e-12)


@given(configs)
def test_inverse_of_forward_with_hip_and_torso_tip(q):
    pts = forward_kinematics(q)
    q_back = inverse_kinematics(swing_foot=pts.swing_foot, hip=pts.hip, torso_tip=pts.torso_tip)
    np.testing.assert_allclose(q_back, q, atol=1e-9)


@given(st.floats(-0.9, 0.9), st.floats(-0.9, 0.9), angle)
def test_inverse_of_forward_from_the_swing_foot_alone(q1, q2, q3):
    q = np.array([q1, q2, q3])
    pts = forward_kinematics(q)
    foot = pts.swing_foot
    assume(np.hypot(*foot) > 1e-3)
    # The documented branch: the hip on the upper side of the foot-to-foot line.
    normal = np.array([-foot[1], foot[0]])
    normal = normal if normal[1] > 0 else -normal
    assume(pts.hip @ normal > 1e-6)
    np.testing.assert_allclose(inverse_kinematics(swing_foot=foot, torso_angle=q3), q, atol=1e-7)


def test_unreachable_targets_are_clear_errors():
    with pytest.raises(UnreachableError, match="reachable"):
        inverse_kinematics(swing_foot=[1.5, 0.0], torso_angle=0.0)
    with pytest.raises(UnreachableError, match="hip"):
        inverse_kinematics(swing_foot=[0.2, 0.0], hip=[0.1, 0.1], torso_angle=0.0)
    with pytest.raises(UnreachableError, match="torso"):
        inverse_kinematics(swing_foot=[0.0, 0.0], hip=[0.0, 0.5], torso_tip=[0.0, 2.0])
    with pytest.raises(ValueError, match="exactly one"):
        inverse_kinematics(swing_foot=[0.3, 0.0])


@pytest.mark.parametrize("bad, error", [([np.nan, 0, 0], ValueError), ([0, 0], ValueError), ("abc", TypeError),
                                        ([[0, 0, 0]], ValueError), (None, TypeError)])
def test_bad_configurations_raise(bad, error):
    with pytest.raises(error, match="q must be a sequence of 3 real numbers"):
        forward_kinematics(bad)


@pytest.mark.parametrize("tol", [np.nan, -1.0, np.inf, 0.5, "1e-9", None, True])
def test_inverse_kinematics_refuses_bad_tol(tol):
    # tol = nan accepted any distance and returned a wrong pose; tol = -1 blamed the target instead of tol
    with pytest.raises((ValueError, TypeError), match="tol") as info:
        inverse_kinematics(swing_foot=[0.3, 0.0], hip=[0.15, 0.4770], torso_angle=0.0, tol=tol)
    assert not isinstance(info.value, UnreachableError)


def test_inverse_kinematics_with_nan_tol_used_to_accept_a_wrong_hip():
    # the hip below is 0.2 m from the stance foot, not l1 = 0.5 m: no pose reaches it whatever tol says
    with pytest.raises(UnreachableError, match="hip"):
        inverse_kinematics(swing_foot=[0.3, 0.0], hip=[0.0, 0.2], torso_angle=0.0, tol=1e-6)


@pytest.mark.parametrize("kwargs, name", [
    (dict(torso_angle=np.nan), "torso_angle"), (dict(torso_angle="up"), "torso_angle"),
    (dict(torso_angle=0.0, params="default"), "params"),
])
def test_inverse_kinematics_bad_arguments_name_themselves(kwargs, name):
    with pytest.raises((ValueError, TypeError), match=name):
        inverse_kinematics(swing_foot=[0.3, 0.0], **kwargs)


@pytest.mark.parametrize("bad", [[True, False, True], ["0.1", "0.2", "0.3"], np.array([1, 0, 1], dtype=bool)])
def test_booleans_and_strings_are_not_angles(bad):
    # they used to become 1 rad / 0.1 rad silently; a wrong type is a TypeError
    with pytest.raises(TypeError, match="q must be a sequence of 3 real numbers"):
        forward_kinematics(bad)


def test_overflow_is_an_error_not_a_silent_nan():
    from bipedlab import forward_dynamics, kinetic_energy_loss

    with pytest.raises(ValueError, match="overflow"):
        kinetic_energy_loss([1e300, 0.0, 0.0], [1e300, 0.0, 0.0])  # returned nan
    with pytest.raises(ValueError, match="forward_dynamics overflowed"):
        forward_dynamics([0.3, -0.3, 0.0], [1e300, 0.0, 0.0])  # returned +-inf


def test_rule_formulas_are_the_kinematics_on_arrays_and_in_compiled_code():
    from bipedlab.three_link import rules

    rng = np.random.default_rng(3)
    q = rng.uniform(-1.2, 1.2, (5, 3))
    dq = rng.uniform(-3, 3, (5, 3))
    for qi, dqi, z_swf, x_swf, v_hip in zip(q, dq, swing_foot_height(q), step_length(q), hip_velocity(q, dq)):
        pts = forward_kinematics(qi)
        assert z_swf == pytest.approx(pts.swing_foot[1], abs=1e-14)
        assert x_swf == pytest.approx(pts.swing_foot[0], abs=1e-14)
        assert v_hip == pytest.approx(point_velocities(qi, dqi).hip[0], abs=1e-13)
        clearance = rules.impact_event_kernel(qi[0], qi[1], P.l1, P.l2, 0.01, 1e-4)
        assert clearance == pytest.approx(z_swf + 0.01 * np.cos(qi[0]) + 1e-4, abs=1e-15)
        assert rules.hip_velocity_kernel(qi[0], dqi[0], P.l1) == pytest.approx(v_hip, abs=1e-15)
        assert rules.hip_x_kernel(2.0, qi[0], P.l1) == pytest.approx(2.0 + pts.hip[0], abs=1e-14)


def test_motor_power_is_the_power_of_b_u():
    from bipedlab.three_link import rules

    B = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]])  # report eq. 4
    rng = np.random.default_rng(4)
    for u, dq in zip(rng.uniform(-30, 30, (5, 2)), rng.uniform(-3, 3, (5, 3))):
        p1, p2 = rules.motor_powers(u[0], u[1], *dq)
        assert p1 == pytest.approx(u[0] * (dq[0] - dq[2]), abs=1e-12)
        assert p2 == pytest.approx(u[1] * (dq[1] - dq[2]), abs=1e-12)
        assert p1 + p2 == pytest.approx(dq @ B @ u, abs=1e-12)
        assert rules.motor_powers_kernel(u[0], u[1], *dq) == pytest.approx((p1, p2), abs=1e-15)


def test_positions_of_samples_are_forward_kinematics_of_each_configuration():
    rng = np.random.default_rng(7)
    q = rng.uniform(-1.2, 1.2, size=(9, 3))
    many = positions_of_samples(q)
    assert many.shape == (9, 6, 2)
    for i in range(len(q)):
        np.testing.assert_array_equal(many[i], forward_kinematics(q[i]).as_array())  # the same function
    assert positions_of_samples(np.zeros((0, 3))).shape == (0, 6, 2)
    with pytest.raises(ValueError, match="q"):
        positions_of_samples([[0.0, np.nan, 0.0]])
    with pytest.raises(ValueError, match="q"):
        positions_of_samples([0.1, 0.2, 0.3])  # one configuration: forward_kinematics' job
