"""The compiled engine (bipedlab.simulation.compiled_engine) against the scipy reference engine."""
from __future__ import annotations

import numpy as np
import pytest

from bipedlab import BipedParams, GROUND_FALL_RULES, StopReason, VirtualConstraintPD, simulate
from bipedlab.controllers import compiled_law, compiled_law_of
from bipedlab.three_link.dynamics import forward_dynamics
from bipedlab.three_link.impact import impact_map
from bipedlab.three_link import codegen
from bipedlab.simulation.hybrid import COURSE_DQ0, COURSE_Q0
from bipedlab.simulation import compiled_engine as compiled
from tests.background import background_fixture, computed_in_a_process

T_TOL = 1e-6  # impact times [s]
X_TOL = 1e-5  # states


def assert_same_run(a, b, num_steps=10):
    """Same status, same step structure, impact times within T_TOL and states within X_TOL."""
    assert a.status is b.status, (a.message, b.message)
    assert a.message == b.message
    assert len(a.steps) == len(b.steps)
    for sa, sb in zip(a.steps[:num_steps], b.steps[:num_steps]):
        assert len(sa.t) == len(sb.t)
        np.testing.assert_allclose(sa.t, sb.t, rtol=0, atol=T_TOL)
        np.testing.assert_allclose(sa.q, sb.q, rtol=0, atol=X_TOL)
        np.testing.assert_allclose(sa.dq, sb.dq, rtol=0, atol=X_TOL)
        assert (sa.t_impact is None) == (sb.t_impact is None)
        if sa.t_impact is not None:
            assert abs(sa.t_impact - sb.t_impact) <= T_TOL
            np.testing.assert_allclose(sa.q_minus, sb.q_minus, rtol=0, atol=X_TOL)
            np.testing.assert_allclose(sa.dq_minus, sb.dq_minus, rtol=0, atol=X_TOL)
        assert abs(sa.r0 - sb.r0) <= X_TOL
    np.testing.assert_allclose(a.impact_times, b.impact_times, rtol=0, atol=T_TOL)


def test_generated_model_matches_sympy():
    """The committed generated kernels are exactly what the code generator prints from sympy today."""
    assert codegen.GENERATED_PATH.read_text() == codegen.generate_source()


@pytest.mark.parametrize("params", [BipedParams(), BipedParams(m3=12.0, l3=0.45, g=9.7)])
def test_kernels_match_numpy_model(params):
    rng = np.random.default_rng(1)
    model = params.as_array()
    ws = [np.empty((3, 3)), np.empty(3), np.empty(2), np.empty(3), np.empty(3), np.empty((6, 3))]
    controller = VirtualConstraintPD()
    lookup = compiled_law_of(controller)
    law, gains = lookup.law, lookup.gains
    for _ in range(20):
        x = np.concatenate((rng.uniform(-0.6, 0.6, 3), rng.uniform(-3, 3, 3)))
        out = np.empty(6)
        compiled.rhs(0.0, x, model, law, gains, None, None, out, *ws)
        u = np.clip(controller(x[:3], x[3:]), -params.torque_limit, params.torque_limit)
        np.testing.assert_allclose(out[3:], forward_dynamics(x[:3], x[3:], u, params), rtol=1e-12, atol=1e-10)
        np.testing.assert_array_equal(out[:3], x[3:])
        qp, dqp = np.empty(3), np.empty(3)
        compiled.impact(x[:3].copy(), x[3:].copy(), model, qp, dqp)
        q_ref, dq_ref = impact_map(x[:3], x[3:], params)
        np.testing.assert_array_equal(qp, q_ref)
        np.testing.assert_allclose(dqp, dq_ref, rtol=1e-12, atol=1e-12)


def test_default_gait_agrees():
    a = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 10, engine="scipy")
    b = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 10, engine="compiled")
    c = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 10)  # auto
    assert a.status is StopReason.COMPLETED and a.num_impacts == 10
    assert_same_run(a, b)
    np.testing.assert_array_equal(b.q, c.q)
    np.testing.assert_allclose(a.u, b.u, rtol=0, atol=1e-6)


@background_fixture
def random_walkers(runner, folder):
    """The reference runs of :func:`seeded_random_walkers`, computed in the background in a process of its
    own (tests/background.py: 20 s of scipy walks that the unit tests' core does not wait for)."""
    return computed_in_a_process("tests.test_engine", "seeded_random_walkers", folder)


def seeded_random_walkers():
    """20 seeded perturbations of the course gait that walk 10 steps on the scipy path, plus the rejects."""
    rng = np.random.default_rng(2024)
    walking, others = [], []
    while len(walking) < 20:
        q0 = np.asarray(COURSE_Q0) + rng.normal(0, 0.02, 3)
        dq0 = np.asarray(COURSE_DQ0) + rng.normal(0, 0.3, 3)
        ref = simulate(q0, dq0, VirtualConstraintPD(), 10, engine="scipy")
        (walking if ref.status is StopReason.COMPLETED else others).append((q0, dq0, ref))
        assert len(walking) + len(others) < 60
    return walking, others


@pytest.mark.slow
def test_random_walking_initial_conditions_agree(random_walkers):
    walking, others = random_walkers
    for q0, dq0, ref in walking + others:
        assert_same_run(ref, simulate(q0, dq0, VirtualConstraintPD(), 10, engine="compiled"))


@pytest.mark.parametrize(
    "controller, q0, dq0, status",
    [
        (None, COURSE_Q0, COURSE_DQ0, StopReason.FELL),  # passive: the torso falls over
        (None, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), StopReason.STOOD_STILL),  # balanced: no impact in 2 s
        (VirtualConstraintPD(), (0.3, -0.3, 0.0), (0.0, 0.0, 30.0), StopReason.FELL),
        (VirtualConstraintPD(kp1=0.0), COURSE_Q0, COURSE_DQ0, StopReason.FELL),
        (VirtualConstraintPD(), (0.1, 0.1, 0.1), (0.0, 0.0, 0.0), StopReason.COMPLETED),
        (None, (0.2, 0.25, 0.0), (1.5, 0.0, 0.0), None),
        (None, (0.05, 0.3, 0.0), (4.0, 0.0, 0.0), StopReason.FELL),  # hip reaches the ground in step 4
    ],
)
@pytest.mark.slow
def test_falls_and_standing_agree(controller, q0, dq0, status):
    a = simulate(q0, dq0, controller, 10, engine="scipy")
    b = simulate(q0, dq0, controller, 10, engine="compiled")
    if status is not None:
        assert a.status is status
    assert_same_run(a, b)


@pytest.mark.parametrize(
    "controller, q0, dq0, status",
    [
        (None, (0.05, 0.3, 0.0), (4.0, 0.0, 0.0), StopReason.FELL),  # hip reaches the ground in step 4
        (None, (1.2, 1.25, 0.0), (0.0, 0.0, 0.0), StopReason.FELL),  # hip down in step 1
    ],
)
def test_ground_fall_rule_agrees(controller, q0, dq0, status):
    a = simulate(q0, dq0, controller, 10, engine="scipy", rules=GROUND_FALL_RULES)
    b = simulate(q0, dq0, controller, 10, engine="compiled", rules=GROUND_FALL_RULES)
    if status is not None:
        assert a.status is status
    assert_same_run(a, b)


def test_other_params_agree():
    params = BipedParams(m3=15.0, l3=0.4)
    a = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 6, params, engine="scipy")
    b = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 6, params, engine="compiled")
    assert_same_run(a, b)
    default = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 6, engine="compiled")
    assert not np.allclose(default.impact_times[: len(b.impact_times)], b.impact_times[: len(default.impact_times)])
    assert b.params == params


def test_python_controller_uses_scipy_and_agrees():
    pd = VirtualConstraintPD()

    def student(q, dq):
        return pd(q, dq)

    with pytest.raises(ValueError, match="engine='compiled'"):
        simulate(COURSE_Q0, COURSE_DQ0, student, 3, engine="compiled")
    auto = simulate(COURSE_Q0, COURSE_DQ0, student, 3)
    ref = simulate(COURSE_Q0, COURSE_DQ0, student, 3, engine="scipy")
    np.testing.assert_array_equal(auto.q, ref.q)
    assert_same_run(auto, simulate(COURSE_Q0, COURSE_DQ0, pd, 3, engine="compiled"))


def test_subclass_overriding_call_is_not_compiled():
    class Softer(VirtualConstraintPD):
        def __call__(self, q, dq):
            return 0.5 * super().__call__(q, dq)

    lookup = compiled_law_of(Softer())
    assert lookup.law is None and lookup.gains is None and not lookup.runs_compiled
    assert "overrides __call__" in lookup.reason
    with pytest.raises(ValueError, match="overrides __call__"):
        simulate(COURSE_Q0, COURSE_DQ0, Softer(), 2, engine="compiled")
    a = simulate(COURSE_Q0, COURSE_DQ0, Softer(), 2)
    b = simulate(COURSE_Q0, COURSE_DQ0, Softer(), 2, engine="scipy")
    np.testing.assert_array_equal(a.q, b.q)


@pytest.mark.parametrize("engine_name", ["auto", "compiled", "scipy"])
def test_input_validation(engine_name):
    with pytest.raises(ValueError):
        simulate((0.1, -0.1), COURSE_DQ0, engine=engine_name)
    with pytest.raises(ValueError):
        simulate(COURSE_Q0, (0.0, np.nan, 0.0), engine=engine_name)
    with pytest.raises(ValueError):
        simulate(COURSE_Q0, COURSE_DQ0, num_steps=0, engine=engine_name)
    with pytest.raises(ValueError, match="already fallen"):
        simulate((2.0, 0.0, 0.0), (0.0, 0.0, 0.0), engine=engine_name)
    with pytest.raises(TypeError):
        simulate(COURSE_Q0, COURSE_DQ0, controller=3.0, engine=engine_name)
    with pytest.raises(ValueError, match="below the ground"):
        simulate((0.35, -0.1, 0.0), COURSE_DQ0, engine=engine_name)  # swing foot 2.8 cm under the ground
    with pytest.raises(ValueError, match="engine"):
        simulate(COURSE_Q0, COURSE_DQ0, engine="fast")


def test_single_step_and_one_step_runs():
    a = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 1, engine="scipy")
    b = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 1, engine="compiled")
    assert_same_run(a, b)
    assert b.num_impacts == 1


# ------------------------------------------------------------------- one law, both engines (issue: edits)

@compiled_law
def _half_swing_law(x, model, gains, u):
    """A different law: the PD of eq. 13 with half the swing-leg stiffness and no torso damping."""
    u[0] = gains[0] * (x[2] - gains[4])
    u[1] = 0.5 * gains[1] * (-x[1] - x[0]) + gains[3] * (-x[4] - x[3])


def test_patched_law_runs_on_both_engines(monkeypatch):
    """Replacing the PD law changes the walk identically on both engines: nothing silently keeps the old law."""
    before = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 6, engine="compiled")
    monkeypatch.setattr(VirtualConstraintPD, "law", _half_swing_law)
    a = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 6, engine="scipy")
    b = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 6, engine="compiled")
    assert_same_run(a, b)
    assert not np.allclose(a.q[:200], before.q[:200])


def test_subclass_with_own_law_runs_on_both_engines():
    class HalfSwing(VirtualConstraintPD):
        law = _half_swing_law

    a = simulate(COURSE_Q0, COURSE_DQ0, HalfSwing(), 6, engine="scipy")
    b = simulate(COURSE_Q0, COURSE_DQ0, HalfSwing(), 6)  # auto: compiled
    assert_same_run(a, b)
    reference = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 6)
    assert not np.allclose(b.q[:200], reference.q[:200])


def test_python_law_is_run_as_written_or_refused(monkeypatch):
    """A law that is plain Python (zero torque) is refused by the compiled engine and run by auto/scipy."""
    def zero_law(x, model, gains, u):
        u[0] = 0.0
        u[1] = 0.0

    monkeypatch.setattr(VirtualConstraintPD, "law", zero_law)
    with pytest.raises(ValueError, match="not compiled"):
        simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 3, engine="compiled")
    auto = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 3)
    passive = simulate(COURSE_Q0, COURSE_DQ0, None, 3, engine="compiled")
    assert_same_run(auto, passive)  # zero torque is the passive walker: it falls
    assert auto.status is StopReason.FELL


# ------------------------------------------------------------------------------ pushes, sampled control

@pytest.mark.slow
def test_push_agrees_and_matters():
    from bipedlab import Push

    push = Push(force=(60.0, 0.0), start=1.0, duration=0.2)
    a = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 8, engine="scipy", push=push)
    b = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 8, engine="compiled", push=push)
    assert_same_run(a, b)
    free = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 8)
    before = free.t < 1.0
    np.testing.assert_array_equal(free.q[before][:900], b.q[b.t < 1.0][:900])  # nothing before the push
    assert not np.allclose(free.q[-50:], b.q[-50:])


@pytest.mark.slow
def test_push_on_each_point_enters_as_jacobian_transpose():
    """tau = J^T F: a vertical pull on the torso tip, hip and swing foot each changes q_ddot as predicted."""
    from bipedlab import Push
    from bipedlab.three_link.kinematics import point_jacobian
    from bipedlab.three_link.dynamics import mass_matrix

    x = np.array([0.2, -0.1, 0.1, 0.5, -0.3, 0.2])
    model = BipedParams().as_array()
    lookup = compiled_law_of(None)
    law, gains = lookup.law, lookup.gains
    ws = [np.empty((3, 3)), np.empty(3), np.empty(2), np.empty(3), np.empty(3), np.empty((6, 3))]
    base = np.empty(6)
    compiled.rhs(0.5, x, model, law, gains, None, None, base, *ws)
    for index, point in enumerate(("hip", "swing_foot", "torso_tip")):
        F = np.array([12.0, -7.0])
        table = np.array([[0.0, 1.0, index, *F]])
        out = np.empty(6)
        compiled.rhs(0.5, x, model, law, gains, None, table, out, *ws)
        J = point_jacobian(point, x[:3])
        expected = np.linalg.solve(mass_matrix(x[:3]), J.T @ F)
        np.testing.assert_allclose(out[3:] - base[3:], expected, rtol=1e-10, atol=1e-10)
        outside = np.empty(6)
        compiled.rhs(1.5, x, model, law, gains, None, table, outside, *ws)
        np.testing.assert_array_equal(outside, base)


@pytest.mark.slow
def test_sampled_control_agrees_and_holds_torques():
    from bipedlab import SampledControl

    sampling = SampledControl(period=1e-3)
    a = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 3, engine="scipy", sampling=sampling)
    b = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 3, engine="compiled", sampling=sampling)
    assert_same_run(a, b, num_steps=3)
    np.testing.assert_allclose(a.u, b.u, rtol=0, atol=1e-6)
    # zero-order hold: the torque recorded at a grid sample is the law at the previous sample's state
    step = b.steps[1]
    pd = VirtualConstraintPD()
    for i in (5, 50, 100):
        np.testing.assert_allclose(step.u[i + 1], np.clip(pd(step.q[i], step.dq[i]), -30, 30), atol=1e-9)
    continuous = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 3)
    n = min(len(continuous.steps[0].t), len(b.steps[0].t))
    gap = np.max(np.abs(continuous.steps[0].q[:n] - b.steps[0].q[:n]))
    assert 0 < gap < 1e-2  # close to, not equal to, continuous control (1 ms of delay at kp1 = 457)


def test_sensor_noise_is_seeded_and_agrees():
    from bipedlab import SampledControl

    noisy = SampledControl.with_noise("dq3", 0.5, seed=7)
    a = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 3, engine="scipy", sampling=noisy)
    b = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 3, engine="compiled", sampling=noisy)
    assert_same_run(a, b, num_steps=3)
    again = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 3, sampling=noisy)
    np.testing.assert_array_equal(again.q, b.q)
    other_seed = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 3,
                          sampling=SampledControl.with_noise("dq3", 0.5, seed=8))
    assert not np.array_equal(other_seed.u, b.u)


def test_noise_draws_are_standard_normal():
    from bipedlab.simulation.inputs import noise_draw

    draws = np.array([noise_draw(11, k, 2) for k in range(40000)])
    assert abs(draws.mean()) < 0.02 and abs(draws.std() - 1) < 0.02
    assert abs(np.corrcoef(draws[:-1], draws[1:])[0, 1]) < 0.02


# ------------------------------------------------------------------------- budgets and extreme inputs

@pytest.mark.parametrize("engine_name", ["scipy", "compiled"])
def test_budget_labels_a_stiff_model(engine_name):
    """A very light torso makes the model stiff: the run ends with BUDGET, not a frozen kernel."""
    from bipedlab import HybridRules

    rules = HybridRules(max_integrator_steps=300)
    sol = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 3, BipedParams(m3=0.01, l3=0.01),
                   engine=engine_name, rules=rules)
    assert sol.status is StopReason.BUDGET
    assert "budget of 300 integrator steps" in sol.message


@pytest.mark.parametrize("engine_name", ["scipy", "compiled"])
def test_huge_rates_give_a_label_not_a_crash(engine_name):
    sol = simulate(COURSE_Q0, (0.0, 0.0, 1e300), VirtualConstraintPD(), 2, engine=engine_name)
    assert sol.status in (StopReason.DIVERGED, StopReason.BUDGET, StopReason.FELL)


def test_fall_rule_half_leg_versus_ground():
    """The course's rule ends a walk whose hip sinks below l1/2; the ground rule lets it go on."""
    sinking = ((0.05, 0.3, 0.0), (4.0, 0.0, 0.0))
    course = simulate(*sinking, None, 10, engine="compiled")
    ground = simulate(*sinking, None, 10, engine="compiled", rules=GROUND_FALL_RULES)
    assert course.status is StopReason.FELL and "hip below" in course.message
    assert course.duration < ground.duration
    assert min(0.5 * np.cos(course.q[:, 0])) >= 0.25 - 1e-9


@pytest.mark.parametrize("params, dq0", [
    (BipedParams(), (0.0, 0.0, 1e300)),        # huge rates: the initial step underflows
    (BipedParams(), (0.0, 1e10, 0.0)),         # a swing leg at 1e10 rad/s
    (BipedParams(m3=0.01, l3=0.01), COURSE_DQ0),  # valid but stiff: the step budget runs out
])
def test_extreme_inputs_get_the_same_label_on_both_engines(params, dq0):
    """Inputs that used to raise ZeroDivisionError in the compiled engine, hang, or disagree now give one label.
    (Models outside BipedParams' ranges, e.g. g = 1e300 or l = 1e-300, are refused before simulating.)"""
    from bipedlab import HybridRules

    rules = HybridRules(max_integrator_steps=500)
    a = simulate(COURSE_Q0, dq0, VirtualConstraintPD(), 10, params, engine="scipy", rules=rules)
    b = simulate(COURSE_Q0, dq0, VirtualConstraintPD(), 10, params, engine="compiled", rules=rules)
    assert a.status is b.status and a.message == b.message


def test_run_into_returns_named_buffers_and_engine_run_takes_the_filled_rows():
    from bipedlab import COURSE_RULES
    from bipedlab.simulation.results import EngineRun
    from bipedlab.simulation.status import STATUS_COMPLETED

    lookup = compiled_law_of(VirtualConstraintPD())
    small = 8  # far below the two steps' samples: the engine must grow the buffers and say so
    buffers = compiled.run_into_any(
        np.array(COURSE_Q0), np.array(COURSE_DQ0), BipedParams().as_array(), lookup.law, lookup.gains,
        COURSE_RULES.as_array(), None, None, 2, np.empty(small), np.empty((small, 6)), np.empty((small, 2)))
    assert isinstance(buffers, compiled.RunBuffers)
    assert buffers.status == STATUS_COMPLETED and buffers.num_steps_stored == 2 and buffers.which == 0
    assert buffers.T.shape[0] >= buffers.num_samples > small
    run = EngineRun.from_buffers(buffers)
    assert len(run.T) == run.bounds[-1] == buffers.num_samples and len(run.r0s) == 2
    assert np.shares_memory(run.X, buffers.X)  # views: the batch reuses its buffers
    owned = run.owned()
    assert not np.shares_memory(owned.X, buffers.X) and not np.shares_memory(owned.bounds, buffers.bounds)
    solution = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 2)
    np.testing.assert_array_equal(owned.T, solution.t)
    np.testing.assert_array_equal(owned.X[:, :3], solution.q)
    assert owned.t_event == solution.steps[-1].t_impact
