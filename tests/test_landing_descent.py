"""The landing levers of WalkingNMPC against sensor noise (scheduled contact): the landing row's height bound
(landing_height), the least downward speed at the end of the landing interval (landing_descent) and the soft
landing cost (w_land), checked against the numpy kinematics (foot height, J q_dot - L_dot e)."""
import math

import numpy as np
import pytest

from bipedlab.continuous import params as cp
from bipedlab.continuous.numeric import forward_kinematics, point_jacobian
from bipedlab.continuous.plant import standing_state
from bipedlab.controllers import nmpc

P = cp.COULOMB_PARAMS


def moving():
    x = standing_state(P, q_legs=0.15)
    x[1] += 0.004  # the feet 4 mm up
    x[5:10] = [0.3, -0.05, 0.4, -0.6, 0.2]
    x[10:12] = [0.48, 0.49]
    return x, np.array([5.0, -3.0, 0.2, -0.1])


def landing_parameters(size=18):
    par = np.zeros(size)
    par[12:14] = [0.0, 1.0]  # held: foot 2
    par[14:16] = [1.0, 0.0]  # landing: foot 1
    return par


def test_the_landing_rows_bound_the_height_and_ask_for_a_descent_between_two_speeds():
    """Foot 1 landing, foot 2 held: the height row is z - landing_height (<= 0), the cap v_z + landing_speed
    (>= 0) and the descent v_z + landing_descent (<= 0), z and v = J q_dot - L_dot e of the numpy back-end; on
    the held foot the descent row is the constant -1, strictly inside its bound."""
    c = nmpc.WalkingNMPC(compiled=False, v_target=0.4, landing_height=0.01, landing_speed=0.1, landing_descent=0.03)
    x, w = moving()
    rows = c._scheduled_rows(x, w, landing_parameters())
    per_foot = len(rows) // 2  # f_z, the cone's two, clearance, height, speed, descent, slide's two, leg force
    assert per_foot == 10
    height = forward_kinematics(x[:5], P, x[10:12]).foot1[1]
    v = point_jacobian("foot1", x[:5], P, x[10:12]) @ x[5:10] - w[2] * np.array([math.sin(x[2]), math.cos(x[2])])
    assert float(rows[4][0]) == pytest.approx(height - 0.01, abs=1e-12)
    assert float(rows[5][0]) == pytest.approx(v[1] + 0.1, abs=1e-9) and rows[5][1:] == (0.0, math.inf)
    assert float(rows[6][0]) == pytest.approx(v[1] + 0.03, abs=1e-9) and rows[6][1:] == (-math.inf, 0.0)
    assert float(rows[per_foot + 6][0]) == -1.0
    default = nmpc.WalkingNMPC(compiled=False, v_target=0.4)._scheduled_rows(x, w, landing_parameters())
    assert float(default[4][0]) == pytest.approx(height - nmpc.LANDING_HEIGHT, abs=1e-12)


def test_the_soft_landing_costs_w_land_times_the_landing_feet_height_squared():
    x, _ = moving()
    par = landing_parameters()
    par[5:12] = [500.0, 2000.0, 200.0, 50.0, 1e-3, 50.0, 0.05]
    soft = nmpc.WalkingNMPC(compiled=False, v_target=0.4, w_land=1e4)
    plain = nmpc.WalkingNMPC(compiled=False, v_target=0.4)
    height = forward_kinematics(x[:5], P, x[10:12]).foot1[1]
    assert float(soft._state_cost(x, par) - plain._state_cost(x, par)) == pytest.approx(1e4 * height**2, rel=1e-9)
    par[14:16] = 0.0  # no foot landing: no term
    assert float(soft._state_cost(x, par) - plain._state_cost(x, par)) == pytest.approx(0.0, abs=1e-12)


def test_the_landing_levers_check_their_arguments():
    with pytest.raises(ValueError, match="landing_descent"):
        nmpc.WalkingNMPC(compiled=False, landing_speed=0.05, landing_descent=0.05)
    with pytest.raises(ValueError, match="landing_height"):
        nmpc.WalkingNMPC(compiled=False, landing_height=0.0)
    with pytest.raises(TypeError, match="w_land"):
        nmpc.WalkingNMPC(compiled=False, w_land="a lot")
    with pytest.raises(ValueError, match="landing_descent"):
        nmpc.WalkingNMPC(**nmpc.FIRST_WALKING, landing_descent=0.03)
