"""Force-controlled stance legs: the admittance law of the leg drives (``casadi_admitted_rates``), the plant
that takes a :class:`LegForceCommand`, and ``WalkingNMPC(stance_admittance=...)`` (:data:`FORCE_STANCE`)."""
from __future__ import annotations

import numpy as np
import pytest

from bipedlab.continuous.actuator import (
    ADMITTANCE_RANGE, END_STOP_TIME, LEG_ACTUATOR, YIELD_TOLERANCE, casadi_admitted_rates, casadi_yielding_rates,
    leg_forces)
from bipedlab.continuous.params import COULOMB_PARAMS
from bipedlab.continuous.plant import NO_LEG_FORCE, LegForceCommand, Plant, standing_state
from bipedlab.continuous.touchdown import flight_samples
from bipedlab.controllers import nmpc
from bipedlab.controllers.scheduled_contact import held_foot_forces

P = COULOMB_PARAMS
GAIN = nmpc.FORCE_STANCE["stance_admittance"]
STAND = standing_state(P)   # both feet on the floor at rest, each carrying half the weight on the spring
STAND[1] -= 0.01            # ... with both legs 1 cm short of full length (the body 1 cm lower, the feet where
STAND[10:12] -= 0.01        # they were): room to extend before the end stop
AT_REST = np.zeros(4)


def admitted_rates(x, w, force, admitted=(1.0, 1.0), gain=GAIN):
    return np.asarray(casadi_admitted_rates(P, LEG_ACTUATOR, gain)(x, w, force, admitted), dtype=float).ravel()


@pytest.mark.parametrize("force", [200.0, 300.0, 450.0])
def test_an_admitted_leg_solves_its_law_and_carries_more_than_the_spring_when_asked(force):
    """L_dot = L_dot_cmd + K (F - F_leg(L_dot)) holds at the returned rate (the Newton steps converged), and
    asked more than it carries, the leg extends and its force rises towards the command."""
    rates = admitted_rates(STAND, AT_REST, [force, force])
    carried = leg_forces(STAND, P, rates)
    residual = rates - (AT_REST[2:] + GAIN * (force - carried))
    assert np.max(np.abs(residual)) / GAIN < 1e-3   # [N]: the law's residual as a force
    resting = leg_forces(STAND, P, AT_REST[2:])
    assert np.all(rates > 0) and np.all(carried > resting)
    assert np.all(np.abs(carried - force) < 0.02 * force)   # the floor's damper makes the law nearly force control


def test_asked_less_than_the_spring_carries_a_leg_lifts_its_foot_at_the_admittance_rate():
    """Below the spring's load the floor gives the same force at any rising rate: the leg retracts at
    K (F - F_spring) and its force stays the spring's (why pure force control is not possible on this floor)."""
    resting = leg_forces(STAND, P, AT_REST[2:])
    rates = admitted_rates(STAND, AT_REST, resting - 50.0)
    assert rates == pytest.approx(-GAIN * 50.0, rel=1e-5)
    assert leg_forces(STAND, P, rates) == pytest.approx(resting, rel=1e-5)


def test_a_leg_not_admitted_is_the_rate_servo_and_the_limits_hold():
    w = np.array([0.0, 0.0, 0.01, -0.02])
    servo = np.asarray(casadi_yielding_rates(P, LEG_ACTUATOR)(STAND, w), dtype=float).ravel()
    assert np.array_equal(admitted_rates(STAND, w, [400.0, 400.0], [0.0, 0.0]), servo)
    mixed = admitted_rates(STAND, w, [400.0, 400.0], [1.0, 0.0])
    assert mixed[1] == servo[1] and mixed[0] != servo[0]
    # far above the actuator's force: the leg gives way at its limit
    pushing = admitted_rates(STAND, AT_REST, [3000.0, 3000.0])
    assert np.all(leg_forces(STAND, P, pushing) <= LEG_ACTUATOR.force_limit + YIELD_TOLERANCE)
    # a foot in the air carries nothing at any rate: its leg runs out at K F, at most the drive's rate limit
    lifted = STAND.copy()
    lifted[1] += 0.05
    assert admitted_rates(lifted, AT_REST, [300.0, 300.0]) == pytest.approx([GAIN * 300.0] * 2)
    assert admitted_rates(lifted, AT_REST, [500.0, 500.0]) == pytest.approx([LEG_ACTUATOR.rate_limit] * 2)


def test_an_admitted_leg_stops_at_its_full_length():
    """The admittance's correction would run a leg that carries less than asked past its full length; the end
    stop slows it to (l - L) / END_STOP_TIME, 0 at the stop (the standing start has both legs at full length)."""
    at_stop = standing_state(P)
    assert np.allclose(at_stop[10:12], [P.biped.l1, P.biped.l2])
    assert np.all(admitted_rates(at_stop, AT_REST, [600.0, 600.0]) <= 1e-12)
    near = at_stop.copy()
    near[1] -= 1e-4
    near[10:12] -= 1e-4   # 0.1 mm short
    rates = admitted_rates(near, AT_REST, [600.0, 600.0])
    assert np.all(rates > 0) and np.all(rates <= 1e-4 / END_STOP_TIME * (1 + 1e-9))


def test_the_interval_where_cvodes_crawled_at_a_hovering_foot_integrates():
    """An interval of the robot's first step (the -O1 library at 0.4 m/s, captured 2026-12-18): both legs
    force-controlled, the feet hovering at the floor damper's onset. On the machine that captured it CVODES
    took 14,231 steps for its 25 ms, more than 10,000 in one 2.5 ms sample, and failed under the old budget
    of 5,000 steps per sample (CV_TOO_MUCH_WORK, the run labelled "integrator failed" at 0.2 s); the budget
    (MAX_CVODES_STEPS) covers it, and the interval ends on the ground, both legs within their limits."""
    from bipedlab.continuous.actuator import LEG_ACTUATOR, leg_forces

    x = np.array([0.004795369232566607, 0.4688636452703012, 0.2059045045941314, -0.19690393590690025,
                  0.03174030891507427, 0.04029282829931862, -0.01594804879050186, 0.1974976107074733,
                  0.17551548535021558, -0.35384351794929336, 0.4994755252293977, 0.4983726078689195])
    w = np.array([-1.5440918416639253, -1.5390859667534817, -0.0011544116193999137, -0.04258267330374766])
    command = LegForceCommand(np.array([222.68487090811078, 72.39196241277739]), np.array([1.0, 1.0]))
    plant = Plant(COULOMB_PARAMS, interval=0.025, samples=10, actuator=LEG_ACTUATOR, stance_admittance=3e-3)
    states = plant.step(x, w, leg_force=command)
    assert states.shape == (10, 12) and np.all(np.isfinite(states))
    rates = plant.applied_leg_rates(states, w, leg_force=command)
    legs = np.array([leg_forces(xk, COULOMB_PARAMS, rk) for xk, rk in zip(states, rates)])
    assert np.all(legs <= LEG_ACTUATOR.force_limit + 1.0) and np.all(np.abs(rates) <= LEG_ACTUATOR.rate_limit + 1e-9)
    assert np.all(states[:, 10:12] <= 0.5 + 1e-6)

@pytest.mark.parametrize("gain", [0.0, ADMITTANCE_RANGE[1] * 2, float("nan")])
def test_an_admittance_outside_its_range_is_refused(gain):
    with pytest.raises(ValueError, match="admittance"):
        casadi_admitted_rates(P, LEG_ACTUATOR, gain)
    with pytest.raises(ValueError, match="stance_admittance"):
        Plant(P, interval=0.025, samples=5, actuator=LEG_ACTUATOR, stance_admittance=gain)


def test_the_plant_takes_a_leg_force_command_and_without_one_is_the_rate_plant():
    with pytest.raises(ValueError, match="actuator"):
        Plant(P, stance_admittance=GAIN)
    with pytest.raises(ValueError, match="leg_rate_hold"):
        Plant(P, actuator=LEG_ACTUATOR, leg_rate_hold="lag", stance_admittance=GAIN)
    rate_plant = Plant(P, interval=0.025, samples=5, actuator=LEG_ACTUATOR)
    force_plant = Plant(P, interval=0.025, samples=5, actuator=LEG_ACTUATOR, stance_admittance=GAIN)
    w = np.array([1.0, -1.0, 0.01, 0.0])
    np.testing.assert_allclose(force_plant.step(STAND, w, leg_force=NO_LEG_FORCE), rate_plant.step(STAND, w),
                               rtol=1e-9, atol=1e-12)
    with pytest.raises(ValueError, match="stance_admittance"):
        rate_plant.step(STAND, w, leg_force=NO_LEG_FORCE)
    # both legs asked for 300 N, twice the half weight each carries standing: at every sample the leg force of
    # the rate the plant reports obeys the law, F_leg = 300 N - L_dot / K, and the legs push the body up
    command = LegForceCommand([300.0, 300.0], [1.0, 1.0])
    states = force_plant.step(STAND, AT_REST, leg_force=command)
    rates = force_plant.applied_leg_rates(states, AT_REST, leg_force=command)
    carried = np.array([leg_forces(xk, P, rk) for xk, rk in zip(states, rates)])
    np.testing.assert_allclose(carried, 300.0 - rates / GAIN, atol=1e-3)
    assert np.all(rates > 0) and np.all(np.diff(states[:, 1]) > 0)


@pytest.mark.parametrize("force, admitted, match", [([1.0], [1.0, 1.0], "force"), ([1.0, 2.0], [0.5, 1.0], "flags"),
                                                    ([np.nan, 1.0], [1.0, 1.0], "force")])
def test_a_leg_force_command_is_checked(force, admitted, match):
    with pytest.raises(ValueError, match=match):
        LegForceCommand(force, admitted)


def test_walking_nmpc_refuses_stance_admittance_where_it_has_no_meaning():
    with pytest.raises(ValueError, match="contact='scheduled'"):
        nmpc.WalkingNMPC(**nmpc.FIRST_WALKING, stance_admittance=GAIN)
    with pytest.raises(ValueError, match="leg_rate_hold='zero'"):
        nmpc.WalkingNMPC(v_target=0.4, leg_rate_hold="lag", stance_admittance=GAIN)
    for bad in (1.0, -1e-3, 1e-7, float("nan")):   # above the range, negative, below it (0 is off), not a number
        with pytest.raises(ValueError, match="stance_admittance"):
            nmpc.WalkingNMPC(stance_admittance=bad)
    assert nmpc.WalkingNMPC(v_target=0.3).leg_force_command is None   # the slow gait: rate servos


def test_the_fast_gait_force_controls_its_held_legs_where_it_can_and_the_slow_gait_does_not():
    """The gait's stance_admittance and w_l (None): FORCE_STANCE in the fast gait, RATE_SERVOS in the slow one;
    where the legs cannot take force control (the soft predictor, lagged drives) the gait's value is off and
    w_l stays the gait's; a value given wins, 0 is rate servos anywhere."""
    def legs(**options):
        c = nmpc.WalkingNMPC(**options)
        return c.stance_admittance, c.weights["w_l"]

    assert legs(v_target=0.4) == legs(v_target=0.5) == (GAIN, nmpc.FORCE_STANCE["w_l"]) == (3e-3, 3000.0)
    assert legs(v_target=0.3) == legs(v_target=0.5, gait="slow") == (None, nmpc.RATE_SERVOS["w_l"]) == (None, 2000.0)
    assert legs(v_target=0.5, **nmpc.RATE_SERVOS) == legs(v_target=0.5, stance_admittance=0.0, w_l=2000.0)
    assert legs(v_target=0.3, **nmpc.FORCE_STANCE) == (GAIN, 3000.0)
    assert legs(v_target=0.5, **nmpc.LAGGED_DRIVES) == (None, 3000.0)
    assert legs(v_target=0.5, contact="soft", clock_ramp=False, late_retraction=False, clock_warm_start=False,
                landing_slide=None) == (None, 3000.0)
    assert legs(**nmpc.FIRST_WALKING) == legs(**nmpc.REAL_ROBOT) == (None, 2000.0)   # as they were stored
    assert legs(**nmpc.FIRST_WALKING, stance_admittance=0.0) == (None, 2000.0)


def test_the_command_is_the_plans_held_leg_force_for_the_interval_its_input_is_applied_over():
    """After one solve from standing: the legs the schedule holds over the returned input's interval (the
    second, with the delay) are admitted, at the mean of the plan's leg force at that interval's ends (the
    scheduled predictor's, recomputed here through its public function), within the actuator's limit."""
    c = nmpc.WalkingNMPC(v_target=0.4, **nmpc.FORCE_STANCE)
    x0 = c.default_x0()
    c.solve(0.0, x0)
    command = c.leg_force_command
    held = c.contact_schedule(0.0)[0:2, 1]
    assert np.array_equal(command.admitted, held)
    N, s = c.horizon, c.stage_size
    stages = c._last_solution[: N * s].reshape(N, s)
    ends = [stages[1, :12], stages[2, :12]]
    w = stages[1, 12:16]
    expected = np.mean([held_foot_forces(xk, w, held, c.predictor, c.baumgarte_rate).leg_forces for xk in ends],
                       axis=0) * held
    np.testing.assert_allclose(command.force, np.clip(expected, -650.0, 650.0), rtol=1e-9, atol=1e-9)
    # a foot the last plant sample did not load is not admitted (its load cell reads nothing)
    forces = np.zeros((1, 2, 2))
    forces[0, 0, 1] = c.plant_params.weight
    c.observe(0.025, np.tile(x0, (1, 1)), forces)
    assert np.array_equal(c.leg_force_command.admitted, held * [1.0, 0.0])


def test_force_stance_takes_away_the_first_steps_flight_samples():
    """0.4 m/s for 1 s from standing: rate servos (RATE_SERVOS) let both feet go for some samples in the first
    step (the cuts of the stance leg's rate, docs/walking_nmpc.md); the defaults, whose fast gait force-controls
    the held legs, have no flight sample."""
    duration = 1.0
    rates_only = nmpc.closed_loop(nmpc.WalkingNMPC(v_target=0.4, **nmpc.RATE_SERVOS), duration)
    robot = nmpc.WalkingNMPC(v_target=0.4)
    assert robot.stance_admittance == GAIN
    admitted = nmpc.closed_loop(robot, duration)
    assert rates_only.status == admitted.status == "completed"
    assert flight_samples(rates_only.forces, rates_only.params).sum() > 0
    assert flight_samples(admitted.forces, admitted.params).sum() == 0
    assert admitted.peak_leg_force <= LEG_ACTUATOR.force_limit + YIELD_TOLERANCE
