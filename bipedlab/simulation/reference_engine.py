"""The reference engine: the course's solve loop with ``scipy.integrate.solve_ivp`` (RK45).

Per step: integrate the swing-phase model (eq. 4) from the post-impact state on the output grid
t0 + k h (h = 1 ms, at most 2 s) at rtol = 1e-5, atol = 1e-6, with three terminal events crossed
downwards (the impact event, the hip fall rule, the torso fall rule; all from
:mod:`bipedlab.three_link.rules`); append the event point to the step's samples, apply the impact map
(eq. 5-8), advance the stance-foot position r0 by the step length, and go on. Under sampled control each
hold interval is its own ``solve_ivp`` call with the torques fixed. An impact crossing that is no touchdown
(:func:`bipedlab.three_link.rules.is_touchdown`: the swing foot short of the rules' minimum step length)
ends its ``solve_ivp`` call without a sample; a fresh call goes on from that point seeking EVENT_REARM
upwards (the foot back above the ground, :data:`~bipedlab.three_link.rules.REARM_HEIGHT`), then another one
the impact event downwards again.

It reads exactly what the compiled engine reads (model array, rules, the controller's law, the push
table, the sampling array) and returns the same :class:`~bipedlab.simulation.results.EngineRun`.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from bipedlab.controllers.base import torque_function
from bipedlab.three_link.dynamics import forward_dynamics_kernel
from bipedlab.three_link.impact import impact_map
from bipedlab.three_link import rules as three_link
from bipedlab.three_link.rules import EVENT_IMPACT, EVENT_REARM
from bipedlab.three_link.rules import HybridRules
from bipedlab.params import BipedParams
from bipedlab.simulation.inputs import add_push_torques, measure
from bipedlab.simulation.results import EngineRun
from bipedlab.simulation.status import (
    STATUS_BUDGET, STATUS_COMPLETED, STATUS_FAILED, STATUS_FELL_EVENT, STATUS_NO_IMPACT,
)


class _BudgetExhausted(Exception):
    """The swing phase used up its right-hand-side budget (ends the run with STATUS_BUDGET)."""


class _Diverged(Exception):
    """A non-finite state or a singular mass matrix (ends the run with STATUS_FAILED)."""


def run(q0, dq0, controller, params: BipedParams, rules: HybridRules, pushes: np.ndarray,
        sampling: np.ndarray, num_steps: int) -> EngineRun:
    model = params.as_array()
    rules_array = rules.as_array()
    torques = torque_function(controller, params)
    h = rules.sample_period
    grid_points = rules.grid_points
    period = sampling[0]

    push_rows = np.ascontiguousarray(pushes, dtype=np.float64)
    jacobian_workspace = np.empty((6, 3))

    def push_torques(t, x):
        tau = np.zeros(3)
        add_push_torques(t, np.ascontiguousarray(x), model, push_rows, jacobian_workspace, tau)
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
            tau_push = push_torques(t, x) if len(pushes) else None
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
        g.terminal, g.direction = True, 1 if which == EVENT_REARM else -1
        return g

    falls = (event(1), event(2))
    events_for = {first: (event(first),) + falls for first in (EVENT_IMPACT, EVENT_REARM)}

    T_parts, X_parts, U_parts = [], [], []
    bounds, r0s = [0], []
    y = np.concatenate((q0, dq0)).astype(float)
    t0, r0, n, sample = 0.0, 0.0, 0, 0
    status, which, t_event = STATUS_COMPLETED, -1, 0.0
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
        first_event = EVENT_IMPACT
        segments.reverse()  # popped from the end; an ignored crossing pushes the rest of its interval back
        measured_segment = True
        while segments:
            a, b = segments.pop()
            if period > 0 and measured_segment:
                measured = np.empty(6)
                measure(y, sampling, sample, measured)
                sample += 1
                u_held = torques(measured)
            elif period == 0:
                u_held = None
            measured_segment = True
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
                    sol = solve_ivp(make_rhs(u_held), (a, b), y, method="RK45", t_eval=t_eval,
                                    events=events_for[first_event], rtol=rules.rtol, atol=rules.atol)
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
                slot = min(fired, key=lambda i: sol.t_events[i][0])
                t_event, x_event = sol.t_events[slot][0], sol.y_events[slot][0]
                which = first_event if slot == 0 else slot
            if fired and (which == EVENT_REARM or which == EVENT_IMPACT and not three_link.is_touchdown(
                    np.ascontiguousarray(x_event), model, rules_array)):
                # no touchdown (or the foot back above the ground): the samples so far, then a fresh call
                # from the crossing to the end of this interval, with the torques held as they were
                grid_i += len(t)
                step_t.append(t), step_x.append(x.reshape(-1, 6))
                if u_held is not None:
                    step_u.append(np.tile(u_held, (len(t), 1)))
                segments.append((float(t_event), b))
                measured_segment = False
                first_event = EVENT_REARM if which == EVENT_IMPACT else EVENT_IMPACT
                y = np.array(x_event, dtype=float)
                continue
            if fired:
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
            status = STATUS_FAILED
            break
        if outcome == "budget":
            status = STATUS_BUDGET
            break
        if outcome == "end":
            status = STATUS_NO_IMPACT
            break
        if which != EVENT_IMPACT:
            status = STATUS_FELL_EVENT
            break
        q_minus, dq_minus = xs[-1, :3], xs[-1, 3:]
        r0 += float(three_link.step_length(q_minus[0], q_minus[1], params.l1, params.l2))
        q_plus, dq_plus = impact_map(q_minus, dq_minus, params)
        y = np.concatenate((q_plus, dq_plus))
        t0 = float(t_event)
    return EngineRun(T=np.concatenate(T_parts), X=np.concatenate(X_parts), U=np.concatenate(U_parts),
                     bounds=np.array(bounds, dtype=np.int64), r0s=np.array(r0s), status=status, which=which,
                     t_event=float(t_event), num_steps_stored=len(r0s))
