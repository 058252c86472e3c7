"""Fixed-step integrators, the oscillator test problem and linear stability (report, "Solving Equations of Motion").

The report compares three fixed-step methods on the test problem m ÿ + d ẏ + k y = 0 (eq. 11):

* explicit Euler, eq. 9 (applied to the first-order system ẋ = f(t, x)),
* semi-implicit (symplectic) Euler, the eq. 10 variant that updates the velocity first and moves the
  position with the *new* velocity,
* the classical fourth-order Runge-Kutta method, eq. 12,

and then scipy's adaptive ``odeint`` (LSODA). This module provides the steppers, a fixed-step driver
:func:`integrate`, the test problem :class:`Oscillator` with its closed-form solution, the methods'
amplification matrices and stability limits, and the helpers of the notebook's "beyond the report" parts
(:func:`work_precision`, :func:`stiff_oscillator`).

Conventions: every right-hand side is ``f(t, x) -> dx/dt`` (scipy's ``solve_ivp`` order; the report's
eq. 12 writes ``f(x, t)``). A stepper is ``step(f, t, x, dt) -> x_next``.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Callable, Iterator, Sequence

import numpy as np

from bipedlab.validation import as_vector, choice, positive_int, real_number

Rhs = Callable[[float, np.ndarray], np.ndarray]
Stepper = Callable[[Rhs, float, np.ndarray, float], np.ndarray]

__all__ = [
    "explicit_euler",
    "semi_implicit_euler",
    "rk4",
    "METHODS",
    "get_method",
    "IntegrationResult",
    "integrate",
    "Oscillator",
    "stiff_oscillator",
    "amplification_matrix",
    "spectral_radius",
    "stability_limit",
    "stability_function",
    "semi_implicit_spectral_radius",
    "convergence_order",
    "WorkPrecisionPoint",
    "work_precision",
    "FIXED_STEP_METHODS",
    "ADAPTIVE_METHODS",
    "CountingRhs",
]


# --------------------------------------------------------------------------------------------------------
# Steppers
# --------------------------------------------------------------------------------------------------------
def explicit_euler(f: Rhs, t: float, x: np.ndarray, dt: float) -> np.ndarray:
    """One explicit Euler step, report eq. 9: x(t + dt) = x(t) + f(t, x) dt (local error O(dt²))."""
    return x + dt * f(t, x)


def semi_implicit_euler(f: Rhs, t: float, x: np.ndarray, dt: float) -> np.ndarray:
    """One semi-implicit (symplectic) Euler step, the report's variant of eq. 10.

    The state is the second-order form x = [positions, velocities] (split in half), and ``f`` must return
    [velocities, accelerations]. The velocity is updated first, u⁺ = u + a(t, y, u) dt, and the position is
    then moved with the *new* velocity, y⁺ = y + u⁺ dt. One right-hand-side evaluation per step, like explicit
    Euler, but the map is symplectic for d = 0, which is why its orbits stay bounded (see
    :meth:`Oscillator.modified_energy`).

    Works column-wise on a matrix ``x`` of shape (2n, m) too (used by :func:`amplification_matrix`).
    """
    n2 = x.shape[0]
    if n2 % 2:
        raise ValueError(
            f"semi_implicit_euler needs the second-order form x = [positions, velocities] of even length, "
            f"got a state of length {n2}"
        )
    n = n2 // 2
    accel = f(t, x)[n:]
    velocity = x[n:] + dt * accel
    position = x[:n] + dt * velocity
    return np.concatenate([position, velocity], axis=0)


def rk4(f: Rhs, t: float, x: np.ndarray, dt: float) -> np.ndarray:
    """One classical Runge-Kutta step, report eq. 12 (local error O(dt⁵), global error O(dt⁴)).

    The report calls it "Runge-Kutta of Order 4 (Midpoint Method)"; the midpoint method is the second-order
    Runge-Kutta method, eq. 12 is the classical four-stage RK4.
    """
    half = 0.5 * dt
    k1 = f(t, x)
    k2 = f(t + half, x + half * k1)
    k3 = f(t + half, x + half * k2)
    k4 = f(t + dt, x + dt * k3)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


METHODS: dict[str, Stepper] = {
    "explicit_euler": explicit_euler,
    "semi_implicit_euler": semi_implicit_euler,
    "rk4": rk4,
}


def get_method(method: str | Stepper) -> Stepper:
    """The stepper for a name in :data:`METHODS`, or ``method`` itself if it is callable."""
    if callable(method):
        return method
    return METHODS[choice(method, "method (or a stepper function)", tuple(sorted(METHODS)))]


def _method_name(method: str | Stepper) -> str:
    return method if isinstance(method, str) else getattr(method, "__name__", repr(method))


# --------------------------------------------------------------------------------------------------------
# Driver
# --------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class IntegrationResult:
    """Output of :func:`integrate`: times ``t`` (shape (N+1,)) and states ``x`` (shape (N+1, n)).

    Unpacks like a tuple: ``t, x = integrate(...)``.
    """

    t: np.ndarray
    x: np.ndarray
    method: str = ""
    nfev: int = 0

    def __iter__(self) -> Iterator[np.ndarray]:
        yield self.t
        yield self.x


class CountingRhs:
    """Wraps a right-hand side, counts its calls and checks every output (shape and finiteness).

    The check is what turns a diverging or broken model into a ``ValueError`` that says so, instead of a
    trajectory full of NaN.
    """

    def __init__(self, f: Rhs, shape: tuple[int, ...], check: bool = True):
        self.f = f
        self.shape = shape
        self.check = check
        self.nfev = 0

    def __call__(self, t, x):
        self.nfev += 1
        out = np.asarray(self.f(t, x), dtype=float)
        if self.check:
            if out.shape != self.shape:
                raise ValueError(
                    f"right-hand side returned shape {out.shape} at t={float(t):.6g}, expected {self.shape} "
                    f"(the shape of x0)"
                )
            if not np.all(np.isfinite(out)):
                raise ValueError(
                    f"right-hand side returned non-finite values {out.tolist()} at t={float(t):.6g} "
                    f"(state {np.asarray(x).tolist()}); the solution has probably diverged: "
                    f"reduce dt or choose a more stable method"
                )
        return out


MAX_STEPS = 1_000_000
"""Default limit on the number of steps of one :func:`integrate` call. Each step is a few Python calls of
the right-hand side (RK4 on the oscillator: 0.05-0.2 ms per step, so 10⁶ steps are one to three minutes);
a larger run is almost always a mistyped dt. Raise it with ``max_steps=``."""

MAX_STATE_VALUES = 100_000_000
"""Limit on the size of the stored trajectory, (steps + 1) x len(x0) floats (800 MB)."""

FAR_PAST_LIMIT_GROWTH = 10.0
"""integrate warns when one step multiplies the linearised error by more than this (far past the limit)."""


def _linearised_growth(step, f: Rhs, t0: float, x: np.ndarray, dt: float, second_order: bool):
    """(ρ(G(dt)), A) for the built-in ``step`` on f linearised at (t0, x0) by central differences, or None."""
    n = x.size
    if n > 50:
        return None
    try:
        A = np.empty((n, n))
        for j in range(n):
            h = 1e-6 * max(1.0, abs(x[j]))
            e = np.zeros(n)
            e[j] = h
            A[:, j] = (np.asarray(f(t0, x + e), dtype=float) - np.asarray(f(t0, x - e), dtype=float)) / (2 * h)
        if not np.all(np.isfinite(A)):
            return None
        if second_order:  # exact structure of [u, a(y, u)]: rounding must not hide it
            half = n // 2
            A[:half, :half] = 0.0
            A[:half, half:] = np.eye(half)
        with np.errstate(all="ignore"):
            rho = spectral_radius(amplification_matrix(step, A, dt))
    except Exception:  # noqa: BLE001 - only a diagnostic: a probe that fails gives no warning
        return None
    return (float(rho), A) if np.isfinite(rho) or rho == np.inf else None


def integrate(
    method: str | Stepper,
    f: Rhs,
    x0,
    dt: float,
    t_end: float,
    t0: float = 0.0,
    *,
    max_steps: int = MAX_STEPS,
) -> IntegrationResult:
    """Integrate ẋ = f(t, x) from ``t0`` to ``t_end`` with a fixed step ``dt``.

    The grid is t0, t0 + dt, ..., and the last step is shortened so that the run ends exactly at ``t_end``
    (when ``t_end - t0`` is a multiple of ``dt`` up to rounding, all steps are equal).

    Parameters
    ----------
    method : "explicit_euler" | "semi_implicit_euler" | "rk4" | stepper
        The method by name or a function ``step(f, t, x, dt) -> x_next``.
    f : callable
        Right-hand side ``f(t, x)`` returning an array of the shape of ``x0``. For "semi_implicit_euler" it
        must be the second-order form: its first half equals the second half of ``x`` (checked at t0).
    x0 : array_like
        Finite initial state.
    dt, t_end, t0 : float
        Step (finite, > 0), end time (> t0) and start time.
    max_steps : int
        Refuse (before the first step) a run of more steps than this; default :data:`MAX_STEPS` = 10⁶.

    Raises
    ------
    ValueError
        For a non-positive or non-finite ``dt``, ``t_end <= t0``, non-finite ``x0``, an unknown method, a
        run longer than ``max_steps`` (or a trajectory above :data:`MAX_STATE_VALUES` numbers), or a
        right-hand side that returns a wrong shape or non-finite values.

    Warns
    -----
    RuntimeWarning
        When a built-in method's step is far past its stability limit for f linearised at x0 (one step
        multiplies errors by more than :data:`FAR_PAST_LIMIT_GROWTH`); the message gives the limit
        (:func:`stability_limit`). The result is then likely finite garbage.
    """
    step = get_method(method)
    if not callable(f):
        raise TypeError(f"f must be callable as f(t, x) -> dx/dt, got {type(f).__name__}")
    dt = real_number(dt, "dt", above=0.0)
    max_steps = positive_int(max_steps, "max_steps")
    t0 = real_number(t0, "t0")
    t_end = real_number(t_end, "t_end (after t0)", above=t0)
    x = as_vector(x0, np.size(x0), "x0")
    if x.size == 0:
        raise ValueError("x0 must be a non-empty sequence of real numbers, got an empty one")

    rhs = CountingRhs(f, x.shape)
    if step is semi_implicit_euler:
        if x.size % 2:
            raise ValueError(f"semi_implicit_euler needs x0 = [positions, velocities] of even length, got {x.size}")
        first = rhs(t0, x)
        n = x.size // 2
        if not np.allclose(first[:n], x[n:], rtol=1e-12, atol=1e-12):
            raise ValueError(
                "semi_implicit_euler needs the second-order form: f(t, [y, u]) must return [u, a]; "
                f"got f(t0, x0)[:n] = {first[:n].tolist()} but u0 = {x[n:].tolist()}"
            )
        rhs.nfev = 0

    span = t_end - t0
    # A relative slack so that 5 / 0.1 counts as 50 steps, not 51 with a last step of 1e-15.
    wanted = span / dt - 1e-9
    if not wanted <= max_steps:  # also catches an infinite ratio
        raise ValueError(
            f"dt = {dt:g} from t0 = {t0:g} to t_end = {t_end:g} needs {wanted:.3g} steps, more than "
            f"max_steps = {max_steps}: use a larger dt or a shorter span (or raise max_steps)"
        )
    n_steps = max(1, math.ceil(wanted))
    if (n_steps + 1) * x.size > MAX_STATE_VALUES:
        raise ValueError(
            f"the trajectory would hold {(n_steps + 1) * x.size:.3g} numbers ({n_steps} steps x {x.size} states), "
            f"more than the limit of {MAX_STATE_VALUES:.0e} ({MAX_STATE_VALUES * 8 / 1e9:.1f} GB): "
            "use a larger dt or a shorter span"
        )
    if step in METHODS.values():
        _warn_if_far_past_limit(method, step, f, t0, x, dt, span, step is semi_implicit_euler)
    times = t0 + dt * np.arange(n_steps + 1, dtype=float)
    times[-1] = t_end
    states = np.empty((n_steps + 1, x.size))
    states[0] = x
    # Overflow of a diverging run is reported by CountingRhs as a ValueError; numpy's warning would be noise.
    with np.errstate(over="ignore", invalid="ignore"):
        for i in range(n_steps):
            x = step(rhs, times[i], x, times[i + 1] - times[i])
            states[i + 1] = x
    if not np.all(np.isfinite(states[-1])):
        raise ValueError(f"{_method_name(method)} produced a non-finite state at t={t_end:.6g} (overflow)")
    return IntegrationResult(t=times, x=states, method=_method_name(method), nfev=rhs.nfev)


def _warn_if_far_past_limit(method, step, f, t0, x, dt, span, second_order) -> None:
    h = min(dt, span)  # a dt longer than the span is one shortened step
    found = _linearised_growth(step, f, t0, x, h, second_order)
    if found is None or not found[0] > FAR_PAST_LIMIT_GROWTH:
        return
    rho, A = found
    try:
        value = stability_limit(step, A)
        limit = ("unstable for every dt" if value == 0.0 else
                 "no limit found" if value == math.inf else f"stable for dt up to about {value:.3g} s")
    except ValueError:
        limit = "limit unknown"
    taken = f" (one step of {h:g} s to t_end)" if h < dt else ""
    warnings.warn(
        f"dt = {dt:g} s{taken} is far past the stability limit of {_method_name(method)} for this problem "
        f"(linearised at x0: {limit}); each step multiplies errors by up to {rho:.3g}, so the result is "
        "likely meaningless even if finite. Use a smaller dt or a more stable method.",
        RuntimeWarning, stacklevel=3,
    )


# --------------------------------------------------------------------------------------------------------
# Test problem
# --------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Oscillator:
    """The report's test problem, eq. 11: m ÿ + d ẏ + k y = 0, y(0) = y0, ẏ(0) = u0.

    Defaults are the course exercise (docs/model.md): m = 1, d = 0, k = 5, y0 = -5, u0 = 0, whose
    eigenvalues are ±i√5 (the report writes ±i√20/2, the same number). State x = [y, ẏ].
    """

    m: float = 1.0
    d: float = 0.0
    k: float = 5.0
    y0: float = -5.0
    u0: float = 0.0

    def __post_init__(self) -> None:
        ranges = {"m": {"above": 0.0}, "k": {"above": 0.0}, "d": {"low": 0.0}}
        for name in ("m", "d", "k", "y0", "u0"):
            object.__setattr__(self, name, real_number(getattr(self, name), f"Oscillator.{name}", **ranges.get(name, {})))

    # -- model ------------------------------------------------------------------------------------------
    @property
    def x0(self) -> np.ndarray:
        """Initial state [y0, u0]."""
        return np.array([self.y0, self.u0])

    @property
    def A(self) -> np.ndarray:
        """Companion matrix of ẋ = A x, x = [y, ẏ]."""
        return np.array([[0.0, 1.0], [-self.k / self.m, -self.d / self.m]])

    def rhs(self, t, x):
        """[ẏ, ÿ] with ÿ = -(k y + d ẏ) / m (report eq. 10, first line). Works column-wise on (2, N) too."""
        x = np.asarray(x, dtype=float)
        return np.stack([x[1], -(self.k * x[0] + self.d * x[1]) / self.m])

    @property
    def natural_frequency(self) -> float:
        """ω0 = √(k/m)."""
        return math.sqrt(self.k / self.m)

    @property
    def damping_ratio(self) -> float:
        """ζ = d / (2 √(k m)): < 1 underdamped, = 1 critically damped, > 1 overdamped."""
        return self.d / (2.0 * math.sqrt(self.k * self.m))

    @property
    def regime(self) -> str:
        """"underdamped", "critical" or "overdamped" (exact comparison of d² with 4 k m)."""
        disc = self.d * self.d - 4.0 * self.k * self.m
        return "underdamped" if disc < 0 else ("critical" if disc == 0 else "overdamped")

    @property
    def eigenvalues(self) -> np.ndarray:
        """Roots of m s² + d s + k = 0 (complex array of 2; ±i√5 for the defaults)."""
        sigma = self.d / (2.0 * self.m)
        disc = sigma * sigma - self.k / self.m
        root = np.sqrt(complex(disc))
        return np.array([-sigma + root, -sigma - root])

    @property
    def period(self) -> float:
        """2π/ω0, the undamped period (used to express long runs in periods)."""
        return 2.0 * math.pi / self.natural_frequency

    # -- closed form ------------------------------------------------------------------------------------
    def exact(self, t) -> np.ndarray:
        """Closed-form state [y(t), ẏ(t)] for any m > 0, d >= 0, k > 0; shape (len(t), 2) (or (2,)).

        With σ = d/(2m), Δ = k/m − σ² and β = √|Δ|, y = e^{−σt} (y0 C(t) + (u0 + σ y0) S(t)) where
        C = cos βt, S = sin(βt)/β (underdamped), C = cosh βt, S = sinh(βt)/β (overdamped) and C = 1, S = t
        (critical). Written this way rather than as A e^{r1 t} + B e^{r2 t} (the report's form) because it
        stays accurate near critical damping, where r1 − r2 → 0 makes A and B blow up and cancel.
        Derivatives: C' = −Δ S and S' = C in every case.
        """
        t = np.asarray(t, dtype=float)
        sigma = self.d / (2.0 * self.m)
        delta = self.k / self.m - sigma * sigma
        beta = math.sqrt(abs(delta))
        bt = beta * t
        decay = np.exp(-sigma * t)
        # Cd = e^{−σt} C and Sd = e^{−σt} S, combined before exponentiating so stiff cases do not overflow.
        if delta > 0:
            Cd = decay * np.cos(bt)
            Sd = decay * t * np.sinc(bt / np.pi)  # sin(βt)/β, well-defined as β → 0
        elif delta < 0:
            slow = -(self.k / self.m) / (sigma + beta)  # the root −σ + β without cancellation
            fast = -(sigma + beta)
            e_slow, e_fast = np.exp(slow * t), np.exp(fast * t)
            Cd = 0.5 * (e_slow + e_fast)
            # sinh(βt)/β by its series where the difference of exponentials would cancel.
            series = decay * t * (1.0 + bt * bt / 6.0 + bt**4 / 120.0)
            with np.errstate(invalid="ignore", divide="ignore"):
                Sd = np.where(bt < 1e-3, series, (e_slow - e_fast) / (2.0 * beta if beta > 0 else 1.0))
        else:
            Cd = decay
            Sd = decay * t
        b = self.u0 + sigma * self.y0
        y = self.y0 * Cd + b * Sd
        dy = -sigma * y + (-self.y0 * delta * Sd + b * Cd)
        return np.stack([y, dy], axis=-1)

    # -- energies ---------------------------------------------------------------------------------------
    def energy(self, x) -> np.ndarray:
        """Mechanical energy ½ m ẏ² + ½ k y² of states x (last axis [y, ẏ])."""
        x = np.asarray(x, dtype=float)
        return 0.5 * self.m * x[..., 1] ** 2 + 0.5 * self.k * x[..., 0] ** 2

    def modified_energy(self, x, dt: float) -> np.ndarray:
        """½ m ẏ² + ½ k y² − ½ dt k y ẏ: exactly conserved by :func:`semi_implicit_euler` when d = 0.

        This "shadow" energy is why semi-implicit Euler's orbit is a closed ellipse, tilted and stretched
        against the true circle-like level set: the numerical orbit is a level set of this quadratic form.
        It is an ellipse (positive definite) iff m k > (dt k / 2)², i.e. dt < 2/ω0, the stability limit.
        """
        x = np.asarray(x, dtype=float)
        y, u = x[..., 0], x[..., 1]
        return 0.5 * self.m * u**2 + 0.5 * self.k * y**2 - 0.5 * dt * self.k * y * u


def stiff_oscillator(stiffness: float = 1000.0, y0: float = 1.0, u0: float = 0.0) -> Oscillator:
    """A stiff spring-damper: roots −1 and −``stiffness`` (m = 1, d = 1 + stiffness, k = stiffness).

    The slow mode (time scale 1 s) is what we want to resolve; the fast one (1/stiffness s) dies out almost
    at once but limits every explicit method to dt ≲ 2.8/stiffness. Like the continuous model's soft ground
    contact (k = 100, d_z = 1e5), it is a very stiff, heavily damped spring.
    """
    stiffness = real_number(stiffness, "stiffness", above=0.0)
    return Oscillator(m=1.0, d=1.0 + stiffness, k=stiffness, y0=y0, u0=u0)


# --------------------------------------------------------------------------------------------------------
# Linear stability
# --------------------------------------------------------------------------------------------------------
def amplification_matrix(method: str | Stepper, A, dt: float) -> np.ndarray:
    """The matrix G with x_{n+1} = G x_n of one step of ``method`` on ẋ = A x.

    Every method here is linear in x for a linear problem, so G is found by stepping the identity
    (column j of G is one step from the unit vector e_j). Closed forms, with z = dt A:
    explicit Euler G = I + z; RK4 G = I + z + z²/2 + z³/6 + z⁴/24 (eq. 12); semi-implicit Euler on the
    companion matrix [[0, 1], [−k/m, −d/m]]: G = [[1 − dt²k/m, dt(1 − dt d/m)], [−dt k/m, 1 − dt d/m]].
    Semi-implicit Euler needs the second-order structure: A = [[0, I], [K, D]] (checked).
    """
    step = get_method(method)
    A = np.asarray(A)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"A must be a square matrix, got shape {A.shape}")
    dt = real_number(dt, "dt", above=0.0)
    n = A.shape[0]
    if step is semi_implicit_euler:
        half = n // 2
        if n % 2 or not (
            np.array_equal(A[:half, :half], np.zeros((half, half)))
            and np.array_equal(A[:half, half:], np.eye(half))
        ):
            raise ValueError(
                "semi_implicit_euler's amplification matrix needs the second-order form A = [[0, I], [K, D]] "
                f"(ẏ = u), got A = {A.tolist()}"
            )
    return step(lambda t, X: A @ X, 0.0, np.eye(n, dtype=A.dtype), dt)


def spectral_radius(G) -> float | np.ndarray:
    """max |eigenvalue| of G; G of shape (n, n) or a stack (..., 2, 2).

    For 2x2 matrices it uses the trace/determinant formula: when the eigenvalues are a complex pair their
    modulus is √det exactly, which is what lets the bisection of :func:`stability_limit` hit the closed-form
    limits to ~1e-12 (a general eigen-solver loses ~1e-8 near the double eigenvalue −1 of semi-implicit
    Euler at its limit).
    """
    G = np.asarray(G)
    if G.shape[-2:] == (2, 2):
        tr = G[..., 0, 0] + G[..., 1, 1]
        det = G[..., 0, 0] * G[..., 1, 1] - G[..., 0, 1] * G[..., 1, 0]
        if np.iscomplexobj(G):
            root = np.sqrt(tr * tr - 4 * det)
            rho = np.maximum(np.abs(0.5 * (tr + root)), np.abs(0.5 * (tr - root)))
        else:
            disc = tr * tr - 4.0 * det
            real_root = np.sqrt(np.abs(disc))
            rho = np.where(
                disc < 0,
                np.sqrt(np.abs(det)),
                0.5 * (np.abs(tr) + real_root),
            )
        return float(rho) if np.ndim(rho) == 0 else rho
    return float(np.max(np.abs(np.linalg.eigvals(G))))


def _problem_matrix(problem) -> np.ndarray:
    """A for an Oscillator, a scalar eigenvalue or a matrix (see :func:`stability_limit`)."""
    if isinstance(problem, Oscillator):
        return problem.A
    arr = np.asarray(problem)
    if arr.ndim == 0:
        lam = complex(arr)
        if not (math.isfinite(lam.real) and math.isfinite(lam.imag)):
            raise ValueError(f"eigenvalue must be finite, got {problem!r}")
        if abs(lam) > 1e150:  # |λ|² would overflow
            raise ValueError(f"eigenvalue must have |λ| <= 1e150, got {problem!r}")
        # The real oscillator with roots λ and its conjugate: s² − 2 Re λ s + |λ|² = 0.
        return np.array([[0.0, 1.0], [-abs(lam) ** 2, 2.0 * lam.real]])
    if arr.ndim == 2 and arr.shape[0] == arr.shape[1] and np.all(np.isfinite(arr)):
        return arr
    raise ValueError(f"problem must be an Oscillator, a scalar eigenvalue or a finite square matrix, got {problem!r}")


MIN_XTOL = 1e-15
"""Smallest relative bisection width :func:`stability_limit` accepts (about 4.5 x the float spacing)."""


def stability_limit(
    method: str | Stepper,
    problem=None,
    *,
    tol: float = 1e-12,
    max_dt: float | None = None,
    min_dt: float | None = None,
    xtol: float = 1e-14,
) -> float:
    """The largest dt for which ``method`` is stable on the linear test problem, found numerically.

    Stable means spectral radius ρ(G(dt)) <= 1 + ``tol`` (``tol`` absorbs rounding where ρ = 1 exactly, e.g.
    semi-implicit Euler on the undamped oscillator). The limit is the first crossing: dt is scanned on a
    geometric grid from ``min_dt`` to ``max_dt`` until ρ exceeds 1 + tol, then the crossing is bisected.

    Parameters
    ----------
    problem : Oscillator | complex | (n, n) array, default Oscillator()
        An Oscillator (its companion matrix), a scalar eigenvalue λ (stands for the real oscillator with roots
        λ and λ̄, so explicit Euler and RK4 see the eigenvalue λ and semi-implicit Euler has its second-order
        form), or a matrix A of ẋ = A x.
    max_dt, min_dt : float, optional
        Scan range; default 1e-4/|λ|max to 1e4/|λ|max (every explicit method here is unstable well inside).
    tol : float in [0, 1)
        Slack on ρ <= 1 (default 1e-12).
    xtol : float in [1e-15, 1)
        Relative width at which the bisection stops (default 1e-14).

    Returns
    -------
    float
        The limit; ``0.0`` if already unstable at ``min_dt`` (no usable dt, e.g. explicit Euler on an undamped
        oscillator, ρ = √(1 + ω² dt²) > 1; a damped problem whose true limit is below ``min_dt`` also reports
        0.0), ``math.inf`` if no instability is found up to ``max_dt`` (e.g. λ = 0).

    Closed forms for the default oscillator (ω = √5): semi-implicit Euler 2/ω ≈ 0.894 (stable for dt < 2/ω:
    at dt = 2/ω the double eigenvalue −1 grows linearly), RK4 2√2/ω ≈ 1.265, explicit Euler 0.0.
    """
    tol = real_number(tol, "tol (rho <= 1 + tol counts as stable)", low=0.0, below=1.0)
    # below about 1e-15 the bisection interval cannot shrink further in double precision
    xtol = real_number(xtol, "xtol (relative width of the bisection)", low=MIN_XTOL, below=1.0)
    get_method(method)
    if problem is None:
        problem = Oscillator()
    A = _problem_matrix(problem)
    scale = float(np.max(np.abs(np.linalg.eigvals(A))))
    if scale == 0.0:
        scale = 1.0
    lo = real_number(min_dt, "min_dt", above=0.0) if min_dt is not None else 1e-4 / scale
    hi = real_number(max_dt, "max_dt (above min_dt)", above=lo) if max_dt is not None else 1e4 / scale
    if hi <= lo:  # a given min_dt at or above the default max_dt
        raise ValueError(f"min_dt must be below the default max_dt = {hi:g} s (or give max_dt), got {lo!r}")

    def unstable(dt: float) -> bool:
        return spectral_radius(amplification_matrix(method, A, dt)) > 1.0 + tol

    if unstable(lo):
        return 0.0
    grid = np.geomspace(lo, hi, max(2, int(math.ceil(math.log(hi / lo) / math.log(1.05))) + 1))
    stable_dt = lo
    for dt in grid[1:]:
        if unstable(dt):
            a, b = stable_dt, float(dt)
            while b - a > xtol * b:
                mid = 0.5 * (a + b)
                if mid <= a or mid >= b:  # adjacent floats: no narrower interval exists
                    break
                if unstable(mid):
                    b = mid
                else:
                    a = mid
            return a
        stable_dt = float(dt)
    return math.inf


def stability_function(method: str, z) -> np.ndarray:
    """Scalar stability function R(z), z = dt λ, of the test equation ẋ = λ x (vectorised over z).

    explicit Euler R = 1 + z (eq. 9); RK4 R = 1 + z + z²/2 + z³/6 + z⁴/24 (eq. 12). Semi-implicit Euler has
    no scalar R: it needs the second-order structure; use :func:`semi_implicit_spectral_radius`.
    """
    z = np.asarray(z, dtype=complex)
    if method == "explicit_euler":
        return 1.0 + z
    if method == "rk4":
        return 1.0 + z * (1.0 + z / 2.0 * (1.0 + z / 3.0 * (1.0 + z / 4.0)))
    if method == "semi_implicit_euler":
        raise ValueError("semi_implicit_euler has no scalar stability function; use semi_implicit_spectral_radius")
    raise ValueError(f"unknown method {method!r} for stability_function; choose 'explicit_euler' or 'rk4'")


def semi_implicit_spectral_radius(z) -> np.ndarray:
    """ρ of semi-implicit Euler on the oscillator whose eigenvalue pair, times dt, is (z, z̄).

    How the region is drawn: each point z = dt λ of the complex plane stands for the real oscillator with
    scaled roots z and z̄ (d dt/m = −2 Re z, k dt²/m = |z|²; the real axis is the critically damped case with a
    double root). Its amplification matrix is [[1 − κ, 1 − δ], [−κ, 1 − δ]] with κ = |z|², δ = −2 Re z, and
    the "stability region" is where its spectral radius is <= 1. It is symmetric about the real axis by
    construction and meets the imaginary axis on |Im z| <= 2 (dt < 2/ω).
    """
    z = np.asarray(z, dtype=complex)
    kappa = np.abs(z) ** 2
    delta = -2.0 * z.real
    G = np.empty(z.shape + (2, 2))
    G[..., 0, 0] = 1.0 - kappa
    G[..., 0, 1] = 1.0 - delta
    G[..., 1, 0] = -kappa
    G[..., 1, 1] = 1.0 - delta
    return spectral_radius(G)


# --------------------------------------------------------------------------------------------------------
# Accuracy and cost
# --------------------------------------------------------------------------------------------------------
def convergence_order(dts: Sequence[float], errors: Sequence[float]) -> float:
    """Least-squares slope of log(error) against log(dt): the measured order p of error ≈ C dt^p."""
    dts = np.asarray(dts, dtype=float)
    errors = np.asarray(errors, dtype=float)
    if dts.shape != errors.shape or dts.size < 2:
        raise ValueError("dts and errors must be equal-length sequences of at least 2 values")
    if np.any(dts <= 0) or np.any(errors <= 0) or not np.all(np.isfinite(errors)):
        raise ValueError("dts and errors must be positive and finite to take logarithms")
    return float(np.polyfit(np.log(dts), np.log(errors), 1)[0])


@dataclass(frozen=True)
class WorkPrecisionPoint:
    """One run of :func:`work_precision`: ``method``, its ``setting`` (dt or rtol), ``nfev`` and ``error``."""

    method: str
    setting: float
    nfev: int
    error: float


FIXED_STEP_METHODS = ("explicit_euler", "semi_implicit_euler", "rk4")
ADAPTIVE_METHODS = ("RK45", "DOP853", "LSODA", "Radau")


def work_precision(
    f: Rhs,
    x0,
    t_end: float,
    error: Callable[[np.ndarray, np.ndarray], float],
    *,
    methods: Sequence[str] = FIXED_STEP_METHODS + ADAPTIVE_METHODS,
    dts: Sequence[float] = (0.1, 0.03, 0.01, 0.003, 0.001),
    rtols: Sequence[float] = (1e-3, 1e-5, 1e-7, 1e-9),
    atol_factor: float = 1e-3,
) -> list[WorkPrecisionPoint]:
    """Global error against right-hand-side evaluations for fixed-step and scipy ``solve_ivp`` methods.

    Fixed-step methods (names in :data:`METHODS`) run once per ``dt`` (an unstable run that overflows is
    skipped); scipy methods ("RK45", "DOP853", "LSODA", "Radau", ...) once per ``rtol`` with
    ``atol = atol_factor * rtol``. ``error(t, x)`` maps a trajectory (times of shape (N,), states of shape
    (N, n): the fixed grid, or the adaptive method's accepted steps) to a non-negative number, e.g. the distance
    to the exact solution at the end, or the largest energy drift of a conservative model. ``nfev`` is counted by wrapping ``f``, so it
    includes the evaluations the implicit methods spend on finite-difference Jacobians.
    """
    from scipy.integrate import solve_ivp

    x0 = np.asarray(x0, dtype=float)
    points: list[WorkPrecisionPoint] = []
    for name in methods:
        if name in METHODS:
            for dt in dts:
                try:
                    res = integrate(name, f, x0, dt, t_end)
                except ValueError:
                    continue  # diverged: no point on the diagram
                points.append(WorkPrecisionPoint(name, float(dt), res.nfev, float(error(res.t, res.x))))
        else:
            for rtol in rtols:
                counter = CountingRhs(f, x0.shape, check=False)
                sol = solve_ivp(counter, (0.0, t_end), x0, method=name, rtol=rtol, atol=atol_factor * rtol)
                if not sol.success:
                    continue
                points.append(WorkPrecisionPoint(name, float(rtol), counter.nfev, float(error(sol.t, sol.y.T))))
    return points
