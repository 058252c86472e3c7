"""The physics that makes the NMPC walk real (issue 17): the Coulomb cone of the contact law, the slip and
flight rules, the leg actuator's force, the step regularity and the deadline statistics."""
import math
import warnings

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from bipedlab import continuous as cm
from bipedlab.continuous import actuator, contact, plant, touchdown
from bipedlab.continuous.params import COULOMB_PARAMS, DEFAULT_CONTINUOUS_PARAMS, ContinuousParams
from bipedlab.controllers import nmpc

REPORT = DEFAULT_CONTINUOUS_PARAMS


def point_force(z, xd, zd, p):
    return np.asarray(contact._point_force()(z, xd, zd, p.contact_args()), dtype=float).ravel()


def report_law(z, xd, zd, p):
    """Eq. 49 as the report prints it (with our saturation), written here independently of the package."""
    fx = -p.d_x / (1 + math.exp(min(p.alpha * z, 700))) * xd
    fz = -p.k * math.exp(min(-p.beta * z, 40)) * z - p.d_z / (1 + math.exp(min(p.gamma * z, 700))) * min(zd, 0)
    return np.clip([fx, fz], -p.force_limit, p.force_limit)


@settings(max_examples=300, deadline=None)
@given(z=st.floats(-0.02, 0.02), xd=st.floats(-5.0, 5.0), zd=st.floats(-2.0, 2.0),
       mu=st.floats(0.05, 2.0))
@example(z=-0.0008772258648015244, xd=4.875, zd=0.0, mu=0.0546875)  # the light sliding foot hypothesis found
def test_coulomb_force_never_leaves_the_cone(z, xd, zd, mu):
    """|f_x| <= mu f_z, to the round-off of the clip: f_x is half the difference of two square roots of the
    size of the damper's force f_v (up to 5e4 N here), so a light, sliding foot (f_z of 0.2 N, f_v 5e4 N)
    carries an absolute error of a few eps f_v, 1e-11 N: measured 3e-12 N over mu f_z = 0.0115 N."""
    p = COULOMB_PARAMS.replace(friction_coefficient=mu)
    fx, fz = point_force(z, xd, zd, p)
    damper = p.d_x / (1 + math.exp(min(p.alpha * z, 700))) * abs(xd)   # |f_v|, the force the cone clips
    cone = mu * max(fz, 0.0)
    roundoff = 8 * np.finfo(float).eps * (damper + cone + p.friction_smoothing)
    assert abs(fx) <= cone * (1 + 1e-12) + roundoff


@settings(max_examples=200, deadline=None)
@given(z=st.floats(-0.01, 0.005), xd=st.floats(-1.0, 1.0), zd=st.floats(-1.0, 1.0))
def test_report_law_is_unchanged_when_selected(z, xd, zd):
    np.testing.assert_allclose(point_force(z, xd, zd, REPORT), report_law(z, xd, zd, REPORT), rtol=1e-9, atol=1e-9)


def test_coulomb_law_is_the_report_law_well_inside_the_cone():
    """Where the damper asks for at most half the cone, the Coulomb law is the report's to 1e-4."""
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(400):
        z, zd = rng.uniform(-0.004, 0.0), rng.uniform(-0.05, 0.0)
        ref = report_law(z, 0.0, zd, REPORT)
        cone = COULOMB_PARAMS.friction_coefficient * max(ref[1], 0.0)
        if cone < 50.0:  # the guarantee needs mu N - |f_v| well above delta
            continue
        sigmoid = 1 / (1 + math.exp(REPORT.alpha * z))
        xd = rng.uniform(-0.5, 0.5) * cone / (REPORT.d_x * sigmoid)  # |f_v| <= cone / 2
        ours = point_force(z, xd, zd, COULOMB_PARAMS)
        ref = report_law(z, xd, zd, REPORT)
        assert ours[1] == pytest.approx(ref[1], rel=1e-12)
        assert ours[0] == pytest.approx(ref[0], rel=1e-4, abs=1e-6)
        checked += 1
    assert checked > 100


def test_a_sliding_foot_is_held_at_the_cone():
    """Far outside the cone the Coulomb law gives mu N (to delta), opposing the motion; the report's damper
    gives whatever d_x x_dot asks."""
    z, zd = -0.002, -0.01
    fx, fz = point_force(z, 0.5, zd, COULOMB_PARAMS)
    assert fx == pytest.approx(-0.8 * fz, abs=COULOMB_PARAMS.friction_smoothing)
    assert abs(point_force(z, 0.5, zd, REPORT)[0]) > 2 * abs(fx)


def test_friction_parameters_are_checked():
    with pytest.raises(ValueError, match="friction"):
        ContinuousParams(friction="sticky")
    with pytest.raises(ValueError, match="friction_coefficient"):
        ContinuousParams(friction_coefficient=-0.1)
    with pytest.raises(TypeError, match="friction_smoothing"):
        ContinuousParams(friction_smoothing="0.5")


def test_leg_forces_carry_the_weight_of_a_robot_standing_on_vertical_legs():
    """Standing at rest on vertical legs, the legs carry the ground's vertical force: together the weight
    once the feet have settled (the ground holds m g), each its foot's normal force."""
    p = COULOMB_PARAMS
    x = cm.standing_state(p, q_legs=0.0)
    legs = actuator.leg_forces(x, p)
    feet = cm.ground_forces(x, p)
    np.testing.assert_allclose(legs, feet[:, 1], rtol=1e-12)
    assert legs.sum() == pytest.approx(p.weight, rel=1e-6)


def test_leg_force_is_the_ground_force_along_the_leg():
    p = COULOMB_PARAMS
    x = cm.standing_state(p, q_legs=0.25)
    x[5] = 0.003  # sliding a little: a horizontal force too
    rates = np.array([0.02, -0.01])
    f = cm.ground_forces(x, p, rates)
    expected = [f[i] @ [math.sin(x[2 + i]), math.cos(x[2 + i])] for i in range(2)]
    np.testing.assert_allclose(actuator.leg_forces(x, p, rates), expected, rtol=1e-12)
    assert actuator.leg_power([100.0, -50.0], [0.1, 0.2]).tolist() == [10.0, 10.0]


def test_actuator_limits_are_checked():
    with pytest.raises(ValueError, match="force_limit"):
        actuator.LegActuator(force_limit=0.0)
    with pytest.raises(ValueError, match="rate_limit"):
        actuator.LegActuator(rate_limit=-1.0)
    assert actuator.LEG_ACTUATOR.force_limit > 2 * COULOMB_PARAMS.weight  # one leg carries the robot


def samples_sliding(speed, duration, load_fraction, n=40, dt=0.005):
    """n samples of a standing robot whose centre of mass (so both feet) slides at ``speed`` for
    ``duration`` from t = 0.05 s, each foot loaded with ``load_fraction`` of the weight."""
    p = COULOMB_PARAMS
    t = np.arange(n) * dt
    x = np.tile(cm.standing_state(p, q_legs=0.0), (n, 1))
    x[(t >= 0.05) & (t < 0.05 + duration - 1e-12), 5] = speed
    forces = np.zeros((n, 2, 2))
    forces[:, :, 1] = load_fraction * p.weight
    return t, x, np.zeros((n, 4)), forces


def test_slip_rule_needs_a_loaded_foot_sliding_fast_for_long():
    p = COULOMB_PARAMS
    fast = 2 * plant.SLIP_SPEED
    long = 2 * plant.SLIP_DURATION
    assert plant.slip_time(*samples_sliding(fast, long, 0.5), p) == pytest.approx(0.05 + 0.055)
    assert plant.slip_time(*samples_sliding(fast, 0.6 * plant.SLIP_DURATION, 0.5), p) is None  # too short
    assert plant.slip_time(*samples_sliding(0.5 * plant.SLIP_SPEED, long, 0.5), p) is None  # creeping
    assert plant.slip_time(*samples_sliding(fast, long, 0.01), p) is None  # a light foot may slide


def test_flight_is_a_sample_where_no_foot_carries_five_percent_of_the_weight():
    p = COULOMB_PARAMS
    w = p.weight
    forces = np.zeros((3, 2, 2))
    forces[0, :, 1] = (0.04 * w, 0.04 * w)  # 8 % of the weight in all, but no foot carries 5 %
    forces[1, :, 1] = (0.05 * w, 0.0)
    forces[2, :, 1] = (0.0, 0.9 * w)
    assert touchdown.flight_samples(forces, p).tolist() == [True, False, False]


def test_flight_episodes_group_the_flight_samples_and_measure_how_far_the_robot_left_the_floor():
    p = COULOMB_PARAMS
    w = p.weight
    t = np.arange(8) * 0.0025
    x = np.tile(cm.standing_state(p), (8, 1))
    forces = np.zeros((8, 2, 2))
    forces[:, :, 1] = (w / 2, w / 2)
    # samples 3 and 4: nobody loaded, the whole robot 0.1 mm then 0.3 mm above where it stood (the feet with it)
    forces[3:5, :, 1] = 0.0
    x[3, 1] += 1e-4
    x[4, 1] += 3e-4
    forces[5, :, 1] = (0.1 * w, 0.9 * w)  # foot 2 catches the body
    forces[7, :, 1] = 0.0  # and a flight still running at the last sample
    x[7, 1] += 2e-3
    episodes = touchdown.flight_episodes(t, x, forces, p)
    assert len(episodes) == 2  # samples 3-4, then 7
    first, last = episodes
    assert first.start == pytest.approx(t[3]) and first.duration == pytest.approx(t[5] - t[3])
    assert first.foot == 1 and first.rise == pytest.approx(3e-4, abs=1e-12)
    assert last.start == pytest.approx(t[7]) and last.duration == 0.0 and last.rise == pytest.approx(2e-3, abs=1e-12)
    assert touchdown.flight_episodes(t[:3], x[:3], forces[:3], p) == ()
    with pytest.raises(ValueError, match="forces"):
        touchdown.flight_episodes(t, x, forces[:, 0], p)


def test_gait_regularity_measures_the_change_from_step_to_step():
    Td = touchdown.Touchdown
    steady = [Td(0.4 * k, k % 2, 0.2 * k) for k in range(8)]
    r = touchdown.gait_regularity(steady, skip=3)
    assert r.period_one and len(r.lengths) == 4 and r.length_change == pytest.approx(0.0, abs=1e-12)
    limp = [Td(0.4 * k, k % 2, 0.2 * k + (0.012 if k == 6 else 0.0)) for k in range(8)]
    r = touchdown.gait_regularity(limp, skip=3)
    assert not r.period_one and r.length_change == pytest.approx((0.212 - 0.188) / 0.212, rel=1e-9)  # 6 -> 7
    backwards = steady[:5] + [Td(2.0, 1, 0.7), Td(2.4, 0, 1.0), Td(2.8, 1, 1.2)]
    assert not touchdown.gait_regularity(backwards, skip=3).period_one
    assert not touchdown.gait_regularity(steady[:4], skip=3).period_one  # too few steps to judge
    # two touchdowns in one sample: a step of zero duration, then an infinite change (no NaN, no warning)
    doubled = steady[:6] + [Td(2.0, 0, 1.2), Td(2.4, 1, 1.4)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = touchdown.gait_regularity(doubled, skip=3)
    assert r.durations.tolist()[-2] == pytest.approx(0.0, abs=1e-12)
    assert r.duration_change == math.inf and not r.period_one


def test_deadline_statistics():
    stats = nmpc.DeadlineStats.of([0.01] * 98 + [0.03, 0.05], [True] * 99 + [False], deadline=0.025)
    assert (stats.misses, stats.unconverged_applied, stats.solves) == (2, 1, 100)
    assert stats.median == pytest.approx(0.01) and stats.p90 == pytest.approx(0.01)
    assert 0.03 < stats.p99 < 0.05


@pytest.mark.slow
def test_the_real_robot_plant_keeps_its_actuator_friction_and_delay():
    """Eight solves of WalkingNMPC(**REAL_ROBOT) (the virtual machine: no compile in CI): the delay holds the
    robot at rest over the first interval; in the plant no sample is flight, every foot force is inside the
    friction cone, every leg force at most YIELD_TOLERANCE above the actuator's limit (the legs give way),
    every leg rate within the rate limit; the deadline statistics count every solve.
    (Whether it walks for 15 s is not asserted here: see notebook 07 and benchmarks/nmpc_closed_loop_runs.py.)"""
    c = nmpc.WalkingNMPC(**nmpc.REAL_ROBOT, v_target=0.4, compiled=False)
    assert c.plan_mu is not None and c.predictor.friction == "report"  # the cone is a constraint of the plan
    samples = 5
    r = nmpc.closed_loop(c, 8 * c.dt, samples=samples, plan_first=True)
    assert r.delay and r.deadline.solves == len(r.solve_times) == 8
    assert 0 < r.deadline.median <= r.deadline.p90 <= r.deadline.p99 and 0 <= r.deadline.misses <= 8
    assert 0 <= r.deadline.unconverged_applied <= 8
    assert np.all(r.w[1:samples + 1] == 0.0)  # the first interval: nothing committed yet
    assert r.flight_fraction == 0.0 and not r.fell
    mu = r.params.friction_coefficient
    fx, fz = r.forces[..., 0], r.forces[..., 1]
    assert np.all(np.abs(fx) <= mu * np.maximum(fz, 0.0) + 1e-9)
    assert r.peak_friction_ratio <= mu + 1e-9
    e = np.stack((np.sin(r.x[:, 2:4]), np.cos(r.x[:, 2:4])), axis=-1)  # each leg's direction, foot to hip
    along = np.sum(r.forces * e, axis=-1)
    assert np.max(np.abs(along)) <= c.actuator.force_limit + actuator.YIELD_TOLERANCE
    assert r.peak_leg_force == pytest.approx(np.max(np.abs(along)), rel=1e-9)
    step = c.dt / samples
    assert np.all(np.abs(r.w[:, 2:4]) <= c.actuator.rate_limit)  # commanded
    # integrated: a leg commanded at its rate limit that also gives way moves a little faster
    assert np.all(np.abs(np.diff(r.x[:, 10:12], axis=0)) <= 1.01 * c.actuator.rate_limit * step)


def test_plan_mu_is_checked():
    with pytest.raises(ValueError, match="plan_mu"):
        nmpc.WalkingNMPC(plan_mu=0.0)
    with pytest.raises(TypeError, match="plan_mu"):
        nmpc.WalkingNMPC(plan_mu="0.7")


def test_friction_cone_rows_bind_on_the_cone_and_never_in_the_air():
    """The plan's cone rows (f_x - mu N, -f_x - mu N), N the smooth positive part of f_z: by hand."""
    mu, delta = 0.7, 10.0
    normal = 300.0
    positive = (normal + math.sqrt(normal**2 + delta**2)) / 2  # 300.083 N
    on_cone = contact.friction_cone_rows(mu * positive, normal, mu, delta)
    assert on_cone[0] == pytest.approx(0.0, abs=1e-12) and on_cone[1] == pytest.approx(-2 * mu * positive)
    inside = contact.friction_cone_rows(0.5 * mu * normal, normal, mu, delta)
    assert max(inside) < 0
    outside = contact.friction_cone_rows(-1.1 * mu * normal, normal, mu, delta)
    assert outside[1] > 0 > outside[0]
    # a foot in the air: no force, or the soft spring's pull just above the ground (f_z < 0)
    for pull in (0.0, -3.0):
        rows = contact.friction_cone_rows(0.0, pull, mu, delta)
        assert rows[0] == rows[1] < 0
        assert rows[0] == pytest.approx(-mu * (pull + math.sqrt(pull**2 + delta**2)) / 2)


def hand_yield_target(force, limit, eps):
    """F - relu(F - limit) + relu(-F - limit), relu(a) = (a + sqrt(a^2 + eps^2)) / 2 (the actuator docstring)."""
    def relu(a):
        return (a + math.sqrt(a * a + eps * eps)) / 2
    return force - relu(force - limit) + relu(-force - limit)


@pytest.mark.parametrize("floor", [REPORT, COULOMB_PARAMS], ids=["report", "coulomb"])
def test_a_yielding_leg_holds_the_actuators_limit(floor):
    """A standing robot whose legs are commanded to extend at 0.5 m/s (its feet sliding forward at 0.2 m/s on
    the Coulomb floor, where the law bends at the cone): the commanded rate asks far more than 650 N of
    each leg; the plant's yielding rates give the smooth limit of the hand formula, to YIELD_TOLERANCE, and
    a leg commanded gently keeps its rate."""
    act = actuator.LEG_ACTUATOR
    x = cm.standing_state(floor, q_legs=0.2)
    x[5] = 0.2
    w = np.array([0.0, 0.0, 0.5, -0.01])  # leg 2 shortens slowly: its foot unloads onto the spring alone
    commanded = actuator.leg_forces(x, floor, w[2:4])
    assert commanded[0] > 2 * act.force_limit and commanded[1] < act.force_limit - 100  # leg 2 below
    rates = np.asarray(actuator.casadi_yielding_rates(floor, act)(x, w), dtype=float).ravel()
    held = actuator.leg_forces(x, floor, rates)
    expected = hand_yield_target(commanded[0], act.force_limit, actuator.YIELD_SMOOTHING)
    assert expected < act.force_limit
    assert held[0] == pytest.approx(expected, abs=actuator.YIELD_TOLERANCE)
    assert held[0] <= act.force_limit + actuator.YIELD_TOLERANCE
    assert rates[1] == pytest.approx(w[3], abs=1e-3)  # below the limit the command is applied (to 1 mm/s)
    assert held[1] == pytest.approx(commanded[1], abs=0.1)


def test_the_plants_legs_never_push_above_the_limit_on_a_run_that_saturates():
    """The standing robot on the Coulomb floor, both legs commanded to extend at the rate limit for 0.1 s (the
    commanded rate alone would ask several kN of each leg): every plant sample's leg force is at most
    YIELD_TOLERANCE above the limit, and the legs do saturate (within YIELD_SMOOTHING below it)."""
    act = actuator.LEG_ACTUATOR
    p = COULOMB_PARAMS
    x = cm.standing_state(p, q_legs=0.2)
    w = np.array([0.0, 0.0, act.rate_limit, act.rate_limit])
    assert np.all(actuator.leg_forces(x, p, w[2:4]) > 3 * act.force_limit)
    run = plant.Plant(p, interval=0.1, samples=50, actuator=act)
    states = run.step(x, w)
    rates = run.applied_leg_rates(states, w)
    legs = np.array([actuator.leg_forces(xk, p, rk) for xk, rk in zip(states, rates)])
    assert np.max(np.abs(legs)) <= act.force_limit + actuator.YIELD_TOLERANCE
    assert np.max(legs) >= act.force_limit - actuator.YIELD_SMOOTHING


class _Tight(nmpc.WalkingNMPC):
    """WalkingNMPC solved to a tight tolerance (the default 1e-4 leaves a flat direction, the torques' small
    weight, loose by more than the comparison below needs)."""

    def solver_options(self):
        options = super().solver_options()
        if self.solver == "fatrop":
            options["fatrop"].update(tol=1e-9)
        else:
            options["ipopt"].update(tol=1e-9, acceptable_tol=1e-9, acceptable_iter=0)
        return options


class _RowsOnNextState(_Tight):
    """The formulation before fatrop could take it, built with continuity_rows=True (each stage holding its end
    point, tied to x_{k+1} by the continuity rows): each stage's path rows written on x_{k+1}."""

    def _path_state(self, end, x_next):
        return x_next


@pytest.mark.slow
def test_path_rows_on_the_stage_own_variables_give_the_same_solution_and_fatrop_takes_them():
    """REAL_ROBOT's rows (cone, leg force, no flight, delay) on a 4-interval horizon, with a 150 N leg limit
    and plan_mu 0.2 so that rows bind: one solve from standing by IPOPT on the stage layout with the rows on
    x_{k+1} (before), by IPOPT without the continuity rows (x_{k+1} as the last collocation state: now), and
    by fatrop on the stage layout with the rows on the end point of the stage's own interval (it refuses the
    first, asserted): the same solution. The virtual machine, a few tens of milliseconds per solve."""
    options = {**nmpc.REAL_ROBOT, "max_iter": 300, "plan_mu": 0.2, "actuator": actuator.LegActuator(force_limit=150.0),
               "v_target": 0.4, "compiled": False, "horizon": 4}
    assert options["continuity_rows"]  # REAL_ROBOT's own NLP has them
    solutions = {}
    for name, cls, solver, rows in (("before", _RowsOnNextState, "ipopt", True), ("ipopt", _Tight, "ipopt", False),
                                    ("fatrop", _Tight, "fatrop", True)):
        c = cls(**{**options, "continuity_rows": rows}, solver=solver)
        z, converged, _, _ = c._solve_nlp(0.0, c.default_x0())
        assert converged, name
        solutions[name] = c._split(z)
    with pytest.raises(RuntimeError, match="structure"):  # fatrop's stages cannot hold a row on x_{k+1}
        _RowsOnNextState(**options, solver="fatrop").build()
    X, W = solutions["before"]
    support = actuator.casadi_support_forces(c.predictor, c.smooth_eps)
    legs = np.array([np.asarray(support(X[:, k + 1], W[:, k])[1]).ravel() for k in range(1, c.horizon)])
    assert np.max(np.abs(legs)) == pytest.approx(150.0, abs=1e-4)  # a leg-force row binds: the test can tell
    for name in ("ipopt", "fatrop"):
        for before, now in zip(solutions["before"], solutions[name]):
            assert np.max(np.abs(now - before)) < 1e-4, name  # states [m, rad, /s], inputs [N m, m/s]


def test_solve_deadline_is_checked():
    for bad in (0.0, -0.01, nmpc.DEADLINE_MARGIN, nmpc.MAX_SOLVE_DEADLINE * 2, float("nan")):
        with pytest.raises(ValueError, match="solve_deadline"):
            nmpc.WalkingNMPC(solve_deadline=bad)
    with pytest.raises(TypeError, match="solve_deadline"):
        nmpc.WalkingNMPC(solve_deadline="0.025")
    with pytest.raises(ValueError, match="solve_deadline.*ipopt"):
        nmpc.WalkingNMPC(solve_deadline=0.025, solver="fatrop")
    assert "max_wall_time" not in nmpc.WalkingNMPC(compiled=False).solver_options()["ipopt"]  # off by default
    c = nmpc.WalkingNMPC(solve_deadline=0.025, compiled=False)
    assert c.solver_options()["ipopt"]["max_wall_time"] == pytest.approx(0.025 - nmpc.DEADLINE_MARGIN)


@pytest.mark.slow
def test_a_solve_stopped_at_its_deadline_is_unconverged_and_the_first_plan_has_none():
    """REAL_ROBOT's NLP on a 4-interval horizon (the virtual machine) from standing needs tens of IPOPT
    iterations (7, about 10 ms); with a deadline of DEADLINE_MARGIN + 1 ms (IPOPT's max_wall_time 1 ms) the solve
    is stopped: reported not converged and stopped, with IPOPT's status, after fewer iterations (1, about 3 ms),
    returning within the deadline plus DEADLINE_MARGIN (IPOPT looks at its clock after each iteration). The
    first plan, without a deadline, still converges."""
    options = {**nmpc.REAL_ROBOT, "max_iter": 300, "v_target": 0.4, "compiled": False, "horizon": 4}
    free = nmpc.WalkingNMPC(**options)
    full = free.solve(0.0, free.default_x0())
    assert full.converged and not full.stopped and free.last_return_status != "Maximum_WallTime_Exceeded"
    deadline = nmpc.DEADLINE_MARGIN + 0.001
    c = nmpc.WalkingNMPC(**options, solve_deadline=deadline)
    c.build()
    c.solve(0.0, c.default_x0())  # a first call: CasADi's one-time work, outside the deadline's check below
    c.reset()
    r = c.solve(0.0, c.default_x0())
    assert c.last_return_status == "Maximum_WallTime_Exceeded"
    assert r.stopped and not r.converged and np.all(np.isfinite(r.w))
    assert 0 <= r.iterations < full.iterations
    assert r.seconds <= deadline + nmpc.DEADLINE_MARGIN
    c.reset()
    assert c.plan_before_start(0.0, c.default_x0()) > 0  # converged: the plan has no deadline
