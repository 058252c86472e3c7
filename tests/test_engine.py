"""The compiled engine (bipedlab.engine) against the scipy reference path of simulate()."""
from __future__ import annotations

import importlib

import numpy as np
import pytest

from bipedlab import BipedParams, StopReason, VirtualConstraintPD, simulate
from bipedlab import _codegen, _engine_hook, engine
from bipedlab.dynamics import forward_dynamics
from bipedlab.impact import impact_map
from bipedlab.simulate import COURSE_DQ0, COURSE_Q0

simulate_module = importlib.import_module("bipedlab.simulate")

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
    assert _codegen.GENERATED_PATH.read_text() == _codegen.generate_source()


def test_engine_constants_match_simulate():
    assert engine.SAMPLE_PERIOD == simulate_module.SAMPLE_PERIOD
    assert (engine.GRID_POINTS - 1) * engine.SAMPLE_PERIOD == simulate_module.MAX_STEP_DURATION
    assert (engine.RTOL, engine.ATOL) == (simulate_module.RTOL, simulate_module.ATOL)
    assert (engine.CLEARANCE_COS, engine.CLEARANCE_CONST) == (
        simulate_module.CLEARANCE_COS, simulate_module.CLEARANCE_CONST)
    assert engine.FALL_HIP_HEIGHT == simulate_module.FALL_HIP_HEIGHT
    assert engine.TORSO_FALL_ANGLE == simulate_module.TORSO_FALL_ANGLE


@pytest.mark.parametrize("params", [BipedParams(), BipedParams(m3=12.0, l3=0.45, g=9.7)])
def test_kernels_match_numpy_model(params):
    rng = np.random.default_rng(1)
    par = np.asarray(params.as_tuple())
    ws = [np.empty((3, 3)), np.empty(3), np.empty(2), np.empty(3), np.empty(3)]
    controller = VirtualConstraintPD()
    kind, cpar = _engine_hook.compiled_controller(controller)
    for _ in range(20):
        x = np.concatenate((rng.uniform(-0.6, 0.6, 3), rng.uniform(-3, 3, 3)))
        out = np.empty(6)
        engine.rhs(x, par, kind, cpar, params.torque_limit, out, *ws)
        u = np.clip(controller(x[:3], x[3:]), -params.torque_limit, params.torque_limit)
        np.testing.assert_allclose(out[3:], forward_dynamics(x[:3], x[3:], u, params), rtol=1e-12, atol=1e-10)
        np.testing.assert_array_equal(out[:3], x[3:])
        qp, dqp = np.empty(3), np.empty(3)
        engine.impact(x[:3].copy(), x[3:].copy(), par, qp, dqp)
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


@pytest.fixture(scope="module")
def random_walkers():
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
        (None, (1.2, 0.5, 0.0), (0.0, 0.0, 0.0), StopReason.FELL),  # hip down in step 1
    ],
)
def test_falls_and_standing_agree(controller, q0, dq0, status):
    a = simulate(q0, dq0, controller, 10, engine="scipy")
    b = simulate(q0, dq0, controller, 10, engine="compiled")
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

    assert _engine_hook.compiled_controller(Softer()) is None
    with pytest.raises(ValueError):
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
    with pytest.raises(ValueError, match="engine"):
        simulate(COURSE_Q0, COURSE_DQ0, engine="fast")


def test_single_step_and_one_step_runs():
    a = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 1, engine="scipy")
    b = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 1, engine="compiled")
    assert_same_run(a, b)
    assert b.num_impacts == 1
