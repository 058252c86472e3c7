"""Self-checking exercises for the notebooks: ``check("01.jacobian_entry", answer)`` prints ✔ or ✘ with a hint.

Every notebook ends with a few exercises in the spirit of the course's questions. The student writes code in
a marked cell (a stub: ``answer = ...`` or a function whose body is ``...`` / ``raise NotImplementedError``)
and runs the check cell below it:

    >>> from bipedlab.course.exercises import check
    >>> check("03.energy_loss", ...)
    … 03.energy_loss: not attempted yet (replace the ... in the cell above with your answer)

The checks compare with the package's own functions (``bipedlab.three_link.kinematics``, ``dynamics``, ``impact``,
``integrators``, ``simulate``, ``optimize``, ``limit_cycle``, ``controllers.vmc``, ``robustness``,
``models.continuous``): one source for every formula. A check never
shows a traceback: an exception in the student's code is reported in one line, with the hint.
:func:`evaluate` returns the verdict as a :class:`Feedback` instead of printing it (the tests use it).
:func:`exercises` lists the exercises of a notebook; reference solutions are in the repository's tests.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from bipedlab.validation import choice, instance, integer

CORRECT, WRONG, NOT_ATTEMPTED = "correct", "wrong", "not attempted"
SYMBOLS = {CORRECT: "✔", WRONG: "✘", NOT_ATTEMPTED: "…"}


class _NotAttempted(Exception):
    """Raised inside a judge when the answer is still the stub."""


class _Wrong(Exception):
    """Raised inside a judge with the reason an answer is wrong."""


@dataclass(frozen=True)
class Feedback:
    """The verdict on one answer: ``status`` is "correct", "wrong" or "not attempted"."""

    exercise: str
    status: str
    message: str

    @property
    def passed(self) -> bool:
        return self.status == CORRECT

    def __str__(self) -> str:
        return f"{SYMBOLS[self.status]} {self.exercise}: {self.message}"


@dataclass(frozen=True)
class Exercise:
    """One exercise: its key ("NN.name"), a one-line task, the judge and the hint shown when it is wrong."""

    key: str
    task: str
    judge: Callable[[Any], str]  # returns the success message; raises _Wrong / _NotAttempted
    hint: str


_REGISTRY: dict[str, Exercise] = {}


def _exercise(key: str, task: str, hint: str):
    def register(judge):
        _REGISTRY[key] = Exercise(key, task, judge, hint)
        return judge

    return register


def exercises(notebook: str | int | None = None) -> list[Exercise]:
    """The exercises, all or those of one notebook: "01" ... "07", or its number 1 ... 7."""
    if notebook is not None:
        numbers = sorted({k.split(".")[0] for k in _REGISTRY})
        if not isinstance(notebook, str):  # a notebook's number: 1 is "01"
            number = integer(notebook, "notebook (a number, or a name such as '01')", low=1, high=len(numbers))
            notebook = f"{number:02d}"
        choice(notebook, "notebook", tuple(numbers))
    return [e for k, e in _REGISTRY.items() if notebook is None or k.split(".")[0] == notebook]


def evaluate(key: str, answer: Any) -> Feedback:
    """Judge ``answer`` for exercise ``key`` and return the :class:`Feedback` (never raises for the answer)."""
    instance(key, "key (an exercise name such as '01.jacobian_entry')", str)
    if key not in _REGISTRY:
        raise ValueError(f"unknown exercise {key!r}; the exercises are {sorted(_REGISTRY)}")
    ex = _REGISTRY[key]
    try:
        if _is_stub(answer):
            raise _NotAttempted
        message = ex.judge(answer)
    except _NotAttempted:
        return Feedback(key, NOT_ATTEMPTED, "not attempted yet (replace the ... in the cell above with your answer)")
    except _Wrong as exc:
        return Feedback(key, WRONG, f"not yet: {exc} Hint: {ex.hint}")
    except Exception as exc:  # the student's code raised: one line, no traceback
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        return Feedback(key, WRONG, f"your code raised {type(exc).__name__}{': ' + text[:200] if text else ''}. "
                                    f"Hint: {ex.hint}")
    return Feedback(key, CORRECT, message)


def check(key: str, answer: Any) -> None:
    """Print ✔ (correct), ✘ with a hint (wrong), or "not attempted yet" for exercise ``key``."""
    print(evaluate(key, answer))


# ---------------------------------------------------------------------------------------------------------
# helpers


def _is_stub(answer) -> bool:
    return answer is Ellipsis or answer is None


def _call(func, *args):
    """Call a student function; NotImplementedError or a missing return value (None, ...) = not attempted."""
    if not callable(func):
        raise _Wrong(f"expected a function, got {type(func).__name__}.")
    try:
        value = func(*args)
    except NotImplementedError:
        raise _NotAttempted from None
    if _is_stub(value):
        raise _NotAttempted
    return value


def _number(value, what="the answer") -> float:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise _Wrong(f"{what} should be a number, got {type(value).__name__}.") from None
    if arr.size != 1:
        raise _Wrong(f"{what} should be one number, got shape {arr.shape}.")
    number = float(arr.reshape(-1)[0])
    if not math.isfinite(number):
        raise _Wrong(f"{what} is {number}.")
    return number


def _array(value, shape, what="the answer") -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise _Wrong(f"{what} should be numbers of shape {shape}, got {type(value).__name__}.") from None
    if arr.shape != shape:
        raise _Wrong(f"{what} should have shape {shape}, got {arr.shape}.")
    if not np.all(np.isfinite(arr)):
        raise _Wrong(f"{what} contains non-finite values {arr.tolist()}.")
    return arr


def _sympy_or_function(answer, nargs: int):
    """A callable of ``nargs`` angles from a function or a sympy expression in q1, q2, q3 (and l1, l2, l3,
    m1, m2, m3, g, which take the default parameters)."""
    try:
        import sympy as sp
    except ImportError:  # pragma: no cover - sympy is a dependency
        sp = None
    if sp is not None and isinstance(answer, sp.Basic):
        from bipedlab.three_link.kinematics import symbols
        from bipedlab.params import DEFAULT_PARAMS

        q, _, par = symbols()
        # match the student's symbols by name (sp.symbols("q1") without assumptions is another symbol)
        by_name = {**{str(s): s for s in q}, **{str(s): v for s, v in zip(par, DEFAULT_PARAMS.as_tuple())}}
        expr = sp.sympify(answer)
        expr = expr.subs({s: by_name[str(s)] for s in expr.free_symbols if str(s) in by_name})
        extra = expr.free_symbols - set(q)
        if extra:
            raise _Wrong(f"the expression has symbols {sorted(map(str, extra))} besides q1, q2, q3 and the parameters.")
        f = sp.lambdify(list(q), expr, "numpy")
        return lambda qv: f(*np.asarray(qv, dtype=float)[:3])
    if callable(answer):
        return lambda qv: _call(answer, np.asarray(qv, dtype=float))
    raise _Wrong(f"expected a function of q (or a sympy expression), got {type(answer).__name__}.")


def _probe_states(n: int, seed: int, low=-1.0, high=1.0, size=3) -> np.ndarray:
    return np.random.default_rng(seed).uniform(low, high, size=(n, size))


def _compare_functions(student, reference, points, *, rtol=1e-6, atol=1e-9, shape=None, diagnose=None):
    """student(x) against reference(x) at every point; raises _Wrong at the first mismatch."""
    for x in points:
        expected = np.asarray(reference(x), dtype=float)
        got = student(x)
        got = _array(got, expected.shape if shape is None else shape, "your function's value")
        if not np.allclose(got, expected, rtol=rtol, atol=atol):
            extra = diagnose(got, expected, x) if diagnose else ""
            raise _Wrong(f"at q = {np.round(x, 3).tolist()} your function gives {np.round(got, 6).tolist()}, "
                         f"expected {np.round(expected, 6).tolist()}.{' ' + extra if extra else ''}")


# ---------------------------------------------------------------------------------------------------------
# 01 kinematics


@_exercise(
    "01.jacobian_entry",
    "Derive the entry dz_t/dq3 of the task-space Jacobian (report eq. 17): a function of q or a sympy "
    "expression in q1, q2, q3, l1, l2, l3.",
    "z_t = l1 cos q1 + l3 cos q3 (the torso tip); differentiate with respect to q3 only. The printed eq. 17 "
    "has 0 here, which is one of its typos.",
)
def _jacobian_entry(answer):
    from bipedlab.three_link.kinematics import TASK_COORDINATES
    from bipedlab.three_link.kinematics import task_space_jacobian

    row, col = TASK_COORDINATES.index("z_torso_tip"), 2
    f = _sympy_or_function(answer, 3)

    def diagnose(got, expected, q):
        if np.allclose(got, 0.0):
            return "You have 0, as the report prints."
        if np.allclose(got, -expected):
            return "The sign is flipped."
        return ""

    _compare_functions(lambda q: f(q), lambda q: task_space_jacobian(q)[row, col], _probe_states(6, 11),
                       diagnose=diagnose)
    return "correct: dz_t/dq3 = -l3 sin q3, the entry the printed eq. 17 misses."


@_exercise(
    "01.swing_foot_height",
    "Write z_swf(q): the height of the swing foot above the ground [m] for the default lengths.",
    "The swing foot is the hip minus the swing-leg vector: p_swf = p_h - l2 e(q2), e(a) = (sin a, cos a); "
    "q2 is measured from the swing foot up to the hip.",
)
def _swing_foot_height(answer):
    from bipedlab.three_link.kinematics import forward_kinematics

    def diagnose(got, expected, q):
        return "Check the sign of the l2 term." if got > 0.6 else ""

    _compare_functions(lambda q: _call(answer, np.asarray(q)), lambda q: forward_kinematics(q).swing_foot[1],
                       _probe_states(6, 12), diagnose=diagnose)
    return "correct: z_swf = l1 cos q1 - l2 cos q2 (zero at q2 = -q1 and at q2 = q1: the scuffing problem)."


@_exercise(
    "01.double_support_ik",
    "Both feet on the ground 0.3 m apart (swing foot ahead), torso upright: give q = [q1, q2, q3].",
    "The hip is at the apex of the triangle of two 0.5 m legs over a 0.3 m base; q1 and q2 are measured "
    "from the vertical, positive towards +x, q2 from the swing foot to the hip.",
)
def _double_support_ik(answer):
    from bipedlab.three_link.kinematics import inverse_kinematics

    expected = inverse_kinematics(swing_foot=(0.3, 0.0), torso_angle=0.0)
    got = _array(answer, (3,), "q")
    if not np.allclose(got, expected, atol=1e-6):
        extra = " q1 and q2 have the right size but the wrong signs." if np.allclose(np.abs(got), np.abs(expected), atol=1e-6) else ""
        raise _Wrong(f"q = {np.round(got, 5).tolist()} is not the double-support pose.{extra}")
    return f"correct: q = {np.round(expected, 5).tolist()} (q2 = -q1, as in the course start)."


# ---------------------------------------------------------------------------------------------------------
# 02 dynamics


@_exercise(
    "02.mass_matrix_entry",
    "The entry M11 of the mass matrix (the stance-leg inertia about the foot) for the default parameters "
    "[kg m^2]: one number.",
    "When q1 turns, all three point masses move: the stance-leg mass at l1/2 and the swing-leg and torso "
    "masses, which ride on the hip at l1.",
)
def _mass_matrix_entry(answer):
    from bipedlab.three_link.dynamics import mass_matrix
    from bipedlab.params import DEFAULT_PARAMS as p

    expected = float(mass_matrix(np.zeros(3))[0, 0])
    got = _number(answer)
    if not math.isclose(got, expected, rel_tol=1e-6):
        extra = ""
        if math.isclose(got, p.m1 * (p.l1 / 2) ** 2, rel_tol=1e-6):
            extra = " That is the stance-leg mass alone."
        raise _Wrong(f"{got:.6g} kg m^2 is not M11.{extra}")
    return f"correct: M11 = {expected:.6g} kg m^2, the same for every q."


@_exercise(
    "02.potential_energy",
    "Write V(q): the potential energy [J] of the three point masses for the default parameters.",
    "V = g (m1 z1 + m2 z2 + m3 z3) with each mass at the middle of its link; the swing-leg mass hangs l2/2 "
    "below the hip along the swing leg.",
)
def _potential_energy(answer):
    from bipedlab.three_link.dynamics import potential_energy

    _compare_functions(lambda q: _call(answer, np.asarray(q)), lambda q: potential_energy(q), _probe_states(6, 21))
    return "correct."


@_exercise(
    "02.gravity_vector",
    "Write G(q) = dV/dq, the gravity vector of eq. 4 (3 numbers) for the default parameters.",
    "G is the gradient of V, and eq. 4 reads M q'' + C q' + G = B u. A flipped sign is the report's eq. 2 "
    "typo.",
)
def _gravity_vector(answer):
    from bipedlab.three_link.dynamics import gravity_vector

    def diagnose(got, expected, q):
        return "You have -G (the sign of the report's eq. 2)." if np.allclose(got, -expected) else ""

    _compare_functions(lambda q: _call(answer, np.asarray(q)), lambda q: gravity_vector(q), _probe_states(6, 22),
                       shape=(3,), diagnose=diagnose)
    return "correct: G = dV/dq."


# ---------------------------------------------------------------------------------------------------------
# 03 impact

REPORT_Q_MINUS = (math.pi / 6, -math.pi / 6, math.pi / 10)
REPORT_DQ_MINUS = (1.0, 0.2, 0.0)


@_exercise(
    "03.relabel",
    "q+ right after the impact at the report's state q- = [pi/6, -pi/6, pi/10] (3 numbers).",
    "The configuration does not move during the impact, but the legs swap names (eq. 5).",
)
def _relabel(answer):
    from bipedlab.three_link.impact import impact_map

    expected = impact_map(REPORT_Q_MINUS, REPORT_DQ_MINUS)[0]
    got = _array(answer, (3,), "q+")
    if not np.allclose(got, expected, atol=1e-9):
        extra = " That is q- unchanged." if np.allclose(got, REPORT_Q_MINUS) else ""
        raise _Wrong(f"q+ = {np.round(got, 4).tolist()} is not right.{extra}")
    return "correct: q+ = [q2-, q1-, q3-]."


@_exercise(
    "03.energy_loss",
    "The fraction of kinetic energy lost at the report's impact (q- above, dq- = [1, 0.2, 0]): a number "
    "between 0 and 1.",
    "Compute T- and T+ = T(q+, dq+) with the impact map; the loss is (T- - T+) / T-. Give a fraction, not "
    "a percentage.",
)
def _energy_loss(answer):
    from bipedlab.three_link.impact import kinetic_energy_loss

    expected = kinetic_energy_loss(REPORT_Q_MINUS, REPORT_DQ_MINUS)
    got = _number(answer)
    if not math.isclose(got, expected, rel_tol=1e-4):
        extra = " That looks like a percentage." if math.isclose(got, 100 * expected, rel_tol=1e-3) else ""
        raise _Wrong(f"{got:.6g} is not the loss.{extra}")
    return f"correct: {100 * expected:.2f} % of the kinetic energy is lost (report: 27.9 %)."


MAX_LOSS_DQ_MINUS = (1.0, 0.0, 0.0)  # the swing leg not rotating at impact (Figure 4 of notebook 03 uses [1, 0.2, 0])


@functools.cache
def _max_loss_alpha() -> tuple[float, float]:
    from scipy.optimize import minimize_scalar

    from bipedlab.three_link.impact import kinetic_energy_loss

    def loss(a):
        return kinetic_energy_loss([a, -a, REPORT_Q_MINUS[2]], MAX_LOSS_DQ_MINUS)

    res = minimize_scalar(lambda a: -loss(a), bounds=(0.01, math.pi / 2 - 0.01), method="bounded",
                          options={"xatol": 1e-10})
    return float(res.x), float(-res.fun)


@_exercise(
    "03.max_loss_alpha",
    "Impacts at q- = [a, -a, pi/10] (half inter-leg angle a) with the swing leg not rotating, "
    "dq- = [1, 0, 0]: which a in (0, pi/2) loses the largest fraction of kinetic energy? [rad], to 1e-3",
    "Scan kinetic_energy_loss over a, then refine (e.g. scipy.optimize.minimize_scalar on minus the loss); "
    "the maximum is inside the interval, and it moves with dq-.",
)
def _max_loss(answer):
    a_star, loss_star = _max_loss_alpha()
    got = _number(answer, "a")
    if abs(got - a_star) > 2e-3:
        extra = ""
        if math.isclose(got, loss_star, rel_tol=1e-2):
            extra = " That is the loss, not the angle."
        elif abs(got - 0.85) < 0.01:
            extra = " That is Figure 4's peak, for dq- = [1, 0.2, 0]."
        elif abs(got - math.degrees(a_star)) < 0.2:
            extra = " Give the angle in radians."
        raise _Wrong(f"a = {got:.4g} rad is not the maximiser.{extra}")
    return (f"correct: a* = {a_star:.4f} rad ({math.degrees(a_star):.1f} deg) loses {100 * loss_star:.1f} % "
            f"(for dq- = [1, 0.2, 0] the peak is near 0.85 rad).")


# ---------------------------------------------------------------------------------------------------------
# 04 integrators


@_exercise(
    "04.semi_implicit_euler",
    "Implement one semi-implicit Euler step step(f, t, x, dt) for x = [positions, velocities] and "
    "f(t, x) = [velocities, accelerations].",
    "Update the velocity first with the acceleration at the old state, then move the position with the "
    "NEW velocity (moving it with the old one is explicit Euler).",
)
def _semi_implicit(answer):
    from bipedlab.course.integrators import Oscillator
    from bipedlab.course.integrators import explicit_euler
    from bipedlab.course.integrators import semi_implicit_euler

    osc = Oscillator()

    def pendulum(t, x):  # a nonlinear second-order system, 2 positions
        return np.concatenate([x[2:], [-np.sin(x[0]) + 0.3 * x[3], -4.0 * x[1] * x[0] + np.cos(t)]])

    cases = [(osc.rhs, np.array([-5.0, 0.0]), 0.1), (osc.rhs, np.array([1.0, 2.0]), 0.3),
             (pendulum, np.array([0.3, -0.2, 0.5, 1.0]), 0.05)]
    for f, x, dt in cases:
        expected = semi_implicit_euler(f, 0.2, x, dt)
        got = _array(_call(answer, f, 0.2, x.copy(), dt), expected.shape, "your step")
        if not np.allclose(got, expected, rtol=1e-10, atol=1e-12):
            extra = " That is explicit Euler." if np.allclose(got, explicit_euler(f, 0.2, x, dt)) else ""
            raise _Wrong(f"from x = {x.tolist()} with dt = {dt} your step gives {np.round(got, 6).tolist()}, "
                         f"expected {np.round(expected, 6).tolist()}.{extra}")
    return "correct: velocity first, then the position with the new velocity."


@_exercise(
    "04.stability_limit",
    "The largest stable step dt of semi-implicit Euler on the course oscillator (m = 1, k = 5, d = 0) [s].",
    "One step multiplies x by a 2x2 amplification matrix G(dt); find where its eigenvalues leave the unit "
    "circle (the eigenvalues of the oscillator are +-i sqrt(5)).",
)
def _stability_limit(answer):
    from bipedlab.course.integrators import stability_limit

    expected = stability_limit("semi_implicit_euler")
    got = _number(answer, "dt")
    if not math.isclose(got, expected, rel_tol=1e-4):
        extra = " That is sqrt(20)/2 = sqrt(5), the eigenvalue's modulus, not a step." if math.isclose(got, math.sqrt(5), rel_tol=1e-3) else ""
        raise _Wrong(f"dt = {got:.6g} s is not the limit.{extra}")
    return f"correct: dt < {expected:.6f} s = 2/sqrt(5)."


def _rk4_measured_order() -> float:
    from bipedlab.course.integrators import Oscillator
    from bipedlab.course.integrators import convergence_order
    from bipedlab.course.integrators import integrate

    osc = Oscillator()
    dts = (0.1, 0.05, 0.025)
    errors = [np.max(np.abs(integrate("rk4", osc.rhs, osc.x0, dt, 5.0).x[-1] - osc.exact(5.0))) for dt in dts]
    return convergence_order(dts, errors)


@_exercise(
    "04.rk4_order",
    "Measure the order p of RK4's global error (error ~ C dt^p) on the oscillator up to t = 5 with "
    "dt = 0.1, 0.05, 0.025: one number.",
    "Halving dt divides the error by 2^p: p = log2(e(dt) / e(dt / 2)). The global error is one order below "
    "the local (per-step) error.",
)
def _rk4_order(answer):
    expected = _rk4_measured_order()
    got = _number(answer, "p")
    if abs(got - expected) > 0.15:
        extra = " That is the order of the local error." if abs(got - 5) < 0.2 else ""
        raise _Wrong(f"p = {got:.3g} is not what the errors show.{extra}")
    return f"correct: measured p = {expected:.2f} (RK4 is a fourth-order method)."


# ---------------------------------------------------------------------------------------------------------
# 05 virtual constraints


@_exercise(
    "05.outputs",
    "Write y(q): the two virtual-constraint outputs [y1, y2] of eq. 13 for the course torso lean alpha.",
    "y1 holds the torso at the lean alpha, y2 makes the swing leg mirror the stance leg (zero when "
    "q2 = -q1).",
)
def _outputs(answer):
    from bipedlab.controllers import VirtualConstraintPD

    c = VirtualConstraintPD()
    _compare_functions(lambda q: _call(answer, np.asarray(q)), lambda q: c.outputs(q, np.zeros(3))[0],
                       _probe_states(6, 51), shape=(2,))
    return "correct: y1 = q3 - alpha, y2 = -q2 - q1."


@_exercise(
    "05.reward",
    "The reward f of eq. 14 for the course gait with w = (1, 0.5, 0) and target 0.4 m/s (10 steps): "
    "one number.",
    "f = w1 |target - v| + w2 CoT - w3 d, with v the mean hip velocity of the last step and CoT = effort / d "
    "(use analyse(default_walk())).",
)
def _reward(answer):
    from bipedlab.optimization.pd_objective import GaitObjective, GaitParameters

    expected = GaitObjective(w1=1.0, w2=0.5, w3=0.0, target_velocity=0.4)(GaitParameters().to_vector())
    got = _number(answer, "f")
    if not math.isclose(got, expected, rel_tol=1e-6):
        raise _Wrong(f"f = {got:.6g} is not the reward.")
    return f"correct: f = {expected:.6g} (the CoT term dominates)."


HALF_METRE_TOLERANCE = 0.02  # [m/s]


@_exercise(
    "05.tune_for_half_metre",
    "Change the controller's gains or lean (a VirtualConstraintPD) so that the walker from the course start "
    "walks 10 steps at 0.5 m/s (last-step mean, +-0.02 m/s).",
    "The course gains walk at 0.87 m/s. The torso lean alpha sets the pace: the more the torso leans "
    "forward, the faster the walker falls into its steps. Try the gain panel of section 3.",
)
def _tune(answer):
    from bipedlab.analysis.metrics import analyse
    from bipedlab.controllers import VirtualConstraintPD
    from bipedlab.simulation.hybrid import COURSE_DQ0
    from bipedlab.simulation.hybrid import COURSE_Q0
    from bipedlab.simulation.hybrid import StopReason
    from bipedlab.simulation.hybrid import simulate

    if isinstance(answer, dict):
        answer = VirtualConstraintPD(**answer)
    if not isinstance(answer, VirtualConstraintPD):
        raise _Wrong(f"give a VirtualConstraintPD(...) (or a dict of its arguments), got {type(answer).__name__}.")
    m = analyse(simulate(COURSE_Q0, COURSE_DQ0, answer, 10))
    if m.status is not StopReason.COMPLETED:
        raise _Wrong(f"the walker does not take 10 steps ({m.status.value} after {m.num_steps}).")
    if abs(m.mean_velocity - 0.5) > HALF_METRE_TOLERANCE:
        raise _Wrong(f"it walks at {m.mean_velocity:.3f} m/s.")
    return f"correct: {m.mean_velocity:.3f} m/s over the last step, 10 steps."


@functools.cache
def _steps_to_shrink(factor: float = 1000.0) -> int:
    from bipedlab.analysis.limit_cycle import limit_cycle

    rho = limit_cycle().spectral_radius
    return int(math.ceil(math.log(factor) / -math.log(rho)))


@_exercise(
    "05.limit_cycle_steps",
    "From the spectral radius of the return map of the default gait: after how many steps has a small "
    "deviation shrunk 1000-fold (the linear estimate rho^n <= 1/1000)? An integer.",
    "A deviation is multiplied by about rho = max |lambda| per step: solve rho^n <= 1e-3 for the smallest "
    "integer n, n = ceil(log(1000) / -log(rho)).",
)
def _limit_cycle_steps(answer):
    expected = _steps_to_shrink()
    got = _number(answer, "n")
    if got != round(got):
        raise _Wrong(f"n = {got} is not an integer.")
    if int(round(got)) != expected:
        raise _Wrong(f"n = {int(round(got))} steps is not the estimate.")
    return f"correct: {expected} steps."



# ---------------------------------------------------------------------------------------------------------
# 06 virtual model control


@_exercise(
    "06.critical_stiffness",
    "The critical spring constants (k_h, k_s, k_t) [N/rad] of the three oscillators for the report's initial "
    "set, b = 100 N s/rad each, with the default masses and lengths (eq. 27): 3 numbers.",
    "Critical damping b_sys^2 = 4 m_sys k_sys with m_sys = m (l/2)^2, b_sys = b l and k_sys = k l -+ m g l / 2 "
    "gives k = b^2 / (m l) + m g / 2 for the inverted pendulums (hip: link 1, torso: link 3) and "
    "k = b^2 / (m l) - m g / 2 for the hanging swing leg (link 2).",
)
def _critical_stiffness(answer):
    from bipedlab.controllers.vmc import VMCOscillators
    from bipedlab.params import DEFAULT_PARAMS as p

    expected = np.array(VMCOscillators.report_initial().stiffnesses())
    got = _array(answer, (3,), "(k_h, k_s, k_t)")
    if not np.allclose(got, expected, rtol=1e-6):
        extra = ""
        bs = [b * b / (m * l) for b, m, l in ((100, p.m1, p.l1), (100, p.m2, p.l2), (100, p.m3, p.l3))]
        if np.allclose(got, bs, rtol=1e-6):
            extra = " That is b^2 / (m l) without the gravity term."
        elif np.allclose(got[[0, 2]], expected[[0, 2]], rtol=1e-6):
            extra = " The hip and torso are right: check the sign of the gravity term for the swing leg."
        elif np.allclose(got, [100.0**2 / m for m in (p.m1, p.m2, p.m3)], rtol=1e-6):
            extra = " That is b^2 / m, the k_sys / m_sys ratio's numerator, not the spring constant k."
        raise _Wrong(f"{np.round(got, 2).tolist()} N/rad are not the critical constants.{extra}")
    return f"correct: k = {np.round(expected, 1).tolist()} N/rad (the report's table prints these as k_sys)."


@_exercise(
    "06.pseudo_inverse",
    "The pseudo-inverse B+ of B = [[1, 0], [0, 1], [-1, -1]] (eq. 18): a 2 x 3 array.",
    "B+ = (B^T B)^-1 B^T for a B with independent columns; check that B+ B is the 2 x 2 identity.",
)
def _pseudo_inverse(answer):
    from bipedlab.controllers.vmc import B_PINV, INPUT_MATRIX

    got = _array(answer, B_PINV.shape, "B+")
    if not np.allclose(got, B_PINV, atol=1e-9):
        extra = ""
        if np.allclose(got, INPUT_MATRIX.T):
            extra = " That is B^T: B^T B is not the identity here."
        elif np.allclose(got, 3 * B_PINV):
            extra = " Right shape and pattern, but the factor (B^T B)^-1 brings a 1/3."
        elif np.allclose(got @ INPUT_MATRIX, np.eye(2), atol=1e-9):
            extra = " It is a left inverse (X B = I) but not the pseudo-inverse, which is the one whose rows lie in the range of B."
        raise _Wrong(f"{np.round(got, 4).tolist()} is not B+.{extra}")
    return "correct: B+ = 1/3 [[2, -1, -1], [-1, 2, -1]], and B B+ projects onto the torques that sum to zero."


VMC_EXERCISE_Q = (0.1, -0.25, 0.2)
VMC_EXERCISE_DQ = (0.5, 1.0, -1.0)


@_exercise(
    "06.vmc_torque",
    "The two hip torques u = B+ J^T F [N m] (eq. 18, before the +-30 N m clip) of the optimised set "
    "VMCOscillators() at q = [0.1, -0.25, 0.2], dq = [0.5, 1.0, -1.0]: 2 numbers.",
    "Get the key-point forces with VMCOscillators().task_forces(q, dq) (6 numbers) and the Jacobian with "
    "bipedlab.three_link.kinematics.task_space_jacobian(q) (6 x 3); tau = J^T F has 3 entries, and B+ maps it to the 2 "
    "motor torques.",
)
def _vmc_torque(answer):
    from bipedlab.controllers.vmc import B_PINV, VMCOscillators
    from bipedlab.three_link.kinematics import task_space_jacobian
    from bipedlab.params import DEFAULT_PARAMS as p

    vmc = VMCOscillators()
    expected = vmc.unclipped_torques(VMC_EXERCISE_Q, VMC_EXERCISE_DQ)
    got = _array(answer, (2,), "u")
    if not np.allclose(got, expected, rtol=1e-6, atol=1e-6):
        tau = task_space_jacobian(np.array(VMC_EXERCISE_Q)).T @ vmc.task_forces(VMC_EXERCISE_Q, VMC_EXERCISE_DQ)
        extra = ""
        if np.allclose(got, np.clip(expected, -p.torque_limit, p.torque_limit)):
            extra = " That is the clipped torque; the exercise asks for u before the clip."
        elif np.allclose(got, tau[:2]):
            extra = " That is the first two entries of J^T F: B+ is missing."
        elif np.allclose(got, B_PINV @ -tau):
            extra = " The sign is flipped."
        raise _Wrong(f"u = {np.round(got, 3).tolist()} N m is not the VMC torque.{extra}")
    inside = bool(np.all(np.abs(expected) <= p.torque_limit))
    return (f"correct: u = {np.round(expected, 2).tolist()} N m ({'inside' if inside else 'beyond'} the "
            f"+-{p.torque_limit:g} N m clip at this state).")


PUSH_EXERCISE_STEP = 5
PUSH_EXERCISE_TOLERANCE = 3.0  # [N]


@functools.cache
def _pd_push_threshold() -> float:
    from bipedlab.controllers import VirtualConstraintPD
    from bipedlab.analysis.robustness import push_threshold
    from bipedlab.analysis.robustness import step_midpoint
    from bipedlab.simulation.hybrid import default_walk

    onset = step_midpoint(default_walk(PUSH_EXERCISE_STEP), PUSH_EXERCISE_STEP)
    return push_threshold(VirtualConstraintPD(), +1, onset=onset, max_force=400.0, tol=0.25, grid=41,
                          workers=1).threshold


@_exercise(
    "06.pd_push",
    "The largest forward push F_x [N] on the hip, for 0.2 s from the midpoint of step 5, that the course's PD "
    "gait (VirtualConstraintPD(), course start) survives, to +-3 N. Survived: 10 impacts after the push, no fall.",
    "Simulate with push=Push((F, 0), start=onset) and count the impacts after onset + 0.2 s; bisect on F "
    "between a force that is survived and one that is not (bipedlab.analysis.robustness.step_midpoint gives the onset). "
    "The PD gait is far less robust than the VMC set.",
)
def _pd_push(answer):
    expected = _pd_push_threshold()
    got = _number(answer, "F")
    if abs(got - expected) > PUSH_EXERCISE_TOLERANCE:
        extra = " Is that the VMC set's threshold?" if got > 80 else ""
        extra += " A pull is negative; the exercise asks for a push (F_x > 0)." if got < 0 else ""
        raise _Wrong(f"F = {got:.1f} N is not the threshold.{extra}")
    return f"correct: the PD gait survives pushes up to about {expected:.0f} N at that onset."


# ---------------------------------------------------------------------------------------------------------
# 07 continuous model


@functools.cache
def _ground_force_law():
    """The package's ground force of eq. 49 (saturated) as a function (z, xdot, zdot) -> (f_x, f_z), default
    continuous parameters."""
    import sympy as sp

    from bipedlab import continuous as cm

    force, (z, xd, zd) = cm.symbolic_ground_force()
    values = dict(zip(cm.symbols()[5], cm.DEFAULT_CONTINUOUS_PARAMS.contact_args()))
    f = sp.lambdify((z, xd, zd), force.subs(values), "numpy")
    return lambda x: np.asarray(f(*x), dtype=float).reshape(2)


CONTACT_PROBES = (
    (-0.002, 0.01, -0.05),   # in the ground, sinking slowly
    (-0.003, 0.0, -0.2),     # sinking fast: the damper saturates at 5000 N
    (-0.002, 0.2, 0.05),     # rising: the one-sided damper is off
    (0.002, 0.1, -0.05),     # 2 mm above the ground: the sigmoids already act
    (-0.004, -1.0, 0.0),     # sliding backwards: f_x saturates
)


@_exercise(
    "07.contact_force",
    "Write f(z, xdot, zdot) -> (f_x, f_z): the ground force [N] of eq. 49 on a foot at height z [m] with "
    "velocity (xdot, zdot) [m/s], with k = 100, d_x = 1e4, d_z = 1e5, alpha = beta = gamma = 1000 and each "
    "component saturated at +-5000 N.",
    "f_x = -d_x xdot / (1 + e^(alpha z)); f_z = -k e^(-beta z) z - d_z min(zdot, 0) / (1 + e^(gamma z)) "
    "(eq. 49: the damper only acts while the foot moves down); then clip each component to [-5000, 5000].",
)
def _contact_force(answer):
    if not callable(answer):
        raise _Wrong(f"expected a function f(z, xdot, zdot), got {type(answer).__name__}.")
    law = _ground_force_law()

    def diagnose(got, expected, x):
        z, xd, zd = x
        if np.any(np.abs(got) > 5000 + 1e-6):
            return "The saturation at +-5000 N is missing."
        if zd > 0 and not np.isclose(got[1], expected[1]):
            return "While the foot rises the damper is off (eq. 49, min(zdot, 0)); that is eq. 46's two-sided damper."
        if np.allclose(got, -expected):
            return "The signs are flipped: the ground pushes up (f_z > 0) on a foot below z = 0."
        return ""

    for x in CONTACT_PROBES:
        expected = law(x)
        got = _array(_call(answer, *x), (2,), "f(z, xdot, zdot)")
        if not np.allclose(got, expected, rtol=1e-6, atol=1e-6):
            extra = diagnose(got, expected, x)
            raise _Wrong(f"at (z, xdot, zdot) = {list(x)} your f gives {np.round(got, 3).tolist()} N, expected "
                         f"{np.round(expected, 3).tolist()} N.{' ' + extra if extra else ''}")
    return "correct: eq. 49 with the saturation (the code writes min and clip with |.|, one expression for numpy and CasADi)."


DET_EXERCISE_Q = (0.0, 0.45, 0.3, 0.3, 0.3)


@_exercise(
    "07.mass_matrix_determinant",
    "det M of the continuous model at q = [x_g, z_g, q1, q2, q3] = [0, 0.45, 0.3, 0.3, 0.3], for the report's "
    "point masses and for rods (I = m l^2 / 12): 2 numbers [det_point, det_rods].",
    "All three links are parallel at this q. With point masses the hip can slide across the links without "
    "moving any mass; use bipedlab.continuous.mass_matrix(q, params) with REPORT_PARAMS and "
    "DEFAULT_CONTINUOUS_PARAMS.",
)
def _det_mass_matrix(answer):
    from bipedlab import continuous as cm

    point = cm.mass_matrix_determinant(DET_EXERCISE_Q, cm.REPORT_PARAMS)
    rods = cm.mass_matrix_determinant(DET_EXERCISE_Q, cm.DEFAULT_CONTINUOUS_PARAMS)
    got = _array(answer, (2,), "[det_point, det_rods]")
    scale = abs(rods)
    if abs(got[0] - point) > 1e-6 * scale:
        raise _Wrong(f"det_point = {got[0]:.6g} is not right: what do parallel links do to a point-mass model?")
    if not math.isclose(got[1], rods, rel_tol=1e-6):
        extra = " That is the point-mass value." if abs(got[1]) < 1e-6 * scale else ""
        raise _Wrong(f"det_rods = {got[1]:.6g} is not right.{extra}")
    return f"correct: det M = 0 with point masses (singular), {rods:.4g} with rods."


@functools.cache
def _stiff_state_and_limit() -> tuple[float, float]:
    from bipedlab.course.integrators import stability_limit
    from bipedlab import continuous as cm

    x = cm.standing_state(cm.DEFAULT_CONTINUOUS_PARAMS, q_legs=0.15)
    x[6] = -0.01  # sinking at 1 cm/s
    eig = np.linalg.eigvals(cm.dynamics_jacobian(x, None, cm.DEFAULT_CONTINUOUS_PARAMS))
    fastest = complex(eig[np.argmax(np.abs(eig))])
    return abs(fastest), stability_limit("rk4", fastest)


@_exercise(
    "07.rk4_step_limit",
    "The robot standing with the legs at +-0.15 rad (standing_state(q_legs=0.15)), sinking at 1 cm/s (x[6] = "
    "-0.01): the largest RK4 step [s] that is stable on the fastest eigenvalue of the dynamics Jacobian.",
    "Take the eigenvalue of largest modulus of cm.dynamics_jacobian(x) and find where RK4's amplification "
    "|1 + z + z^2/2 + z^3/6 + z^4/24|, z = lambda dt, reaches 1 (notebook 04's stability_limit does it); on "
    "the negative real axis that is |lambda| dt = 2.785.",
)
def _rk4_step_limit(answer):
    modulus, expected = _stiff_state_and_limit()
    got = _number(answer, "dt")
    if not math.isclose(got, expected, rel_tol=0.01):
        extra = ""
        if math.isclose(got, 2.0 / modulus, rel_tol=0.02):
            extra = " 2 / |lambda| is explicit Euler's limit; RK4's stability region reaches further."
        elif math.isclose(got, 1.0 / modulus, rel_tol=0.02):
            extra = " 1 / |lambda| is the fastest time constant, not a step limit."
        elif math.isclose(got, 1000 * expected, rel_tol=0.01):
            extra = " That looks like milliseconds; give seconds."
        raise _Wrong(f"dt = {got:.4g} s is not the limit.{extra}")
    return (f"correct: |lambda| = {modulus:.0f} 1/s, so RK4 needs dt < {1000 * expected:.3f} ms, far below the 1-2 ms one "
            f"would like: the contact law is stiff.")

__all__ = ["Exercise", "Feedback", "check", "evaluate", "exercises"]
