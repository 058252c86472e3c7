"""Hybrid simulation of the walking biped: swing phases joined by impacts (the course's solve loop).

Per step (docs/model.md, "Hybrid simulation"): integrate the swing-phase model (eq. 4) from the
post-impact state on the output grid t0 + k h (h = 1 ms, at most 2 s) with an adaptive Runge-Kutta 4(5)
at rtol = 1e-5, atol = 1e-6 (the MATLAB ode45 defaults); stop on the impact event
z_swf + 0.01 cos q1 + 0.0001 = 0 (crossed downwards), append the event point to the step's samples, apply
the impact map (eq. 5-8), advance the global stance-foot position r0 by the step length and go on.

A run ends when all steps are done, when the walker falls (the hip below half the leg length, or the torso
past horizontal: a *result*, in :attr:`Solution.status`), when no impact comes within 2 s, or when the
integrator fails or runs out of its step budget. The rules are :class:`HybridRules` (``rules=``).

Two engines compute this loop from the same data: :mod:`bipedlab.simulation.compiled_engine` (numba, the default)
and :mod:`bipedlab.simulation.reference_engine` (``scipy.integrate.solve_ivp``, ``engine="scipy"``). Both run the
controller's own law (:mod:`bipedlab.controllers.base`), so they agree to round-off; a controller written in
Python runs on the scipy path.
"""
from __future__ import annotations

import warnings

import numpy as np

from bipedlab.validation import as_vector, choice, instance, positive_int
from bipedlab.params import params_or_default
from bipedlab.controllers.base import LawLookup, compiled_law_of
from bipedlab.three_link import rules as three_link
from bipedlab.three_link.rules import COURSE_RULES
from bipedlab.three_link.rules import GROUND_FALL_RULES
from bipedlab.three_link.rules import HybridRules
from bipedlab.three_link.rules import has_fallen
from bipedlab.params import BipedParams
from bipedlab.simulation import compiled_engine as compiled
from bipedlab.simulation.inputs import Push, SampledControl, push_table, pushes_after, sampling_array
from bipedlab.simulation.results import EngineRun, Solution, Step, StopReason

COURSE_Q0 = (np.pi / 9, -np.pi / 9, 0.0)
"""Course initial configuration [rad]: on the ground (q2 = -q1), so step 1 is a short pseudo-step."""
COURSE_DQ0 = (0.0, 0.0, 8.0)
"""Course initial velocities [rad/s]: the torso swings forward at 8 rad/s."""

SAMPLE_PERIOD = COURSE_RULES.sample_period
"""h, the course's output grid spacing [s] (an alias of COURSE_RULES.sample_period)."""

ENGINES = ("auto", "compiled", "scipy")
MAX_SAMPLES = 50_000_000
"""Largest number of output samples a simulation may ask for (about 2.4 GB of arrays)."""


def impact_event_value(q, params: BipedParams | None = None, rules: HybridRules = COURSE_RULES):
    """The impact event function z_swf + 0.01 cos q1 + 0.0001 [m] (zero at impact, crossed downwards)."""
    p = params_or_default(params)
    q = np.asarray(q, dtype=float)
    return three_link.impact_event(q[..., 0], q[..., 1], p.l1, p.l2, rules.clearance_cos, rules.clearance_const)


def check_num_steps(num_steps, rules: HybridRules = COURSE_RULES) -> int:
    """num_steps as an int in [1, the steps whose output fits the sample budget MAX_SAMPLES]."""
    return positive_int(num_steps, "num_steps", high=MAX_SAMPLES // rules.grid_points)


def check_engine(engine) -> str:
    return choice(engine, "engine", ENGINES)


def check_rules(rules) -> HybridRules:
    return instance(rules, "rules", HybridRules)


def check_controller(controller) -> None:
    if controller is not None and not callable(controller):
        raise TypeError(f"controller must be None or callable as controller(q, dq) -> u, "
                        f"got {type(controller).__name__} {controller!r}")


def check_start(q0, params: BipedParams, rules: HybridRules, what: str = "the initial state") -> None:
    """Refuse a start that has already fallen or has the swing foot below the virtual ground clearance."""
    if has_fallen(q0, params, rules):
        raise ValueError(f"{what} has already fallen (q0 = {np.asarray(q0).tolist()}; the hip must be above "
                         f"{rules.fall_hip_fraction:g} l1 and |q3| below {rules.torso_fall_angle:.4g} rad)")
    clearance = float(impact_event_value(q0, params, rules))
    if clearance < 0:
        z_swf = three_link.swing_foot_height(q0[0], q0[1], params.l1, params.l2)
        raise ValueError(f"{what} has the swing foot {-z_swf * 100:.3g} cm below the ground, beyond the virtual "
                         f"clearance of the impact event (q0 = {np.asarray(q0).tolist()}): the impact event "
                         f"z_swf + {rules.clearance_cos:g} cos q1 + {rules.clearance_const:g} must be >= 0 at the start")


def compiled_law_for(controller, engine: str) -> LawLookup | None:
    """The compiled law to run the controller with (a :class:`LawLookup` that runs compiled), or None for
    the scipy engine; engine='compiled' with a controller it cannot run is a ValueError that says why."""
    if engine == "scipy":
        return None
    lookup = compiled_law_of(controller)
    if not lookup.runs_compiled:
        if engine == "compiled":
            raise ValueError(f"engine='compiled' cannot run this controller: {lookup.reason}; use engine='auto' or "
                             "engine='scipy' to run it as written")
        return None
    return lookup


def run_engine(q0, dq0, controller, num_steps: int, params: BipedParams, rules: HybridRules,
               pushes: np.ndarray, sampling: np.ndarray, compiled_law: LawLookup | None) -> EngineRun:
    """One walk on the engine chosen by :func:`compiled_law_for` (inputs already checked): the compiled engine
    with ``compiled_law``, or the scipy engine when it is None."""
    if compiled_law is None:
        # imported here: a compiled walk never needs scipy's integrators or the sympy model
        from bipedlab.simulation import reference_engine

        return reference_engine.run(q0, dq0, controller, params, rules, pushes, sampling, num_steps)
    return compiled.run(np.ascontiguousarray(q0, dtype=np.float64), np.ascontiguousarray(dq0, dtype=np.float64),
                        params.as_array(), compiled_law.law, compiled_law.gains, rules.as_array(),
                        np.ascontiguousarray(pushes), sampling, num_steps)


def simulate(
    q0,
    dq0,
    controller=None,
    num_steps: int = 10,
    params: BipedParams | None = None,
    *,
    engine: str = "auto",
    push=None,
    sampling: SampledControl | None = None,
    rules: HybridRules = COURSE_RULES,
) -> Solution:
    """Simulate ``num_steps`` steps of the hybrid model from (q0, dq0) [rad, rad/s].

    Parameters
    ----------
    controller : None, a bipedlab Controller, or any callable ``controller(q, dq) -> u``
        The two hip torques [N m], saturated at ``params.torque_limit``; None is the passive walker.
    engine : "auto", "compiled" or "scipy"
        "compiled": the numba engine (the package's controllers, and any Controller with a compiled law);
        "scipy": ``scipy.integrate.solve_ivp`` (RK45), the reference; "auto" (default): compiled when the
        controller's law is compiled, else scipy. Both take the same integrator steps.
    push : Push or sequence of Push, optional
        External forces on a point of the robot over a time window (tau = J^T F).
    sampling : SampledControl, optional
        Evaluate the controller every ``sampling.period`` seconds with zero-order hold, optionally on a
        noisy measurement. Default: continuous control (the law at every right-hand side).
    rules : HybridRules
        Event, fall rule, tolerances and integrator budget (default: the course's; GROUND_FALL_RULES is
        the earlier hip-at-the-ground fall rule).
    """
    p = params_or_default(params)
    rules = check_rules(rules)
    q0 = as_vector(q0, 3, "q0")
    dq0 = as_vector(dq0, 3, "dq0")
    check_controller(controller)
    num_steps = check_num_steps(num_steps, rules)
    check_engine(engine)
    check_start(q0, p, rules)
    pushes = push_table(push)
    sampling_data = sampling_array(sampling)
    compiled_law = compiled_law_for(controller, engine)
    run = run_engine(q0, dq0, controller, num_steps, p, rules, pushes, sampling_data, compiled_law)
    solution = run.to_solution(num_steps, p, rules)
    late = pushes_after(pushes, float(solution.t[-1]))
    if late and solution.status is StopReason.COMPLETED:
        # a warning, not an error: the walk's end is known only once it is simulated, and the run is valid
        warnings.warn(f"push starting at t = {late[0]:g} s never acted: the walk of {num_steps} steps ended at "
                      f"t = {float(solution.t[-1]):.3f} s (simulate more steps, or start the push earlier)",
                      stacklevel=2)
    return solution


def default_walk(num_steps: int = 10, params: BipedParams | None = None, **kwargs) -> Solution:
    """The course's default gait: :class:`VirtualConstraintPD` with the course gains from
    (COURSE_Q0, COURSE_DQ0); walks at about 0.87 m/s."""
    from bipedlab.controllers import VirtualConstraintPD

    return simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), num_steps, params, **kwargs)


__all__ = [
    "COURSE_DQ0", "COURSE_Q0", "COURSE_RULES", "GROUND_FALL_RULES", "HybridRules", "Push", "SampledControl",
    "Solution", "Step", "StopReason", "default_walk", "impact_event_value", "simulate",
]
