"""bipedlab.analysis.energetics: motor work and the dimensionless cost of transport E / (m g d)."""
import numpy as np
import pytest

import bipedlab
from bipedlab import VirtualConstraintPD, simulate
from bipedlab.three_link.dynamics import total_energy
from bipedlab.analysis.energetics import dimensionless_cost_of_transport, motor_power, motor_work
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
