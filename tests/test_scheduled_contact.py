"""The contact-scheduled predictor of WalkingNMPC: held feet, checked against first principles (the weight, a
symmetric stance, finite differences of the foot's velocity along the predicted motion)."""
import math

import numpy as np
import pytest

from bipedlab.continuous import params as cp
from bipedlab.continuous.numeric import forward_kinematics, point_jacobian
from bipedlab.continuous.plant import standing_state
from bipedlab.controllers import nmpc
from bipedlab.controllers.scheduled_contact import BAUMGARTE_RATE, held_foot_forces

P = cp.COULOMB_PARAMS


def foot_velocity(x, w, foot, p=P):
    """The foot's velocity from the numpy back-end: J(q, L) q_dot - L_dot e(q) (the leg rate moves the foot)."""
    J = point_jacobian(f"foot{foot + 1}", x[:5], p, x[10:12])
    angle = x[2 + foot]
    return J @ x[5:10] - w[2 + foot] * np.array([math.sin(angle), math.cos(angle)])


def test_standing_still_on_one_leg_the_stance_foot_carries_the_weight_and_the_swing_foot_nothing():
    """A vertical leg under the centre of mass, at rest, motors off: f = (0, m g) on the held foot, the leg
    force m g, and no force at all on the foot in the air; the body does not accelerate."""
    x = standing_state(P, q_legs=0.0)
    for stance in (0, 1):
        contact = np.eye(2)[stance]
        r = held_foot_forces(x, np.zeros(4), contact, P)
        assert r.forces[stance] == pytest.approx([0.0, P.weight], abs=1e-9)
        assert r.forces[1 - stance] == pytest.approx([0.0, 0.0], abs=1e-12)
        assert r.leg_forces == pytest.approx(np.eye(2)[stance] * P.weight, abs=1e-9)
        assert r.x_dot[5:10] == pytest.approx(np.zeros(5), abs=1e-9)


def test_double_support_at_rest_shares_the_weight_symmetrically():
    """Legs at +-0.2 rad, torso upright, at rest: each foot carries half the weight, with equal and opposite
    horizontal forces (the two legs' thrusts f . e cancel sideways), and the body stays at rest."""
    x = standing_state(P, q_legs=0.2)
    r = held_foot_forces(x, np.zeros(4), [1, 1], P)
    assert r.forces[:, 1] == pytest.approx([P.weight / 2, P.weight / 2], rel=1e-9)
    assert r.forces[0, 0] == pytest.approx(-r.forces[1, 0], abs=1e-9)
    assert r.x_dot[5:10] == pytest.approx(np.zeros(5), abs=1e-9)


def test_a_held_foot_decelerates_at_the_baumgarte_rate():
    """A moving robot with an input: the stance foot's acceleration, by central differences of its velocity
    (numpy back-end) along the predicted motion x + s x_dot, is -BAUMGARTE_RATE times its velocity (the leg
    rate held over the interval); the foot in the air is free (no force)."""
    x = standing_state(P, q_legs=0.15)
    x[5:10] = [0.3, -0.05, 0.4, -0.6, 0.2]
    x[10:12] = [0.48, 0.49]
    w = np.array([5.0, -3.0, 0.2, -0.1])
    r = held_foot_forces(x, w, [0, 1], P)
    step = 1e-6
    acceleration = (foot_velocity(x + step * r.x_dot, w, 1) - foot_velocity(x - step * r.x_dot, w, 1)) / (2 * step)
    velocity = foot_velocity(x, w, 1)
    assert np.linalg.norm(velocity) > 0.1  # the check is not trivial
    assert acceleration == pytest.approx(-BAUMGARTE_RATE * velocity, abs=1e-5)
    assert r.velocities[1] == pytest.approx(velocity, abs=1e-12)
    assert r.forces[0] == pytest.approx([0.0, 0.0], abs=1e-12)
    assert r.heights == pytest.approx([forward_kinematics(x[:5], P, x[10:12]).foot1[1],
                                       forward_kinematics(x[:5], P, x[10:12]).foot2[1]], abs=1e-12)


def test_held_foot_forces_and_the_option_reject_bad_input():
    x = standing_state(P, q_legs=0.2)
    with pytest.raises(ValueError, match="contact must be two flags"):
        held_foot_forces(x, np.zeros(4), [0, 0], P)
    with pytest.raises(ValueError, match="contact must be two flags"):
        held_foot_forces(x, np.zeros(4), [0.5, 1], P)
    with pytest.raises(ValueError, match="contact"):
        nmpc.WalkingNMPC(contact="rigid")
    with pytest.raises(ValueError, match="double_support"):
        nmpc.WalkingNMPC(contact="scheduled", double_support=-0.1)
    with pytest.raises(ValueError, match="start_support"):
        nmpc.WalkingNMPC(contact="scheduled", start_support=10.0)
    with pytest.raises(ValueError, match="baumgarte_rate"):
        nmpc.WalkingNMPC(contact="scheduled", baumgarte_rate=-1.0)


def test_contact_schedule_follows_the_gait_clock():
    """From standing: both feet held for start_support, then the stance foot (leg 2) alone; the swing foot
    lands on the interval before the nominal step end (step_time = 2 l sin(step_angle) / v) and is held from
    the next, without a double support after a touchdown, and leg 2 swings; a swing foot's least height is
    swing_clearance sin(pi s), s its phase over the swing, and 0 on its landing interval."""
    c = nmpc.WalkingNMPC(contact="scheduled", v_target=0.4, horizon=24, start_support=0.1, dt=0.025,
                         clock_ramp=False, late_retraction=False)  # the nominal clock (the ramped one: below)
    step_time = 2 * 0.5 * math.sin(0.2) / 0.4
    assert c.step_time == pytest.approx(step_time)
    s = c.contact_schedule(0.0)
    ends = 0.025 * np.arange(1, 25)  # each interval is labelled by the clock at its end
    first = ends < step_time
    double = ends < 0.1 - 1e-9
    held = np.vstack((np.where(first, double, True), np.where(first, True, False))).astype(float)
    assert np.array_equal(s[0:2], held)
    landing = np.zeros((2, 24))
    landing[0, np.flatnonzero(~first)[0] - 1] = 1.0
    assert np.array_equal(s[2:4], landing)
    clearance = np.zeros((2, 24))
    swing1 = first & ~double
    clearance[0, swing1] = c.swing_clearance * np.sin(np.pi * (ends[swing1] - 0.1) / (step_time - 0.1))
    clearance[1, ~first] = c.swing_clearance * np.sin(np.pi * (ends[~first] - step_time) / step_time)
    clearance[landing == 1.0] = 0.0
    assert s[4:6] == pytest.approx(clearance)


@pytest.mark.slow
def test_scheduled_walking_nmpc_short_run_converges_and_stays_up():
    """A quarter second of the robot (WalkingNMPC's defaults) from standing on the virtual machine (no compilation): every
    solve converges, the robot stays up, the leg force stays within the actuator's limit (the plant's legs
    yield), and no foot's ground force leaves the floor's cone."""
    controller = nmpc.WalkingNMPC(compiled=False, v_target=0.4)
    result = nmpc.closed_loop(controller, 10 * controller.dt, plan_first=True)
    assert not result.fell
    assert result.converged.all()
    assert result.peak_leg_force <= controller.actuator.force_limit + 1.0  # YIELD_TOLERANCE
    assert result.peak_friction_ratio <= P.coulomb_limit * (1 + 1e-9)


def test_leg_acceleration_is_the_rate_change_over_the_interval():
    """Leg rates 0.1 and -0.2 m/s, then 0.3 and -0.2 m/s, over 25 ms intervals: 8 and 0 m/s^2 (the torques do
    not enter)."""
    a = nmpc.leg_acceleration(np.array([5.0, 1.0, 0.1, -0.2]), np.array([-3.0, 0.0, 0.3, -0.2]), 0.025)
    assert a == pytest.approx([8.0, 0.0])


def test_the_leg_acceleration_term_adds_dt_w_a_a_squared_for_the_held_legs_between_consecutive_intervals():
    """The NLP's objective with w_a = 2 minus the same objective with w_a = 0, at one decision vector, is
    sum_k dt w_a sum_i c_ik |(L_dot_ik - L_dot_i,k-1) / dt|^2 over the pairs of consecutive intervals of the
    horizon (the first pair: the committed input and the first free one), c_ik = 1 where leg i is held over
    interval k, written out by hand; a horizon of 3 intervals (uncompiled). After a touchdown of leg 2 at
    t = 0 (its stance, a single support: only leg 2 held, leg 1 swings: its rate changes are free); before the
    first touchdown (the start from rest, both feet held) the term is off."""
    options = dict(compiled=False, horizon=3, v_target=0.4)
    with_term = nmpc.WalkingNMPC(**{**options, "w_a": 2.0}).build()
    without = nmpc.WalkingNMPC(**{**options, "w_a": 0.0}).build()
    x = with_term.default_x0()
    z = with_term._initial_guess(x)
    rates = np.array([[0.1, -0.2], [0.3, -0.2], [0.3, 0.1]])  # L1_dot, L2_dot of intervals 0, 1, 2
    for k in range(3):
        z[k * with_term.stage_size + 12 + 2: k * with_term.stage_size + 12 + 4] = rates[k]
    leg_2_held = 0.025 * 2.0 * ((0.1 + 0.2) / 0.025) ** 2
    for first_step, by_hand in ((True, 0.0), (False, leg_2_held)):
        with_term._first_step = without._first_step = first_step
        t = 0.0
        assert with_term.contact_schedule(t)[0:2].tolist() == ([[1.0] * 3, [1.0] * 3] if first_step else
                                                             [[0.0] * 3, [1.0] * 3])
        p_with = np.r_[x, with_term._parameters(t, x).ravel(order="F")]
        p_without = np.r_[x, without._parameters(t, x).ravel(order="F")]
        difference = float(with_term._objective(z, p_with)) - float(without._objective(z, p_without))
        assert difference == pytest.approx(by_hand, rel=1e-9)


def test_the_leg_acceleration_and_landing_speed_options_reject_bad_input():
    with pytest.raises(ValueError, match="w_a"):
        nmpc.WalkingNMPC(contact="scheduled", w_a=-1.0)
    with pytest.raises(ValueError, match="fatrop"):
        nmpc.WalkingNMPC(contact="scheduled", w_a=1.0, solver="fatrop")
    with pytest.raises(ValueError, match="landing_speed"):
        nmpc.WalkingNMPC(contact="scheduled", landing_speed=0.0)
    with pytest.raises(ValueError, match="landing_speed"):
        nmpc.WalkingNMPC(contact="soft", landing_speed=0.1)
    with pytest.raises(TypeError, match="w_a"):
        nmpc.WalkingNMPC(contact="scheduled", w_a="1")
    with pytest.raises(ValueError, match="landing_slide"):
        nmpc.WalkingNMPC(contact="scheduled", landing_slide=-0.1)
    with pytest.raises(ValueError, match="landing_slide"):
        nmpc.WalkingNMPC(contact="soft", landing_slide=0.1)


def test_the_landing_rows_cap_the_landing_foot_velocity_from_the_numpy_kinematics():
    """Foot 1 in the air on its landing interval, foot 2 held, the robot moving: the landing rows of
    landing_speed = 0.3 and landing_slide = 0.2 are v_z + 0.3 (>= 0) and v_x - 0.2, -v_x - 0.2 (<= 0), v the
    foot's velocity J q_dot - L_dot e from the numpy back-end; on a foot that is not landing they are the
    constant 1 and -1, strictly inside their bounds."""
    c = nmpc.WalkingNMPC(compiled=False, landing_speed=0.3, landing_slide=0.2, v_target=0.4)
    x = standing_state(P, q_legs=0.15)
    x[5:10] = [0.3, -0.05, 0.4, -0.6, 0.2]
    x[10:12] = [0.48, 0.49]
    w = np.array([5.0, -3.0, 0.2, -0.1])
    par = np.zeros(18)
    par[12:14] = [0.0, 1.0]  # held: foot 2
    par[14:16] = [1.0, 0.0]  # landing: foot 1
    rows = c._scheduled_rows(x, w, par)
    per_foot = len(rows) // 2  # f_z, the cone's two, clearance, landing height, speed, slide's two, leg force
    assert per_foot == 9
    v = foot_velocity(x, w, 0)
    speed, slide_ahead, slide_back = (float(rows[i][0]) for i in (5, 6, 7))
    assert speed == pytest.approx(v[1] + 0.3, abs=1e-9)
    assert (rows[5][1], rows[5][2]) == (0.0, math.inf)
    assert slide_ahead == pytest.approx(v[0] - 0.2, abs=1e-9)
    assert slide_back == pytest.approx(-v[0] - 0.2, abs=1e-9)
    assert rows[6][1:] == rows[7][1:] == (-math.inf, 0.0)
    assert [float(rows[per_foot + i][0]) for i in (5, 6, 7)] == [1.0, -1.0, -1.0]


def test_step_for_speed_keeps_the_step_while_it_is_short_enough_and_shortens_it_below():
    """max_step_time 0.4 s on 0.5 m legs with step_angle 0.2 rad (a step of 2 l sin 0.2 = 0.199 m): at 0.5 m/s
    the step takes 0.397 s, the angle is kept; at 0.3 m/s the step is 0.3 * 0.4 = 0.12 m long, 2 l sin(angle)
    = 0.12, and WalkingNMPC's step time is 0.4 s; without the cap the step time is 0.199 / 0.3 = 0.662 s."""
    assert nmpc.step_for_speed(0.2, 0.5, 0.4, 0.5) == 0.2
    assert nmpc.step_for_speed(0.2, 0.3, 0.4, 0.5) == pytest.approx(math.asin(0.12))
    slow = nmpc.WalkingNMPC(contact="scheduled", v_target=0.3, max_step_time=0.4)
    assert slow.step_angle == pytest.approx(math.asin(0.12))
    assert slow.step_time == pytest.approx(0.4)
    assert nmpc.WalkingNMPC(contact="scheduled", v_target=0.3, gait="fast").step_time == pytest.approx(math.sin(0.2) / 0.3)
    assert nmpc.WalkingNMPC(contact="scheduled", v_target=0.5, max_step_time=0.4).step_angle == 0.2


def test_the_ramped_clock_runs_at_the_pace_of_the_speed_ramp():
    """Ramp 0.5 s: at t = 0.25 s the clock shows 0.25^2 / (2 * 0.5) = 0.0625 s, at the ramp's end 0.25 s, and
    after it runs at full pace, 1.0 - 0.25 = 0.75 s at t = 1 s; without a ramp it is t."""
    assert nmpc.ramped_clock_time(0.25, 0.5) == pytest.approx(0.0625)
    assert nmpc.ramped_clock_time(0.5, 0.5) == pytest.approx(0.25)
    assert nmpc.ramped_clock_time(1.0, 0.5) == pytest.approx(0.75)
    assert nmpc.ramped_clock_time(0.3, 0.0) == 0.3


def test_clock_ramp_and_late_retraction_shape_the_first_step_from_standing():
    """clock_ramp: before the first touchdown, the phase at the end of interval k is the ramped clock's time at
    (k + 1) dt over the step time, and both feet are held while the clock's time is below its time at
    start_support; after a touchdown the clock is the nominal one again. late_retraction: the swing leg's length
    reference is l during that double support and l - retraction sin^2(pi s) after it, s its phase over the
    swing (by hand from the clock)."""
    c = nmpc.WalkingNMPC(contact="scheduled", v_target=0.4, horizon=24, clock_ramp=True, late_retraction=True,
                         start_support=0.4, ramp_time=0.5)
    ends = 0.025 * np.arange(1, 25)
    clock = np.array([nmpc.ramped_clock_time(e, 0.5) for e in ends])
    assert [phase for _, phase, _ in c.gait_clock(0.0, 24)] == pytest.approx(clock / c.step_time)
    support = nmpc.ramped_clock_time(0.4, 0.5)
    held = c.contact_schedule(0.0)[0:2]
    assert np.array_equal(held[0], (clock < support - 1e-9).astype(float))  # leg 1 swings after the support
    assert np.array_equal(held[1], np.ones(24))
    swing = np.clip((clock - support) / (c.step_time - support), 0.0, None)
    assert c.reference(0.0)[2] == pytest.approx(0.5 - c.retraction * np.sin(np.pi * swing) ** 2)
    c._first_step, c._t_touchdown = False, 1.0  # a touchdown at t = 1 s: the nominal clock
    assert [phase for _, phase, _ in c.gait_clock(1.0, 3)] == pytest.approx(0.025 * np.arange(1, 4) / c.step_time)
    plain = nmpc.WalkingNMPC(contact="scheduled", v_target=0.4, clock_ramp=False)
    assert [plain.clock_time(t) for t in (0.1, 0.7)] == [0.1, 0.7]


def test_the_first_step_options_reject_bad_input():
    with pytest.raises(ValueError, match="max_step_time"):
        nmpc.WalkingNMPC(contact="scheduled", max_step_time=0.0)
    with pytest.raises(ValueError, match="step_time or max_step_time"):
        nmpc.WalkingNMPC(contact="scheduled", max_step_time=0.4, step_time=0.4)
    with pytest.raises(TypeError, match="max_step_time"):
        nmpc.WalkingNMPC(contact="scheduled", max_step_time="0.4")
    for name in ("clock_ramp", "late_retraction"):
        with pytest.raises(ValueError, match=name):
            nmpc.WalkingNMPC(contact="soft", **{name: True})
        with pytest.raises(TypeError, match=name):
            nmpc.WalkingNMPC(contact="scheduled", **{name: 1})
    with pytest.raises(ValueError, match="ramped clock"):  # 0.6 s of support is 0.35 s by the ramped clock
        nmpc.WalkingNMPC(contact="scheduled", v_target=1.0, clock_ramp=True, start_support=0.6)
    with pytest.raises(ValueError, match="start_support"):  # 0.5 s, longer than the 0.497 s step
        nmpc.WalkingNMPC(contact="scheduled", v_target=0.4, start_support=0.5, clock_ramp=False)
    ramped = nmpc.WalkingNMPC(contact="scheduled", v_target=0.4, clock_ramp=True, start_support=0.5)
    assert ramped.support_end(True) == pytest.approx(0.25)  # by the ramped clock: a swing of 0.247 s is left


def test_the_robot_options_that_do_not_apply_are_named_together_with_their_off_values():
    """The defaults (the robot) hold options of the scheduled predictor and of IPOPT only: another predictor
    or solver is refused with one message naming each and the value that turns it off; FIRST_WALKING and
    REAL_ROBOT turn them off, so they take the soft predictor, and REAL_ROBOT also fatrop."""
    with pytest.raises(ValueError) as soft:
        nmpc.WalkingNMPC(contact="soft")
    assert ("clock_ramp, late_retraction, clock_warm_start, landing_slide are options of contact='scheduled' only: "
            "with contact='soft' give clock_ramp=False, late_retraction=False, clock_warm_start=False, "
            "landing_slide=None") in str(soft.value)
    with pytest.raises(ValueError, match=r"tuned_line_search, warm_multipliers, steady_max_iter, tolerance are "
                                         r"options of solver='ipopt' only: with solver='sqpmethod' give "
                                         r"tuned_line_search=False, warm_multipliers=False, steady_max_iter=None, "
                                         r"tolerance=0.0001"):
        nmpc.WalkingNMPC(solver="sqpmethod")
    assert nmpc.WalkingNMPC(**nmpc.FIRST_WALKING).contact == "soft"
    assert nmpc.WalkingNMPC(**{**nmpc.REAL_ROBOT, "solver": "fatrop"}).solver == "fatrop"


def test_the_defaults_are_the_real_robot_with_the_scheduled_predictor_and_its_levers():
    """WalkingNMPC's defaults against REAL_ROBOT: the scheduled contact, the gait's w_v and w_l, the levers of issue 17
    and the NLP without continuity rows,
    written out by hand (the signature is their one source; REAL_ROBOT and FIRST_WALKING switch them off)."""
    assert nmpc.defaults_against(nmpc.REAL_ROBOT) == dict(
        contact="scheduled", w_v=None, tuned_ipopt=True, w_a=0.03, landing_slide=0.2, tuned_line_search=True,
        warm_multipliers=True, clock_warm_start=True, clock_ramp=True, late_retraction=True, gait="by speed",
        start_rate_drop=None, steady_max_iter=8, tolerance=1e-3, optimised_code=True, w_l=None, continuity_rows=None)
    robot = nmpc.WalkingNMPC()
    assert (robot.plant_params, robot.actuator, robot.delay, robot.plan_mu, robot.max_iter) == (
        nmpc.COULOMB_PARAMS, nmpc.LEG_ACTUATOR, True, nmpc.PLAN_MU, 60)


def test_the_gait_schedule_walks_slow_below_0_39_m_s_and_a_given_value_wins():
    """gait="by speed": at 0.3 m/s steps of at most 0.4 s (0.12 m: asin(0.12 / 1.0) = 0.1203 rad, l = 0.5 m),
    w_v 400, w_t 200, torso lean 0.1 rad, and so at 0.385 m/s; at 0.39 and 0.5 m/s the 0.2 rad steps, w_v 200,
    w_t 50, lean 0.05; a value given wins over the gait's; gait="fast" at 0.3 m/s has no step cap (0.2 rad, a
    0.662 s step)."""
    slow, fast = nmpc.WalkingNMPC(v_target=0.3), nmpc.WalkingNMPC(v_target=0.39)
    assert nmpc.WalkingNMPC(v_target=0.385).weights == slow.weights
    assert (slow.weights["w_v"], slow.weights["w_t"], slow.torso_lean, slow.max_step_time) == (400.0, 200.0, 0.1, 0.4)
    assert slow.start_rate_drop == 0.005 and fast.start_rate_drop == math.inf  # the first step's rate drop limit
    assert slow.step_angle == pytest.approx(math.asin(0.12), rel=1e-12) and slow.step_time == pytest.approx(0.4)
    for c in (fast, nmpc.WalkingNMPC(v_target=0.5)):
        assert (c.weights["w_v"], c.weights["w_t"], c.torso_lean, c.max_step_time, c.step_angle) == (
            200.0, 50.0, 0.05, None, 0.2)
    assert nmpc.WalkingNMPC(v_target=0.3, w_v=250.0).weights["w_v"] == 250.0
    plain = nmpc.WalkingNMPC(v_target=0.3, gait="fast")
    assert plain.step_angle == 0.2 and plain.step_time == pytest.approx(2 * 0.5 * math.sin(0.2) / 0.3)
    with pytest.raises(ValueError, match="gait"):
        nmpc.WalkingNMPC(gait="run")
    with pytest.raises(ValueError, match="no WalkingNMPC option"):
        nmpc.defaults_against({"mu": 0.8})
