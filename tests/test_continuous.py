"""The continuous five-coordinate model (report section 3.2): kinematics, M, C, G, B, contact, simulation."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bipedlab.three_link import dynamics; from bipedlab.three_link import kinematics
from bipedlab import continuous as c
from bipedlab.three_link.rules import COURSE_RULES, GROUND_FALL_RULES

RNG = np.random.default_rng(11)
RODS = c.DEFAULT_CONTINUOUS_PARAMS
POINT = c.REPORT_PARAMS


def random_q(rng, n=5):
    return [np.concatenate((rng.uniform(-1, 1, 2), rng.uniform(-1.2, 1.2, 3))) for _ in range(n)]


def test_mass_matrix_symmetric_positive_definite_with_rods():
    for q in random_q(RNG, 8) + [np.zeros(5)]:
        M = c.mass_matrix(q, RODS)
        assert np.allclose(M, M.T, atol=1e-12)
        assert np.linalg.eigvalsh(M).min() > 1e-3


def test_point_masses_singular_when_links_parallel():
    """Report's point masses: det M = 0 exactly when q1 = q2 = q3 (mod pi); regular otherwise."""
    for angle in (0.0, 0.3, -0.7):
        q = [0.1, 0.5, angle, angle, angle]
        assert abs(c.mass_matrix_determinant(q, POINT)) < 1e-9
        assert c.mass_matrix_determinant(q, RODS) > 1e-2
    q = [0.0, 0.5, 0.0, 0.0, math.pi]  # torso antiparallel: still parallel links
    assert abs(c.mass_matrix_determinant(q, POINT)) < 1e-9
    assert c.mass_matrix_determinant([0.0, 0.5, 0.2, -0.2, 0.1], POINT) > 1e-4


def test_com_coordinates_decouple_translation_and_gravity():
    """In the coordinates of eq. 30, M = blockdiag(m I, M_qq) and G = [0, m g, 0, 0, 0]."""
    m = RODS.total_mass
    for q in random_q(RNG, 3):
        M = c.mass_matrix(q, RODS)
        assert np.allclose(M[:2, :2], m * np.eye(2))
        assert np.allclose(M[:2, 2:], 0.0)
        assert np.allclose(c.gravity_vector(q, RODS), [0.0, m * RODS.biped.g, 0.0, 0.0, 0.0])


def report_printed_M_G(q, p):
    """The matrices printed in report section 3.2.2 (transcribed as printed)."""
    b = p.biped
    m1, m2, m3, l1, l2, l3, g = b.as_tuple()
    _, _, q1, q2, q3 = q
    m = m1 + m2 + m3
    M = np.array([
        [m, 0, l1 * m1 * math.cos(q1) / 2, l2 * m2 * math.cos(q2) / 2, -l3 * m3 * math.cos(q3) / 2],
        [0, m, -l1 * m1 * math.sin(q1) / 2, -l2 * m2 * math.sin(q2) / 2, l3 * m3 * math.sin(q3) / 2],
        [l1 * m1 * math.cos(q1) / 2, -l1 * m1 * math.sin(q1) / 2, l1**2 * m1 / 4, 0, 0],
        [l2 * m2 * math.cos(q2) / 2, -l2 * m2 * math.sin(q2) / 2, 0, l2**2 * m2 / 4, 0],
        [-l3 * m3 * math.cos(q3) / 2, l3 * m3 * math.sin(q3) / 2, 0, 0, l3**2 * m3 / 4],
    ])
    G = np.array([0, g * m, -g * l1 * m1 * math.sin(q1) / 2, -g * l2 * m2 * math.sin(q2) / 2,
                  g * l3 * m3 * math.sin(q3) / 2])
    return M, G


def test_report_matrices_are_hip_base_with_reversed_links():
    """The printed M, G equal the hip-base matrices at q_i + pi (to 1e-12), not the CoM ones of eq. 30."""
    for q in random_q(RNG, 4):
        M_rep, G_rep = report_printed_M_G(q, POINT)
        shifted = np.asarray(q, dtype=float) + np.array([0, 0, math.pi, math.pi, math.pi])
        M_hip, G_hip = c.hip_base_matrices(shifted, POINT)
        assert np.allclose(M_hip, M_rep, atol=1e-12)
        assert np.allclose(G_hip, G_rep, atol=1e-12)
        # ... and they are not the matrices of the coordinates the report states (eq. 30).
        assert not np.allclose(c.mass_matrix(q, POINT), M_rep, atol=1e-3)


def test_jacobians_match_finite_differences():
    h = 1e-6
    legs = [0.45, 0.5]
    for q in random_q(RNG, 3):
        for name in c.JACOBIAN_POINTS:
            J = c.point_jacobian(name, q, RODS, legs)
            fd = np.empty((2, 5))
            for j in range(5):
                dq = np.zeros(5)
                dq[j] = h
                plus = getattr(c.forward_kinematics(q + dq, RODS, legs), name)
                minus = getattr(c.forward_kinematics(q - dq, RODS, legs), name)
                fd[:, j] = (plus - minus) / (2 * h)
            assert np.allclose(J, fd, atol=1e-8), name


def test_centre_of_mass_is_the_base_coordinate():
    for q in random_q(RNG, 3):
        assert np.allclose(c.forward_kinematics(q, RODS).com, q[:2], atol=1e-12)


def test_coriolis_skew_property():
    """M_dot - 2C is skew-symmetric (Christoffel form)."""
    h = 1e-6
    for q in random_q(RNG, 2):
        dq = RNG.normal(size=5)
        M_dot = (c.mass_matrix(q + h * dq, RODS) - c.mass_matrix(q - h * dq, RODS)) / (2 * h)
        S = M_dot - 2 * c.coriolis_matrix(q, dq, RODS)
        assert np.allclose(S, -S.T, atol=1e-6)


@pytest.mark.parametrize("params", [RODS, POINT], ids=["rods", "point"])
def test_energy_conserved_in_flight_without_torque(params):
    """High above the ground (no contact force) with u = 0, T + V is conserved (rel. 1e-7 over 0.5 s)."""
    x0 = np.concatenate(([0.0, 5.0, 0.3, -0.4, 0.2], [0.5, 2.0, 3.0, -2.0, 1.0], [0.5, 0.5]))
    f = c.numpy_rhs(params)
    sol = solve_ivp(f, (0, 0.5), x0, method="DOP853", rtol=1e-11, atol=1e-11, t_eval=np.linspace(0, 0.5, 11))
    assert np.abs(c.ground_forces(sol.y[:, -1], params)).max() < 1e-6
    energy = [c.total_energy(x[:5], x[5:10], params) for x in sol.y.T]
    assert np.ptp(energy) / abs(energy[0]) < 1e-7
    # and the same with the CVODES plant used everywhere else
    s = c.simulate_continuous(x0, None, 0.5, params, rtol=1e-10, atol=1e-12)
    assert np.ptp(s.energy()) / abs(energy[0]) < 1e-6


def test_ground_force_law():
    p = RODS
    # far above: nothing; at rest at the static depth: the load; saturation at force_limit
    high = c.standing_state(p)
    high[1] += 0.2
    assert np.abs(c.ground_forces(high, p)).max() < 1e-6
    x = c.standing_state(p)
    assert np.allclose(c.ground_forces(x, p)[:, 1], p.total_mass * p.biped.g / 2, rtol=1e-9)
    fast_down = x.copy()
    fast_down[6] = -5.0
    assert np.allclose(c.ground_forces(fast_down, p)[:, 1], p.force_limit)
    # eq. 49: the vertical damper does not act on a foot moving up; eq. 46 does
    up = x.copy()
    up[6] = 0.01
    f49 = c.ground_forces(up, p)[0, 1]
    f46 = c.ground_forces(up, p.replace(damper="two_sided"))[0, 1]
    assert f49 == pytest.approx(p.total_mass * p.biped.g / 2, rel=1e-9)
    assert f46 < f49 - 100.0
    # horizontal damper opposes slip
    slip = x.copy()
    slip[5] = 0.001
    assert np.all(c.ground_forces(slip, p)[:, 0] < -1.0)


def test_passive_drop_feet_neither_slip_nor_sink():
    """Figure 18: dropped from 2 cm with u = 0 the feet land, stay within a few mm and do not bounce."""
    x0 = c.standing_state(RODS, q_legs=0.2, settle=False)
    x0[1] += 0.02
    s = c.simulate_continuous(x0, None, 0.5, RODS)
    pts = s.points()
    for foot in ("foot1", "foot2"):
        z = pts[foot][:, 1]
        assert z.min() > -0.005  # sinks less than 5 mm
        assert np.ptp(pts[foot][:, 0]) < 0.01  # slips less than 1 cm
        after = z[s.t > 0.1]
        assert np.all(np.diff(after) < 1e-5)  # no bounce: only sinks slowly after landing


def _pinned_hybrid_and_continuous(qh, dqh, u, duration=0.2):
    f = lambda t, x: np.concatenate((x[3:], dynamics.forward_dynamics(x[:3], x[3:], u)))  # noqa: E731
    sol = solve_ivp(f, (0, duration), np.concatenate((qh, dqh)), rtol=1e-10, atol=1e-10, dense_output=True)
    p = POINT  # the hybrid model has point masses
    b = p.biped

    def com(t):
        k = kinematics.forward_kinematics(sol.sol(t)[:3])
        return (b.m1 * k.stance_mass + b.m2 * k.swing_mass + b.m3 * k.torso_mass) / p.total_mass

    h = 1e-4
    reaction = p.total_mass * ((com(2 * h) - 2 * com(h) + com(0)) / h**2 + np.array([0, b.g]))
    # consistent start: the stance foot at the depth and slip speed at which the contact gives the reaction
    depth = c.static_depth(reaction[1], p)
    slip = -reaction[0] * (1 + math.exp(-p.alpha * depth)) / p.d_x
    q = np.array([0.0, 0.0, *qh])
    pts = c.forward_kinematics(q, p)
    q[0] -= pts.foot1[0]
    q[1] -= pts.foot1[1] + depth
    J = c.point_jacobian("foot1", q, p)
    dq = np.concatenate((np.array([slip, 0.0]) - J[:, 2:] @ dqh, dqh))
    s = c.simulate_continuous(np.concatenate((q, dq)), lambda t, x: u, duration, p)
    return s, sol.sol(s.t).T


def test_continuous_matches_pinned_hybrid_model_for_0_2_s():
    """Leg 1 held by the ground, leg 2 swinging clear: the angles follow the pinned model within 5 mrad."""
    qh = np.array([-0.2, -0.6, 0.1])
    dqh = np.array([0.8, -0.5, 0.0])
    u = np.array([4.0, -2.0])
    s, hybrid = _pinned_hybrid_and_continuous(qh, dqh, u)
    assert min(kinematics.swing_foot_height(x[:3]) for x in hybrid) > 0.02  # the swing foot stays clear
    assert np.abs(s.x[:, 2:5] - hybrid[:, :3]).max() < 5e-3
    assert np.abs(s.x[:, 7:10] - hybrid[:, 3:]).max() < 5e-2
    foot = s.points()["foot1"]
    assert np.abs(foot - foot[0]).max() < 5e-3  # the stance foot moved less than 5 mm


def test_contact_is_stiff():
    """The loaded, sinking foot makes the dynamics stiff: |lambda|max > 5e3 1/s (RK4 needs dt < 0.6 ms)."""
    x = c.standing_state(RODS)
    x[6] = -1e-3
    assert c.stiffness(x, None, RODS) > 5e3


def test_bad_input_is_rejected():
    with pytest.raises(ValueError, match="inertia"):
        c.ContinuousParams(inertia="disc")
    with pytest.raises(ValueError, match="d_z"):
        c.ContinuousParams(d_z=-1.0)
    with pytest.raises(TypeError, match="params"):
        c.mass_matrix(np.zeros(5), params="rods")
    with pytest.raises(ValueError, match="q"):
        c.mass_matrix([0.0, float("nan"), 0, 0, 0])
    with pytest.raises(ValueError, match="x"):
        c.simulate_continuous(np.zeros(7), None, 0.1)
    with pytest.raises(ValueError, match="duration"):
        c.simulate_continuous(c.standing_state(), None, -1.0)
    with pytest.raises(TypeError, match="controller"):
        c.simulate_continuous(c.standing_state(), 3.0, 0.1)


def _with_hip_height(height, q_torso=0.0):
    x = c.standing_state(RODS, q_legs=0.3, settle=False, q_torso=q_torso)
    x[1] += height - c.forward_kinematics(x[:5], RODS).hip[1]
    return x


def test_fall_rule_is_the_three_link_rule():
    """The hip below fall_hip_fraction l1 (0.5 in the course rules, 0 in the ground rule) or the torso past
    horizontal: the same rule as the hybrid model, read from its HybridRules."""
    l1 = RODS.biped.l1
    assert not c.has_fallen(_with_hip_height(0.55 * l1), RODS)
    assert c.has_fallen(_with_hip_height(0.45 * l1), RODS)
    assert c.has_fallen(_with_hip_height(0.45 * l1), RODS, COURSE_RULES)
    assert not c.has_fallen(_with_hip_height(0.45 * l1), RODS, GROUND_FALL_RULES)
    assert not c.has_fallen(_with_hip_height(0.9 * l1, q_torso=1.5), RODS)
    assert c.has_fallen(_with_hip_height(0.9 * l1, q_torso=-1.6), RODS)
    with pytest.raises(TypeError, match="rules"):
        c.has_fallen(_with_hip_height(0.9 * l1), RODS, rules=0.5)
