"""WalkingNMPC's ``held_rate_drop`` (issue 17's flight samples at the touchdowns, an opt-in lever): the rows on
consecutive inputs that limit how much a held leg's rate drops from one interval to the next, checked by hand
(the row's value, where it applies and where it does not), in a solve, and in the shift of their multipliers."""
import math

import numpy as np
import pytest

from bipedlab.controllers import nmpc

SMALL = dict(compiled=False, horizon=3, v_target=0.4)


def test_the_row_is_the_held_legs_drop_minus_the_limit_and_a_constant_on_a_foot_in_the_air():
    """Leg rates 0.3 and -0.1 m/s, then 0.2 and -0.4 m/s (drops of 0.1 and 0.3 m/s), limit 0.05 m/s: with foot 1
    held over the interval the row is 0.1 - 0.05 = 0.05 > 0 (violated: its rate dropped by more than the limit);
    with a rise (0.2 to 0.3 m/s) it is -0.1 - 0.05 < 0; foot 2 in the air gives the constant -1, strictly inside
    the bound (<= 0) whatever its drop. The torques do not enter."""
    c = nmpc.WalkingNMPC(**SMALL, held_rate_drop=0.05)
    par = c._parameters(0.0, c.default_x0())[:, 0].copy()
    par[c.SCHEDULE_ROWS] = [1.0, 0.0]  # foot 1 held, foot 2 in the air over the interval
    assert par[c._rate_drop_row] == 0.05
    before, after = np.array([7.0, -2.0, 0.3, -0.1]), np.array([-5.0, 3.0, 0.2, -0.4])
    rows = c._input_change_rows(before, after, par)
    assert [float(e) for e, _, _ in rows] == pytest.approx([0.1 - 0.05, -1.0], abs=1e-12)
    assert all((lo, hi) == (-math.inf, 0.0) for _, lo, hi in rows)
    rise = c._input_change_rows(after, before, par)
    assert float(rise[0][0]) == pytest.approx(-0.1 - 0.05, abs=1e-12)
    par[c._rate_drop_row] = nmpc.MAX_HELD_RATE_DROP  # no limit: the bound no drop reaches (|L_dot| <= 1 m/s)
    assert float(c._input_change_rows(before, after, par)[0][0]) == pytest.approx(0.1 - 2.0, abs=1e-12)


def test_a_solve_keeps_every_held_legs_drop_within_the_limit_from_the_committed_input_on():
    """One solve from standing with both legs 3 cm short of their full length (the body 3 cm lower, the feet
    on the ground; both feet held over the horizon, the first step), after a committed input whose leg rates
    are 0.2 m/s (the delay: the plan's first interval holds it): every pair of consecutive intervals, the
    committed one and the first free one included, has each held leg's rate dropping by at most 0.01 m/s (to
    IPOPT's tolerance), although the plan's cost on the leg rates (w_r) pulls them towards zero."""
    def plan_drops(limit):
        c = nmpc.WalkingNMPC(**{**SMALL, "horizon": 4}, held_rate_drop=limit)
        x = c.default_x0()
        x[1] -= 0.03
        x[10:12] -= 0.03
        c._committed = np.array([0.0, 0.0, 0.2, 0.2])
        assert c.contact_schedule(0.0)[0:2].tolist() == [[1.0] * 4, [1.0] * 4]
        assert c.solve(0.0, x).converged
        rates = c._split(c._last_solution)[1][2:4]
        assert rates[:, 0].tolist() == [0.2, 0.2]  # the committed input
        return rates[:, :-1] - rates[:, 1:]

    assert plan_drops(None).max() > 0.05  # without the limit the plan cuts the rates at once
    drops = plan_drops(0.01)
    assert drops.max() <= 0.01 + 1e-6
    assert drops.max() >= 0.01 - 1e-4  # the limit binds


def test_the_pair_rows_follow_the_stages_in_g_and_their_multipliers_shift_by_one_pair():
    """A horizon of 3 (uncompiled): after the 96 rows of the stages (as without the option: 40, 28, 28) come
    2 rows per pair of consecutive intervals, 2 pairs; with each multiplier equal to its index, pair 0 takes
    pair 1's and pair 1 keeps its own (the last repeated), written out by hand."""
    c = nmpc.WalkingNMPC(**SMALL, held_rate_drop=0.05).build()
    assert c._g_stages.tolist() == [0, 40, 68, 96]
    assert c._g_pairs == (96, 2) and c._lbg.size == 100
    _, lam_g = c._shift_multipliers(np.arange(60.0), np.arange(100.0), costate=np.zeros(12))
    assert lam_g[96:].tolist() == [98.0, 99.0, 98.0, 99.0]
    assert nmpc.WalkingNMPC(**{**nmpc.REAL_ROBOT, **SMALL}).build()._g_pairs is None  # the soft predictor: none


def test_the_option_rejects_bad_input_and_is_off_in_the_formulations_of_before():
    with pytest.raises(ValueError, match="held_rate_drop"):
        nmpc.WalkingNMPC(held_rate_drop=-0.01)
    with pytest.raises(TypeError, match="held_rate_drop"):
        nmpc.WalkingNMPC(held_rate_drop="0.05")
    with pytest.raises(ValueError, match="held_rate_drop=None"):
        nmpc.WalkingNMPC(**{**nmpc.REAL_ROBOT, "held_rate_drop": 0.05})
    with pytest.raises(ValueError, match="fatrop"):
        nmpc.WalkingNMPC(held_rate_drop=0.05, w_a=0.0, solver="fatrop", tuned_line_search=False,
                         warm_multipliers=False)
    assert nmpc.FIRST_WALKING["held_rate_drop"] is None and nmpc.REAL_ROBOT["held_rate_drop"] is None
    assert nmpc.WalkingNMPC().held_rate_drop is None  # not in the defaults (the robot)


def test_the_limit_of_each_solve_is_the_first_steps_until_the_first_touchdown_then_the_held_one():
    """rate_drop_limit: in the first step from standing the smaller of held_rate_drop and start_rate_drop,
    after the first touchdown held_rate_drop; no limit (None, inf) is MAX_HELD_RATE_DROP, a bound the rates
    (within the actuator's +-1 m/s) never reach; the NLP of the scheduled contact has the rows with or without a
    limit (one NLP), the soft predictor's and fatrop's none. The slow gait (0.3 m/s) has start_rate_drop 0.005
    m/s (SLOW_WALK), the fast one none; a value given wins."""
    cases = [(dict(held_rate_drop=0.05), 0.05, 0.05), (dict(held_rate_drop=0.05, start_rate_drop=0.01), 0.01, 0.05),
             (dict(held_rate_drop=0.002, start_rate_drop=0.01), 0.002, 0.002),
             (dict(start_rate_drop=0.01), 0.01, nmpc.MAX_HELD_RATE_DROP)]
    for options, first, after in cases:
        c = nmpc.WalkingNMPC(**SMALL, **options)
        assert c.limits_rate_drops
        assert c.rate_drop_limit() == first
        c._first_step = False
        assert c.rate_drop_limit() == after
        assert c._parameters(0.0, c.default_x0())[c._rate_drop_row].tolist() == [after] * 3
    fast = nmpc.WalkingNMPC(**SMALL)
    assert fast.limits_rate_drops and fast.rate_drop_limit() == nmpc.MAX_HELD_RATE_DROP
    slow = nmpc.WalkingNMPC(**{**SMALL, "v_target": 0.3})
    assert slow.limits_rate_drops and slow.rate_drop_limit() == nmpc.SLOW_WALK["start_rate_drop"] == 0.005
    undone = nmpc.WalkingNMPC(**{**SMALL, "v_target": 0.3}, start_rate_drop=math.inf)
    assert undone.rate_drop_limit() == nmpc.MAX_HELD_RATE_DROP
    soft = nmpc.WalkingNMPC(**{**nmpc.REAL_ROBOT, **SMALL})
    assert not soft.limits_rate_drops and soft._input_change_rows(np.zeros(4), np.zeros(4), np.zeros(12)) == []
    plain_fatrop = dict(w_a=0.0, solver="fatrop", tuned_line_search=False, warm_multipliers=False,
                        steady_max_iter=None, tolerance=1e-4)
    assert not nmpc.WalkingNMPC(**SMALL, **plain_fatrop).limits_rate_drops
    with pytest.raises(ValueError, match="start_rate_drop=inf"):  # the slow gait's limit needs held feet
        nmpc.WalkingNMPC(**{**nmpc.REAL_ROBOT, "gait": "by speed", "start_rate_drop": None}, v_target=0.3)
    with pytest.raises(ValueError, match="start_rate_drop"):
        nmpc.WalkingNMPC(start_rate_drop=-1.0)
    assert nmpc.FIRST_WALKING["start_rate_drop"] == nmpc.REAL_ROBOT["start_rate_drop"] == math.inf


def test_swap_rate_drop_bounds_only_the_pairs_at_and_after_the_old_stance_foot_is_released():
    """A schedule written by hand, horizon 6: foot 1 held throughout, foot 2 held over intervals 0-2 and in the
    air from 3 on (released at the pair (2, 3)). With swap_rate_drop 0.03 and a window of 2 pairs, the bound is
    0.03 on the pairs (2, 3) and (3, 4) (stages 3 and 4) and no limit (MAX_HELD_RATE_DROP) elsewhere; with a
    window of 1 on stage 3 only; a release at the last pair is cut at the horizon's end; with held_rate_drop
    0.05 as well, 0.05 on the other stages (the smaller of the two at the swap). Without swap_rate_drop no
    stage is bounded, and the option is off in the formulations of before."""
    c = nmpc.WalkingNMPC(**{**SMALL, "horizon": 6}, swap_rate_drop=0.03, swap_rate_window=2)
    c._first_step = False
    schedule = np.zeros((6, 6))
    schedule[0] = 1.0
    schedule[1, 0:3] = 1.0
    none = nmpc.MAX_HELD_RATE_DROP
    assert c.rate_drop_limits(schedule, 1.0).tolist() == [none, none, none, 0.03, 0.03, none]
    c.swap_rate_window = 1
    assert c.rate_drop_limits(schedule, 1.0).tolist() == [none, none, none, 0.03, none, none]
    late = np.zeros((6, 6))
    late[0], late[1, 0:5] = 1.0, 1.0  # foot 2 released at the last pair (4, 5)
    c.swap_rate_window = 3
    assert c.rate_drop_limits(late, 1.0).tolist() == [none] * 5 + [0.03]
    both = nmpc.WalkingNMPC(**{**SMALL, "horizon": 6}, swap_rate_drop=0.03, held_rate_drop=0.05)
    both._first_step = False
    assert both.rate_drop_limits(schedule, 1.0).tolist() == [0.05, 0.05, 0.05, 0.03, 0.05, 0.05]
    plain = nmpc.WalkingNMPC(**{**SMALL, "horizon": 6})
    plain._first_step = False
    assert plain.rate_drop_limits(schedule, 1.0).tolist() == [none] * 6
    assert nmpc.FIRST_WALKING["swap_rate_drop"] is None and nmpc.REAL_ROBOT["swap_rate_drop"] is None
    assert nmpc.WalkingNMPC().swap_rate_drop is None  # not in the defaults


def test_swap_rate_drop_after_an_observed_touchdown_bounds_the_window_from_the_first_free_pair_on():
    """Foot 1 the stance foot after a touchdown at 0.99 s, foot 2 (the old stance foot) in the air over the
    whole horizon (double support 0): in the solve at 1.0 s (the touchdown in the interval just ended, dt =
    0.025 s) the swap pair is behind the solve (the input before and the committed one), so with a window of
    3 the next two pairs, stages 1 and 2, are bounded; in the solve at 1.025 s (the touchdown an interval
    earlier) no stage is; nor in the first step (no touchdown yet)."""
    c = nmpc.WalkingNMPC(**{**SMALL, "horizon": 6}, swap_rate_drop=0.03, swap_rate_window=3)
    assert c.dt == 0.025
    c._first_step, c.stance, c._t_touchdown = False, 0, 0.99
    schedule = np.zeros((6, 6))
    schedule[0] = 1.0
    none = nmpc.MAX_HELD_RATE_DROP
    assert c.rate_drop_limits(schedule, 1.0).tolist() == [none, 0.03, 0.03, none, none, none]
    assert c.rate_drop_limits(schedule, 1.025).tolist() == [none] * 6
    c._first_step = True
    assert c.rate_drop_limits(schedule, 1.0).tolist() == [none] * 6


def test_swap_rate_drop_rejects_bad_input():
    with pytest.raises(ValueError, match="swap_rate_drop"):
        nmpc.WalkingNMPC(swap_rate_drop=-0.01)
    with pytest.raises(TypeError, match="swap_rate_drop"):
        nmpc.WalkingNMPC(swap_rate_drop="0.03")
    with pytest.raises(ValueError, match="swap_rate_window"):
        nmpc.WalkingNMPC(swap_rate_drop=0.03, swap_rate_window=0)
    with pytest.raises(ValueError, match="swap_rate_drop=None"):
        nmpc.WalkingNMPC(**{**nmpc.REAL_ROBOT, "swap_rate_drop": 0.03})


def test_swap_window_behind_bounds_a_windows_later_pairs_in_the_solves_after_the_swap():
    """dt = 0.025 s, horizon 6, window 3 pairs, swap_rate_drop 0.03. A predicted swap: in the solve at 1.0 s foot 2
    is held over interval 0 and in the air from 1 on (released at stage 1, the boundary 1.025 s its returned
    input begins); stages 1-3 are bounded. In the solves at 1.025 and 1.05 s (foot 2 in the air over the whole
    horizon) the window's later pairs, at the boundaries 1.05 and 1.075 s, are stages 1 and 2, then stage 1;
    at 1.075 s the window is over. A touchdown observed at 0.99 s: in the solve at 1.0 s stages 1 and 2 (the
    existing rule), and in the one at 1.025 s stage 1 (the boundary 1.05 s). Without the option neither later
    solve bounds a stage (test_swap_rate_drop_after_an_observed_touchdown_...)."""
    none = nmpc.MAX_HELD_RATE_DROP
    c = nmpc.WalkingNMPC(**{**SMALL, "horizon": 6}, swap_rate_drop=0.03, swap_rate_window=3, swap_window_behind=True)
    c._first_step, c.stance, c._t_touchdown = False, 0, 0.5
    released = np.zeros((6, 6))
    released[0], released[1, 0] = 1.0, 1.0
    in_air = np.zeros((6, 6))
    in_air[0] = 1.0
    assert c.rate_drop_limits(released, 1.0).tolist() == [none, 0.03, 0.03, 0.03, none, none]
    assert c.rate_drop_limits(in_air, 1.025).tolist() == [none, 0.03, 0.03, none, none, none]
    assert c.rate_drop_limits(in_air, 1.05).tolist() == [none, 0.03, none, none, none, none]
    assert c.rate_drop_limits(in_air, 1.075).tolist() == [none] * 6
    c.reset()
    assert c._swap_boundaries == ()
    c._first_step, c.stance, c._t_touchdown = False, 0, 0.99
    assert c.rate_drop_limits(in_air, 1.0).tolist() == [none, 0.03, 0.03, none, none, none]
    assert c.rate_drop_limits(in_air, 1.025).tolist() == [none, 0.03, none, none, none, none]
    assert c.rate_drop_limits(in_air, 1.05).tolist() == [none] * 6
    assert nmpc.WalkingNMPC().swap_window_behind is False  # not in the defaults
    with pytest.raises(TypeError, match="swap_window_behind"):
        nmpc.WalkingNMPC(swap_window_behind="yes")
