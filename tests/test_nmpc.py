"""NMPC on the continuous model: short closed-loop runs (a few IPOPT solves each), never wall-time checks."""
import numpy as np
import pytest

from bipedlab.controllers import nmpc
from bipedlab import continuous as cm
from bipedlab.continuous import touchdown


def test_collocation_matrices_integrate_polynomials_exactly():
    """Radau collocation of degree d reproduces x' = t^(d-1) exactly (C: derivatives, D: end point)."""
    for d in (1, 2, 3):
        C, D = nmpc.radau_collocation(d)
        import casadi as ca

        tau = np.append(0.0, ca.collocation_points(d, "radau"))
        values = tau**d  # x(tau) = tau^d
        for j in range(1, d + 1):
            assert C[:, j] @ values == pytest.approx(d * tau[j] ** (d - 1), abs=1e-10)
        assert D @ values == pytest.approx(1.0, abs=1e-12)


def test_detect_touchdowns_counts_alternating_forward_steps():
    p = cm.DEFAULT_CONTINUOUS_PARAMS
    t = np.arange(8) * 0.1
    w = p.total_mass * p.biped.g
    # foot 2 lifts (leg 2 retracted by 2 cm) and lands, then foot 1 lifts and lands: two touchdowns
    x = np.tile(cm.standing_state(p), (8, 1))
    x[1, 11] -= 0.02
    x[4, 10] -= 0.02
    fz = np.array([[w / 2, w / 2], [w, 0.0], [w / 2, w / 2], [w / 2, w / 2], [0.0, w], [w / 2, w / 2],
                   [w / 2, w / 2], [w / 2, w / 2]])
    forces = np.zeros((8, 2, 2))
    forces[:, :, 1] = fz
    touchdowns, steps, flight = touchdown.detect_touchdowns(t, x, forces, p)
    assert [(round(a, 3), f) for a, f, _ in touchdowns] == [(0.2, 1), (0.5, 0)]
    assert steps == 0  # both feet at the same x: not ahead
    assert flight == 0.0


def test_alternates_ahead_breaks_on_a_repeated_foot_or_a_step_back():
    td = touchdown.Touchdown
    walk = [td(0.5, 1, 0.2), td(1.0, 0, 0.4), td(1.5, 1, 0.6)]
    assert touchdown.alternates_ahead(walk) and touchdown.alternates_ahead(walk[:1]) and touchdown.alternates_ahead([])
    assert not touchdown.alternates_ahead(walk + [td(1.6, 1, 0.65)])   # a bounce: the same foot again
    assert not touchdown.alternates_ahead(walk + [td(2.0, 0, 0.55)])   # the other foot, put down behind
    assert not touchdown.alternates_ahead(walk + [td(2.0, 0, 0.6)])    # level with the last is not ahead
    # the same chain forward_steps counts along: three steps ahead, and the bounce is dropped there
    assert touchdown.forward_steps(walk + [td(1.6, 1, 0.65), td(2.0, 0, 0.8)]) == 3


@pytest.mark.slow
def test_report_nmpc_fixed_legs_runs_and_takes_no_step():
    """Three solves of the report's formulation from standing: no fall, no forward step, IPOPT iterates."""
    controller = nmpc.ReportNMPC()
    result = nmpc.closed_loop(controller, 3 * controller.dt)
    assert len(result.solve_times) == 3
    assert not result.fell
    assert result.steps == 0
    assert np.all(result.iterations > 0)
    assert np.all(np.abs(result.w[:, :2]) <= 30.0 + 1e-9)
    assert np.all(result.w[:, 2:] == 0.0)  # fixed legs


@pytest.mark.slow
def test_walking_nmpc_short_run_stays_up_and_moves_forward():
    controller = nmpc.WalkingNMPC(**nmpc.FIRST_WALKING)
    result = nmpc.closed_loop(controller, 12 * controller.dt)
    assert not result.fell
    # the first solves from the cold start hit the iteration cap (convergence is checked in the slow test)
    assert np.all((result.iterations > 0) & (result.iterations <= controller.max_iter + 1))  # fatrop: +1
    assert result.loop_factor > 0 and 0 < result.wall_clock_factor <= result.loop_factor
    b = result.params.biped
    assert np.all(result.x[:, 10] <= b.l1 + 1e-9) and np.all(result.x[:, 10] >= 0.8 * b.l1 - 1e-9)
    # the velocity term drives the centre of mass forward after the start (a small hop back first)
    assert result.x[-1, 5] > 0.1


def test_closed_loop_rejects_bad_input():
    with pytest.raises(TypeError, match="controller"):
        nmpc.closed_loop("ipopt", 1.0)
    with pytest.raises(ValueError, match="duration"):
        nmpc.closed_loop(nmpc.ReportNMPC(), -1.0)
    with pytest.raises(ValueError, match="horizon"):
        nmpc.ReportNMPC(horizon=0)
    with pytest.raises(ValueError, match="r_red"):
        nmpc.ReportNMPC(r_red=1.5)


def test_retraction_may_reach_the_shortest_leg_exactly():
    """The swing leg's reference l - retraction may reach r_red l (0.1 m with the defaults) but not pass it:
    the edge, computed as (1 - 0.8) 0.5 = 0.09999999999999998, must not refuse a student's 0.1."""
    assert nmpc.WalkingNMPC(retraction=0.1).retraction == 0.1
    with pytest.raises(ValueError, match="retraction"):
        nmpc.WalkingNMPC(retraction=0.1001)


def test_hip_push_changes_linear_momentum_by_the_impulse():
    p = cm.DEFAULT_CONTINUOUS_PARAMS
    x = cm.standing_state(p, q_legs=0.2)
    pushed = nmpc.hip_push(x, 12.0, p)
    assert p.total_mass * (pushed[5] - x[5]) == pytest.approx(12.0, rel=1e-12)
    assert pushed[6] - x[6] == pytest.approx(0.0, abs=1e-12)
    hip_velocity = cm.point_jacobian("hip", pushed[:5], p) @ pushed[5:10]
    assert hip_velocity[0] > 0.3


def test_walking_reference_is_event_driven():
    """The phase clock restarts at a touchdown and the reference swaps the legs at the nominal step end."""
    c = nmpc.WalkingNMPC(**nmpc.FIRST_WALKING)
    ref = c.reference(0.0)
    assert ref[1, 0] < 0 < ref[0, 0]  # leg 2 (stance) ahead, leg 1 behind at the start
    late = c.reference(10.0)  # no touchdown for 10 s: the clock waits at the end of the step
    assert np.allclose(late[:4, 0], c.reference(c.step_time - c.dt)[:4, 1])  # legs (the speed ramps)
    c.stance, c._t_touchdown = 0, 1.0
    after = c.reference(1.0)
    assert after[0, 0] < 0 < after[1, 0]  # now leg 1 is the stance leg, ahead


@pytest.mark.slow
def test_walking_nmpc_walks_from_standing():
    """From standing at rest: at least 3 forward steps in 1.7 s without a fall (the full run: 22 in 12 s)."""
    result = nmpc.closed_loop(nmpc.WalkingNMPC(**nmpc.FIRST_WALKING), 1.7)
    assert not result.fell
    assert result.steps >= 3
    assert result.convergence_rate >= 0.8
    assert result.flight_fraction < 0.25


def test_compiled_nlp_is_cached_under_the_hash_of_its_nlp(tmp_path, monkeypatch):
    """A small NLP: the first call compiles into the cache directory (through a temporary directory that
    is removed), a second call with the same NLP loads the same library without generating any code, a
    different NLP gets another."""
    import casadi as ca

    from bipedlab.controllers import casadi_compile

    if casadi_compile.c_compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv(casadi_compile.CACHE_ENV_VAR, str(tmp_path))
    x, p = ca.MX.sym("x", 2), ca.MX.sym("p")
    opts = {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}}

    def rosenbrock(a):
        return {"x": x, "p": p, "f": (a - x[0]) ** 2 + p * (x[1] - x[0] ** 2) ** 2}

    solver, info = casadi_compile.compiled_nlpsol("test", "ipopt", rosenbrock(1.0), opts, tag="test")
    assert not info.cached and info.library.parent == tmp_path and info.library.exists()
    assert not list(tmp_path.glob(".gen-*")) and not list(tmp_path.glob(".tmp-*"))
    assert np.allclose(np.asarray(solver(x0=[0.0, 0.0], p=100.0)["x"]).ravel(), [1.0, 1.0], atol=1e-6)
    with monkeypatch.context() as patch:
        patch.setattr(casadi_compile, "_generate_and_compile", lambda *a: pytest.fail("generated on a hit"))
        again = casadi_compile.compiled_nlpsol("test", "ipopt", rosenbrock(1.0), opts, tag="test")[1]
    assert again.cached and again.library == info.library and again.generate_seconds == 0.0
    other = casadi_compile.compiled_nlpsol("test", "ipopt", rosenbrock(2.0), opts, tag="test")[1]
    assert not other.cached and other.library != info.library


@pytest.mark.slow
def test_compiled_walking_nmpc_matches_the_virtual_machine():
    """The default (compiled, cached) controller and CasADi's virtual machine solve the same NLP: solved to
    convergence from the standing start, the same first input; weights are NLP parameters, so a controller
    with other weights loads the same library."""
    compiled = nmpc.WalkingNMPC(**{**nmpc.FIRST_WALKING, "max_iter": 300}).build()  # solver options are not part of the compiled code
    if compiled.compile_info is None:
        pytest.skip("no C compiler")
    assert nmpc.WalkingNMPC(**{**nmpc.FIRST_WALKING, "w_v": 80.0}).build().compile_info.library == compiled.compile_info.library
    vm = nmpc.WalkingNMPC(**{**nmpc.FIRST_WALKING, "compiled": False, "max_iter": 300})
    x = vm.default_x0()
    a, b = compiled.solve(0.0, x), vm.solve(0.0, x)
    assert vm.compile_info is None
    assert a.converged and b.converged  # (rounding differs, so the iterates do: 54 and 57 iterations here)
    assert np.allclose(a.w, b.w, rtol=1e-3, atol=1e-3)  # the same optimum, to the solver's tolerance


@pytest.mark.slow
def test_no_compiler_falls_back_to_the_virtual_machine_with_a_warning(monkeypatch):
    from bipedlab.controllers import casadi_compile

    monkeypatch.setattr(casadi_compile, "c_compiler", lambda: None)
    controller = nmpc.WalkingNMPC(horizon=2)
    with pytest.warns(RuntimeWarning, match="no C compiler"):
        controller.build()
    assert controller.compile_info is None
    assert controller.solve(0.0, controller.default_x0()).iterations > 0


def test_cache_directory_honours_the_environment(monkeypatch, tmp_path):
    from bipedlab.controllers import casadi_compile

    monkeypatch.setenv(casadi_compile.CACHE_ENV_VAR, str(tmp_path / "c"))
    assert casadi_compile.cache_dir() == tmp_path / "c"
    monkeypatch.delenv(casadi_compile.CACHE_ENV_VAR)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert casadi_compile.cache_dir() == tmp_path / "bipedlab" / "casadi"


def test_warm_start_shift_moves_every_stage_one_interval_earlier():
    c = nmpc.WalkingNMPC(horizon=3, degree=1)
    s = c.stage_size
    z = np.arange(3 * s + cm.NX, dtype=float)
    shifted = c._shift(z)
    assert np.array_equal(shifted[:s], z[s:2 * s]) and np.array_equal(shifted[s:2 * s], z[2 * s:3 * s])
    assert np.array_equal(shifted[2 * s:2 * s + cm.NX], z[3 * s:])  # the last state stays last
    assert np.array_equal(shifted[2 * s + cm.NX:3 * s], z[2 * s + cm.NX:3 * s])  # last input repeated
    X, W = c._split(z)
    assert X.shape == (cm.NX, 4) and W.shape == (cm.NW, 3)
    assert np.array_equal(X[:, 1], z[s:s + cm.NX]) and np.array_equal(W[:, 0], z[cm.NX:cm.NX + cm.NW])


def test_solver_and_iteration_arguments_are_checked():
    with pytest.raises(ValueError, match="solver"):
        nmpc.WalkingNMPC(solver="snopt")
    with pytest.raises(ValueError, match="max_iter"):
        nmpc.WalkingNMPC(max_iter=0)


def test_unusable_cache_directory_falls_back_with_a_warning(tmp_path, monkeypatch):
    from bipedlab.controllers import casadi_compile

    if casadi_compile.c_compiler() is None:
        pytest.skip("no C compiler")
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    monkeypatch.setenv(casadi_compile.CACHE_ENV_VAR, str(blocker / "cache"))
    with pytest.warns(RuntimeWarning, match="cache directory"):
        assert casadi_compile.compiled_nlpsol("x", "ipopt", None, {}) == (None, None)


def test_touchdown_rule_needs_a_lift_and_a_load_below_the_lift_height():
    w = 200.0
    loaded, light = 1.1 * touchdown.FOOT_DOWN_FRACTION * w, 0.9 * touchdown.FOOT_DOWN_FRACTION * w
    high, low = 1.2 * touchdown.FOOT_UP_HEIGHT, 0.5 * touchdown.FOOT_UP_HEIGHT
    assert touchdown.foot_event(False, high, loaded, w) == (True, False)  # above the lift height: lifted, not down
    assert touchdown.foot_event(True, high, loaded, w) == (True, False)
    assert touchdown.foot_event(True, low, loaded, w) == (False, True)  # lifted, then loaded: a touchdown
    assert touchdown.foot_event(True, low, light, w) == (True, False)  # not loaded yet
    assert touchdown.foot_event(False, low, loaded, w) == (False, False)  # never lifted: standing, no touchdown


def test_gait_clock_and_step_count_see_the_same_touchdown():
    """WalkingNMPC.observe (the gait clock) and detect_touchdowns (the step count) use one rule: fed the same
    samples, the clock restarts at the sample the count records; a loaded foot above the lift height is no
    touchdown for either."""
    p = cm.DEFAULT_CONTINUOUS_PARAMS
    c = nmpc.WalkingNMPC()
    assert c.stance == 1  # foot 1 swings; it lands ahead of foot 2 below
    x = np.tile(cm.standing_state(p, q_legs=-0.2), (4, 1))
    hip_z, q1 = cm.forward_kinematics(x[0, :5], p).hip[1], x[0, 2]

    def foot1_at(height):
        return (hip_z - height) / np.cos(q1)

    forces = np.zeros((4, 2, 2))
    forces[:, 1, 1] = p.weight
    x[0, 10] = foot1_at(0.02)  # lifted
    x[1, 10], forces[1, 0, 1] = foot1_at(1.2 * touchdown.FOOT_UP_HEIGHT), 0.5 * p.weight  # loaded, but up
    x[2, 10], forces[2, 0, 1] = foot1_at(0.5 * touchdown.FOOT_UP_HEIGHT), 0.01 * p.weight  # low, not loaded
    forces[3, 0, 1] = 0.5 * p.weight  # on the ground (legs at l1) and loaded: the touchdown
    assert cm.forward_kinematics(x[1, :5], p, x[1, 10:12]).foot1[1] == pytest.approx(0.006)
    t_end = 0.1
    t = t_end - c.dt + c.dt * np.arange(1, 5) / 4
    c.observe(t_end, x, forces)
    counted = touchdown.detect_touchdowns(t, x, forces, p)
    assert [(td.time, td.foot) for td in counted.touchdowns] == [(pytest.approx(t[3]), 0)]
    assert c.stance == 0 and c._t_touchdown == pytest.approx(t[3])
