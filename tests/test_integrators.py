"""Tests of bipedlab.course.integrators: expected values come from closed forms, never from the code under test."""
from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from bipedlab.course.integrators import (  # noqa: E402
    METHODS,
    Oscillator,
    amplification_matrix,
    convergence_order,
    explicit_euler,
    integrate,
    rk4,
    semi_implicit_euler,
    semi_implicit_spectral_radius,
    spectral_radius,
    stability_function,
    stability_limit,
    stiff_oscillator,
    work_precision,
)

OMEGA = math.sqrt(5.0)
COURSE = Oscillator()  # m = 1, d = 0, k = 5, y0 = -5, u0 = 0


def global_error(method, osc, dt, t_end=5.0):
    res = integrate(method, osc.rhs, osc.x0, dt, t_end)
    return float(np.max(np.linalg.norm(res.x - osc.exact(res.t), axis=1)))


# ---------------------------------------------------------------------------------------------------- steppers
def test_single_steps_match_hand_computation():
    # One step on ẋ = A x from x = [y, u] = [1, 2], dt = 0.1, m = 1, k = 5, d = 0, computed by hand.
    x = np.array([1.0, 2.0])
    f = COURSE.rhs
    np.testing.assert_allclose(explicit_euler(f, 0.0, x, 0.1), [1.0 + 0.1 * 2.0, 2.0 - 0.1 * 5.0])
    u_new = 2.0 - 0.1 * 5.0
    np.testing.assert_allclose(semi_implicit_euler(f, 0.0, x, 0.1), [1.0 + 0.1 * u_new, u_new])
    # RK4 on the scalar ẋ = λx is x R(λ dt) with R the degree-4 Taylor polynomial of exp.
    lam, dt = -0.7, 0.3
    z = lam * dt
    expected = 1.0 + z + z**2 / 2 + z**3 / 6 + z**4 / 24
    np.testing.assert_allclose(rk4(lambda t, x: lam * x, 0.0, np.array([1.0]), dt), [expected], rtol=1e-15)


def test_rk4_uses_time_argument():
    # ẋ = 3 t² integrates exactly by RK4 (Simpson's rule is exact for cubics): x(2) = 8.
    res = integrate("rk4", lambda t, x: np.array([3.0 * t * t]), [0.0], 0.5, 2.0)
    assert res.x[-1, 0] == pytest.approx(8.0, rel=1e-13)


@pytest.mark.parametrize(
    "method, Ns, order",
    [
        ("explicit_euler", (200, 400, 800, 1600), 1.0),
        ("semi_implicit_euler", (200, 400, 800, 1600), 1.0),
        ("rk4", (25, 50, 100, 200), 4.0),
    ],
)
def test_measured_convergence_order(method, Ns, order):
    dts = [5.0 / n for n in Ns]
    errors = [global_error(method, COURSE, dt) for dt in dts]
    assert convergence_order(dts, errors) == pytest.approx(order, abs=0.15)


def test_convergence_order_on_damped_problem():
    osc = Oscillator(d=0.8, y0=1.0, u0=2.0)
    dts = [0.02, 0.01, 0.005]
    assert convergence_order(dts, [global_error("rk4", osc, dt) for dt in dts]) == pytest.approx(4.0, abs=0.15)
    assert convergence_order(dts, [global_error("semi_implicit_euler", osc, dt) for dt in dts]) == pytest.approx(
        1.0, abs=0.15
    )


def test_convergence_order_helper():
    dts = np.array([0.1, 0.05, 0.025])
    assert convergence_order(dts, 3.0 * dts**2) == pytest.approx(2.0, abs=1e-12)
    with pytest.raises(ValueError):
        convergence_order([0.1], [1.0])


# ---------------------------------------------------------------------------------------------------- driver
def test_driver_grid_and_unpacking():
    t, x = integrate("explicit_euler", COURSE.rhs, COURSE.x0, 0.1, 5.0)
    assert t.shape == (51,) and x.shape == (51, 2)
    np.testing.assert_allclose(t, np.linspace(0.0, 5.0, 51), atol=1e-12)
    # A t_end that is not a multiple of dt: the last step is shortened to land on it.
    res = integrate("rk4", COURSE.rhs, COURSE.x0, 0.3, 1.0)
    assert res.t[-1] == 1.0 and res.t.size == 5
    assert res.nfev == 4 * 4


def test_driver_accepts_a_stepper_function():
    a = integrate("rk4", COURSE.rhs, COURSE.x0, 0.05, 1.0).x
    b = integrate(rk4, COURSE.rhs, COURSE.x0, 0.05, 1.0).x
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("dt, error", [(0.0, ValueError), (-0.1, ValueError), (math.nan, ValueError),
                                       (math.inf, ValueError), ("abc", TypeError), (None, TypeError)])
def test_driver_rejects_bad_dt(dt, error):
    with pytest.raises(error, match=r"dt must be a real number in \(0, inf\)"):
        integrate("rk4", COURSE.rhs, COURSE.x0, dt, 5.0)


@pytest.mark.parametrize("x0", [[math.nan, 0.0], [0.0, math.inf]])
def test_driver_rejects_non_finite_x0(x0):
    with pytest.raises(ValueError, match="x0"):
        integrate("rk4", COURSE.rhs, x0, 0.1, 5.0)


def test_driver_rejects_bad_method_and_time_span():
    with pytest.raises(ValueError, match="method .* must be one of .*'rk4'"):
        integrate("rk5", COURSE.rhs, COURSE.x0, 0.1, 5.0)
    with pytest.raises(TypeError, match="method"):
        integrate(4, COURSE.rhs, COURSE.x0, 0.1, 5.0)
    with pytest.raises(ValueError, match="t_end"):
        integrate("rk4", COURSE.rhs, COURSE.x0, 0.1, 0.0)
    with pytest.raises(ValueError, match="t_end"):
        integrate("rk4", COURSE.rhs, COURSE.x0, 0.1, -1.0)


def test_driver_rejects_bad_rhs():
    with pytest.raises(ValueError, match="shape"):
        integrate("explicit_euler", lambda t, x: np.zeros(3), [1.0, 2.0], 0.1, 1.0)
    with pytest.raises(ValueError, match="non-finite"):
        integrate("rk4", lambda t, x: np.array([math.nan, 0.0]), [1.0, 2.0], 0.1, 1.0)
    # Overflow of a diverging run is reported, not returned as inf/NaN (after the stability warning)
    with pytest.raises(ValueError, match="non-finite"), pytest.warns(RuntimeWarning, match="stability limit"):
        integrate("explicit_euler", lambda t, x: 1e200 * x, [1.0], 1.0, 5.0)
    # Semi-implicit Euler needs f(t, [y, u])[:n] == u.
    with pytest.raises(ValueError, match="second-order form"):
        integrate("semi_implicit_euler", lambda t, x: -x, [1.0, 2.0], 0.1, 1.0)


# ---------------------------------------------------------------------------------------------------- long runs
def test_explicit_euler_energy_grows_geometrically():
    # G = I + dt A is √(1 + ω²dt²) times a rotation in the energy-scaled coordinates: E_n = E_0 (1 + ω² dt²)^n.
    dt = 0.05
    n_steps = round(100 * COURSE.period / dt)  # 100 periods, a whole number of steps
    res = integrate("explicit_euler", COURSE.rhs, COURSE.x0, dt, n_steps * dt)
    expected = COURSE.energy(COURSE.x0) * (1.0 + 5.0 * dt * dt) ** np.arange(n_steps + 1)
    np.testing.assert_allclose(COURSE.energy(res.x), expected, rtol=1e-9)
    assert COURSE.energy(res.x[-1]) > 1e30 * COURSE.energy(COURSE.x0)


@pytest.mark.slow
def test_semi_implicit_euler_energy_bounded_over_1000_periods():
    dt = 0.05
    n_steps = round(1000 * COURSE.period / dt)  # a whole number of equal steps (no shortened last step)
    res = integrate("semi_implicit_euler", COURSE.rhs, COURSE.x0, dt, n_steps * dt)
    mod = COURSE.modified_energy(res.x, dt)
    np.testing.assert_allclose(mod, mod[0], rtol=1e-10)
    # E / E_mod lies between 1/(1 + ω dt/2) and 1/(1 − ω dt/2): the eigenvalues of the two quadratic forms.
    ratio = COURSE.energy(res.x) / mod[0]
    half = OMEGA * dt / 2
    assert ratio.min() >= 1 / (1 + half) - 1e-9
    assert ratio.max() <= 1 / (1 - half) + 1e-9
    assert ratio.min() < 1 / (1 + half) + 1e-3 and ratio.max() > 1 / (1 - half) - 1e-3  # the bounds are reached


# ---------------------------------------------------------------------------------------------------- exact solution
@pytest.mark.parametrize(
    "osc",
    [
        Oscillator(),
        Oscillator(m=2.0, d=1.0, k=3.0, y0=1.0, u0=-2.0),  # underdamped
        Oscillator(m=1.0, d=4.0, k=4.0, y0=1.0, u0=3.0),  # critically damped (d² = 4km exactly)
        Oscillator(m=0.5, d=6.0, k=2.0, y0=-1.0, u0=0.5),  # overdamped
    ],
    ids=["course", "under", "critical", "over"],
)
def test_exact_solution_satisfies_ode(osc):
    h = 1e-4
    t = np.linspace(0.1, 3.0, 40)
    y = lambda s: osc.exact(s)[..., 0]  # noqa: E731
    dy_fd = (y(t + h) - y(t - h)) / (2 * h)
    ddy_fd = (y(t + h) - 2 * y(t) + y(t - h)) / h**2
    x = osc.exact(t)
    scale = osc.k * np.max(np.abs(x[:, 0])) + 1.0
    np.testing.assert_allclose(dy_fd, x[:, 1], atol=1e-6 * scale)
    residual = osc.m * ddy_fd + osc.d * x[:, 1] + osc.k * x[:, 0]
    assert np.max(np.abs(residual)) < 1e-4 * scale
    np.testing.assert_allclose(osc.exact(0.0), [osc.y0, osc.u0], atol=1e-15)


def test_exact_solution_regimes_and_continuity():
    assert Oscillator(d=1.0).regime == "underdamped"
    assert Oscillator(m=1.0, d=4.0, k=4.0).regime == "critical"
    assert Oscillator(d=10.0).regime == "overdamped"
    t = np.linspace(0.0, 4.0, 9)
    crit = Oscillator(m=1.0, d=4.0, k=4.0, y0=1.0, u0=3.0)
    # Closed form of the critical case: y = (y0 + (u0 + 2 y0) t) e^{-2t}.
    np.testing.assert_allclose(crit.exact(t)[:, 0], (1.0 + 5.0 * t) * np.exp(-2 * t), rtol=1e-13)
    for d in (4.0 * (1 - 1e-9), 4.0 * (1 + 1e-9)):
        near = Oscillator(m=1.0, d=d, k=4.0, y0=1.0, u0=3.0)
        np.testing.assert_allclose(near.exact(t), crit.exact(t), atol=1e-7)
    # Course problem: y = -5 cos(√5 t).
    np.testing.assert_allclose(COURSE.exact(t)[:, 0], -5.0 * np.cos(OMEGA * t), atol=1e-13)
    np.testing.assert_allclose(sorted(COURSE.eigenvalues.imag), [-OMEGA, OMEGA], rtol=1e-15)


@pytest.mark.parametrize("kwargs", [dict(m=0.0), dict(m=-1.0), dict(k=0.0), dict(d=-0.1), dict(y0=math.nan)])
def test_oscillator_validates(kwargs):
    with pytest.raises(ValueError):
        Oscillator(**kwargs)


# ---------------------------------------------------------------------------------------------------- stability
def test_stability_limits_match_closed_forms():
    assert stability_limit("semi_implicit_euler", COURSE) == pytest.approx(2 / OMEGA, abs=1e-6)
    assert stability_limit("rk4", COURSE) == pytest.approx(2 * math.sqrt(2) / OMEGA, abs=1e-6)
    assert stability_limit("explicit_euler", COURSE) == 0.0
    # The same from the eigenvalue i√5 alone.
    assert stability_limit("rk4", 1j * OMEGA) == pytest.approx(2 * math.sqrt(2) / OMEGA, abs=1e-6)
    assert stability_limit("semi_implicit_euler", 1j * OMEGA) == pytest.approx(2 / OMEGA, abs=1e-6)


def test_stability_limit_damped_and_real_eigenvalues():
    # Explicit Euler on ẋ = λx, λ < 0 real: |1 + λ dt| <= 1  <=>  dt <= 2/|λ|.
    assert stability_limit("explicit_euler", -4.0) == pytest.approx(0.5, abs=1e-6)
    # Complex λ = a + ib, a < 0: |1 + λdt|² <= 1  <=>  dt <= -2a/|λ|².
    lam = -0.5 + 2.0j
    assert stability_limit("explicit_euler", lam) == pytest.approx(1.0 / abs(lam) ** 2, abs=1e-6)
    # Stiff oscillator (roots −1, −1000): explicit Euler 2/1000, RK4 2.785293563.../1000 (real-axis RK4 bound).
    stiff = stiff_oscillator(1000.0)
    assert stability_limit("explicit_euler", stiff) == pytest.approx(2e-3, abs=1e-9)
    assert stability_limit("rk4", stiff) == pytest.approx(2.785293563405e-3, abs=1e-9)
    # A growing mode: no dt is stable.
    assert stability_limit("rk4", 1.0) == 0.0


def test_stability_limit_inf_when_no_instability():
    # λ = 0 (free particle): ρ = 1 for every dt, so no limit is found.
    assert stability_limit("rk4", 0.0) == math.inf
    assert stability_limit("explicit_euler", 0.0) == math.inf
    # With a small scan range, the course problem's RK4 limit lies beyond max_dt.
    assert stability_limit("rk4", COURSE, max_dt=1.0) == math.inf


def test_amplification_matrices_closed_forms():
    dt, osc = 0.3, Oscillator(m=2.0, d=0.5, k=3.0)
    k, d, m = osc.k, osc.d, osc.m
    G_semi = np.array([[1 - dt * dt * k / m, dt * (1 - dt * d / m)], [-dt * k / m, 1 - dt * d / m]])
    np.testing.assert_allclose(amplification_matrix("semi_implicit_euler", osc.A, dt), G_semi, rtol=1e-14)
    np.testing.assert_allclose(amplification_matrix("explicit_euler", osc.A, dt), np.eye(2) + dt * osc.A)
    z = dt * osc.A
    G_rk4 = np.eye(2) + z + z @ z / 2 + z @ z @ z / 6 + z @ z @ z @ z / 24
    np.testing.assert_allclose(amplification_matrix("rk4", osc.A, dt), G_rk4, rtol=1e-14)
    with pytest.raises(ValueError, match="second-order form"):
        amplification_matrix("semi_implicit_euler", np.array([[-1.0, 0.0], [0.0, -2.0]]), 0.1)


@settings(max_examples=60, deadline=None)
@given(
    m=st.floats(0.1, 10.0),
    k=st.floats(0.1, 10.0),
    dt=st.floats(1e-3, 3.0),
)
def test_spectral_radius_closed_forms(m, k, dt):
    osc = Oscillator(m=m, k=k)
    w2 = k / m
    rho_ee = spectral_radius(amplification_matrix("explicit_euler", osc.A, dt))
    assert rho_ee == pytest.approx(math.sqrt(1 + w2 * dt * dt), rel=1e-12)
    # RK4: |R(i ω dt)| with R the degree-4 Taylor polynomial of exp.
    y = math.sqrt(w2) * dt
    r = abs(complex(1 - y**2 / 2 + y**4 / 24, y - y**3 / 6))
    assert spectral_radius(amplification_matrix("rk4", osc.A, dt)) == pytest.approx(r, rel=1e-10)
    # Semi-implicit Euler: det G = 1, so ρ = 1 while ω dt < 2 and ρ = |tr|/2 + √(tr²/4 − 1) beyond, tr = 2 − ω²dt².
    tr = 2 - w2 * dt * dt
    expected = 1.0 if abs(tr) <= 2 else abs(tr) / 2 + math.sqrt(tr * tr / 4 - 1)
    assert spectral_radius(amplification_matrix("semi_implicit_euler", osc.A, dt)) == pytest.approx(
        expected, rel=1e-7, abs=1e-7
    )


def test_stability_functions():
    z = np.array([0.0, -1.0, 1j, -2.0 + 0.5j])
    np.testing.assert_allclose(stability_function("explicit_euler", z), 1 + z)
    np.testing.assert_allclose(stability_function("rk4", z), 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)
    # RK4 meets the imaginary axis at |z| = 2√2 exactly: |R(2√2 i)| = 1.
    assert abs(stability_function("rk4", 2j * math.sqrt(2))) == pytest.approx(1.0, abs=1e-14)
    with pytest.raises(ValueError):
        stability_function("semi_implicit_euler", z)
    # Semi-implicit Euler's region on the imaginary axis: stable for |Im z| <= 2, unstable beyond.
    rho = semi_implicit_spectral_radius(np.array([0.5j, 1.9j, 2.1j, 3.0j]))
    np.testing.assert_allclose(rho[:2], 1.0, atol=1e-12)
    assert np.all(rho[2:] > 1.0)


@settings(max_examples=25, deadline=None)
@given(dt=st.floats(0.005, 0.4))
def test_rk4_error_decreases_with_dt(dt):
    t_end = 2.0
    e_big = global_error("rk4", COURSE, dt, t_end)
    e_small = global_error("rk4", COURSE, dt / 2, t_end)
    assert e_small < e_big
    # ... and by roughly 2⁴ (between 2³ and 2⁵) while dt is in the asymptotic range.
    if dt < 0.1:
        assert 8.0 < e_big / e_small < 32.0


# ---------------------------------------------------------------------------------------------------- work-precision
def test_work_precision_counts_evaluations():
    osc = COURSE
    err = lambda t, x: float(np.linalg.norm(x[-1] - osc.exact(t[-1])))  # noqa: E731
    pts = work_precision(
        osc.rhs, osc.x0, 2.0, err, methods=("explicit_euler", "rk4", "RK45", "Radau"), dts=(0.1, 0.01), rtols=(1e-6,)
    )
    by = {(p.method, p.setting): p for p in pts}
    assert by[("explicit_euler", 0.1)].nfev == 20
    assert by[("rk4", 0.01)].nfev == 800
    assert by[("rk4", 0.01)].error < 1e-6 < by[("explicit_euler", 0.01)].error
    assert by[("RK45", 1e-6)].nfev > 0 and by[("Radau", 1e-6)].nfev > 0


def test_stiff_problem_explicit_vs_implicit():
    from scipy.integrate import solve_ivp

    stiff = stiff_oscillator(1000.0)
    assert sorted(stiff.eigenvalues.real) == pytest.approx([-1000.0, -1.0])
    # RK4 just above its limit 2.785e-3 blows up; Radau needs far fewer evaluations than the explicit RK45.
    with pytest.raises(ValueError):
        integrate("rk4", stiff.rhs, stiff.x0, 3e-3, 10.0)
    radau = solve_ivp(stiff.rhs, (0, 10), stiff.x0, method="Radau", rtol=1e-6, atol=1e-9)
    rk45 = solve_ivp(stiff.rhs, (0, 10), stiff.x0, method="RK45", rtol=1e-6, atol=1e-9)
    assert radau.nfev * 5 < rk45.nfev


# ---------------------------------------------------------------------------------------------------- widgets
def test_plot_methods_and_explorer():
    from bipedlab.widgets.integrators import integrator_explorer, plot_methods

    summary = plot_methods(0.5, 0.0)
    fig = summary.pop("figure")
    assert set(summary) == set(METHODS)
    assert summary["explicit_euler"]["spectral_radius"] == pytest.approx(math.sqrt(1 + 5 * 0.25), rel=1e-12)
    assert summary["semi_implicit_euler"]["spectral_radius"] == pytest.approx(1.0, abs=1e-12)
    plt.close(fig)

    w = integrator_explorer()
    w.children[0].value = 0.2  # dt
    assert w.result["explicit_euler"]["spectral_radius"] == pytest.approx(math.sqrt(1 + 5 * 0.04), rel=1e-12)
    w.children[1].value = 1.0  # damping: explicit Euler now stable for dt <= d/k = 0.2 (dt <= -2 Re λ/|λ|²)
    assert w.result["explicit_euler"]["spectral_radius"] <= 1.0 + 1e-12
    w.children[0].value = 0.3
    assert w.result["explicit_euler"]["spectral_radius"] > 1.0
    plt.close("all")


# ---------------------------------------------------------------------------------------------------- bad input (issue 12)
@pytest.mark.parametrize("xtol", [0.0, 1e-17, 1e-300, -1e-3, math.nan, math.inf, 1.0, "tiny", None, True])
def test_stability_limit_refuses_bad_xtol(xtol):
    # xtol = 0 (or below the float spacing) used to bisect forever; NaN returned 1.2444 instead of 1.2649
    with pytest.raises((ValueError, TypeError), match="xtol"):
        stability_limit("rk4", xtol=xtol)


@pytest.mark.parametrize("tol", [math.nan, -1.0, math.inf, 1.0, "0", None])
def test_stability_limit_refuses_bad_tol(tol):
    # tol = nan gave inf and tol = -1 gave 0.0
    with pytest.raises((ValueError, TypeError), match="tol"):
        stability_limit("rk4", tol=tol)


def test_stability_limit_smallest_xtol_ends_and_is_accurate():
    assert stability_limit("rk4", xtol=1e-15) == pytest.approx(2 * math.sqrt(2) / OMEGA, rel=1e-14)


def test_integrate_refuses_too_many_steps():
    # dt = 1e-12 over 5 s is 5e12 steps (7 TiB of states); dt = 1e-6 over 100 s is 1e8 Python steps
    for dt, t_end in ((1e-12, 5.0), (1e-6, 100.0)):
        with pytest.raises(ValueError, match=r"dt = .* needs .* steps.*max_steps = 1000000"):
            integrate("rk4", COURSE.rhs, COURSE.x0, dt, t_end)
    calls = []
    with pytest.raises(ValueError, match="max_steps"):
        integrate("rk4", lambda t, x: calls.append(t) or -x, [1.0], 0.1, 100.0, max_steps=999)
    assert not calls  # refused before any step
    assert len(integrate("rk4", COURSE.rhs, COURSE.x0, 0.1, 100.0, max_steps=1000).t) == 1001


@pytest.mark.parametrize("max_steps", [0, -5, 2.5, "many", None, True])
def test_integrate_refuses_bad_max_steps(max_steps):
    with pytest.raises((ValueError, TypeError), match="max_steps"):
        integrate("rk4", COURSE.rhs, COURSE.x0, 0.1, 1.0, max_steps=max_steps)


def test_integrate_warns_far_past_the_stability_limit():
    # rk4 with dt = 1e6 on the course oscillator returned finite garbage without a word
    with pytest.warns(RuntimeWarning, match=r"dt = 1e\+06 .*stability limit of rk4.*1\.26"):
        res = integrate("rk4", COURSE.rhs, COURSE.x0, 1e6, 5.0)
    assert res.t[-1] == 5.0
    with pytest.warns(RuntimeWarning, match="explicit_euler"):
        integrate("explicit_euler", stiff_oscillator(1000.0).rhs, [1.0, 0.0], 0.05, 1.0)


def test_integrate_stays_quiet_near_and_below_the_limit():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        integrate("rk4", COURSE.rhs, COURSE.x0, 1.3, 60.0)  # just unstable (rho = 1.02): the notebook's demo
        integrate("explicit_euler", COURSE.rhs, COURSE.x0, 0.1, 5.0)  # slowly growing energy, on purpose
        integrate("explicit_euler", COURSE.rhs, COURSE.x0, 1.5, 10.0)  # the widget's largest dt
        integrate("semi_implicit_euler", COURSE.rhs, COURSE.x0, 0.5, 5.0)
        integrate(rk4, lambda t, x: np.array([3.0 * t * t]), [0.0], 0.5, 2.0)
