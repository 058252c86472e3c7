"""The reference engine: the course's solve loop with ``scipy.integrate.solve_ivp`` (RK45).

Per step: integrate the swing-phase model (eq. 4) from the post-impact state on the output grid
t0 + k h (h = 1 ms, at most 2 s) at rtol = 1e-5, atol = 1e-6, with three terminal events crossed
downwards (the impact event, the hip fall rule, the torso fall rule; all from
:mod:`bipedlab.three_link.rules`); append the event point to the step's samples, apply the impact map
(eq. 5-8), advance the stance-foot position r0 by the step length, and go on. Under sampled control each
hold interval is its own ``solve_ivp`` call with the torques fixed.

It reads exactly what the compiled engine reads (model array, rules, the controller's law, the push
table, the sampling array) and returns the same :class:`~bipedlab.simulation.results.EngineRun`.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from bipedlab.three_link.dynamics import forward_dynamics_kernel
from bipedlab.three_link.kinematics import task_space_jacobian
from bipedlab.three_link import rules as three_link
from bipedlab.three_link.rules import EVENT_IMPACT
from bipedlab.three_link.rules import HybridRules
from bipedlab.params import BipedParams
from bipedlab.simulation import compiled_engine as compiled
from bipedlab.simulation.inputs import measure
from bipedlab.simulation.results import EngineRun


class _BudgetExhausted(Exception):
    pass


class _Diverged(Exception):
    pass


class ControllerError(ValueError):
    """A Python controller returned something that is not two finite torques."""


def python_torques(controller, params: BipedParams):
    """torques(x) -> u (2,), saturated, for a controller run from Python: a Controller's law or a callable."""
    from bipedlab.controllers.base import Controller, compiled_law_of

    limit = params.torque_limit
    model = params.as_array()
    if controller is None:
        return lambda x: np.zeros(2)
    law, gains = compiled_law_of(controller)
    if law is None and isinstance(controller, Controller) and type(controller).__call__ is Controller.__call__:
        law, gains = type(controller).law, controller.parameter_vector()  # a Python law, run as written
    if law is not None:
        def torques(x):
            u = np.zeros(2)
            law(np.ascontiguousarray(x, dtype=np.float64), model, gains, u)
            return _checked(_saturated(u, limit), x)
        return torques

    def torques(x):
        try:
            u = np.asarray(controller(x[:3].copy(), x[3:].copy()), dtype=float)
        except (TypeError, ValueError) as err:
            raise ControllerError(f"controller must return 2 real torques, got an error: {err}") from None
        if u.shape != (2,):
            raise ControllerError(f"controller must return 2 torques, got shape {u.shape}")
        return _checked(_saturated(u, limit), x)
    return torques


def _saturated(u, limit):
    return np.array([three_link.saturate(float(u[0]), limit), three_link.saturate(float(u[1]), limit)])


def _checked(u, x):
    if not np.all(np.isfinite(u)):
        raise ControllerError(f"controller returned non-finite torques {u.tolist()} at state {np.asarray(x).tolist()}")
    return u


def run(q0, dq0, controller, params: BipedParams, rules: HybridRules, pushes: np.ndarray,
        sampling: np.ndarray, num_steps: int) -> EngineRun:
    model = params.as_array()
    rules_array = rules.as_array()
    torques = python_torques(controller, params)
    h = rules.sample_period
    grid_points = rules.grid_points
    period = sampling[0]

    def push_torques(t, q):
        tau = np.zeros(3)
        active = [row for row in pushes if row[0] <= t < row[1]]
        if active:
            J = task_space_jacobian(q, params)
            for start, end, point, fx, fz in active:
                r = 2 * int(point)
                tau += J[r] * fx + J[r + 1] * fz
        return tau

    calls = [0]
    # solve_ivp has no step limit: count right-hand sides instead (RK45 takes 6 per step, as compiled)
    call_budget = 6 * rules.max_integrator_steps + 2

    def make_rhs(u_held):
        def rhs(t, x):
            calls[0] += 1
            if calls[0] > call_budget:
                raise _BudgetExhausted
            if not np.all(np.isfinite(x)):
                raise _Diverged
            u = torques(x) if u_held is None else u_held
            tau_push = push_torques(t, x[:3]) if len(pushes) else None
            try:
                ddq = forward_dynamics_kernel(x, u, tau_push, model)
            except np.linalg.LinAlgError:
                raise _Diverged from None
            if not np.all(np.isfinite(ddq)):
                raise _Diverged
            return np.concatenate((x[3:], ddq))
        return rhs

    def event(which):
        def g(t, x):
            return three_link.event_value(which, np.ascontiguousarray(x), model, rules_array)
        g.terminal, g.direction = True, -1
        return g

    events = tuple(event(e) for e in range(3))

    T_parts, X_parts, U_parts = [], [], []
    bounds, r0s = [0], []
    y = np.concatenate((q0, dq0)).astype(float)
    t0, r0, n, sample = 0.0, 0.0, 0, 0
    status, which, t_event = compiled.STATUS_COMPLETED, -1, 0.0
    for k in range(num_steps):
        r0s.append(r0)
        grid = t0 + h * np.arange(grid_points)
        t_bound = grid[-1]
        if period > 0:
            starts = list(t0 + period * np.arange(int(np.ceil((t_bound - t0) / period - 1e-9))))
            segments = [(a, min(t0 + period * (j + 1), t_bound)) for j, a in enumerate(starts)]
        else:
            segments = [(t0, t_bound)]
        step_t, step_x, step_u = [], [], []
        calls[0] = 0
        outcome = "end"
        grid_i = 0
        for a, b in segments:
            if period > 0:
                measured = np.empty(6)
                measure(y, sampling, sample, measured)
                sample += 1
                u_held = torques(measured)
            else:
                u_held = None
            stop = grid_i
            while stop < grid_points and grid[stop] <= b:
                stop += 1
            t_eval = grid[grid_i:stop]
            # the hold interval's end state starts the next interval: sample it even off the output grid
            extra = len(t_eval) == 0 or t_eval[-1] != b
            if extra:
                t_eval = np.append(t_eval, b)
            try:
                with np.errstate(all="ignore"):
                    sol = solve_ivp(make_rhs(u_held), (a, b), y, method="RK45", t_eval=t_eval, events=events,
                                    rtol=rules.rtol, atol=rules.atol)
            except _BudgetExhausted:
                outcome = "budget"
                break
            except _Diverged:
                outcome = "failed"
                break
            t, x = sol.t, np.asarray(sol.y).reshape(6, -1).T
            if extra and len(t) and t[-1] == b:
                y_end = x[-1].copy()
                t, x = t[:-1], x[:-1]
            else:
                y_end = x[-1].copy() if len(t) else y
            if sol.status == -1:
                step_t.append(t), step_x.append(x)
                step_u.append(np.tile(u_held, (len(t), 1)) if u_held is not None else np.zeros((len(t), 2)))
                outcome = "failed"
                break
            fired = [i for i, te in enumerate(sol.t_events) if len(te)]
            if fired:
                which = min(fired, key=lambda i: sol.t_events[i][0])
                t_event, x_event = sol.t_events[which][0], sol.y_events[which][0]
                if len(t) == 0 or t[-1] < t_event:
                    t, x = np.append(t, t_event), np.vstack((x.reshape(-1, 6), x_event))
            grid_i += len(sol.t)
            step_t.append(t), step_x.append(x.reshape(-1, 6))
            if u_held is not None:
                step_u.append(np.tile(u_held, (len(t), 1)))
            if fired:
                outcome = "event"
                break
            y = y_end
        ts = np.concatenate(step_t) if step_t else np.zeros(0)
        xs = np.concatenate(step_x) if step_x else np.zeros((0, 6))
        if len(ts) == 0:
            ts, xs = np.array([t0]), y[None, :].copy()
        us = np.concatenate(step_u) if period > 0 and step_u else np.array([torques(xi) for xi in xs]).reshape(-1, 2)
        if period > 0 and len(us) < len(ts):
            us = np.vstack((us, np.zeros((len(ts) - len(us), 2))))
        T_parts.append(ts), X_parts.append(xs), U_parts.append(us)
        n += len(ts)
        bounds.append(n)
        if outcome == "failed":
            status = compiled.STATUS_FAILED
            break
        if outcome == "budget":
            status = compiled.STATUS_BUDGET
            break
        if outcome == "end":
            status = compiled.STATUS_NO_IMPACT
            break
        if which != EVENT_IMPACT:
            status = compiled.STATUS_FELL_EVENT
            break
        q_minus, dq_minus = xs[-1, :3], xs[-1, 3:]
        r0 += float(three_link.step_length(q_minus[0], q_minus[1], params.l1, params.l2))
        from bipedlab.three_link.impact import impact_map

        q_plus, dq_plus = impact_map(q_minus, dq_minus, params)
        y = np.concatenate((q_plus, dq_plus))
        t0 = float(t_event)
    return EngineRun(np.concatenate(T_parts), np.concatenate(X_parts), np.concatenate(U_parts),
                     np.array(bounds, dtype=np.int64), np.array(r0s), status, which, float(t_event), len(r0s))
