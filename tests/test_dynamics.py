import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from bipedlab import (
    BipedParams,
    coriolis_matrix,
    forward_dynamics,
    forward_kinematics,
    gravity_vector,
    input_matrix,
    kinetic_energy,
    mass_matrix,
    point_velocities,
    potential_energy,
    symbolic_model,
    total_energy,
)
from bipedlab.three_link.dynamics import swing_rhs

P = BipedParams()
angle = st.floats(-1.3, 1.3)
rate = st.floats(-5.0, 5.0)
configs = st.tuples(angle, angle, angle).map(np.array)
rates = st.tuples(rate, rate, rate).map(np.array)


def kinetic_energy_from_points(q, dq, p=P):
    v = point_velocities(q, dq, p)
    return 0.5 * (p.m1 * v.stance_mass @ v.stance_mass + p.m2 * v.swing_mass @ v.swing_mass + p.m3 * v.torso_mass @ v.torso_mass)


def potential_energy_from_points(q, p=P):
    pts = forward_kinematics(q, p)
    return p.g * (p.m1 * pts.stance_mass[1] + p.m2 * pts.swing_mass[1] + p.m3 * pts.torso_mass[1])


@given(configs)
def test_mass_matrix_symmetric_positive_definite(q):
    M = mass_matrix(q)
    np.testing.assert_allclose(M, M.T, atol=1e-14)
    assert np.linalg.eigvalsh(M).min() > 1e-4


@given(configs, rates)
def test_kinetic_energy_is_half_dq_M_dq_of_the_point_masses(q, dq):
    expected = kinetic_energy_from_points(q, dq)
    assert 0.5 * dq @ mass_matrix(q) @ dq == pytest.approx(expected, rel=1e-12, abs=1e-12)
    assert kinetic_energy(q, dq) == pytest.approx(expected, rel=1e-12, abs=1e-12)
    assert potential_energy(q) == pytest.approx(potential_energy_from_points(q), rel=1e-12, abs=1e-12)


@given(configs)
def test_gravity_is_the_gradient_of_the_potential(q):
    eps = 1e-6
    fd = [(potential_energy(q + eps * ei) - potential_energy(q - eps * ei)) / (2 * eps) for ei in np.eye(3)]
    np.testing.assert_allclose(gravity_vector(q), fd, atol=1e-7)


@given(configs, rates)
def test_mdot_minus_two_c_is_skew_symmetric(q, dq):
    dt = 1e-6
    M_dot = (mass_matrix(q + dt * dq) - mass_matrix(q - dt * dq)) / (2 * dt)
    N = M_dot - 2 * coriolis_matrix(q, dq)
    np.testing.assert_allclose(N, -N.T, atol=1e-7)


@pytest.mark.slow
@given(configs, rates, st.tuples(st.floats(-30, 30), st.floats(-30, 30)).map(np.array))
def test_forward_dynamics_solves_the_equation_of_motion(q, dq, u):
    ddq = forward_dynamics(q, dq, u)
    residual = mass_matrix(q) @ ddq + coriolis_matrix(q, dq) @ dq + gravity_vector(q) - input_matrix() @ u
    np.testing.assert_allclose(residual, 0.0, atol=1e-9)


def test_input_matrix_is_the_virtual_work_of_the_hip_motors():
    # dW = u1 (dq1 - dq3) + u2 (dq2 - dq3) for every virtual displacement
    rng = np.random.default_rng(0)
    for _ in range(5):
        u, dq = rng.normal(size=2), rng.normal(size=3)
        assert (input_matrix() @ u) @ dq == pytest.approx(u[0] * (dq[0] - dq[2]) + u[1] * (dq[1] - dq[2]))


@pytest.mark.slow
def test_passive_swing_conserves_energy_tightly():
    x0 = np.array([0.2, -0.2, 0.1, 1.0, 0.0, 0.0])
    sol = solve_ivp(swing_rhs(), (0.0, 1.0), x0, method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True)
    energies = [total_energy(x[:3], x[3:]) for x in sol.sol(np.linspace(0, 1, 200)).T]
    assert np.ptp(energies) / abs(energies[0]) < 1e-8


@settings(max_examples=15)
@given(st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)),
       st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(-2, 2)))
@pytest.mark.slow
def test_passive_swing_conserves_energy_from_any_start(q0, dq0):
    x0 = np.array([*q0, *dq0])
    sol = solve_ivp(swing_rhs(), (0.0, 0.25), x0, method="DOP853", rtol=1e-11, atol=1e-12)
    e0, e1 = total_energy(x0[:3], x0[3:]), total_energy(sol.y[:3, -1], sol.y[3:, -1])
    assert abs(e1 - e0) < 1e-7 * max(1.0, abs(e0))


def test_work_of_the_motors_equals_the_energy_change():
    # Power balance d(T+V)/dt = (B u) . dq is an independent check of the Lagrangian and of B's sign.
    def controller(q, dq):
        return np.array([10.0 * np.sin(q[2]), -5.0 + dq[1]])

    rhs = swing_rhs(controller=controller)
    B = input_matrix()

    def augmented(t, x):
        dx = rhs(t, x[:6])
        return np.append(dx, (B @ np.clip(controller(x[:3], x[3:6]), -30, 30)) @ x[3:6])

    x0 = np.array([0.1, -0.1, 0.05, 0.5, 0.0, 0.3, 0.0])
    sol = solve_ivp(augmented, (0.0, 0.5), x0, method="DOP853", rtol=1e-11, atol=1e-12)
    x = sol.y[:, -1]
    energy_gain = total_energy(x[:3], x[3:6]) - total_energy(x0[:3], x0[3:6])
    assert abs(energy_gain) > 0.1  # the motors did real work
    assert energy_gain == pytest.approx(x[6], rel=1e-7)


def test_symbolic_model_is_derived_once():
    assert symbolic_model() is symbolic_model()
    s = symbolic_model()
    assert s.M.shape == (3, 3) and s.C.shape == (3, 3) and s.G.shape == (3, 1) and s.B.shape == (3, 2)


def test_parameters_are_used():
    heavy = BipedParams(m3=34.0)
    q = np.array([0.1, -0.1, 0.2])
    assert mass_matrix(q, heavy)[2, 2] == pytest.approx(2 * mass_matrix(q)[2, 2])


@pytest.mark.parametrize(
    "call",
    [
        lambda: mass_matrix([np.nan, 0, 0]),
        lambda: forward_dynamics([0, 0, 0], [0, np.inf, 0]),
        lambda: forward_dynamics([0, 0, 0], [0, 0, 0], [1, 2, 3]),
        lambda: coriolis_matrix([0, 0], [0, 0, 0]),
    ],
)
def test_bad_states_raise_clear_errors(call):
    with pytest.raises(ValueError, match="must"):
        call()


def test_params_must_be_biped_params():
    with pytest.raises(TypeError, match="BipedParams"):
        mass_matrix([0, 0, 0], {"m1": 7})
