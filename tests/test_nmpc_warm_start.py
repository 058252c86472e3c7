"""The real-time levers of WalkingNMPC's warm start (issue 17): the shifted multipliers, the plan's shift with
the gait clock, IPOPT's line search; their input checks, and the solve's CPU time."""
import numpy as np
import pytest

from bipedlab.controllers import nmpc

LEVERS = dict(tuned_line_search=True, warm_multipliers=True, clock_warm_start=True)


def test_the_multipliers_shift_stage_by_stage_and_x0_takes_the_old_stage_0_costate():
    """A horizon of 3 (uncompiled): rows of g per stage, stage 0 = x_0 = x (12), path (28), stages 1 and 2 =
    path (28), then the rows on consecutive inputs (2 per pair, 2 pairs: the held legs' rate drops); variables
    per stage 16 (state, input: at degree 1 the collocation state is x_{k+1}), then x_N (12). With each
    multiplier equal to its index, the shift written out by hand: stage k takes stage k + 1's (the last its own
    again), stage 0's x_0 rows the old stage 0's costate given with them (J^T lam of its path rows, kept by the
    solve with its multipliers and checked against the other layout's continuity multipliers below), pair 0
    pair 1's (the last its own again); x_N's are kept."""
    c = nmpc.WalkingNMPC(**{"compiled": False, "horizon": 3, **LEVERS}, v_target=0.4).build()
    assert c._g_stages.tolist() == [0, 40, 68, 96] and c._g_pairs == (96, 2) and c.stage_size == 16
    # a solve leaves the next start's multipliers, shaped as the NLP's, and its thread's CPU time
    result = c.solve(0.0, c.default_x0())
    assert result.converged
    assert [m.shape for m in c._multipliers] == [(60,), (100,)]
    assert 0.0 < result.cpu_seconds <= result.seconds + 1e-3  # one thread's CPU time never exceeds the wall time
    r = np.arange
    lam_x, lam_g = c._shift_multipliers(r(60.0), r(100.0), costate=r(1000.0, 1012.0))
    assert lam_g.tolist() == np.r_[r(1000, 1012), r(40, 68), r(68, 96), r(68, 96), r(98, 100), r(98, 100)].tolist()
    assert lam_x.tolist() == np.r_[r(16, 32), r(32, 48), r(32, 48), r(48, 60)].tolist()
    with pytest.raises(ValueError, match="stage-0 costate"):  # without it this layout has nothing to shift from
        c._shift_multipliers(r(60.0), r(100.0))
    assert len(c._last_multipliers) == 3 and c._last_multipliers[2].shape == (12,)  # the solve kept it


def test_both_layouts_are_one_nlp_the_same_iterations_plans_and_multipliers():
    """The robot (uncompiled, a horizon of 4, the warm-start levers) from standing, then from the state its
    plan predicts: IPOPT on the layout without the continuity rows (x_{k+1} as the last collocation state)
    and on fatrop's (the end point a variable of the stage, 48 variables and 48 equality rows more) takes the
    same iterations to the same plans; the continuity rows' multipliers at stage 0 equal the costate the
    shift computes without them, so the second solves start from the same multipliers too."""
    options = {"compiled": False, "horizon": 4, **LEVERS}
    reduced = nmpc.WalkingNMPC(**options, v_target=0.4).build()
    full = nmpc.WalkingNMPC(**options, v_target=0.4, continuity_rows=True).build()
    assert full._nz - reduced._nz == 48 and full._lbg.size - reduced._lbg.size == 48
    x = reduced.default_x0()
    for _ in range(2):
        a, b = reduced.solve(0.0, x), full.solve(0.0, x)
        assert a.iterations == b.iterations > 0
        np.testing.assert_allclose(a.w, b.w, atol=1e-8)
        for one, other in zip(reduced._split(reduced._last_solution), full._split(full._last_solution)):
            np.testing.assert_allclose(one, other, atol=1e-8)
        assert full._last_multipliers[2] is None  # its own continuity rows' multipliers are in lam_g
        np.testing.assert_allclose(reduced._last_multipliers[2], full._last_multipliers[1][:12], rtol=1e-6, atol=1e-8)
        x = reduced.predicted_state()


def test_the_layout_is_fatrops_only_where_it_must_be_or_is_pinned():
    """continuity_rows: None means fatrop's layout for fatrop only; the formulations stored before the layout
    without them pin it; fatrop without it, or a non-boolean, is refused."""
    assert not nmpc.WalkingNMPC().continuity_rows and nmpc.WalkingNMPC(solver="fatrop", **nmpc.REAL_ROBOT).continuity_rows
    assert nmpc.WalkingNMPC(**nmpc.FIRST_WALKING).continuity_rows and nmpc.WalkingNMPC(**nmpc.REAL_ROBOT).continuity_rows
    assert nmpc.WalkingNMPC(continuity_rows=True).stage_size == nmpc.WalkingNMPC().stage_size + 12
    with pytest.raises(ValueError, match="fatrop's stage structure needs continuity_rows"):
        nmpc.WalkingNMPC(**{**nmpc.REAL_ROBOT, "continuity_rows": False}, solver="fatrop")
    with pytest.raises(TypeError, match="continuity_rows"):
        nmpc.WalkingNMPC(continuity_rows="yes")


def test_the_plan_shifts_by_none_while_the_gait_clock_is_held_and_by_one_while_it_runs():
    """The robot (the defaults) at 0.4 m/s, a touchdown at t = 0 (no NLP built): the clock holds
    LATE_LANDING_INTERVALS dt before the step's end, so two solves an interval apart after that see the same
    contact schedule (shift 0); two solves mid-step, or just before the hold, see it move by an interval
    (shift 1, also the tie-break when no flag changes); without a last plan, 1."""
    c = nmpc.WalkingNMPC(**{"compiled": False, **LEVERS}, v_target=0.4)
    c._first_step, c._t_touchdown = False, 0.0
    assert c._plan_shift(c.contact_schedule(0.0)[0:4]) == 1
    hold = c.step_time - nmpc.LATE_LANDING_INTERVALS * c.dt
    for t, shift in ((hold + 0.3 * c.dt, 0), (0.1, 1), (hold - 1.2 * c.dt, 1)):
        c._last_plan = (c.contact_schedule(t)[0:4], None, None)
        later = c.contact_schedule(t + c.dt)[0:4]
        assert c._plan_shift(later) == shift, t
        moved = not np.array_equal(later, c._last_plan[0])
        assert moved == (shift == 1), t  # a swap within the horizon: the schedule moved, except while held


def test_the_warm_start_levers_reject_bad_input():
    with pytest.raises(ValueError, match="tuned_line_search"):
        nmpc.WalkingNMPC(tuned_line_search=True, solver="sqpmethod")
    with pytest.raises(ValueError, match="warm_multipliers"):
        nmpc.WalkingNMPC(warm_multipliers=True, solver="fatrop")
    with pytest.raises(TypeError, match="warm_multipliers"):
        nmpc.WalkingNMPC(warm_multipliers=1)
    with pytest.raises(TypeError, match="tuned_line_search"):
        nmpc.WalkingNMPC(tuned_line_search="yes")
    with pytest.raises(ValueError, match="clock_warm_start"):
        nmpc.WalkingNMPC(contact="soft", clock_warm_start=True)
    with pytest.raises(TypeError, match="clock_warm_start"):
        nmpc.WalkingNMPC(contact="scheduled", clock_warm_start=None)


def test_the_line_search_options_reach_ipopt_only_when_asked():
    """IPOPT_LINE_SEARCH is in IPOPT's options with tuned_line_search (the default), and not without."""
    on = nmpc.WalkingNMPC(tuned_line_search=True).solver_options()["ipopt"]
    off = nmpc.WalkingNMPC(tuned_line_search=False).solver_options()["ipopt"]
    assert all(on[k] == v for k, v in nmpc.IPOPT_LINE_SEARCH.items())
    assert not any(k in off for k in nmpc.IPOPT_LINE_SEARCH)


def test_the_optimised_code_has_its_own_key_which_names_the_cpu(monkeypatch):
    """The -O3 -march=native library of an NLP is cached under another key than the -O1 one (the flags are
    in the key), and that key changes with the CPU's identity (machine code for one CPU is never loaded on
    another); the -O1 key does not depend on the CPU."""
    import casadi as ca

    from bipedlab.controllers import casadi_compile

    x = ca.MX.sym("x", 2)
    nlp = {"x": x, "p": ca.MX.sym("p", 0), "f": (1 - x[0]) ** 2 + (x[1] - x[0] ** 2) ** 2}
    plain = casadi_compile.nlp_key(nlp, "ipopt")
    native = casadi_compile.nlp_key(nlp, "ipopt", casadi_compile.OPTIMISED_COMPILE_FLAGS)
    assert plain != native
    monkeypatch.setattr(casadi_compile, "cpu_identity", lambda: "another CPU")
    assert casadi_compile.nlp_key(nlp, "ipopt", casadi_compile.OPTIMISED_COMPILE_FLAGS) != native
    assert casadi_compile.nlp_key(nlp, "ipopt") == plain
    with pytest.raises(TypeError, match="optimised_code"):
        nmpc.WalkingNMPC(optimised_code="-O3")


def test_a_held_clock_starts_the_next_solve_from_the_last_plan_unshifted():
    """A horizon of 3 (uncompiled), a touchdown at t = 0: two solves an interval apart while the clock is held
    start the second from the first's solution as it was; two solves mid-step, from it shifted by one
    interval (the start each solve is given, read where the solver is called)."""
    c = nmpc.WalkingNMPC(**{"compiled": False, "horizon": 3, **LEVERS}, v_target=0.4)
    starts = []
    solve_nlp = c._solve_nlp

    def recording(t, x, solver=None):
        starts.append(c._guess.copy())
        return solve_nlp(t, x, solver)

    c._solve_nlp = recording
    hold = c.step_time - nmpc.LATE_LANDING_INTERVALS * c.dt
    x = c.default_x0()
    for t, expected in ((hold + 0.3 * c.dt, "unshifted"), (0.1, "shifted")):
        c.reset()
        c._first_step, c._t_touchdown = False, 0.0
        c._guess = c._initial_guess(x)
        c.solve(t, x)
        first = c._last_solution.copy()
        c.solve(t + c.dt, x)
        assert np.array_equal(starts[-1], first if expected == "unshifted" else c._shift(first)), t
        assert not np.array_equal(first, c._shift(first))  # the two starts differ


def test_the_steady_cap_bounds_the_iterations_from_the_first_touchdown_on():
    """steady_max_iter caps IPOPT once the first step is over, and only then. A horizon of 3 (uncompiled), the
    same cold start each time: in the first step (from standing) the capped controller takes the iterations of
    the uncapped one (max_iter, more than 2); after a touchdown it stops at 2, not converged, where the uncapped
    one converges in more."""
    capped = nmpc.WalkingNMPC(compiled=False, horizon=3, v_target=0.4, steady_max_iter=2)
    free = nmpc.WalkingNMPC(compiled=False, horizon=3, v_target=0.4, steady_max_iter=None)

    def cold_solve(c, first_step):
        c.reset()
        c._first_step = first_step  # False: as after a touchdown (the clock from t = 0)
        return c.solve(0.0, c.default_x0())

    first_capped, first_free = cold_solve(capped, True), cold_solve(free, True)
    assert first_free.converged and first_free.iterations > 2
    assert (first_capped.iterations, first_capped.converged) == (first_free.iterations, True)
    steady_free, steady_capped = cold_solve(free, False), cold_solve(capped, False)
    assert steady_free.converged and steady_free.iterations > 2
    assert (steady_capped.iterations, steady_capped.converged) == (2, False)
    assert capped.solver_options()["ipopt"]["max_iter"] == 60  # the first step's solver keeps max_iter


def test_the_tolerance_reaches_ipopt_and_the_constraints_keep_theirs():
    """tolerance is IPOPT's tol and compl_inf_tol (1e-3 in the defaults, 1e-4 in FIRST_WALKING, REAL_ROBOT and
    the report's NMPC, as before), constr_viol_tol stays 1e-4; a loose one stops a cold solve sooner."""
    def tolerances(c):
        options = c.solver_options()["ipopt"]
        return options["tol"], options["compl_inf_tol"], options["constr_viol_tol"]

    assert tolerances(nmpc.WalkingNMPC()) == (1e-3, 1e-3, 1e-4)
    for options in (nmpc.FIRST_WALKING, nmpc.REAL_ROBOT):
        assert tolerances(nmpc.WalkingNMPC(**options)) == (1e-4, 1e-4, 1e-4)
    assert tolerances(nmpc.ReportNMPC()) == (1e-4, 1e-4, 1e-4)
    iterations = {}
    for tolerance in (1e-1, 1e-4):
        c = nmpc.WalkingNMPC(compiled=False, horizon=3, v_target=0.4, tolerance=tolerance)
        result = c.solve(0.0, c.default_x0())
        assert result.converged
        iterations[tolerance] = result.iterations
    assert iterations[1e-1] < iterations[1e-4]


def test_the_steady_cap_and_the_tolerance_reject_bad_input():
    with pytest.raises(ValueError, match="steady_max_iter"):
        nmpc.WalkingNMPC(steady_max_iter=0)
    with pytest.raises(TypeError, match="steady_max_iter"):
        nmpc.WalkingNMPC(steady_max_iter=7.5)
    with pytest.raises(ValueError, match="tolerance"):
        nmpc.WalkingNMPC(tolerance=0.0)
    with pytest.raises(TypeError, match="tolerance"):
        nmpc.WalkingNMPC(tolerance="1e-3")
    with pytest.raises(ValueError, match=r"steady_max_iter, tolerance .*give .*steady_max_iter=None, tolerance=0.0001"):
        nmpc.WalkingNMPC(solver="sqpmethod", tuned_line_search=False, warm_multipliers=False)
