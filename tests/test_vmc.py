"""The virtual-oscillator controller (report eq. 18-27) against an independent numpy evaluation."""
import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from bipedlab import COURSE_DQ0, COURSE_Q0, BipedParams, StopReason, simulate
from bipedlab.controllers.base import compiled_law_of
from bipedlab.controllers.vmc import (
    B_PINV,
    INPUT_MATRIX,
    VMCNoGate,
    VMCOppositeGate,
    VMCOscillators,
    critical_stiffness,
    equivalent_oscillator,
    input_pseudo_inverse,
    vmc_law,
)
from bipedlab.three_link.kinematics import task_space_jacobian

P = BipedParams()

angles = st.floats(-1.2, 1.2)
rates = st.floats(-10.0, 10.0)
gain_sets = st.builds(
    VMCOscillators,
    b_h=st.floats(0.0, 200.0), b_s=st.floats(0.0, 200.0), b_t=st.floats(0.0, 200.0),
    q_target_1=st.floats(-0.6, 0.6), q_target_2=st.floats(-0.6, 0.6), q_target_3=st.floats(-0.3, 0.3),
    sigma_swf=st.floats(0.02, 0.5), f_lift=st.floats(0.0, 200.0), q1_lift_trigger=st.floats(-0.6, 0.0),
)


def reference_forces(c: VMCOscillators, q, dq, p: BipedParams = P) -> np.ndarray:
    """Eq. 22, 24, 26 typed in again from the report, with k from b by eq. 27 solved by hand."""
    q1, q2, q3 = q
    k_h = c.b_h**2 / (p.m1 * p.l1) + p.m1 * p.g / 2
    k_s = c.b_s**2 / (p.m2 * p.l2) - p.m2 * p.g / 2
    k_t = c.b_t**2 / (p.m3 * p.l3) + p.m3 * p.g / 2
    a_h = k_h * (q1 - c.q_target_1) + c.b_h * dq[0]
    a_s = k_s * (q2 - c.q_target_2) + c.b_s * dq[1]
    a_t = k_t * (q3 - c.q_target_3) + c.b_t * dq[2]
    f_h = (q1 < 0) * np.array([-a_h * np.cos(q1), a_h * np.sin(q1)])
    two_s2 = 2 * c.sigma_swf**2
    with np.errstate(over="ignore"):  # exp overflows to inf far from the switch: weight 0, as it should
        lift = 1 / (1 + np.exp((q1 - c.q1_lift_trigger) / two_s2))
        sync = 1 / (1 + np.exp(-q1 / two_s2))
    f_swf = lift * np.array([0.0, c.f_lift]) + sync * np.array([a_s * np.cos(q2), -a_s * np.sin(q2)])
    f_t = np.array([-a_t * np.cos(q3), a_t * np.sin(q3)])
    return np.concatenate((f_h, f_swf, f_t))


def reference_torques(c, q, dq, p=P):
    """u = pinv(B) J^T F with numpy's pinv and the sympy-derived Jacobian (eq. 18, 23)."""
    return np.linalg.pinv(INPUT_MATRIX) @ task_space_jacobian(q, p).T @ reference_forces(c, q, dq, p)


@settings(max_examples=150, deadline=None)
@given(c=gain_sets, q1=angles, q2=angles, q3=angles, dq1=rates, dq2=rates, dq3=rates)
def test_law_matches_an_independent_evaluation(c, q1, q2, q3, dq1, dq2, dq3):
    q, dq = np.array([q1, q2, q3]), np.array([dq1, dq2, dq3])
    np.testing.assert_allclose(c.task_forces(q, dq), reference_forces(c, q, dq), rtol=1e-9, atol=1e-9)
    expected = reference_torques(c, q, dq)
    np.testing.assert_allclose(c.unclipped_torques(q, dq), expected, rtol=1e-9, atol=1e-7)
    np.testing.assert_allclose(c(q, dq), np.clip(expected, -P.torque_limit, P.torque_limit), rtol=1e-9, atol=1e-7)


def test_law_uses_the_model_parameters():
    heavy = BipedParams(m3=25.0, l3=0.4, torque_limit=1e5)
    c, q, dq = VMCOscillators(), np.array([-0.2, 0.25, 0.05]), np.array([1.0, -2.0, 0.5])
    np.testing.assert_allclose(c(q, dq, heavy), reference_torques(c, q, dq, heavy), rtol=1e-9)
    assert not np.allclose(c(q, dq, heavy), c(q, dq))


def test_torques_are_clipped_to_the_model_limit():
    c = VMCOscillators()
    q, dq = np.array(COURSE_Q0), np.array(COURSE_DQ0)
    raw = c.unclipped_torques(q, dq)
    assert np.all(np.abs(raw) > P.torque_limit)  # the course start saturates both torques
    np.testing.assert_array_equal(c(q, dq), np.sign(raw) * P.torque_limit)
    np.testing.assert_array_equal(c(q, dq, BipedParams(torque_limit=5.0)), np.sign(raw) * 5.0)


def test_pseudo_inverse_of_B():
    np.testing.assert_allclose(B_PINV, np.array([[2, -1, -1], [-1, 2, -1]]) / 3, atol=1e-15)
    np.testing.assert_allclose(B_PINV, np.linalg.pinv(INPUT_MATRIX), atol=1e-14)
    np.testing.assert_allclose(B_PINV @ INPUT_MATRIX, np.eye(2), atol=1e-15)
    # B B+ is the orthogonal projector onto range(B) = the torques orthogonal to (1, 1, 1)
    proj = INPUT_MATRIX @ B_PINV
    np.testing.assert_allclose(proj, proj.T, atol=1e-15)
    np.testing.assert_allclose(proj @ proj, proj, atol=1e-15)
    rng = np.random.default_rng(0)
    for u in rng.normal(size=(5, 2)):
        tau = INPUT_MATRIX @ u
        np.testing.assert_allclose(proj @ tau, tau, atol=1e-14)
    np.testing.assert_allclose(proj @ np.ones(3), 0.0, atol=1e-15)
    with pytest.raises(np.linalg.LinAlgError):
        input_pseudo_inverse(np.array([[1.0, 1.0], [1.0, 1.0], [0.0, 0.0]]))


@pytest.mark.parametrize("b", [0.0, 1.0, 37.5, 100.0, 250.0])
def test_critical_damping_discriminant_is_zero(b):
    for m, l, s in ((P.m1, P.l1, 1.0), (P.m2, P.l2, -1.0), (P.m3, P.l3, 1.0)):
        m_sys, b_sys, k_sys = equivalent_oscillator(b, m, l, P.g, s)
        assert m_sys == pytest.approx(m * (l / 2) ** 2)
        assert b_sys == pytest.approx(b * l)
        assert b_sys**2 - 4 * m_sys * k_sys == pytest.approx(0.0, abs=1e-9 * max(1.0, b_sys**2))
        assert k_sys == pytest.approx(b * b / m)  # k_sys = b^2 / m; the report's table prints k, not k_sys
        if b > 0:  # a double real root: tau = 2 m_sys / b_sys (eq. 27)
            roots = np.roots([m_sys, b_sys, k_sys])
            np.testing.assert_allclose(roots, -b_sys / (2 * m_sys), rtol=1e-6)
            tau = 2 * m_sys / b_sys
            assert k_sys / m_sys - 1 / tau**2 == pytest.approx(0.0, abs=1e-9 * k_sys / m_sys)


def test_critical_stiffness_equals_the_sympy_solution_and_the_report_table():
    b, m, l, g, k = sp.symbols("b m l g k", positive=True)
    for s in (1, -1):
        k_sys = k * l - s * m * g * l / 2
        solution = sp.solve(sp.Eq((b * l) ** 2, 4 * m * (l / 2) ** 2 * k_sys), k)[0]
        report = (2 * b**2 + s * g * l * m**2) / (2 * l * m)  # the report's "k_sys" column
        assert sp.simplify(solution - report) == 0
        assert sp.simplify(solution - critical_stiffness(b, m, l, g, s)) == 0


def test_gate_is_q1_negative():
    """Eq. 24: f_h only acts while q1 < 0 (hip behind the stance foot)."""
    c = VMCOscillators()
    assert np.all(c.task_forces([0.05, 0.0, 0.0], [1.0, 0.0, 0.0])[:2] == 0.0)
    assert np.all(c.task_forces([-0.05, 0.0, 0.0], [1.0, 0.0, 0.0])[:2] != 0.0)


def test_parameters_and_report_sets():
    assert VMCOscillators.parameter_names() == (
        "b_h", "b_s", "b_t", "q_target_1", "q_target_2", "q_target_3", "sigma_swf", "f_lift", "q1_lift_trigger")
    c0 = VMCOscillators.report_initial()
    np.testing.assert_allclose(c0.parameter_vector(), [100, 100, 100, math.pi / 9, -math.pi / 9, 0.0,
                                                       math.pi / 18, 100, -math.pi / 12])
    assert VMCOscillators().q_target_1 == 0.3227 and VMCOscillators().q1_lift_trigger == -0.2187
    with pytest.raises(ValueError, match="sigma_swf"):
        VMCOscillators(sigma_swf=0.0)
    with pytest.raises(ValueError, match="b_s"):
        VMCOscillators(b_s=-1.0)
    with pytest.raises(TypeError, match="f_lift"):
        VMCOscillators(f_lift="100")
    with pytest.raises(ValueError, match="q_target_1"):
        VMCOscillators(q_target_1=float("nan"))


def test_runs_on_the_compiled_path():
    lookup = compiled_law_of(VMCOscillators())
    assert lookup.law is vmc_law and lookup.gains.shape == (9,)


def test_opposite_gate_sign_falls_and_report_sign_walks():
    walks = simulate(COURSE_Q0, COURSE_DQ0, VMCOscillators(), 10)
    assert walks.status is StopReason.COMPLETED
    for variant in (VMCOppositeGate(), VMCNoGate()):
        run = simulate(COURSE_Q0, COURSE_DQ0, variant, 10)
        assert run.status is StopReason.FELL


@pytest.mark.parametrize("engine, controller", [
    ("compiled", VMCOscillators()), ("scipy", VMCOscillators()), ("compiled", VMCOscillators.report_initial())],
    ids=["optimised-compiled", "optimised-scipy", "initial-compiled"])
@pytest.mark.slow
def test_report_sets_walk_100_steps_from_the_course_start(engine, controller):
    run = simulate(COURSE_Q0, COURSE_DQ0, controller, 100, engine=engine)
    assert run.status is StopReason.COMPLETED and run.num_impacts == 100
