"""The compiled hybrid simulation: numba machine code for the whole multi-step walk.

What runs compiled (``njit(cache=True, nogil=True)``: the machine code is cached on disk across processes,
and the calls release the GIL for :func:`bipedlab.simulation.batch.simulate_many`):

* the swing-phase right-hand side from the kernels printed from the sympy model
  (:mod:`bipedlab.three_link.kernels`: ``M``, ``C dq + G``, ``B u``, the task-space Jacobian for
  pushes, the impact momenta), with a 3x3 LU solve with partial pivoting;
* the controller's own law, the very function its class names (``Controller.law``), called through a
  first-class function pointer (:data:`bipedlab.controllers.base.LAW_SIGNATURE`), so one machine code serves
  every law and a new law needs no change here;
* the rules of :mod:`bipedlab.three_link.rules` (event functions, fall rule, torque clip), read from the
  ``rules`` array, never copied;
* a Dormand-Prince 5(4) integrator that replicates ``scipy.integrate.RK45`` as driven by ``solve_ivp``:
  the same initial step (``select_initial_step``), stage arithmetic, RMS error norm with
  ``scale = atol + max(|y|, |y_new|) rtol``, safety 0.9, step factors in [0.2, 10] (no growth right after a
  rejection), minimum step ``10 ulp(t)``, clipping to the end of the interval, the same quartic dense
  output (RK45's ``P`` matrix) for the output grid, and event location as ``solve_ivp`` does it: a sign
  change of an event function between step ends (with its direction), then Brent's method (``brentq``,
  xtol = rtol = 4 eps) on the dense output of that step, the earliest root terminating;
* the touchdown rule (:func:`bipedlab.three_link.rules.is_touchdown`): an impact crossing short of the
  rules' minimum step length is ignored, the segment ends there without a sample, and a fresh segment
  (as a fresh ``solve_ivp`` call) starts from that point seeking EVENT_REARM upwards (the foot back above
  the ground, :data:`~bipedlab.three_link.rules.REARM_HEIGHT`), after which another fresh segment seeks
  the impact event downwards again;
* sampled control (the law evaluated every ``period`` on the measured state, the torques held in between):
  each hold interval is one fresh ``solve_ivp`` call, exactly as :mod:`bipedlab.simulation.reference_engine`
  does it;
* the impact map (leg relabelling and ``dq+ = (A+)^-1 A- dq-``) and the step loop.

So the compiled path and ``engine="scipy"`` take the same steps and agree to round-off.

A walk ends with one of the status codes of :mod:`bipedlab.simulation.status`; :func:`run_into` returns
the filled buffers as a :class:`RunBuffers`.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, types

from bipedlab.numba_cache import track_dependencies

track_dependencies(__file__, "three_link/rules.py", "three_link/kernels.py", "simulation/inputs.py",
                   "simulation/status.py", "controllers/base.py", "controllers/registry.py",
                   "controllers/virtual_constraints.py")

from bipedlab.controllers.base import LAW_SIGNATURE, LAW_TYPE
from bipedlab.controllers.registry import apply_law, inlined_law_number
from bipedlab.three_link.rules import (
    EVENT_IMPACT, EVENT_REARM, P_L1, P_L2, P_TORQUE_LIMIT, R_ATOL, R_MAX_INTEGRATOR_STEPS,
    R_MAX_STEP_DURATION, R_RTOL, R_SAMPLE_PERIOD, event_value, is_touchdown, saturate, step_length_kernel,
)
from bipedlab.three_link.kernels import input_torques, mass_bias, momentum_minus, momentum_plus, relabel
from bipedlab.simulation.inputs import add_push_torques, measure
from bipedlab.simulation.results import EngineRun
from bipedlab.simulation.status import (
    STATUS_BUDGET, STATUS_COMPLETED, STATUS_FAILED, STATUS_FELL_EVENT, STATUS_NO_IMPACT,
)

SEGMENT_REACHED_END, SEGMENT_EVENT, SEGMENT_FAILED, SEGMENT_BUDGET, SEGMENT_RESTART = 0, 1, -1, -2, 2

EPS = float(np.finfo(float).eps)
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
ERROR_EXPONENT = -1.0 / 5.0  # -1 / (error_estimator_order + 1)

# Dormand-Prince 5(4) as in scipy.integrate.RK45 (same literals, so the same doubles).
RK_C = np.array([0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1])
RK_A = np.array([
    [0, 0, 0, 0, 0],
    [1 / 5, 0, 0, 0, 0],
    [3 / 40, 9 / 40, 0, 0, 0],
    [44 / 45, -56 / 15, 32 / 9, 0, 0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
])
RK_B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
RK_E = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
RK_P = np.array([
    [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0, 0, 0, 0],
    [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
])
for _a in (RK_C, RK_A, RK_B, RK_E, RK_P):
    _a.setflags(write=False)


_INTERNAL = {"cache": False, "nogil": True, "no_cpython_wrapper": True, "no_cfunc_wrapper": True}
"""njit options of functions only compiled code calls: numba builds no Python or C entry point for them
and writes no cache file of their own (the cached engine that calls them contains their machine code).
Together about 0.6 s of the engine's one-time compile of about 6 s (measured)."""
_internal = njit(**_INTERNAL)


# --------------------------------------------------------------------------------------------- model

# error_model numpy: a singular M gives inf/NaN (then DIVERGED), not an exception
@njit(**_INTERNAL, error_model="numpy")
def _solve3(A, r, out):
    """out = A^-1 r for a 3x3 A by LU with partial pivoting (A and r are overwritten)."""
    n = 3
    for k in range(n):
        p = k
        big = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > big:
                big = abs(A[i, k])
                p = i
        if p != k:
            for j in range(n):
                tmp = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = tmp
            tmp = r[k]
            r[k] = r[p]
            r[p] = tmp
        for i in range(k + 1, n):
            f = A[i, k] / A[k, k]
            for j in range(k + 1, n):
                A[i, j] -= f * A[k, j]
            r[i] -= f * r[k]
    for i in range(n - 1, -1, -1):
        s = r[i]
        for j in range(i + 1, n):
            s -= A[i, j] * out[j]
        out[i] = s / A[i, i]


@_internal
def control(x, model, law, gains, u):
    """u = the law's torques at the (measured) state x, saturated at the model's torque limit."""
    apply_law(law, x, model, gains, u)
    limit = model[P_TORQUE_LIMIT]
    u[0] = saturate(u[0], limit)
    u[1] = saturate(u[1], limit)


@njit(cache=True, nogil=True)
def rhs(t, x, model, law, gains, u_held, pushes, out, M, b, u, tau, ddq, J):
    """out = f(t, x) = [dq, ddq]: M ddq = B u + sum of active pushes J_p^T F - (C dq + G).

    ``u_held`` None: u = the law at x (continuous control); else u = u_held (sampled control).
    ``pushes`` None or rows [start, end, point, F_x, F_z]. M, b, u, tau, ddq, J: workspace.
    (None is a type to numba, so a walk without pushes or sampling compiles without their code.)
    """
    mass_bias(x, model, M, b)
    if u_held is None:
        control(x, model, law, gains, u)
    else:
        u[0] = u_held[0]
        u[1] = u_held[1]
    input_torques(u, tau)
    for i in range(3):
        tau[i] -= b[i]
    if pushes is not None:
        add_push_torques(t, x, model, pushes, J, tau)
    _solve3(M, tau, ddq)
    for i in range(3):
        out[i] = x[3 + i]
        out[3 + i] = ddq[i]



@njit(cache=True, nogil=True)
def impact(q_minus, dq_minus, model, q_plus, dq_plus):
    """The impact map of bipedlab.three_link.impact: q+ = [q2-, q1-, q3-], A+(q+) dq+ = A-(q-) dq-."""
    Am = np.empty((3, 3))
    Ap = np.empty((3, 3))
    relabel(q_minus, q_plus)
    momentum_minus(q_minus, model, Am)
    momentum_plus(q_plus, model, Ap)
    r = np.empty(3)
    for i in range(3):
        s = 0.0
        for j in range(3):
            s += Am[i, j] * dq_minus[j]
        r[i] = s
    _solve3(Ap, r, dq_plus)


# ---------------------------------------------------------------------------------------- integrator

@_internal
def _rms(v):
    s = 0.0
    for i in range(v.shape[0]):
        s += v[i] * v[i]
    return math.sqrt(s) / v.shape[0] ** 0.5


@_internal
def _dense(t, t_old, h, y_old, Q, out):
    """RK45's dense output: y_old + h Q [x, x^2, x^3, x^4], x = (t - t_old) / h."""
    x = (t - t_old) / h
    p0 = x
    p1 = p0 * x
    p2 = p1 * x
    p3 = p2 * x
    for i in range(out.shape[0]):
        out[i] = h * (Q[i, 0] * p0 + Q[i, 1] * p1 + Q[i, 2] * p2 + Q[i, 3] * p3) + y_old[i]


@_internal
def _event_on_dense(which, t, t_old, h, y_old, Q, model, rules, tmp):
    _dense(t, t_old, h, y_old, Q, tmp)
    return event_value(which, tmp, model, rules)


@_internal
def _brentq(which, xa, xb, t_old, h, y_old, Q, model, rules, tmp):
    """scipy.optimize.brentq (scipy/optimize/Zeros/brentq.c) with xtol = rtol = 4 eps, maxiter 100."""
    xtol = 4 * EPS
    rtol = 4 * EPS
    xpre = xa
    xcur = xb
    xblk = 0.0
    fblk = 0.0
    spre = 0.0
    scur = 0.0
    fpre = _event_on_dense(which, xpre, t_old, h, y_old, Q, model, rules, tmp)
    fcur = _event_on_dense(which, xcur, t_old, h, y_old, Q, model, rules, tmp)
    if fpre * fcur > 0:
        return xcur  # no sign change (cannot happen: the caller checked the bracket)
    if fpre == 0:
        return xpre
    if fcur == 0:
        return xcur
    for _ in range(100):
        if fpre * fcur < 0:
            xblk = xpre
            fblk = fpre
            spre = xcur - xpre
            scur = spre
        if abs(fblk) < abs(fcur):
            xpre = xcur
            xcur = xblk
            xblk = xpre
            fpre = fcur
            fcur = fblk
            fblk = fpre
        delta = (xtol + rtol * abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if fcur == 0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):
                spre = scur
                scur = stry
            else:
                spre = sbis
                scur = sbis
        else:
            spre = sbis
            scur = sbis
        xpre = xcur
        fpre = fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0 else -delta
        fcur = _event_on_dense(which, xcur, t_old, h, y_old, Q, model, rules, tmp)
    return xcur


@_internal
def _grow1(a, rows):
    new = np.empty(rows)
    for i in range(a.shape[0]):  # explicit loops: slice assignment costs seconds of compile time
        new[i] = a[i]
    return new


@_internal
def _grow2(a, rows):
    new = np.empty((rows, a.shape[1]))
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            new[i, j] = a[i, j]
    return new




class SegmentEnd(NamedTuple):
    """How :func:`integrate_segment` ended."""

    num_samples: int  # samples written so far (the caller's new n)
    code: int  # SEGMENT_REACHED_END, SEGMENT_EVENT, SEGMENT_RESTART, SEGMENT_FAILED or SEGMENT_BUDGET
    which: int  # the event (an EVENT_* of three_link.rules) for SEGMENT_EVENT and SEGMENT_RESTART, else -1
    t_event: float  # that event's time; otherwise where the segment stopped [s]
    grid_index: int  # the next output-grid index
    steps_used: int  # integrator steps taken (accepted and rejected)


@njit(**_INTERNAL, inline="always")
def _store_sample(t, t_old, h, y_old, Q, u_held, T, X, U, n):
    """Output sample n: time t, the dense-output state there and, under sampled control, the held torques."""
    T[n] = t
    _dense(t, t_old, h, y_old, Q, X[n])
    if u_held is not None:
        U[n, 0] = u_held[0]
        U[n, 1] = u_held[1]


@_internal
def integrate_segment(t0, t_bound, y, model, law, gains, rules, pushes, u_held,
                      grid_t0, grid_i, grid_end, T, X, U, n, budget, first_event):
    """One ``solve_ivp(RK45, (t0, t_bound), t_eval=grid, events=...)`` call, the swing phase or one hold
    interval of it.

    ``y`` (6,) is the state at t0, overwritten with the state at the segment's end. The output grid is
    grid_t0 + k h for k = grid_i .. grid_end - 1 (h = the rules' sample period); the samples in
    (t0, t_bound] (and t0 itself when grid_i points at it) and the terminal event point are written into
    T[n:], X[n:] and, for sampled control (``u_held`` not None), the held torques into U[n:]. ``budget``
    is the number of integrator steps left in this swing phase. ``first_event`` EVENT_IMPACT seeks the
    impact event downwards, EVENT_REARM seeks the re-arming event upwards in its place (the fall events
    are always sought, downwards).

    Returns a :class:`SegmentEnd`: code SEGMENT_REACHED_END, SEGMENT_EVENT (terminal event ``which`` at
    ``t_event``), SEGMENT_RESTART (``which`` EVENT_IMPACT: a crossing that is no touchdown, or EVENT_REARM,
    at ``t_event``: ``y`` is the state there, no sample written for it), SEGMENT_FAILED or SEGMENT_BUDGET.
    """
    ny = 6
    rtol = rules[R_RTOL]
    atol = rules[R_ATOL]
    h_grid = rules[R_SAMPLE_PERIOD]
    M = np.empty((3, 3))
    b = np.empty(3)
    u = np.empty(2)
    tau = np.empty(3)
    ddq = np.empty(3)
    J = np.empty((6, 3))
    K = np.empty((7, ny))
    Q = np.empty((ny, 4))
    y_new = np.empty(ny)
    ystage = np.empty(ny)
    f = np.empty(ny)
    tmp = np.empty(ny)
    err = np.empty(ny)
    steps = 0

    rhs(t0, y, model, law, gains, u_held, pushes, f, M, b, u, tau, ddq, J)

    # select_initial_step (Hairer, Norsett & Wanner II.4), as scipy.
    interval = abs(t_bound - t0)
    for i in range(ny):
        err[i] = y[i] / (atol + abs(y[i]) * rtol)
    d0 = _rms(err)
    for i in range(ny):
        err[i] = f[i] / (atol + abs(y[i]) * rtol)
    d1 = _rms(err)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, interval)
    for i in range(ny):
        ystage[i] = y[i] + h0 * f[i]
    rhs(t0 + h0, ystage, model, law, gains, u_held, pushes, tmp, M, b, u, tau, ddq, J)
    for i in range(ny):
        err[i] = (tmp[i] - f[i]) / (atol + abs(y[i]) * rtol)
    d2 = _rms(err) / h0 if h0 > 0 else np.inf
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1 / 5)
    h_abs = min(100 * h0, h1, interval)
    if math.isnan(h_abs):  # a non-finite state or model: no step can be taken (h_abs = 0 goes on, as scipy)
        return SegmentEnd(n, SEGMENT_FAILED, -1, t0, grid_i, steps)

    g = np.empty(3)
    g_new = np.empty(3)
    events = np.empty(3, dtype=np.int64)
    events[0] = first_event
    events[1] = 1
    events[2] = 2
    for e in range(3):
        g[e] = event_value(events[e], y, model, rules)

    t = t0
    while True:
        # ---- RungeKutta._step_impl
        min_step = 10 * abs(np.nextafter(t, np.inf) - t)
        if h_abs < min_step:
            h_abs = min_step
        step_rejected = False
        while True:
            if h_abs < min_step:
                return SegmentEnd(n, SEGMENT_FAILED, -1, t, grid_i, steps)
            if steps >= budget:
                return SegmentEnd(n, SEGMENT_BUDGET, -1, t, grid_i, steps)
            steps += 1
            h = h_abs
            t_new = t + h
            if t_new - t_bound > 0:
                t_new = t_bound
            h = t_new - t
            h_abs = abs(h)
            for i in range(ny):
                K[0, i] = f[i]
            for s in range(1, 6):
                for i in range(ny):
                    acc = 0.0
                    for j in range(s):
                        acc += K[j, i] * RK_A[s, j]
                    ystage[i] = y[i] + acc * h
                rhs(t + RK_C[s] * h, ystage, model, law, gains, u_held, pushes, K[s], M, b, u, tau, ddq, J)
            for i in range(ny):
                acc = 0.0
                for j in range(6):
                    acc += K[j, i] * RK_B[j]
                y_new[i] = y[i] + h * acc
            rhs(t + h, y_new, model, law, gains, u_held, pushes, K[6], M, b, u, tau, ddq, J)
            for i in range(ny):
                acc = 0.0
                for j in range(7):
                    acc += K[j, i] * RK_E[j]
                err[i] = acc * h / (atol + max(abs(y[i]), abs(y_new[i])) * rtol)
            error_norm = _rms(err)
            if error_norm < 1:
                if error_norm == 0:
                    factor = MAX_FACTOR
                else:
                    factor = SAFETY * error_norm ** ERROR_EXPONENT
                    if not factor < MAX_FACTOR:
                        factor = MAX_FACTOR
                if step_rejected and not factor < 1:
                    factor = 1.0
                h_abs *= factor
                break
            else:
                factor = SAFETY * error_norm ** ERROR_EXPONENT
                if not factor > MIN_FACTOR:
                    factor = MIN_FACTOR
                h_abs *= factor
                step_rejected = True
        t_old = t
        t = t_new
        finished = t - t_bound >= 0
        for i in range(ny):
            for c in range(4):
                acc = 0.0
                for j in range(7):
                    acc += K[j, i] * RK_P[j, c]
                Q[i, c] = acc
        hd = t - t_old
        # ---- events (solve_ivp: sign change between step ends, direction -1, earliest root terminates)
        for e in range(3):
            g_new[e] = event_value(events[e], y_new, model, rules)
        which = -1
        t_event = 0.0
        for e in range(3):
            if events[e] == EVENT_REARM:
                crossed = g[e] <= 0 and g_new[e] >= 0
            else:
                crossed = g[e] >= 0 and g_new[e] <= 0
            if crossed:
                root = _brentq(events[e], t_old, t, t_old, hd, y, Q, model, rules, tmp)
                if which < 0 or root < t_event:
                    which = events[e]
                    t_event = root
        restart = which == EVENT_REARM
        if which == EVENT_IMPACT:
            _dense(t_event, t_old, hd, y, Q, tmp)
            restart = not is_touchdown(tmp, model, rules)
        t_end = t if which < 0 else t_event
        # ---- output grid points in (previous, t_end]
        while grid_i < grid_end:
            tg = grid_t0 + h_grid * grid_i
            if tg > t_end:
                break
            _store_sample(tg, t_old, hd, y, Q, u_held, T, X, U, n)
            n += 1
            grid_i += 1
        if restart:
            _dense(t_event, t_old, hd, y, Q, y)
            return SegmentEnd(n, SEGMENT_RESTART, which, t_event, grid_i, steps)
        if which >= 0:
            if n == 0 or T[n - 1] < t_event:
                _store_sample(t_event, t_old, hd, y, Q, u_held, T, X, U, n)
                n += 1
            _dense(t_event, t_old, hd, y, Q, y)
            return SegmentEnd(n, SEGMENT_EVENT, which, t_event, grid_i, steps)
        for i in range(ny):
            y[i] = y_new[i]
            f[i] = K[6, i]
        if finished:
            return SegmentEnd(n, SEGMENT_REACHED_END, -1, t, grid_i, steps)
        for e in range(3):
            g[e] = g_new[e]


class RunBuffers(NamedTuple):
    """What :func:`run_into` returns: its sample buffers (replaced by larger ones when they were too
    small) with the walk in their first ``num_samples`` rows, and how the walk ended.

    T (cap,) times [s], X (cap, 6) states [q, dq], U (cap, 2) torques [N m]; bounds (num_steps + 1,) the
    first sample of each step and the end, and r0s (num_steps,) each step's stance-foot x [m], both valid
    up to ``num_steps_stored`` (+ 1); status a ``STATUS_*`` code; which the event that ended a fall;
    t_event its time [s]. :meth:`EngineRun.from_buffers` takes the filled part.
    """

    T: np.ndarray
    X: np.ndarray
    U: np.ndarray
    num_samples: int
    bounds: np.ndarray
    r0s: np.ndarray
    status: int
    which: int
    t_event: float
    num_steps_stored: int


_RUN_RESULT = types.NamedTuple((
    types.float64[::1], types.float64[:, ::1], types.float64[:, ::1], types.int64, types.int64[::1],
    types.float64[::1], types.int64, types.int64, types.float64, types.int64,
), RunBuffers)


def pointer_run_signature(pushes, sampling):
    """The signature of run_into for a law called through its function pointer, with these pushes and
    sampling arguments (None or arrays): one machine code per combination serves every such law."""
    return _RUN_RESULT(
        types.float64[::1], types.float64[::1], types.float64[::1], LAW_TYPE, types.float64[::1],
        types.float64[::1], types.none if pushes is None else types.float64[:, ::1],
        types.none if sampling is None else types.float64[::1], types.int64,
        types.float64[::1], types.float64[:, ::1], types.float64[:, ::1],
    )


@njit(cache=True, nogil=True)
def run_into(q0, dq0, model, law, gains, rules, pushes, sampling, num_steps, T, X, U):
    """The hybrid walk written into reusable buffers T (cap,), X (cap, 6), U (cap, 2).

    ``model`` = BipedParams.as_array(), ``law``/``gains`` the controller's (``law`` is a registered
    law's number, see :mod:`bipedlab.controllers.registry`, or a compiled law), ``rules`` =
    HybridRules.as_array(), ``pushes`` = None or rows [start, end, point, F_x, F_z], ``sampling`` =
    None (continuous control) or SampledControl.as_array(). None is its own type to numba: each
    combination used is compiled once (on first use, then cached), and the plain walk carries no push
    or sampling code. Buffers too small are replaced by larger
    ones (returned), so a caller that keeps them (one set per thread, :mod:`bipedlab.simulation.batch`) stops
    allocating after the first runs. Returns a :class:`RunBuffers`.
    """
    grid_points = np.int64(round(rules[R_MAX_STEP_DURATION] / rules[R_SAMPLE_PERIOD])) + 1
    h_grid = rules[R_SAMPLE_PERIOD]
    step_budget = np.int64(rules[R_MAX_INTEGRATOR_STEPS])
    # np.empty only, filled below before they are read: each numpy constructor costs its own compile
    bounds = np.empty(num_steps + 1, dtype=np.int64)
    bounds[0] = 0
    r0s = np.empty(num_steps)
    y = np.empty(6)
    measured = np.empty(6)
    y_start = np.empty(6)
    u_held = np.empty(2)
    q_plus = np.empty(3)
    dq_plus = np.empty(3)
    for i in range(3):
        y[i] = q0[i]
        y[3 + i] = dq0[i]
    t0 = 0.0
    r0 = 0.0
    n = np.int64(0)  # typed, not a literal: one compiled integrate_segment for every call
    status = STATUS_COMPLETED
    which = -1
    t_event = 0.0
    k_last = 0
    sample = np.int64(0)
    for k in range(num_steps):
        if n + grid_points + 1 > T.shape[0]:
            rows = max(2 * T.shape[0], n + grid_points + 1)
            T = _grow1(T, rows)
            X = _grow2(X, rows)
            U = _grow2(U, rows)
        bounds[k] = n
        r0s[k] = r0
        t_bound = t0 + h_grid * (grid_points - 1)
        k_last = k + 1
        budget = step_budget
        grid_i = np.int64(0)
        for i in range(6):
            y_start[i] = y[i]
        code = SEGMENT_REACHED_END
        first_event = EVENT_IMPACT
        if sampling is None:
            seg_start = t0
            while True:  # restarted at each ignored or re-arming crossing
                end = integrate_segment(seg_start, t_bound, y, model, law, gains, rules, pushes, None,
                                        t0, grid_i, grid_points, T, X, U, n, budget, first_event)
                n, code, which, t_event, grid_i = end.num_samples, end.code, end.which, end.t_event, end.grid_index
                budget -= end.steps_used
                if code != SEGMENT_RESTART:
                    break
                seg_start = t_event
                first_event = EVENT_REARM if which == EVENT_IMPACT else EVENT_IMPACT
        else:
            period = sampling[0]
            j = np.int64(0)
            seg_start = t0
            while True:
                seg_end = t0 + period * (j + 1)
                if seg_end > t_bound:
                    seg_end = t_bound
                measure(y, sampling, sample, measured)
                sample += 1
                control(measured, model, law, gains, u_held)
                while True:  # the hold interval, restarted at each ignored or re-arming crossing
                    end = integrate_segment(seg_start, seg_end, y, model, law, gains, rules, pushes, u_held,
                                            t0, grid_i, grid_points, T, X, U, n, budget, first_event)
                    n, code, which, t_event = end.num_samples, end.code, end.which, end.t_event
                    grid_i = end.grid_index
                    budget -= end.steps_used
                    if code != SEGMENT_RESTART:
                        break
                    seg_start = t_event
                    first_event = EVENT_REARM if which == EVENT_IMPACT else EVENT_IMPACT
                if code != SEGMENT_REACHED_END or seg_end >= t_bound:
                    break
                seg_start = seg_end
                j += 1
        if n == bounds[k]:  # nothing integrated at all: keep the step's start as its one sample
            T[n] = t0
            for i in range(6):
                X[n, i] = y_start[i]
            n += 1
        bounds[k + 1] = n
        if code == SEGMENT_FAILED:
            status = STATUS_FAILED
            break
        if code == SEGMENT_BUDGET:
            status = STATUS_BUDGET
            break
        if code == SEGMENT_REACHED_END:
            status = STATUS_NO_IMPACT
            break
        if which != EVENT_IMPACT:
            status = STATUS_FELL_EVENT
            break
        xe = X[n - 1]
        r0 += step_length_kernel(xe[0], xe[1], model[P_L1], model[P_L2])
        impact(xe[:3], xe[3:], model, q_plus, dq_plus)
        for i in range(3):
            y[i] = q_plus[i]
            y[3 + i] = dq_plus[i]
        t0 = t_event
    if sampling is None:
        for i in range(n):
            control(X[i], model, law, gains, U[i])
    return RunBuffers(T, X, U, n, bounds, r0s, status, which, t_event, k_last)


def run_into_any(q0, dq0, model, law, gains, rules, pushes, sampling, num_steps, T, X, U) -> RunBuffers:
    """:func:`run_into` for any compiled law: a registered law by its number (inlined), any other one
    through its function pointer (that variant is compiled the first time it is needed)."""
    if pushes is not None and pushes.shape[0] == 0:
        pushes = None
    if sampling is not None and not sampling[0] > 0:
        sampling = None
    number = inlined_law_number(law)
    if number is not None:
        return run_into(q0, dq0, model, np.int64(number), gains, rules, pushes, sampling, np.int64(num_steps),
                        T, X, U)
    signature = pointer_run_signature(pushes, sampling)
    if signature.args not in run_into.signatures:
        run_into.compile(signature)
    if LAW_SIGNATURE.args not in law.signatures:
        law.compile(LAW_SIGNATURE)
    # Called through the compiled variant's own entry point: calling run_into itself would type the law
    # as its dispatcher and compile a whole engine for each law (and for each patched copy of one).
    engine = run_into.overloads[signature.args].entry_point
    return engine(q0, dq0, model, law, gains, rules, pushes, sampling, np.int64(num_steps), T, X, U)


def run(q0, dq0, model, law, gains, rules, pushes, sampling, num_steps) -> EngineRun:
    """The hybrid walk in fresh arrays (Python wrapper of :func:`run_into`), as a :class:`EngineRun`."""
    cap = (int(round(rules[R_MAX_STEP_DURATION] / rules[R_SAMPLE_PERIOD])) + 2) * min(num_steps, 4)
    buffers = run_into_any(q0, dq0, model, law, gains, rules, pushes, sampling, num_steps,
                           np.empty(cap), np.empty((cap, 6)), np.empty((cap, 2)))
    return EngineRun.from_buffers(buffers).owned()
