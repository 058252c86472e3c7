"""Issue 20: the bad inputs found in the newer stages (VMC, pushes, sampled control, limit cycle, robustness
studies, optimize_vmc, exercises, the continuous model and the NMPC), one plain test each.

Each case failed before (a crash, a hang, a silent wrong result or an unclear message); now it raises a
ValueError / TypeError that names the argument and its accepted range, or ends in a labelled result. Most
fail in the argument checks, before any simulation: each takes milliseconds.
"""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from bipedlab import COURSE_DQ0, COURSE_Q0, VirtualConstraintPD, simulate
from bipedlab.analysis import limit_cycle as lc
from bipedlab.analysis import robustness as rb
from bipedlab.controllers import nmpc
from bipedlab.controllers.vmc import VMCOscillators
from bipedlab.course import exercises as ex
from bipedlab.optimization.driver import optimize_vmc
from bipedlab.optimization.vmc_objective import VMCObjective
from bipedlab.simulation.inputs import Push, SampledControl
from bipedlab.validation import bisection_tolerance, byte_text, memory_budget, real_sequence

PD = VirtualConstraintPD()


# ------------------------------------------------------------------------------------------- validation

def test_memory_budget_refuses_before_allocating_and_states_the_limit():
    with pytest.raises(ValueError, match=r"resolution 10 x 10 would need 7.45 GiB of memory, over the limit of 2 GiB"):
        memory_budget(100, 80_000_000, "resolution 10 x 10")
    memory_budget(100, 1000, "a small grid")  # 100 kB: fine


def test_byte_text_uses_binary_units():
    assert byte_text(512) == "512 B"
    assert byte_text(44 * 2**40) == "44 TiB"


def test_bisection_tolerance_is_never_below_the_float_spacing():
    assert bisection_tolerance(1.0, 0.0, 100.0) == 1.0
    assert bisection_tolerance(1e-15, 45.0, 46.0) == 4 * np.spacing(46.0)
    lo, hi = 45.0, 46.0
    for _ in range(200):  # a bisection with that tolerance ends
        if hi - lo <= bisection_tolerance(1e-300, lo, hi):
            break
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if mid < 45.7 else (lo, mid)
    assert hi - lo <= 4 * np.spacing(46.0)


def test_real_sequence_refuses_a_single_number_and_names_the_entry():
    with pytest.raises(TypeError, match="v_targets must be a sequence"):
        real_sequence(0.4, "v_targets", max_size=3)
    with pytest.raises(ValueError, match=r"v_targets\[1\] must be a finite real number"):
        real_sequence([0.4, math.nan], "v_targets", max_size=3)
    with pytest.raises(ValueError, match="v_targets must hold 1 to 3 numbers, got 4"):
        real_sequence([0.1] * 4, "v_targets", max_size=3)
    assert real_sequence((np.float64(0.4), np.int64(1)), "v", max_size=3) == [0.4, 1.0]


# ------------------------------------------------------------------------------------------------- VMC

@pytest.mark.parametrize("field, value", [("sigma_swf", 1e-300), ("b_h", 1e300), ("q_target_1", 1e300),
                                          ("f_lift", 1e308), ("q1_lift_trigger", 10.0)])
def test_vmc_parameters_have_ranges(field, value):
    with pytest.raises(ValueError, match=rf"VMCOscillators.{field} must be a real number in \["):
        VMCOscillators(**{field: value})


def test_vmc_accepts_numpy_scalars():
    assert VMCOscillators(b_h=np.float64(50), sigma_swf=np.float32(0.2)).b_h == 50.0


def test_vmc_torques_that_overflow_are_refused_not_nan():
    with pytest.raises(ValueError, match="unclipped_torques overflowed"):
        VMCOscillators().unclipped_torques([0.1, 0.0, 0.0], [1e308] * 3)


# ---------------------------------------------------------------------------------------- Push, sampling

def test_push_force_and_duration_have_limits():
    with pytest.raises(ValueError, match=r"Push.force\[0\] must be a real number in \[-100000, 100000\] N"):
        Push((1e300, 0.0), 1.0)
    with pytest.raises(ValueError, match="Push.duration must be a real number in"):
        Push((10.0, 0.0), 1.0, 1e300)


def test_a_push_after_the_walk_warns():
    with pytest.warns(UserWarning, match="push starting at t = 100 s never acted"):
        simulate(COURSE_Q0, COURSE_DQ0, PD, 2, push=Push((50.0, 0.0), 100.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a push inside the walk: no warning
        simulate(COURSE_Q0, COURSE_DQ0, PD, 2, push=Push((1.0, 0.0), 0.1))


def test_sampled_noise_has_a_limit():
    with pytest.raises(ValueError, match=r"SampledControl.noise_std\[0\] must be a real number in \[0, 1000\]"):
        SampledControl(noise_std=[1e300] * 6)


# ------------------------------------------------------------------------------------------- limit cycle

def fake_cycle() -> lc.LimitCycle:
    """A LimitCycle with the fields basin_of_attraction reads (its argument checks run before any walk)."""
    return lc.LimitCycle(fixed_point=np.zeros(5), eigenvalues=np.zeros(5), jacobian=np.zeros((5, 5)), stable=True,
                         spectral_radius=0.0, iterations=0, residual=0.0, converged=True, q=np.array([0.2, 0.2, 0.0]),
                         dq=np.zeros(3), step_duration=0.5, step_length=0.4, controller=PD)


def test_basin_refuses_a_controller_for_the_cycle():
    with pytest.raises(TypeError, match="cycle .* must be a LimitCycle, got VirtualConstraintPD"):
        lc.basin_of_attraction(PD)


@pytest.mark.parametrize("kwargs, error, text", [
    (dict(resolution=10**6), ValueError, r"resolution \(points per coordinate\) must be an integer in \[2, 501\]"),
    (dict(resolution=2.5), TypeError, "resolution"),
    (dict(resolution="ab"), TypeError, "resolution must be one count or a pair"),
    (dict(coordinates="dq1"), TypeError, "coordinates must be a pair of names"),
    (dict(ranges="ab"), TypeError, "ranges must be two"),
    (dict(ranges=[(0.0, math.inf), (0.0, 1.0)]), ValueError, r"ranges\[0\]\[1\] must be a finite real number"),
    (dict(num_steps=10**9), ValueError, "num_steps"),
    (dict(workers=0), ValueError, "workers"),
])
def test_basin_arguments(kwargs, error, text):
    with pytest.raises(error, match=text):
        lc.basin_of_attraction(fake_cycle(), **kwargs)


@pytest.mark.parametrize("kwargs, text", [
    (dict(impacts=10**6), r"ReturnMap.impacts must be an integer in \[1, 20\]"),
    (dict(warmup_steps=-1), r"warmup_steps must be an integer in \[0, 1000\]"),
    (dict(max_iterations=10**9), r"max_iterations must be an integer in \[0, 200\]"),
    (dict(step=1e300), r"step must be a real number in \(0, 0.1\]"),
    (dict(x0=[1.4, 0.0, 0.0, 0.0, 0.0]), "x0 = .* is no start on the post-impact section"),
    (dict(x0=[1.7, 0.0, 0.0, 0.0, 0.0]), "x0 = .* is no start on the post-impact section"),
])
def test_limit_cycle_arguments(kwargs, text):
    with pytest.raises(ValueError, match=text):
        lc.limit_cycle(**kwargs)


def test_section_q2_checks_q3():
    with pytest.raises(ValueError, match="q3"):
        lc.section_q2(0.1, math.nan)


def test_a_map_that_is_nan_at_x0_names_x0():
    with pytest.raises(lc.ReturnMapError, match=r"x0 = \[0.1, 0.2\] is no start"):
        lc.find_fixed_point(lambda x: x * math.nan, [0.1, 0.2])


def test_newton_on_a_map_without_fixed_point_is_labelled():
    cycle = lc.find_fixed_point(lambda x: x + 1.0, [0.0, 0.0], max_iterations=5, step=2.0**-10)  # J - I = 0 exactly
    assert not cycle.converged
    assert "singular" in cycle.message


def test_an_iterate_leaving_the_domain_ends_the_search_labelled():
    def map_on_a_small_domain(x):  # P(x) = 1.1 x - 1 for |x| <= 2: its fixed point x = 10 is outside
        if np.max(np.abs(x)) > 2.0:
            raise lc.ReturnMapError("outside |x| <= 2")
        return 1.1 * x - 1.0

    cycle = lc.find_fixed_point(map_on_a_small_domain, [0.0], max_iterations=10)  # Newton jumps to x = 10
    assert not cycle.converged
    assert "iteration 1 left the map's domain (outside |x| <= 2)" in cycle.message
    assert cycle.fixed_point.tolist() == [0.0] and cycle.residual == pytest.approx(1.0)
    assert cycle.eigenvalues[0] == pytest.approx(1.1)


# -------------------------------------------------------------------------------------------- robustness

@pytest.mark.parametrize("kwargs, text", [
    (dict(grid=10**9), r"grid must be an integer in \[2, 1001\]"),
    (dict(max_force=1e300), r"max_force must be a real number in \(0, 100000\] N"),
    (dict(duration=1e300), r"duration must be a real number in \(0, 100\] s"),
    (dict(impacts_after=10**9), r"impacts_after must be an integer in \[1, 100\]"),
    (dict(point="knee"), "point must be one of"),
    (dict(q0=[math.nan] * 3), "q0"),
])
def test_push_threshold_arguments(kwargs, text):
    with pytest.raises(ValueError, match=text):
        rb.push_threshold(PD, onset=1.0, **kwargs)


def test_push_threshold_refuses_an_onset_after_the_walk():
    with pytest.raises(ValueError, match="onset must leave 10 impacts .* got 500.0"):
        rb.push_threshold(PD, onset=500.0, grid=3)


@pytest.mark.parametrize("kwargs, error, text", [
    (dict(phases=10**6), ValueError, r"phases must be an integer in \[1, 64\]"),
    (dict(cycle="abc"), TypeError, "cycle .* must be a GaitCycle"),
    (dict(max_push=-1.0), ValueError, "max_push must be"),
])
def test_push_phase_sweep_arguments(kwargs, error, text):
    with pytest.raises(error, match=text):
        rb.push_phase_sweep(PD, **kwargs)


def test_gait_cycle_and_step_midpoint_arguments():
    walk = simulate(COURSE_Q0, COURSE_DQ0, PD, 3)
    with pytest.raises(ValueError, match="tol must be"):
        rb.gait_cycle(walk, tol=math.nan)
    with pytest.raises(ValueError, match="after_time must be"):
        rb.gait_cycle(walk, after_time=math.nan)
    with pytest.raises(TypeError, match="solution must be a Solution"):
        rb.step_midpoint("abc", 1)


@pytest.mark.parametrize("kwargs, text", [
    (dict(grid=10**9), r"grid must be an integer in \[2, 1001\]"),
    (dict(seeds=10**9, required=1), r"seeds must be an integer in \[1, 1000\]"),
    (dict(refine=10**9), r"refine must be an integer in \[0, 60\]"),
    (dict(coordinates=[]), "coordinates must name at least one"),
    (dict(period=0.0), r"period must be a real number in \[1e-06, 0.1\] s"),
    (dict(sigma_max=1e300), r"sigma_max must be a real number in \(0, 1000\]"),
])
def test_noise_tolerance_arguments(kwargs, text):
    with pytest.raises(ValueError, match=text):
        rb.noise_tolerance(PD, **kwargs)


def test_noise_tolerance_says_when_nothing_passed():
    # sigma_max / 256 = 3.9 rad of noise on the torso angle q3: the seed falls even at the smallest sigma tried
    result = rb.noise_tolerance(PD, coordinates="q3", sigma_max=1e3, grid=2, refine=0, seeds=1, required=1,
                                num_steps=3)
    assert result.coordinates == ("q3",)
    assert result.walking.tolist() == [[0, 0]]
    assert result.nothing_passed.tolist() == [True] and result.sigma.tolist() == [0.0]
    assert result.smallest_tested[0] == pytest.approx(1e3 / 256)
    assert "nothing survived the smallest tested value sigma = 3.91" in result.messages["q3"]


# ------------------------------------------------------------------------------- optimize_vmc, exercises

def test_optimize_vmc_names_x0_and_the_objective():
    with pytest.raises(ValueError, match="x0 .* must be a sequence of 9 real numbers, got shape"):
        optimize_vmc(VMCObjective(), x0=[50.0] * 10, max_evaluations=2, progress=False)
    with pytest.raises(TypeError, match="x0"):
        optimize_vmc(VMCObjective(), x0="abc", max_evaluations=2, progress=False)
    with pytest.raises(TypeError, match="objective must be callable"):
        optimize_vmc("abc", max_evaluations=2, progress=False)


def test_exercises_by_number_and_unknown_notebooks():
    assert [e.key for e in ex.exercises(1)] == [e.key for e in ex.exercises("01")]
    assert len(ex.exercises(np.int64(7))) == len(ex.exercises("07")) > 0
    with pytest.raises(ValueError, match="notebook must be one of"):
        ex.exercises("99")
    with pytest.raises(TypeError, match="key"):
        ex.evaluate(5, 1)


# ------------------------------------------------------------------------------------ continuous, NMPC

def test_continuous_ground_constants_have_ranges():
    from bipedlab.continuous import ContinuousParams

    with pytest.raises(ValueError, match=r"ContinuousParams.k must be a real number in \(0, 100000\] N/m"):
        ContinuousParams(k=1e12)
    assert ContinuousParams(k=np.float64(200)).k == 200.0


@pytest.mark.parametrize("kwargs, error, text", [
    (dict(control_period=0), ValueError, r"control_period must be a real number in \[1e-05, 1\] s"),
    (dict(rtol=-1.0), ValueError, r"rtol must be a real number in \[1e-12, 0.1\]"),
    (dict(atol=math.nan), ValueError, "atol must be"),
    (dict(duration=1e9), ValueError, "would need 233 TiB of memory, over the limit of 2 GiB"),
    (dict(wall_budget=0), ValueError, "wall_budget must be"),
    (dict(x0=[0.0] * 7), ValueError, r"x0 \(12 entries"),
])
def test_simulate_continuous_arguments(kwargs, error, text):
    from bipedlab.continuous import simulate_continuous

    args = dict(x0=np.r_[0.0, 0.48, 0.0, 0.0, 0.0, np.zeros(5), 0.5, 0.5], controller=None, duration=0.1) | kwargs
    with pytest.raises(error, match=text):
        simulate_continuous(**args)


def test_nmpc_limits():
    with pytest.raises(ValueError, match=r"horizon must be an integer in \[1, 100\]"):
        nmpc.WalkingNMPC(horizon=10**6)
    assert nmpc.WalkingNMPC(horizon=np.int64(16)).horizon == 16
    for kwargs, text in [(dict(dt=1e300), "dt"), (dict(v_target=1e300), "v_target"), (dict(step_angle=math.nan),
                         "step_angle"), (dict(w_q=math.nan), "w_q"), (dict(step_time=0.0), "step_time"),
                         (dict(ramp_time=-1.0), "ramp_time"), (dict(smooth_eps=-1.0), "smooth_eps"),
                         (dict(max_iter=10**9), "max_iter")]:
        with pytest.raises(ValueError, match=text):
            nmpc.WalkingNMPC(**kwargs)
    with pytest.raises(TypeError, match="step_angle"):
        nmpc.WalkingNMPC(step_angle="abc")
    with pytest.raises(TypeError, match="predictor"):
        nmpc.WalkingNMPC(predictor="abc")
    with pytest.raises(TypeError, match="variable_legs"):
        nmpc.ReportNMPC(variable_legs=1)
    with pytest.raises(ValueError, match="q_max"):
        nmpc.ReportNMPC(q_max=math.nan)


def test_closed_loop_and_sweep_arguments():
    walker = nmpc.WalkingNMPC()
    with pytest.raises(ValueError, match="would need .* of memory"):
        nmpc.closed_loop(walker, 1e9)
    with pytest.raises(TypeError, match="push must be None or a pair"):
        nmpc.closed_loop(walker, 0.05, push=5.0)
    with pytest.raises(ValueError, match=r"push\[1\] \(impulse\) must be"):
        nmpc.closed_loop(walker, 0.05, push=(0.05, math.nan))
    with pytest.raises(ValueError, match="samples"):
        nmpc.closed_loop(walker, 0.05, samples=10**6)
    with pytest.raises(TypeError, match="v_targets must be a sequence"):
        nmpc.velocity_sweep(0.4, 1.0)
    with pytest.raises(TypeError, match=r"v_targets\[0\]"):
        nmpc.velocity_sweep(["a"], 1.0)
    with pytest.raises(ValueError, match="v_targets must hold 1 to 20"):
        nmpc.velocity_sweep([0.4] * 1000, 1.0)


@pytest.mark.slow
def test_plant_failures_and_budgets_are_labelled(capfd):
    # builds the continuous model (sympy, CasADi): paid once per session, shared with test_continuous
    from bipedlab import continuous as cm

    rest = cm.standing_state()
    in_the_air = rest.copy()
    in_the_air[1] += 1.0  # dropped from 1 m: the landing is more than CVODES can integrate
    capfd.readouterr()
    run = cm.simulate_continuous(in_the_air, None, 1.0)
    assert run.status == "integrator failed" and "CV_" in run.message and "x = [" in run.message
    printed = capfd.readouterr().err  # the label says it once: neither SUNDIALS nor CasADi prints it beside
    assert "right-hand side" not in printed and "NaN detected" not in printed, printed[-300:]
    assert np.all(np.isfinite(run.x)) and len(run.t) == len(run.x) < 1001
    stopped = cm.simulate_continuous(rest, lambda t, x: [0.0, 0.0], 100.0, wall_budget=1e-9)
    assert stopped.status == "wall budget" and "wall budget of 1e-09 s ran out" in stopped.message
    underground = rest.copy()
    underground[1] -= 0.1
    with pytest.raises(ValueError, match="x0 puts foot 1 0.1.* m under the ground"):
        cm.simulate_continuous(underground, None, 0.1)
    with pytest.raises(ValueError, match=r"controller\(t, x\) must return 2 torques or 4 inputs"):
        cm.simulate_continuous(rest, lambda t, x: [math.nan, 0.0], 0.01)
    with pytest.raises(ValueError, match="impulse"):
        nmpc.hip_push(rest, math.nan)
    with pytest.raises(ValueError, match="q_legs"):
        cm.standing_state(q_legs=3.0)
