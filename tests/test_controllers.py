"""The controller convention: parameters in a dataclass, one compiled law that both engines run."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from bipedlab import COURSE_DQ0, COURSE_Q0, BipedParams, StopReason, VirtualConstraintPD, simulate
from bipedlab.controllers import Controller, compiled_law, compiled_law_of, is_compiled_law


@compiled_law
def torso_hold_law(x, model, gains, u):
    u[0] = gains[0] * x[2] + gains[1] * x[5]
    u[1] = 0.0


@dataclass(frozen=True)
class TorsoHold(Controller):
    """The README's example controller. kp [N m/rad], kd [N m s/rad]."""

    kp: float = 300.0
    kd: float = 50.0
    law = torso_hold_law


def test_readme_example_runs_compiled_and_agrees_with_scipy():
    lookup = compiled_law_of(TorsoHold())
    assert lookup.runs_compiled and lookup.reason == ""
    assert lookup.law is torso_hold_law and list(lookup.gains) == [300.0, 50.0]
    a = simulate(COURSE_Q0, COURSE_DQ0, TorsoHold(), 2, engine="compiled")
    b = simulate(COURSE_Q0, COURSE_DQ0, TorsoHold(), 2, engine="scipy")
    assert a.status is b.status
    np.testing.assert_allclose(a.q, b.q, atol=1e-6)


def test_call_evaluates_the_law():
    pd = VirtualConstraintPD()
    q, dq = np.array([0.2, -0.1, 0.3]), np.array([1.0, -2.0, 0.5])
    u = pd(q, dq)
    y1, y2 = q[2] - pd.alpha, -q[1] - q[0]
    expected = [pd.kp1 * y1 + pd.kd1 * dq[2], pd.kp2 * y2 + pd.kd2 * (-dq[1] - dq[0])]
    np.testing.assert_allclose(u, np.clip(expected, -30, 30))
    assert pd.parameter_names() == ("kp1", "kp2", "kd1", "kd2", "alpha", "torque_limit")


@pytest.mark.parametrize("bad, error", [("abc", TypeError), (None, TypeError), (True, TypeError),
                                        (float("nan"), ValueError), (float("inf"), ValueError)])
def test_parameters_are_checked_by_name(bad, error):
    with pytest.raises(error, match="VirtualConstraintPD.kp1"):
        VirtualConstraintPD(kp1=bad)


def test_torque_limit_must_be_positive():
    with pytest.raises(ValueError, match="torque_limit"):
        VirtualConstraintPD(torque_limit=0.0)


def test_is_compiled_law():
    assert is_compiled_law(torso_hold_law)
    assert not is_compiled_law(lambda x, model, gains, u: None)


def test_controller_returning_strings_is_a_clear_error():
    with pytest.raises(ValueError, match="controller must return 2 real torques"):
        simulate(COURSE_Q0, COURSE_DQ0, lambda q, dq: ["a", "b"], 1)


def test_controller_returning_nan_is_a_clear_error():
    with pytest.raises(ValueError, match="non-finite torques"):
        simulate(COURSE_Q0, COURSE_DQ0, lambda q, dq: [np.nan, 0.0], 1)


def test_model_torque_limit_applies_to_every_law():
    weak = BipedParams(torque_limit=5.0)
    sol = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 2, weak)
    assert np.max(np.abs(sol.u)) <= 5.0 + 1e-12
    assert sol.status in tuple(StopReason)


@pytest.mark.slow
def test_every_pointer_law_shares_one_compiled_engine():
    """A law outside the registry runs through its function pointer in one engine variant per combination
    of inputs; the engine is never specialised to a law (that would compile a whole engine per law)."""
    from numba import types

    from bipedlab import VMCOscillators
    from bipedlab.simulation import compiled_engine as compiled

    simulate(COURSE_Q0, COURSE_DQ0, TorsoHold(), 2, engine="compiled")
    simulate(COURSE_Q0, COURSE_DQ0, VMCOscillators(), 2, engine="compiled")
    law_types = [signature[3] for signature in compiled.run_into.signatures]
    assert not [t for t in law_types if isinstance(t, types.Dispatcher)], law_types
    assert sum(isinstance(t, types.FunctionType) for t in law_types) >= 1
