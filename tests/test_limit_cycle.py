"""bipedlab.analysis.limit_cycle: Newton and eigenvalues on maps with known answers, the post-impact section, and the
default gait's fixed point, stability and basin."""
from __future__ import annotations

import numpy as np
import pytest

import bipedlab
from bipedlab.three_link.impact import RELABEL, impact_map
from bipedlab.analysis.limit_cycle import (
    BASIN_OUTCOMES,
    SECTION_COORDINATES,
    ReturnMap,
    ReturnMapError,
    basin_of_attraction,
    find_fixed_point,
    jacobian,
    lift,
    limit_cycle,
    project,
    section_q2,
)
from bipedlab.simulation.hybrid import impact_event_value


# --- known answers -----------------------------------------------------------------------------------------


def test_linear_map_fixed_point_and_eigenvalues():
    # A = S diag(0.5, -0.3, rotation 0.8 e^{+-i 0.6}) S^-1: known eigenvalues, known fixed point
    rng = np.random.default_rng(3)
    S = rng.normal(size=(4, 4)) + 3 * np.eye(4)
    r, th = 0.8, 0.6
    D = np.zeros((4, 4))
    D[0, 0], D[1, 1] = 0.5, -0.3
    D[2:, 2:] = r * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    A = S @ D @ np.linalg.inv(S)
    b = rng.normal(size=4)
    cycle = find_fixed_point(lambda x: A @ x + b, np.zeros(4))
    expected = np.linalg.solve(np.eye(4) - A, b)
    np.testing.assert_allclose(cycle.fixed_point, expected, atol=1e-9)
    assert cycle.converged and cycle.residual < 1e-9 and cycle.iterations == 1  # Newton is exact on a linear map
    np.testing.assert_allclose(cycle.moduli, [0.8, 0.8, 0.5, 0.3], atol=1e-8)
    assert np.isclose(abs(np.angle(cycle.eigenvalues[0])), th, atol=1e-8)
    assert cycle.stable and cycle.spectral_radius == pytest.approx(0.8, abs=1e-8)


def test_unstable_linear_map_is_found_and_flagged():
    A = np.array([[1.5, 0.2], [0.0, 0.4]])
    b = np.array([1.0, -2.0])
    cycle = find_fixed_point(lambda x: A @ x + b, [5.0, 5.0])
    np.testing.assert_allclose(cycle.fixed_point, np.linalg.solve(np.eye(2) - A, b), atol=1e-9)
    assert not cycle.stable and cycle.spectral_radius == pytest.approx(1.5, abs=1e-8)


@pytest.mark.parametrize("rate, stable", [(2.5, True), (3.2, False)])
def test_logistic_map(rate, stable):
    # x -> r x (1 - x): fixed point 1 - 1/r with derivative 2 - r (stable for 1 < r < 3)
    cycle = find_fixed_point(lambda x: rate * x * (1 - x), [0.5], step=1e-5, tol=1e-12)
    assert cycle.fixed_point[0] == pytest.approx(1 - 1 / rate, abs=1e-10)
    assert cycle.eigenvalues[0].real == pytest.approx(2 - rate, abs=1e-8)
    assert cycle.stable is stable


def test_bad_arguments_are_value_errors():
    with pytest.raises(ValueError, match="tol"):
        find_fixed_point(lambda x: x / 2, [1.0], tol=0)
    with pytest.raises(ValueError, match="step"):
        jacobian(lambda x: x / 2, [1.0], step=-1)
    with pytest.raises(ValueError, match="q1"):
        section_q2(np.nan)
    with pytest.raises(ValueError, match="x must be a sequence of 5 real numbers"):
        lift([0.1, 0.2])


# --- the post-impact section ---------------------------------------------------------------------------------


def test_section_lies_on_the_impact_event():
    for q1 in (-0.4, -0.3, -0.2):
        q, dq = lift([q1, 0.2, 0.8, -1.1, 4.6])
        assert q[1] > 0
        # the pre-impact configuration (legs relabelled back) is exactly on the event
        assert abs(impact_event_value(RELABEL @ q)) < 1e-12
        np.testing.assert_array_equal(project(q, dq), [q1, 0.2, 0.8, -1.1, 4.6])


def test_post_impact_states_of_a_walk_are_on_the_section():
    walk = bipedlab.default_walk(6)
    for step in walk.steps[1:]:
        q, dq = lift(project(step.q[0], step.dq[0]))
        assert q[1] == pytest.approx(step.q[0, 1], abs=1e-9)


# --- the default gait --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cycle():
    return limit_cycle()


def test_default_gait_fixed_point_maps_to_itself(cycle):
    assert cycle.converged and cycle.residual < 1e-5
    P = ReturnMap()
    np.testing.assert_allclose(P(cycle.fixed_point), cycle.fixed_point, atol=1e-5)
    # and the walk from the course start settles there: the 10th post-impact state is within 1e-3
    walk = bipedlab.default_walk(11)
    np.testing.assert_allclose(project(walk.steps[10].q[0], walk.steps[10].dq[0]), cycle.fixed_point, atol=1e-3)
    assert cycle.step_length == pytest.approx(bipedlab.analyse(walk).step_lengths[-1], abs=1e-3)
    assert len(cycle.eigenvalues) == len(SECTION_COORDINATES)


def test_default_gait_is_a_stable_limit_cycle(cycle):
    assert cycle.stable
    assert 0.3 < cycle.spectral_radius < 0.5  # 0.40 measured: a deviation shrinks by 60 % per step
    # the dominant pair does not depend on the difference step
    for h in (3e-4, 3e-3):
        moduli = np.abs(np.linalg.eigvals(jacobian(ReturnMap(), cycle.fixed_point, h)))
        assert np.max(moduli) == pytest.approx(cycle.spectral_radius, abs=0.02)


def test_eigenvalues_predict_the_simulated_decay(cycle):
    P = ReturnMap()
    rng = np.random.default_rng(0)
    delta0 = 2e-3 * rng.normal(size=5)
    x = cycle.fixed_point + delta0
    predicted = delta0.copy()
    norms = [np.linalg.norm(delta0)]
    for k in range(1, 7):
        x = P(x)
        predicted = cycle.jacobian @ predicted  # J^k delta0 = V Lambda^k V^-1 delta0
        simulated = x - cycle.fixed_point
        norms.append(np.linalg.norm(simulated))
        assert np.linalg.norm(simulated - predicted) < 0.15 * np.linalg.norm(predicted) + 2e-6, k
    # J is far from normal (a deviation first grows, then decays), but the decay rate per step over
    # steps 2-6 is the spectral radius: 0.41 simulated against 0.40
    rate = (norms[6] / norms[2]) ** 0.25
    assert rate == pytest.approx(cycle.spectral_radius, rel=0.25)


def test_a_step_without_impact_is_a_clear_error():
    with pytest.raises(ReturnMapError, match="no impact"):
        ReturnMap(controller=None)([-0.3, 0.25, 0.8, -1.1, 9.0])  # passive, torso thrown forward: falls


def test_basin_of_attraction(cycle):
    basin = basin_of_attraction(cycle, ("dq1", "dq3"), resolution=(5, 5), num_steps=15)
    assert basin.outcome.shape == (5, 5)
    assert basin.attracted[2, 2]  # the centre of the grid is the fixed point itself
    assert 0 < basin.fraction <= 1
    assert sum(basin.counts().values()) == 25 and set(basin.counts()) == set(BASIN_OUTCOMES)
    # hip and torso both thrown forward hard: the walker falls (torso past horizontal)
    far = basin_of_attraction(cycle, ("dq1", "dq3"), ranges=((2.0, 3.0), (10.0, 12.0)), resolution=(2, 2),
                              num_steps=10)
    assert far.counts()["fell"] == 4
    with pytest.raises(ValueError, match="coordinates"):
        basin_of_attraction(cycle, ("dq1", "x"))
    with pytest.raises(ValueError, match="limit_cycle"):
        basin_of_attraction(find_fixed_point(lambda x: x / 2, [1.0]))


def test_basin_over_q1_stays_on_the_section(cycle):
    basin = basin_of_attraction(cycle, ("q1", "dq1"), ranges=((-0.35, -0.25), (0.6, 1.0)), resolution=3,
                                num_steps=10)
    assert basin.attracted[1, 1]


# --- the VMC gait: a cycle of three impacts ------------------------------------------------------------------


@pytest.fixture(scope="module")
def vmc_cycle():
    from bipedlab.controllers.vmc import VMCOscillators
    from bipedlab.analysis.limit_cycle import PRECISE_RULES

    return limit_cycle(VMCOscillators(), impacts=3, warmup_steps=30, rules=PRECISE_RULES, tol=1e-9)


def test_vmc_three_impact_fixed_point(vmc_cycle):
    from bipedlab.controllers.vmc import VMCOscillators
    from bipedlab.analysis.limit_cycle import PRECISE_RULES

    assert vmc_cycle.impacts == 3 and vmc_cycle.converged
    # the residual, recomputed here with a fresh map: three steps from x* land on x*
    P3 = ReturnMap(VMCOscillators(), impacts=3, rules=PRECISE_RULES)
    assert np.max(np.abs(P3(vmc_cycle.fixed_point) - vmc_cycle.fixed_point)) < 1e-8
    # but not one step: the one-step map moves x* (the gait is not a one-impact cycle)
    P1 = ReturnMap(VMCOscillators(), impacts=1, rules=PRECISE_RULES)
    assert np.max(np.abs(P1(vmc_cycle.fixed_point) - vmc_cycle.fixed_point)) > 0.1
    # the course walk (course tolerance rtol 1e-5) settles there: 57 steps in, within the integration error
    walk = bipedlab.simulate(bipedlab.COURSE_Q0, bipedlab.COURSE_DQ0, VMCOscillators(), 60)
    starts = [project(s.q[0], s.dq[0]) for s in walk.steps[57:60]]
    assert min(np.max(np.abs(x - vmc_cycle.fixed_point)) for x in starts) < 1e-3
    # one long step and two short scuffs
    durations = [s.t_impact - s.t[0] for s in P3.steps(vmc_cycle.fixed_point[None, :])[0].steps]
    assert durations[0] > 0.3 and max(durations[1:]) < 0.05
    assert vmc_cycle.step_duration == pytest.approx(sum(durations), abs=1e-12)


def test_vmc_cycle_eigenvalues(vmc_cycle):
    from bipedlab.controllers.vmc import VMCOscillators
    from bipedlab.analysis.limit_cycle import PRECISE_RULES

    P3 = ReturnMap(VMCOscillators(), impacts=3, rules=PRECISE_RULES)
    # the Jacobian recomputed with other difference steps (central, and one-sided here): the same spectrum
    x = vmc_cycle.fixed_point
    h = 1e-4
    base = P3(x)
    forward = np.array([(P3(x + h * e) - base) / h for e in np.eye(5)]).T
    for J in (forward, jacobian(P3, x, 3e-3)):
        rho = np.max(np.abs(np.linalg.eigvals(J)))
        assert rho == pytest.approx(vmc_cycle.spectral_radius, abs=0.01)
    assert vmc_cycle.stable and vmc_cycle.spectral_radius < 1
    # the eigenvalues predict the simulated decay of a small deviation over three cycles
    rng = np.random.default_rng(1)
    delta = 1e-4 * rng.normal(size=5)
    y, predicted = x + delta, delta.copy()
    for _ in range(3):
        y, predicted = P3(y), vmc_cycle.jacobian @ predicted
    assert np.linalg.norm((y - x) - predicted) < 0.05 * np.linalg.norm(predicted) + 1e-8


def test_fixed_point_iteration_on_a_contraction():
    # x -> A x + b with |eig(A)| < 1: the iteration converges to (I - A)^-1 b, and J is A
    A = np.array([[0.5, 0.2], [-0.1, 0.3]])
    b = np.array([1.0, -2.0])
    cycle = find_fixed_point(lambda x: A @ x + b, [0.0, 0.0], method="iteration", tol=1e-12, max_iterations=200)
    np.testing.assert_allclose(cycle.fixed_point, np.linalg.solve(np.eye(2) - A, b), atol=1e-11)
    np.testing.assert_allclose(cycle.jacobian, A, atol=1e-9)
    assert cycle.converged and cycle.iterations > 10  # linear convergence, unlike Newton's single step
    with pytest.raises(ValueError, match="method"):
        find_fixed_point(lambda x: x / 2, [1.0], method="bisection")
    with pytest.raises(ValueError, match="impacts"):
        ReturnMap(impacts=0)


# --- level ground --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def level_cycle():
    from bipedlab.optimization.level_ground import LEVEL_GROUND_PD_GAIT
    from bipedlab.three_link.rules import LEVEL_GROUND_RULES

    return limit_cycle(LEVEL_GROUND_PD_GAIT.controller(), rules=LEVEL_GROUND_RULES)


def test_level_ground_section_is_the_floor():
    from bipedlab.three_link.rules import LEVEL_GROUND_RULES

    # z_swf = l1 cos q1 - l2 cos q2 = 0 with l1 = l2: the old stance foot on the floor, q2+ = -q1+
    assert section_q2(-0.22, 0.2, rules=LEVEL_GROUND_RULES) == pytest.approx(0.22, abs=1e-12)
    # the course's section is 1 cm inside that floor: its q2+ is larger
    assert section_q2(-0.22, 0.2) > 0.22 + 0.01


def test_level_ground_pd_gait_is_a_stable_limit_cycle(level_cycle):
    from bipedlab.optimization.level_ground import LEVEL_GROUND_PD_GAIT
    from bipedlab.three_link.rules import LEVEL_GROUND_RULES

    # measured: eigenvalues 0.72, -0.64, 0.36, -0.03, -0.0006; steps of 0.220 m in 0.253 s
    assert level_cycle.converged and level_cycle.stable
    assert 0.6 < level_cycle.spectral_radius < 0.85
    assert level_cycle.q[1] == pytest.approx(-level_cycle.q[0], abs=1e-12)  # starts with both feet on the floor
    # one step of simulate from the cycle's state lands on it again, at the floor
    step = bipedlab.simulate(level_cycle.q, level_cycle.dq, LEVEL_GROUND_PD_GAIT.controller(), 1,
                             rules=LEVEL_GROUND_RULES).steps[0]
    q_minus = step.q_minus
    assert abs(q_minus[0] + q_minus[1]) < 1e-9  # z_swf = 0 at the impact (equal legs)
    q_plus, dq_plus = impact_map(q_minus, step.dq_minus)
    np.testing.assert_allclose(project(q_plus, dq_plus), level_cycle.fixed_point, atol=1e-5)
    # the gait's own walk settles on the cycle (a deviation shrinks by 0.72 per step): its 30th step is the
    # cycle's step
    last = LEVEL_GROUND_PD_GAIT.simulate(30, rules=LEVEL_GROUND_RULES).steps[29]
    np.testing.assert_allclose(project(last.q[0], last.dq[0]), level_cycle.fixed_point, atol=5e-4)
    assert level_cycle.step_length == pytest.approx(last.length, abs=1e-4)
    assert level_cycle.step_duration == pytest.approx(last.t_impact - last.t[0], abs=1e-4)


def test_basin_on_level_ground_walks_under_the_cycles_rules(level_cycle):
    from dataclasses import replace

    from bipedlab.three_link.rules import COURSE_RULES

    basin = basin_of_attraction(level_cycle, resolution=3, num_steps=15)
    assert basin.outcome[1, 1] == 0  # the centre is the cycle itself
    # the same starts under the course rules walk another gait: the basin takes the cycle's rules
    on_course = basin_of_attraction(replace(level_cycle, rules=COURSE_RULES), resolution=3, num_steps=15)
    assert on_course.outcome[1, 1] == BASIN_OUTCOMES.index("other gait")
