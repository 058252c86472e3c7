"""The leg drives' rate response (``leg_rate_hold``: a ramp or a first-order lag instead of a rate that jumps at
each control interval), checked from first principles: the integral of the response by quadrature, the
lag's differential equation, the plant's leg lengths (the integral of the rates it applied), a held foot's
acceleration with a changing leg rate, and the NLP's leg lengths."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from bipedlab.continuous import actuator, plant
from bipedlab.continuous.numeric import point_jacobian
from bipedlab.continuous.params import COULOMB_PARAMS
from bipedlab.controllers import nmpc
from bipedlab.controllers.scheduled_contact import BAUMGARTE_RATE, held_foot_forces

DT, TAU = 0.025, 0.002


@pytest.mark.parametrize("hold", actuator.LEG_RATE_HOLDS)
def test_the_mean_rate_is_the_integral_of_the_response(hold):
    """From 0.3 to -0.5 m/s over 25 ms: the mean (the length change / dt) equals the quadrature of the response
    over the interval; the ramp's is (a + b) / 2, the held rate's b."""
    a, b = 0.3, -0.5
    integral, _ = quad(lambda s: actuator.leg_rate_response(hold, a, b, s, DT, TAU), 0.0, 1.0, epsabs=1e-13)
    mean = actuator.mean_leg_rate(hold, a, b, DT, TAU)
    assert mean == pytest.approx(integral, abs=1e-12)
    expected = {"zero": b, "ramp": (a + b) / 2}.get(hold)
    if expected is not None:
        assert mean == pytest.approx(expected, abs=1e-15)


def test_the_lag_solves_its_first_order_equation_and_the_slope_is_its_derivative():
    """tau r' = c - r with r(0) = a: the response at 0, its derivative (central differences) against
    (c - r) / tau and against leg_rate_change; it ends at c + (a - c) e^(-dt / tau) (here within 4e-6 of c)."""
    a, c = 0.3, -0.5
    response = lambda s: actuator.leg_rate_response("lag", a, c, s, DT, TAU)  # noqa: E731
    assert response(0.0) == pytest.approx(a, abs=1e-15)
    for s in (0.01, 0.1, 0.5):
        h = 1e-6
        derivative = (response(s + h) - response(s - h)) / (2 * h * DT)
        assert derivative == pytest.approx((c - response(s)) / TAU, rel=1e-6)
        assert actuator.leg_rate_change("lag", a, c, s, DT, TAU) == pytest.approx(derivative, rel=1e-6)
    assert response(1.0) == pytest.approx(c + (a - c) * math.exp(-DT / TAU), abs=1e-15)
    assert actuator.leg_rate_change("ramp", a, c, 0.3, DT, TAU) == pytest.approx((c - a) / DT)


@pytest.mark.parametrize("hold", ("ramp", "lag"))
def test_the_plant_applies_the_response_its_leg_lengths_change_by_dt_times_the_mean(hold):
    """The standing robot on the Coulomb floor, the legs shortening (a loaded foot pushed down even at 2 cm/s
    would ask 2000 N of the floor's damper, and its leg would yield): over one interval from the drives'
    rates (-0.01, -0.02) to (-0.03, 0.0) m/s, each leg length grows by dt times the mean rate, the samples'
    rates are the response at their times, and end_rates is the response at the interval's end."""
    p, act = COULOMB_PARAMS, actuator.LEG_ACTUATOR
    x = plant.standing_state(p, q_legs=0.2)
    start, w = np.array([-0.01, -0.02]), np.array([0.0, 0.0, -0.03, 0.0])
    run = plant.Plant(p, interval=DT, samples=5, actuator=act, leg_rate_hold=hold)
    states = run.step(x, w, start)
    mean = actuator.mean_leg_rate(hold, start, w[2:4], DT, act.time_constant)
    assert states[-1, 10:12] - x[10:12] == pytest.approx(DT * mean, abs=1e-9)
    times = np.arange(1, 6) / 5
    expected = actuator.leg_rate_response(hold, start[None, :], w[None, 2:4], times[:, None], DT, act.time_constant)
    # (the yield law's residue far below the force limit is of order 1e-9 m/s: YIELD_SMOOTHING)
    assert run.applied_leg_rates(states, w, start) == pytest.approx(expected, abs=1e-7)
    assert run.end_rates(w, start) == pytest.approx(expected[-1], abs=1e-15)


def test_a_held_foot_with_a_changing_leg_rate_still_decelerates_at_the_baumgarte_rate():
    """The held foot's velocity v = J q_dot - L_dot e(q), differentiated along the predicted motion with the
    leg rates changing at L_ddot = (2, -3) m/s^2 (x + s x_dot, L_dot + s L_ddot): -BAUMGARTE_RATE v (the
    -L_ddot e term is in the predictor's drift; without it, the foot would be off by L_ddot e)."""
    p = COULOMB_PARAMS
    x = plant.standing_state(p, q_legs=0.15)
    x[5:10] = [0.3, -0.05, 0.4, -0.6, 0.2]
    x[10:12] = [0.48, 0.49]
    w = np.array([5.0, -3.0, 0.2, -0.1])
    change = np.array([2.0, -3.0])

    def velocity(state, rates):
        J = point_jacobian("foot2", state[:5], p, state[10:12])
        return J @ state[5:10] - rates[1] * np.array([math.sin(state[3]), math.cos(state[3])])

    r = held_foot_forces(x, w, [0, 1], p, leg_acceleration=change)
    h = 1e-6
    ahead = velocity(x + h * r.x_dot, w[2:4] + h * change)
    behind = velocity(x - h * r.x_dot, w[2:4] - h * change)
    derivative = (ahead - behind) / (2 * h)
    assert derivative == pytest.approx(-BAUMGARTE_RATE * velocity(x, w[2:4]), abs=1e-5)
    still = held_foot_forces(x, w, [0, 1], p)
    assert np.linalg.norm(r.forces[1] - still.forces[1]) > 1.0  # the change needs another force


def test_the_plan_s_leg_lengths_follow_the_drive_s_lag():
    """The robot with the lag on a 3-interval horizon (uncompiled), one solve from standing with the
    drives shortening the legs at (0.05, 0.1) m/s (legs at full length cannot extend): the plan's leg
    lengths at the end of each interval are those of the interval before plus dt times the lag's mean from
    where the interval before's response ended."""
    c = nmpc.WalkingNMPC(**{"compiled": False, "horizon": 3, "leg_rate_hold": "lag"},
                         v_target=0.4)
    x = c.default_x0()
    c._ramp_start = np.array([0.0, 0.0, -0.05, -0.1])
    z, converged, _, _ = c._solve_nlp(0.0, x)
    assert converged
    X, W = c._split(z)
    start, tau = c.ramp_start[2:4], c.actuator.time_constant
    for k in range(3):
        mean = actuator.mean_leg_rate("lag", start, W[2:4, k], c.dt, tau)
        assert X[10:12, k + 1] == pytest.approx(X[10:12, k] + c.dt * mean, abs=1e-9)
        start = actuator.leg_rate_response("lag", start, W[2:4, k], 1.0, c.dt, tau)


def test_the_leg_rate_hold_options_reject_bad_input():
    with pytest.raises(ValueError, match="leg_rate_hold"):
        nmpc.WalkingNMPC(contact="scheduled", leg_rate_hold="cubic")
    with pytest.raises(ValueError, match="actuator"):
        nmpc.WalkingNMPC(contact="scheduled", leg_rate_hold="lag", actuator=None)
    with pytest.raises(ValueError, match="fatrop"):
        nmpc.WalkingNMPC(**{**nmpc.REAL_ROBOT, "w_a": 0.0}, leg_rate_hold="lag", solver="fatrop")
    with pytest.raises(ValueError, match="time_constant"):
        actuator.LegActuator(time_constant=0.0)
    with pytest.raises(ValueError, match="actuator"):
        plant.Plant(COULOMB_PARAMS, leg_rate_hold="lag")
    with pytest.raises(ValueError, match="leg_rate_hold"):
        plant.Plant(COULOMB_PARAMS, leg_rate_hold="first-order")
    run = plant.Plant(COULOMB_PARAMS, interval=DT, samples=5, leg_rate_hold="ramp")
    with pytest.raises(ValueError, match="samples"):
        run.applied_leg_rates(np.zeros((3, 12)), np.zeros(4), np.zeros(2))
