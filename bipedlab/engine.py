"""The compiled hybrid simulation: numba machine code for the whole multi-step walk.

What runs compiled (``njit(cache=True, nogil=True)``, so the machine code is cached on disk across
processes and the calls release the GIL for :func:`bipedlab.batch.simulate_many`):

* the swing-phase right-hand side, from the sympy model printed into :mod:`bipedlab._generated_model`
  (``M``, ``C dq + G`` and the impact momenta ``A-``, ``A+``; see :mod:`bipedlab._codegen`), with a 3x3
  LU solve with partial pivoting;
* the package's controllers (passive, :class:`~bipedlab.controllers.VirtualConstraintPD`), selected by a
  small integer *kind* and a parameter vector (``controller.parameter_vector()``);
* a Dormand-Prince 5(4) integrator that replicates ``scipy.integrate.RK45`` as driven by ``solve_ivp``:
  the same initial step (``select_initial_step``), stage arithmetic, RMS error norm with
  ``scale = atol + max(|y|, |y_new|) rtol``, safety 0.9, step factors in [0.2, 10] (no growth right after a
  rejection), minimum step ``10 ulp(t)``, clipping to the end of the interval, the same quartic dense
  output (RK45's ``P`` matrix) for the 1 ms output grid, and event location as ``solve_ivp`` does it:
  a sign change of an event function between step ends (with its direction), then Brent's method
  (``brentq``, xtol = rtol = 4 eps) on the dense output of that step, the earliest root terminating;
* the impact map (leg relabelling and ``dq+ = (A+)^-1 A- dq-``) and the step loop.

So the compiled path and ``engine="scipy"`` take the same steps and agree to round-off (the tests check
impact times to 1e-6 s and states to 1e-5 over ten steps, and identical stop reasons).

Status codes returned by :func:`run`: 0 completed, 1 an event other than the impact fired (1 = hip down,
2 = torso down, see ``which``), 2 no impact within the step's 2 s, 3 the integrator failed (step too small).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._generated_model import mass_bias, momentum_minus, momentum_plus

# Must equal the constants of bipedlab.simulate (checked in tests/test_engine.py).
SAMPLE_PERIOD = 1e-3
GRID_POINTS = 2001  # t0 + k h for k = 0 .. 2000: 2 s
RTOL, ATOL = 1e-5, 1e-6
CLEARANCE_COS, CLEARANCE_CONST = 0.01, 1e-4
FALL_HIP_HEIGHT = 0.0
TORSO_FALL_ANGLE = math.pi / 2

KIND_PASSIVE = 0
KIND_VIRTUAL_CONSTRAINT_PD = 1

STATUS_COMPLETED, STATUS_FELL_EVENT, STATUS_NO_IMPACT, STATUS_FAILED = 0, 1, 2, 3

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


# --------------------------------------------------------------------------------------------- model

@njit(cache=True, nogil=True)
def _clip(v, limit):
    # Python's min(max(v, -limit), limit), also for NaN.
    if -limit > v:
        v = -limit
    if limit < v:
        v = limit
    return v


@njit(cache=True, nogil=True)
def torque(x, kind, cpar, limit, u):
    """u = the controller's torques at state x, clipped by the controller's and the model's limit."""
    if kind == KIND_VIRTUAL_CONSTRAINT_PD:
        # cpar = [kp1, kp2, kd1, kd2, alpha, torque_limit]
        u1 = cpar[0] * (x[2] - cpar[4]) + cpar[2] * x[5]
        u2 = cpar[1] * (-x[1] - x[0]) + cpar[3] * (-x[4] - x[3])
        u[0] = _clip(_clip(u1, cpar[5]), limit)
        u[1] = _clip(_clip(u2, cpar[5]), limit)
    else:
        u[0] = 0.0
        u[1] = 0.0


@njit(cache=True, nogil=True)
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


@njit(cache=True, nogil=True)
def rhs(x, par, kind, cpar, limit, out, M, b, u, tau, ddq):
    """out = f(x) = [dq, ddq] of the swing phase: M ddq = B u - (C dq + G). M, b, u, tau, ddq: workspace."""
    mass_bias(x, par, M, b)
    torque(x, kind, cpar, limit, u)
    tau[0] = -b[0] + u[0]
    tau[1] = -b[1] + u[1]
    tau[2] = -b[2] + (-u[0] - u[1])
    _solve3(M, tau, ddq)
    for i in range(3):
        out[i] = x[3 + i]
        out[3 + i] = ddq[i]


@njit(cache=True, nogil=True)
def event_value(which, y, par):
    """0: impact z_swf + 0.01 cos q1 + 1e-4; 1: hip height; 2: torso margin pi/2 - |q3| (all fire decreasing)."""
    l1 = par[3]
    l2 = par[4]
    if which == 0:
        return l1 * math.cos(y[0]) - l2 * math.cos(y[1]) + CLEARANCE_COS * math.cos(y[0]) + CLEARANCE_CONST
    if which == 1:
        return l1 * math.cos(y[0]) - FALL_HIP_HEIGHT
    return TORSO_FALL_ANGLE - abs(y[2])


@njit(cache=True, nogil=True)
def impact(q_minus, dq_minus, par, q_plus, dq_plus):
    """The impact map of bipedlab.impact: q+ = [q2-, q1-, q3-], A+(q+) dq+ = A-(q-) dq-."""
    Am = np.empty((3, 3))
    Ap = np.empty((3, 3))
    q_plus[0] = q_minus[1]
    q_plus[1] = q_minus[0]
    q_plus[2] = q_minus[2]
    momentum_minus(q_minus, par, Am)
    momentum_plus(q_plus, par, Ap)
    r = np.empty(3)
    for i in range(3):
        s = 0.0
        for j in range(3):
            s += Am[i, j] * dq_minus[j]
        r[i] = s
    _solve3(Ap, r, dq_plus)


# ---------------------------------------------------------------------------------------- integrator

@njit(cache=True, nogil=True)
def _rms(v):
    s = 0.0
    for i in range(v.shape[0]):
        s += v[i] * v[i]
    return math.sqrt(s) / v.shape[0] ** 0.5


@njit(cache=True, nogil=True)
def _dense(t, t_old, h, y_old, Q, out):
    """RK45's dense output: y_old + h Q [x, x^2, x^3, x^4], x = (t - t_old) / h."""
    x = (t - t_old) / h
    p0 = x
    p1 = p0 * x
    p2 = p1 * x
    p3 = p2 * x
    for i in range(out.shape[0]):
        out[i] = h * (Q[i, 0] * p0 + Q[i, 1] * p1 + Q[i, 2] * p2 + Q[i, 3] * p3) + y_old[i]


@njit(cache=True, nogil=True)
def _event_on_dense(which, t, t_old, h, y_old, Q, par, tmp):
    _dense(t, t_old, h, y_old, Q, tmp)
    return event_value(which, tmp, par)


@njit(cache=True, nogil=True)
def _brentq(which, xa, xb, t_old, h, y_old, Q, par, tmp):
    """scipy.optimize.brentq (scipy/optimize/Zeros/brentq.c) with xtol = rtol = 4 eps, maxiter 100."""
    xtol = 4 * EPS
    rtol = 4 * EPS
    xpre = xa
    xcur = xb
    xblk = 0.0
    fblk = 0.0
    spre = 0.0
    scur = 0.0
    fpre = _event_on_dense(which, xpre, t_old, h, y_old, Q, par, tmp)
    fcur = _event_on_dense(which, xcur, t_old, h, y_old, Q, par, tmp)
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
        fcur = _event_on_dense(which, xcur, t_old, h, y_old, Q, par, tmp)
    return xcur


@njit(cache=True, nogil=True)
def _grow1(a, rows):
    new = np.empty(rows)
    for i in range(a.shape[0]):  # explicit loops: slice assignment costs seconds of compile time
        new[i] = a[i]
    return new


@njit(cache=True, nogil=True)
def _grow2(a, rows):
    new = np.empty((rows, a.shape[1]))
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            new[i, j] = a[i, j]
    return new


@njit(cache=True, nogil=True)
def integrate_step(t0, y0, par, kind, cpar, limit, T, X, n):
    """One swing phase as ``solve_ivp(RK45, (t0, t0 + 2 s), t_eval=1 ms grid, events=...)``.

    Writes the grid samples (and the terminal event point, when it is not a grid point) into T[n:], X[n:]
    (the caller guarantees GRID_POINTS + 1 free rows). Returns (n_new, status, which, t_event) with status
    0 = reached the end of the interval, 1 = terminal event ``which`` at ``t_event``, -1 = failed.
    """
    ny = 6
    M = np.empty((3, 3))
    b = np.empty(3)
    u = np.empty(2)
    tau = np.empty(3)
    ddq = np.empty(3)
    K = np.empty((7, ny))
    Q = np.empty((ny, 4))
    y = np.empty(ny)
    for i in range(ny):
        y[i] = y0[i]
    y_new = np.empty(ny)
    ystage = np.empty(ny)
    f = np.empty(ny)
    tmp = np.empty(ny)
    err = np.empty(ny)
    t_bound = t0 + SAMPLE_PERIOD * (GRID_POINTS - 1)

    rhs(y, par, kind, cpar, limit, f, M, b, u, tau, ddq)

    # select_initial_step (Hairer, Norsett & Wanner II.4), as scipy.
    interval = abs(t_bound - t0)
    for i in range(ny):
        err[i] = y[i] / (ATOL + abs(y[i]) * RTOL)
    d0 = _rms(err)
    for i in range(ny):
        err[i] = f[i] / (ATOL + abs(y[i]) * RTOL)
    d1 = _rms(err)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, interval)
    for i in range(ny):
        ystage[i] = y[i] + h0 * f[i]
    rhs(ystage, par, kind, cpar, limit, tmp, M, b, u, tau, ddq)
    for i in range(ny):
        err[i] = (tmp[i] - f[i]) / (ATOL + abs(y[i]) * RTOL)
    d2 = _rms(err) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1 / 5)
    h_abs = min(100 * h0, h1, interval)

    g = np.empty(3)
    g_new = np.empty(3)
    for e in range(3):
        g[e] = event_value(e, y, par)

    t = t0
    grid_i = 0
    while True:
        # ---- RungeKutta._step_impl
        min_step = 10 * abs(np.nextafter(t, np.inf) - t)
        if h_abs < min_step:
            h_abs = min_step
        step_rejected = False
        while True:
            if h_abs < min_step:
                return n, -1, -1, t
            h = h_abs
            t_new = t + h
            if t_new - t_bound > 0:
                t_new = t_bound
            h = t_new - t
            h_abs = abs(h)
            # rk_step
            for i in range(ny):
                K[0, i] = f[i]
            for s in range(1, 6):
                for i in range(ny):
                    acc = 0.0
                    for j in range(s):
                        acc += K[j, i] * RK_A[s, j]
                    ystage[i] = y[i] + acc * h
                rhs(ystage, par, kind, cpar, limit, K[s], M, b, u, tau, ddq)
            for i in range(ny):
                acc = 0.0
                for j in range(6):
                    acc += K[j, i] * RK_B[j]
                y_new[i] = y[i] + h * acc
            rhs(y_new, par, kind, cpar, limit, K[6], M, b, u, tau, ddq)
            # error norm
            for i in range(ny):
                acc = 0.0
                for j in range(7):
                    acc += K[j, i] * RK_E[j]
                err[i] = acc * h / (ATOL + max(abs(y[i]), abs(y_new[i])) * RTOL)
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
        # dense output Q = K^T P over the accepted step (y_old = y)
        for i in range(ny):
            for c in range(4):
                acc = 0.0
                for j in range(7):
                    acc += K[j, i] * RK_P[j, c]
                Q[i, c] = acc
        hd = t - t_old
        # ---- events (solve_ivp: sign change between step ends, direction -1, earliest root terminates)
        for e in range(3):
            g_new[e] = event_value(e, y_new, par)
        which = -1
        t_event = 0.0
        for e in range(3):
            if g[e] >= 0 and g_new[e] <= 0:
                root = _brentq(e, t_old, t, t_old, hd, y, Q, par, tmp)
                if which < 0 or root < t_event:
                    which = e
                    t_event = root
        t_end = t if which < 0 else t_event
        # ---- output grid points in (previous, t_end]
        while grid_i < GRID_POINTS:
            tg = t0 + SAMPLE_PERIOD * grid_i
            if tg > t_end:
                break
            T[n] = tg
            _dense(tg, t_old, hd, y, Q, X[n])
            n += 1
            grid_i += 1
        if which >= 0:
            if n == 0 or T[n - 1] < t_event:
                T[n] = t_event
                _dense(t_event, t_old, hd, y, Q, X[n])
                n += 1
            return n, 1, which, t_event
        if finished:
            return n, 0, -1, t
        for i in range(ny):
            y[i] = y_new[i]
            f[i] = K[6, i]
        for e in range(3):
            g[e] = g_new[e]


@njit(cache=True, nogil=True)
def run_into(q0, dq0, par, kind, cpar, limit, num_steps, T, X, U):
    """The hybrid walk written into reusable buffers T (cap,), X (cap, 6), U (cap, 2).

    Buffers too small are replaced by larger ones (returned), so a caller that keeps them (one set per
    thread, see :mod:`bipedlab.batch`) stops allocating after the first runs: fresh large arrays cost page
    faults, which serialise threads. Returns (T, X, U, n, bounds, r0s, status, which, t_event, k_last)
    with the samples in the first n rows and bounds / r0s valid up to k_last (+ 1); see :func:`run`.
    """
    bounds = np.zeros(num_steps + 1, dtype=np.int64)
    r0s = np.zeros(num_steps)
    y = np.empty(6)
    q_plus = np.empty(3)
    dq_plus = np.empty(3)
    for i in range(3):
        y[i] = q0[i]
        y[3 + i] = dq0[i]
    t0 = 0.0
    r0 = 0.0
    n = 0
    status = STATUS_COMPLETED
    which = -1
    t_event = 0.0
    k_last = 0
    for k in range(num_steps):
        if n + GRID_POINTS + 1 > T.shape[0] or n + GRID_POINTS + 1 > X.shape[0]:
            rows = max(2 * T.shape[0], n + GRID_POINTS + 1)
            T = _grow1(T, rows)
            X = _grow2(X, rows)
        bounds[k] = n
        r0s[k] = r0
        n, st, which, t_event = integrate_step(t0, y, par, kind, cpar, limit, T, X, np.int64(n))
        bounds[k + 1] = n
        k_last = k + 1
        if st == -1:
            status = STATUS_FAILED
            break
        if st == 0:
            status = STATUS_NO_IMPACT
            break
        if which != 0:
            status = STATUS_FELL_EVENT
            break
        xe = X[n - 1]
        r0 += par[3] * math.sin(xe[0]) - par[4] * math.sin(xe[1])
        impact(xe[:3], xe[3:], par, q_plus, dq_plus)
        for i in range(3):
            y[i] = q_plus[i]
            y[3 + i] = dq_plus[i]
        t0 = t_event
    if U.shape[0] < n:
        U = np.empty((T.shape[0], 2))
    for i in range(n):
        torque(X[i], kind, cpar, limit, U[i])
    return T, X, U, n, bounds, r0s, status, which, t_event, k_last


def run(q0, dq0, par, kind, cpar, limit, num_steps):
    """The hybrid walk: up to ``num_steps`` swing phases joined by impacts (Python wrapper of run_into).

    Arguments must have the canonical types (float64 arrays, int64 kind and num_steps, float limit) so
    that one compiled signature serves every call; see ``bipedlab._engine_hook.run_compiled``.

    Returns (T, X, U, bounds, r0s, status, which, t_event, k_last):
    T (n,), X (n, 6) = [q, dq], U (n, 2) over all samples; bounds (k + 1,) sample index where each step
    starts (and the end); r0s (k,) global stance-foot x of each step; status (module docstring); which
    the event of a fall; t_event its time; k_last the number of steps stored.
    """
    cap = (GRID_POINTS + 1) * min(num_steps, 4)
    T, X, U, n, bounds, r0s, status, which, t_event, k_last = run_into(
        q0, dq0, par, kind, cpar, limit, num_steps, np.empty(cap), np.empty((cap, 6)), np.empty((cap, 2)))
    return (T[:n].copy(), X[:n].copy(), U[:n].copy(), bounds[: k_last + 1], r0s[:k_last],
            int(status), int(which), float(t_event), int(k_last))


@njit(cache=True, nogil=True)
def summarize(T, X, U, bounds, r0s, l1):
    """The sums behind bipedlab.analysis.analyse, without building a Solution (metrics-only batches).

    Returns (step_means, v_min, v_max, hip_x_start, hip_x_end, sum_u_squared): per-step means of the hip
    velocity l1 cos(q1) dq1 over the samples, its extremes over all samples, the global hip x at the first
    and the last sample, and sum over samples of u1^2 + u2^2.
    """
    k = bounds.shape[0] - 1
    step_means = np.empty(k)
    v_min = np.inf
    v_max = -np.inf
    usq = 0.0
    for s in range(k):
        acc = 0.0
        for i in range(bounds[s], bounds[s + 1]):
            v = l1 * math.cos(X[i, 0]) * X[i, 3]
            acc += v
            if v < v_min:
                v_min = v
            if v > v_max:
                v_max = v
            usq += U[i, 0] ** 2 + U[i, 1] ** 2
        step_means[s] = acc / (bounds[s + 1] - bounds[s])
    n = T.shape[0]
    hip_start = r0s[0] + l1 * math.sin(X[0, 0])
    hip_end = r0s[k - 1] + l1 * math.sin(X[n - 1, 0])
    return step_means, v_min, v_max, hip_start, hip_end, usq
