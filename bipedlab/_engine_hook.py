"""Where :func:`bipedlab.simulate.simulate` asks for the compiled engine (:mod:`bipedlab.engine`).

``try_compiled`` returns a :class:`~bipedlab.simulate.Solution` computed in machine code when the controller
is one the engine knows (None = passive, :class:`~bipedlab.controllers.VirtualConstraintPD`), and None
otherwise so that ``engine="auto"`` falls back to scipy. With ``required=True`` (``engine="compiled"``)
an unknown controller is a ValueError instead.
"""
from __future__ import annotations

import numpy as np

from .params import BipedParams


def compiled_controller(controller):
    """(kind, parameter vector) of a controller the engine runs, or None for user code."""
    from . import engine
    from .controllers import VirtualConstraintPD

    if controller is None:
        return engine.KIND_PASSIVE, np.zeros(6)
    cls = type(controller)
    if isinstance(controller, VirtualConstraintPD) and cls.__call__ is VirtualConstraintPD.__call__ \
            and cls.parameter_vector is VirtualConstraintPD.parameter_vector:
        return engine.KIND_VIRTUAL_CONSTRAINT_PD, np.ascontiguousarray(controller.parameter_vector(), dtype=float)
    return None


def unsupported_message(controller) -> str:
    return (
        f"engine='compiled' runs only the package's controllers (None or VirtualConstraintPD), not "
        f"{type(controller).__name__}; use engine='auto' or engine='scipy' for a Python controller"
    )


def run_compiled(q0, dq0, kind, cpar, num_steps, params: BipedParams):
    """Call the engine with canonical argument types (one compiled signature, cached on disk)."""
    from . import engine

    return engine.run(
        np.ascontiguousarray(q0, dtype=np.float64), np.ascontiguousarray(dq0, dtype=np.float64),
        np.asarray(params.as_tuple(), dtype=np.float64), np.int64(kind),
        np.ascontiguousarray(cpar, dtype=np.float64), float(params.torque_limit), np.int64(num_steps),
    )


def solution_status(result, num_steps, params: BipedParams):
    """(StopReason, message) of an engine run, worded as the scipy path words them."""
    from . import engine
    from .simulate import StopReason, fall_stop, no_impact_stop

    T, X, U, bounds, r0s, status, which, t_event, k = result
    if status == engine.STATUS_COMPLETED:
        return StopReason.COMPLETED, f"completed {num_steps} steps"
    if status == engine.STATUS_FAILED:
        return StopReason.DIVERGED, (
            f"integration failed in step {k}: Required step size is less than spacing between numbers."
        )
    if status == engine.STATUS_NO_IMPACT:
        return no_impact_stop(k, X[-1, :3], params)
    return fall_stop(k, t_event, which)


def solution_from_run(result, num_steps, params: BipedParams):
    """Turn the engine's arrays into a Solution with the same steps, status and message as scipy's path."""
    from . import engine
    from .simulate import Solution, Step

    T, X, U, bounds, r0s, status, which, t_event, k_last = result
    impacts = k_last if status == engine.STATUS_COMPLETED else k_last - 1
    steps = []
    for i in range(k_last):
        a, b = int(bounds[i]), int(bounds[i + 1])
        x = X[a:b]
        if i < impacts:
            steps.append(Step(
                T[a:b], x[:, :3], x[:, 3:], U[a:b], float(r0s[i]), t_impact=float(T[b - 1]),
                q_minus=x[-1, :3].copy(), dq_minus=x[-1, 3:].copy(), _params=params,
            ))
        else:
            steps.append(Step(T[a:b], x[:, :3], x[:, 3:], U[a:b], float(r0s[i]), _params=params))
    stop, message = solution_status(result, num_steps, params)
    return Solution(steps=tuple(steps), status=stop, message=message, params=params)


def try_compiled(q0, dq0, controller, num_steps, params, required: bool):
    spec = compiled_controller(controller)
    if spec is None:
        if required:
            raise ValueError(unsupported_message(controller))
        return None
    kind, cpar = spec
    return solution_from_run(run_compiled(q0, dq0, kind, cpar, num_steps, params), num_steps, params)
