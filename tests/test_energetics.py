"""bipedlab.analysis.energetics: motor work, the dimensionless cost of transport E / (m g d) and the
energy books of a walk (energy_balance)."""
import numpy as np
import pytest
from scipy.integrate import trapezoid  # numpy's own is numpy >= 2 only

import bipedlab
from bipedlab import HybridRules, Push, VirtualConstraintPD, VMCOscillators, simulate
from bipedlab.analysis.energetics import (BOOKS_TOLERANCE, dimensionless_cost_of_transport, energy_balance,
                                          motor_power, motor_work)
from bipedlab.three_link.dynamics import kinetic_energy, total_energy
from bipedlab.simulation.hybrid import COURSE_DQ0, COURSE_Q0


@pytest.fixture(scope="module")
def walk():
    return bipedlab.default_walk(num_steps=6)


def test_net_motor_work_is_the_energy_gained_in_each_swing_phase(walk):
    # within a step only the motors change T + V (impacts happen between steps): a known answer for the
    # power formula u1 (dq1 - dq3) + u2 (dq2 - dq3) = dq . B u
    p = walk.params
    for step in walk.steps:
        gained = total_energy(step.q[-1], step.dq[-1], p) - total_energy(step.q[0], step.dq[0], p)
        power = step.u * (step.dq[:, :2] - step.dq[:, 2:3])
        work = float(np.sum(0.5 * (power[1:] + power[:-1]).sum(axis=1) * np.diff(step.t)))
        assert work == pytest.approx(gained, abs=2e-3 * max(1.0, abs(gained)))


def test_power_matches_dq_dot_B_u(walk):
    B = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]])
    np.testing.assert_allclose(motor_power(walk).sum(axis=1), np.einsum("ni,ij,nj->n", walk.dq, B, walk.u))


def test_work_parts_and_cost_of_transport(walk):
    w = motor_work(walk)
    assert w.positive > 0 > w.negative and w.absolute == pytest.approx(w.positive - w.negative)
    c = dimensionless_cost_of_transport(walk)
    d = walk.hip_x[-1] - walk.hip_x[0]
    p = walk.params
    assert c == pytest.approx(w.absolute / ((p.m1 + p.m2 + p.m3) * p.g * d))
    assert 0.01 < c < 10  # the order of walking robots, not the report's CoT in the hundreds


def test_a_passive_walker_spends_nothing():
    passive = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(kp1=0, kd1=0, kp2=0, kd2=0), 2)
    assert motor_work(passive).absolute == 0.0


def test_bad_input_is_refused(walk):
    with pytest.raises(TypeError, match="Solution"):
        dimensionless_cost_of_transport(walk.q)


# ---------------------------------------------------------------- energy books (energy_balance)


TIGHT = HybridRules(rtol=1e-9, atol=1e-10)  # the integrator's error on Delta E below the books' tolerance
PASSIVE = VirtualConstraintPD(kp1=0, kd1=0, kp2=0, kd2=0)
GAITS = {  # name: (controller, steps, push)
    "pd": (VirtualConstraintPD(), 4, None),
    "vmc": (VMCOscillators(), 4, None),
    "passive": (PASSIVE, 2, None),
    "pd push": (VirtualConstraintPD(), 4, Push((30.0, 0.0), start=0.5)),
    "vmc push": (VMCOscillators(), 4, Push((50.0, 0.0), start=0.4)),
}


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["compiled", "scipy"])
@pytest.mark.parametrize("gait", sorted(GAITS))
def test_the_books_close_per_step_on_both_engines(gait, engine):
    controller, steps, push = GAITS[gait]
    walk = simulate(COURSE_Q0, COURSE_DQ0, controller, steps, engine=engine, push=push, rules=TIGHT)
    books = energy_balance(walk, controller=controller, push=push)
    assert len(books.residual) == len(walk.steps) and walk.num_impacts >= 1
    np.testing.assert_array_less(np.abs(books.residual), BOOKS_TOLERANCE)
    if push is not None:
        assert books.total_push_work > 1.0  # a forward push on a walker going forward does work on it


def test_at_the_course_tolerances_the_residual_is_the_integrators():
    pd = bipedlab.default_walk(num_steps=10)
    assert energy_balance(pd, controller=VirtualConstraintPD()).max_residual < 1e-3
    vmc = simulate(COURSE_Q0, COURSE_DQ0, VMCOscillators(), 10)
    assert energy_balance(vmc, controller=VMCOscillators()).max_residual < 2e-2


def test_without_the_controller_a_switching_law_breaks_the_trapezoid():
    # the VMC gate flips the hip torque between two samples: the trapezoid's error there is ~ |dP| h / 2
    vmc = simulate(COURSE_Q0, COURSE_DQ0, VMCOscillators(), 4, rules=TIGHT)
    assert energy_balance(vmc).max_residual > 0.05
    assert energy_balance(vmc, controller=VMCOscillators()).max_residual < BOOKS_TOLERANCE


def test_the_clearance_is_the_weight_times_the_virtual_depth(walk):
    # the event fires at z_swf = -(clearance_cos cos q1 + clearance_const): the relabelling lifts m g by that
    books = energy_balance(walk)
    p, rules = walk.params, bipedlab.COURSE_RULES
    weight = (p.m1 + p.m2 + p.m3) * p.g
    depth = np.array([rules.clearance_cos * np.cos(s.q_minus[0]) + rules.clearance_const for s in walk.steps])
    np.testing.assert_allclose(books.clearance_gain, weight * depth, rtol=1e-6)
    assert books.clearance_per_impact == pytest.approx(2.88, abs=0.01)  # issue 16's measurement on main


def test_the_impact_loss_matches_the_engines_post_impact_state(walk):
    books = energy_balance(walk)
    p = walk.params
    assert np.all(books.impact_loss > 0)
    for i in range(len(walk.steps) - 1):
        before = kinetic_energy(walk.steps[i].q_minus, walk.steps[i].dq_minus, p)
        after = kinetic_energy(walk.steps[i + 1].q[0], walk.steps[i + 1].dq[0], p)  # the compiled impact map
        assert books.impact_loss[i] == pytest.approx(before - after, abs=1e-9)


def test_push_work_is_force_times_the_hip_path():
    push = Push((40.0, 0.0), start=0.6, duration=0.2)
    walk = bipedlab.default_walk(num_steps=4, push=push)
    books = energy_balance(walk, push=push)
    by_velocity = 0.0  # ∫ F_x x_hip_dot dt, trapezoid per step with the window's edges interpolated
    for step in walk.steps:
        a, b = max(push.start, step.t[0]), min(push.end, step.t[-1])
        if b > a:
            speed = walk.params.l1 * np.cos(step.q[:, 0]) * step.dq[:, 0]
            t = np.concatenate(([a], step.t[(step.t > a) & (step.t < b)], [b]))
            by_velocity += trapezoid(40.0 * np.interp(t, step.t, speed), t)
    assert books.total_push_work == pytest.approx(by_velocity, abs=2e-3)
    assert energy_balance(walk).total_push_work == 0.0  # not told about the push: no push term


def test_totals_share_and_equivalent_slope(walk):
    books = energy_balance(walk)
    p = walk.params
    positive = motor_work(walk).positive  # the metrics kernel's trapezoid, a second route
    assert books.total_positive_motor_work == pytest.approx(positive, rel=1e-9)
    assert books.clearance_share == pytest.approx(
        books.total_clearance_gain / (books.total_clearance_gain + positive), rel=1e-9)
    lengths = bipedlab.analyse(walk).step_lengths
    expected = np.arctan(books.total_clearance_gain / ((p.m1 + p.m2 + p.m3) * p.g * lengths.sum()))
    assert books.equivalent_slope == pytest.approx(expected, rel=1e-12)
    assert 0.0 < np.degrees(books.equivalent_slope) < 5.0


def test_a_passive_walk_gets_all_its_energy_from_the_clearance():
    walk = simulate(COURSE_Q0, COURSE_DQ0, PASSIVE, 2)
    books = energy_balance(walk)
    assert books.total_motor_work == 0.0 and books.clearance_share == 1.0


def test_energy_balance_refuses_bad_input(walk):
    with pytest.raises(TypeError, match="Solution"):
        energy_balance(walk.q)
    with pytest.raises(TypeError, match="push"):
        energy_balance(walk, push=(100.0, 0.0))
