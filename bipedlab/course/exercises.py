"""Self-checking exercises for the notebooks: ``check("01.jacobian_entry", answer)`` prints ✔ or ✘ with a hint.

Every notebook ends with a few exercises in the spirit of the course's questions. The student writes code in
a marked cell (a stub: ``answer = ...`` or a function whose body is ``...`` / ``raise NotImplementedError``)
and runs the check cell below it:

    >>> from bipedlab.course.exercises import check
    >>> check("03.loss_at_double_speed", ...)
    … 03.loss_at_double_speed: not attempted yet (replace the ... in the cell above with your answer)

The checks compare with the package's own functions (``bipedlab.three_link.kinematics``, ``dynamics``, ``impact``,
``integrators``, ``simulate``, ``optimize``, ``limit_cycle``, ``controllers.vmc``, ``robustness``,
``analysis.energetics``, ``analysis.contact``, ``continuous``): one source for every formula. A check never
shows a traceback: an exception in the student's code is reported in one line, with the hint.

Some exercises are **predictions**: the task asks what will happen before the student runs it ("does the
clearance gain grow or shrink with the step length?") and takes a simple answer, a choice string such as
"grow" or a number with a stated tolerance. Their judge runs the simulation (or the model) at check time,
each in well under a second once the package's models are built, and its feedback, right or wrong, gives
the measured values and the physics that explains them.

:func:`evaluate` returns the verdict as a :class:`Feedback` instead of printing it (the tests use it).
:func:`exercises` lists the exercises of a notebook; reference solutions are in the repository's tests.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Callable, NamedTuple

import numpy as np

from bipedlab.course.answer_record import publish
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
    """One exercise: its key ("NN.name"), a one-line task, the judge, the hint shown when it is wrong and its
    weight in a grade (``python -m bipedlab grade``: the points a correct answer earns)."""

    key: str
    task: str
    judge: Callable[[Any], str]  # returns the success message; raises _Wrong / _NotAttempted
    hint: str
    weight: float = 1.0


_REGISTRY: dict[str, Exercise] = {}


def _exercise(key: str, task: str, hint: str, weight: float = 1.0):
    def register(judge):
        _REGISTRY[key] = Exercise(key, task, judge, hint, weight)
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
    """Print ✔ (correct), ✘ with a hint (wrong), or "not attempted yet" for exercise ``key``.

    While a notebook is being graded it also publishes the answer for the grader
    (:func:`bipedlab.course.answer_record.publish`), which judges it again in a fresh process."""
    print(evaluate(key, answer))
    publish(key, answer)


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


def _choice(answer, options: tuple[str, ...], what="the prediction") -> str:
    """A prediction given as one of ``options`` (a string; case and surrounding spaces ignored)."""
    listed = ", ".join(repr(option) for option in options)
    if not isinstance(answer, str):
        raise _Wrong(f"{what} should be one of {listed} (a string), got {type(answer).__name__}.")
    choice = answer.strip().lower()
    if choice not in options:
        raise _Wrong(f"{what} {answer!r} is not one of {listed}.")
    return choice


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


CLEARANCE_LEANS = (0.1, 0.3)
"""Torso leans alpha [rad] of two course PD gaits (VirtualConstraintPD(alpha=...), 10 steps from the course
start): steps of about 0.29 m and 0.39 m, both walking."""
SAME_CHANGE = 0.01
"""A relative change below this counts as "same" in a prediction of a trend [-]."""


class ClearanceOfGait(NamedTuple):
    """The clearance gain of one "03.clearance_vs_step_length" gait, from its energy books."""

    step_length: float  # mean step length [m]
    gain_per_impact: float  # mean clearance gain per impact [J]
    equivalent_slope: float  # the downhill slope that would give the same energy, all impacts [deg]


@functools.cache
def _clearance_by_step_length() -> tuple[ClearanceOfGait, ...]:
    """The CLEARANCE_LEANS gaits' clearance, shortest steps first (the first, pseudo step of the course
    start left out of the means)."""
    from bipedlab.analysis.energetics import energy_balance
    from bipedlab.controllers import VirtualConstraintPD
    from bipedlab.simulation.hybrid import COURSE_DQ0, COURSE_Q0, simulate

    gaits = []
    for lean in CLEARANCE_LEANS:
        books = energy_balance(simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(alpha=lean), 10))
        impacts = np.isfinite(books.step_length[1:])
        gaits.append(ClearanceOfGait(float(np.mean(books.step_length[1:][impacts])),
                                     float(np.mean(books.clearance_gain[1:][impacts])),
                                     math.degrees(books.equivalent_slope)))
    return tuple(sorted(gaits))


def _trend(before: float, after: float, rising: str, falling: str, same: str = "same") -> str:
    """The word for how ``after`` compares with ``before``: ``rising``, ``falling`` or ``same`` (a relative
    change within SAME_CHANGE)."""
    change = (after - before) / abs(before)
    return same if abs(change) < SAME_CHANGE else rising if change > 0 else falling


@_exercise(
    "03.clearance_vs_step_length",
    "Predict before you run it: the course PD walker with a longer step (torso lean alpha = 0.3 rad instead "
    "of 0.1 rad). Does the clearance gain per impact (the energy books' V(q+) - V(q-)) grow, shrink or stay "
    "the same? \"grow\", \"shrink\" or \"same\".",
    "The impact event fires at z_swf = -(0.01 cos q1- + 1e-4) m and the relabelling lifts the whole robot "
    "back to z = 0: what happens to cos q1- when the legs are further apart at impact?",
)
def _clearance_vs_step_length(answer):
    got = _choice(answer, ("grow", "shrink", "same"))
    short, long = _clearance_by_step_length()
    expected = _trend(short.gain_per_impact, long.gain_per_impact, "grow", "shrink")
    measured = (f"{short.gain_per_impact:.3f} J per impact with {short.step_length:.3f} m steps, "
                f"{long.gain_per_impact:.3f} J with {long.step_length:.3f} m steps")
    why = ("The robot is lifted by the depth at which the event catches the foot, 0.01 cos q1- + 1e-4 m: the "
           "wider the legs at impact, the larger q1- and the shallower the catch, so each impact gains a little "
           "less, and per metre walked the invisible staircase flattens even more (equivalent slope "
           f"{short.equivalent_slope:.2f} deg against {long.equivalent_slope:.2f} deg).")
    if got != expected:
        raise _Wrong(f"{got!r} is not what the simulation gives: {measured}. {why}")
    return f"correct: it {expected}s, {measured}. {why}"


@functools.cache
def _loss_at_speeds() -> tuple[float, float]:
    """The kinetic-energy fraction lost at the report's impact, at dq- and at 2 dq- (eq. 5-8)."""
    from bipedlab.three_link.impact import kinetic_energy_loss

    return (kinetic_energy_loss(REPORT_Q_MINUS, REPORT_DQ_MINUS),
            kinetic_energy_loss(REPORT_Q_MINUS, 2 * np.array(REPORT_DQ_MINUS)))


@_exercise(
    "03.loss_at_double_speed",
    "Predict before you compute it: the report's impact (q- = [pi/6, -pi/6, pi/10]) with every velocity "
    "doubled, dq- = [2, 0.4, 0] instead of [1, 0.2, 0]. Is the FRACTION of the kinetic energy lost larger, "
    "smaller or the same? \"larger\", \"smaller\" or \"same\".",
    "Look at eq. 8: how does dq+ depend on dq-? And how does the kinetic energy T = dq^T M dq / 2 scale when "
    "all velocities double?",
)
def _loss_at_double_speed(answer):
    got = _choice(answer, ("larger", "smaller", "same"))
    slow, fast = _loss_at_speeds()
    expected = _trend(slow, fast, "larger", "smaller")
    measured = f"{100 * slow:.2f} % lost at dq-, {100 * fast:.2f} % at 2 dq-"
    why = ("The impact map is linear in the velocities, dq+ = (A+)^-1 A- dq- (eq. 8), so T- and T+ both grow "
           "with the square of the speed and their ratio does not change; only the pose and the direction of "
           "dq- set the fraction (Figure 4).")
    if got != expected:
        raise _Wrong(f"{got!r} is not what the impact map gives: {measured}. {why}")
    return f"correct: the {expected}, {measured}. {why}"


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


EULER_DAMPED_OSCILLATOR = {"m": 1.0, "d": 1.0, "k": 5.0}
"""The course oscillator with damping d = 1 N s/m (explicit Euler has no stable step on the undamped one)."""
EULER_FACTOR_TOLERANCE = 0.02


@functools.cache
def _euler_limits() -> tuple[float, float]:
    """Explicit Euler's largest stable step on EULER_DAMPED_OSCILLATOR and on it with k doubled [s]."""
    from bipedlab.course.integrators import Oscillator, stability_limit

    base = Oscillator(**EULER_DAMPED_OSCILLATOR)
    stiffer = Oscillator(**{**EULER_DAMPED_OSCILLATOR, "k": 2 * base.k})
    return stability_limit("explicit_euler", base), stability_limit("explicit_euler", stiffer)


@_exercise(
    "04.euler_limit_vs_stiffness",
    "Predict before you compute it: explicit Euler on the damped oscillator m = 1, d = 1, k = 5. When the "
    "stiffness doubles (k = 10), the largest stable step dt is multiplied by which factor? One number (+-0.02).",
    "Explicit Euler multiplies each mode by 1 + lambda dt and is stable while |1 + lambda dt| <= 1, a disc "
    "of radius 1 around -1: where do the eigenvalues of m s^2 + d s + k = 0 go when k doubles, and when do "
    "they leave that disc?",
)
def _euler_limit_vs_stiffness(answer):
    got = _number(answer, "the factor")
    base, stiffer = _euler_limits()
    expected = stiffer / base
    measured = f"dt < {base:.4f} s at k = 5, dt < {stiffer:.4f} s at k = 10: a factor {expected:.3f}"
    why = ("For an underdamped mode lambda = -sigma +- i beta, |1 + lambda dt| <= 1 means "
           "dt <= 2 sigma / |lambda|^2 = (d/m) / (k/m) = d / k: the damping sigma = d / 2m does not change with "
           "k while |lambda|^2 = k/m doubles, so the limit goes like 1/k, not like 1/omega = sqrt(m/k).")
    if abs(got - expected) > EULER_FACTOR_TOLERANCE:
        extra = ""
        if abs(got - 1 / math.sqrt(2)) < EULER_FACTOR_TOLERANCE:
            extra = (" 1/sqrt(2) is how 1/omega scales: that is the rule of semi-implicit Euler's and RK4's "
                     "limits on the undamped oscillator (2/omega, 2 sqrt(2)/omega), not of explicit Euler's.")
        elif got > 1:
            extra = " A stiffer spring has faster modes: it never allows a larger step."
        raise _Wrong(f"a factor {got:.3g} is not what stability_limit finds: {measured}.{extra} {why}")
    return f"correct: {measured}. {why}"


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



STEADY_STEPS = 3
"""The last steps of default_walk() averaged in "05.where_the_clearance_goes" (the gait is periodic there)."""


class SteadyStepBooks(NamedTuple):
    """The energy books of a steady step of the default walk, means over its last STEADY_STEPS steps [J]."""

    motor_work: float  # W_motor, net
    clearance_gain: float  # Delta V_clearance
    impact_loss: float  # Delta T_impact
    energy_change: float  # Delta E


@functools.cache
def _steady_step_books() -> SteadyStepBooks:
    """The energy books of default_walk(), trapezoidal motor work (about 1e-3 J per step)."""
    from bipedlab.analysis.energetics import energy_balance
    from bipedlab.simulation.hybrid import default_walk

    books = energy_balance(default_walk())
    last = slice(-STEADY_STEPS, None)
    return SteadyStepBooks(float(np.mean(books.motor_work[last])), float(np.mean(books.clearance_gain[last])),
                           float(np.mean(books.impact_loss[last])), float(np.mean(books.energy_change[last])))


@_exercise(
    "05.where_the_clearance_goes",
    "Predict before you compute it: in a steady step of the default walk (its last steps), which is larger, "
    "the motors' net work W_motor or the kinetic energy the impact absorbs, Delta T_impact? \"motor work\", "
    "\"impact loss\" or \"equal\".",
    "The books of every step read W_motor + Delta V_clearance - Delta T_impact = Delta E. What is Delta E over "
    "one period of a periodic gait?",
)
def _where_the_clearance_goes(answer):
    got = _choice(answer, ("motor work", "impact loss", "equal"))
    books = _steady_step_books()
    expected = _trend(books.impact_loss, books.motor_work, "motor work", "impact loss", "equal")
    measured = (f"per steady step W_motor = {books.motor_work:.2f} J, Delta V_clearance = "
                f"{books.clearance_gain:.2f} J, Delta T_impact = {books.impact_loss:.2f} J, Delta E = "
                f"{books.energy_change:+.3f} J")
    why = ("Over a period of a periodic gait Delta E = 0, so the impact absorbs the motors' net work plus the "
           f"clearance: the motors pay only {100 * books.motor_work / books.impact_loss:.0f} % of what the impacts "
           "destroy, and the invisible staircase pays the rest. That is where the clearance energy goes; on "
           "level ground the motors must pay all of it.")
    if got != expected:
        raise _Wrong(f"{got!r} is not what the energy books give: {measured}. {why}")
    return f"correct: the {expected} is larger, {measured}. {why}"


# ---------------------------------------------------------------------------------------------------------
# 06 virtual model control


SAMPLE_PERIODS_MS = (1, 5, 20, 50)
"""The sample periods [ms] offered in the prediction of "06.sample_period"."""
SAMPLED_WALK_IMPACTS = 30


@functools.cache
def _sampled_walks() -> tuple[tuple[int, bool, int], ...]:
    """(period [ms], walked all SAMPLED_WALK_IMPACTS impacts, impacts made) of the optimised VMC set under
    SampledControl at each of SAMPLE_PERIODS_MS, from the course start."""
    from bipedlab.controllers.vmc import VMCOscillators
    from bipedlab.simulation.hybrid import COURSE_DQ0, COURSE_Q0, StopReason, simulate
    from bipedlab.simulation.inputs import SampledControl

    rows = []
    for period in SAMPLE_PERIODS_MS:
        run = simulate(COURSE_Q0, COURSE_DQ0, VMCOscillators(), SAMPLED_WALK_IMPACTS,
                       sampling=SampledControl(period=period / 1000))
        rows.append((period, run.status is StopReason.COMPLETED, run.num_impacts))
    return tuple(rows)


def _oscillator_time_constants_ms() -> tuple[float, ...]:
    """tau = 2 m_sys / b_sys [ms] of the optimised set's three oscillators (eq. 20-21)."""
    from bipedlab.controllers.vmc import GRAVITY_SIGN, VMCOscillators, equivalent_oscillator
    from bipedlab.params import DEFAULT_PARAMS as p

    vmc = VMCOscillators()
    taus = []
    for b, m, l, sign in zip((vmc.b_h, vmc.b_s, vmc.b_t), (p.m1, p.m2, p.m3), (p.l1, p.l2, p.l3), GRAVITY_SIGN):
        m_sys, b_sys, _ = equivalent_oscillator(b, m, l, p.g, sign)
        taus.append(2000 * m_sys / b_sys)
    return tuple(taus)


@_exercise(
    "06.sample_period",
    "Predict before you run it: the optimised set VMCOscillators() evaluated every T_s and held in between "
    "(simulate(..., sampling=SampledControl(period=T_s)), 30 impacts from the course start). Which is the "
    "longest of T_s = 1, 5, 20, 50 ms with which it still walks? The period in ms.",
    "A torque held for T_s acts on a state that is on average T_s / 2 old; compare with the time constants "
    "tau = 2 m_sys / b_sys of the critically damped oscillators (section 3).",
)
def _sample_period(answer):
    got = _number(answer, "T_s [ms]")
    rows = _sampled_walks()
    walking = [period for period, walked, _ in rows if walked]
    expected = max(walking)
    taus = _oscillator_time_constants_ms()
    measured = ", ".join(f"{period} ms: {'walks' if walked else f'falls after {n} impacts'}"
                         for period, walked, n in rows)
    why = (f"The oscillators are critically damped with time constants tau = {min(taus):.1f}-{max(taus):.1f} ms. "
           "A zero-order hold delays the feedback by about T_s / 2, and a loop shaped to settle within tau "
           "tolerates a delay small against tau, not one comparable to it: digital control must sample several "
           "times faster than the fastest time constant it shapes.")
    if got not in SAMPLE_PERIODS_MS:
        extra = " That looks like seconds; give milliseconds." if got * 1000 in SAMPLE_PERIODS_MS else ""
        raise _Wrong(f"T_s = {got:g} ms is not one of {list(SAMPLE_PERIODS_MS)} ms.{extra}")
    if got != expected:
        raise _Wrong(f"{got:g} ms is not the longest period that walks ({measured}). {why}")
    return f"correct: {expected} ms ({measured}). {why}"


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


FRICTION_PUSH_FORCE = 40.0
"""[N] a forward push on the PD walker below its threshold of about 44 N ("06.pd_push")."""
FRICTION_WALK_STEPS = 8


class PushedFriction(NamedTuple):
    """What the pinned stance foot of the PD walker needs under the "06.push_friction" push."""

    peak_after: float  # the largest |F_x| / F_z from the push on [-]
    peak_time: float  # when [s]
    min_normal_after: float  # the smallest F_z from the push on [N]
    peak_before: float  # the largest |F_x| / F_z before it, after the course's first, pseudo step [-]
    shortest_step_after: float  # the shortest time between two impacts after the push's onset [s]


@functools.cache
def _friction_after_push() -> PushedFriction:
    """contact_feasibility of the PD walker pushed with FRICTION_PUSH_FORCE at the "06.pd_push" onset,
    FRICTION_WALK_STEPS steps from the course start."""
    from bipedlab.analysis.contact import contact_feasibility
    from bipedlab.analysis.robustness import step_midpoint
    from bipedlab.controllers import VirtualConstraintPD
    from bipedlab.simulation.hybrid import COURSE_DQ0, COURSE_Q0, default_walk, simulate
    from bipedlab.simulation.inputs import Push

    onset = step_midpoint(default_walk(PUSH_EXERCISE_STEP), PUSH_EXERCISE_STEP)
    push = Push((FRICTION_PUSH_FORCE, 0.0), start=onset)
    run = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), FRICTION_WALK_STEPS, push=push)
    contact = contact_feasibility(run, push=push).from_step(1)
    after = contact.t >= onset
    ratio = contact.friction_ratio
    peak = int(np.argmax(np.where(after, ratio, -np.inf)))
    return PushedFriction(peak_after=float(ratio[peak]), peak_time=float(contact.t[peak]),
                          min_normal_after=float(np.min(contact.force[after, 1])),
                          peak_before=float(np.max(ratio[~after])),
                          shortest_step_after=float(np.min(np.diff(run.impact_times[run.impact_times >= onset]))))


@_exercise(
    "06.push_friction",
    "Predict before you run it: the course PD walker survives a 40 N forward push (0.2 s from the midpoint "
    "of step 5, as in Exercise 3). From the push on, does its pinned stance foot ever need more friction than "
    "rubber on concrete, |F_x| / F_z > mu = 0.8 (contact_feasibility)? \"yes\" or \"no\".",
    "Surviving is a statement about the pinned model; the floor must also supply F = m a_c - m g - F_push. "
    "What does the walker do in the steps right after the push, and what horizontal force does that take?",
)
def _push_friction(answer):
    from bipedlab.analysis.contact import RUBBER_ON_CONCRETE

    got = _choice(answer, ("yes", "no"))
    needs = _friction_after_push()
    expected = "yes" if needs.peak_after > RUBBER_ON_CONCRETE else "no"
    measured = (f"after the {FRICTION_PUSH_FORCE:g} N push |F_x| / F_z peaks at {needs.peak_after:.2f} (t = "
                f"{needs.peak_time:.2f} s) with F_z >= {needs.min_normal_after:.0f} N; before it the gait needs at "
                f"most {needs.peak_before:.2f}")
    why = (f"The pushed walker stumbles into quick, short steps (the shortest {1000 * needs.shortest_step_after:.0f} "
           "ms), and in each the stance foot must brake or redirect the body's extra forward momentum with a "
           "horizontal force comparable to the normal one: surviving in the pinned model is not the same as "
           "standing on a real floor, where the foot would slip.")
    if got != expected:
        raise _Wrong(f"{got!r} is not what contact_feasibility gives: {measured} (mu = {RUBBER_ON_CONCRETE}). {why}")
    return f"correct: {expected}, {measured} (mu = {RUBBER_ON_CONCRETE}). {why}"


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


STIFF_LEG_ANGLE = 0.15
"""[rad] the legs at +-this angle in the stiff state of "07.rk4_step_limit" (standing_state(q_legs=...))."""
STIFF_SINK_RATE = -0.01
"""[m/s] the stiff state's vertical velocity x[6]: sinking, so the one-sided damper of eq. 49 acts."""


@functools.cache
def _stiff_state_and_limit(params=None) -> tuple[float, float]:
    """(|lambda| [1/s] of the fastest eigenvalue of the dynamics Jacobian, RK4's step limit on it [s]) for the
    robot standing with the legs at +-STIFF_LEG_ANGLE and sinking at STIFF_SINK_RATE, on ``params`` (default:
    the default continuous parameters)."""
    from bipedlab.course.integrators import stability_limit
    from bipedlab import continuous as cm

    params = cm.DEFAULT_CONTINUOUS_PARAMS if params is None else params
    x = cm.standing_state(params, q_legs=STIFF_LEG_ANGLE)
    x[6] = STIFF_SINK_RATE
    eig = np.linalg.eigvals(cm.dynamics_jacobian(x, None, params))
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


GROUND_FACTOR_TOLERANCE = 0.05


@functools.cache
def _step_limit_factors() -> tuple[float, float, float]:
    """RK4's step limit on the "07.rk4_step_limit" state with the ground spring k doubled and with the
    damper d_z doubled, each divided by the limit on the default ground; then the fastest |lambda| on the
    default ground [1/s]."""
    from bipedlab import continuous as cm

    ground = cm.DEFAULT_CONTINUOUS_PARAMS
    modulus, base = _stiff_state_and_limit()
    factor_k = _stiff_state_and_limit(ground.replace(k=2 * ground.k))[1] / base
    factor_dz = _stiff_state_and_limit(ground.replace(d_z=2 * ground.d_z))[1] / base
    return factor_k, factor_dz, modulus


@_exercise(
    "07.ground_step_limit_factors",
    "Predict before you compute it: on the state of Exercise 2 (legs at +-0.15 rad, sinking at 1 cm/s), by "
    "which factor does RK4's largest stable step change when the ground's spring k doubles, and by which "
    "when its damper d_z doubles? Two numbers [factor_k, factor_dz] (+-0.05 each).",
    "The step limit is 2.785 / |lambda| for the fastest real eigenvalue. Which term of eq. 49 makes that "
    "eigenvalue so fast: a spring (rate sqrt(k / m)) or a damper (rate d / m)?",
)
def _ground_step_limit_factors(answer):
    got = _array(answer, (2,), "[factor_k, factor_dz]")
    factor_k, factor_dz, modulus = _step_limit_factors()
    expected = np.array([factor_k, factor_dz])
    measured = (f"factors {factor_k:.3f} (k doubled) and {factor_dz:.3f} (d_z doubled), from |lambda| = "
                f"{modulus:.0f} 1/s")
    why = ("The fastest mode is not an oscillation on the ground's spring (doubling k leaves it where it is) but "
           "the foot's velocity dying out on the damper, lambda ~ -d_z / m_eff: its rate, and so the step limit "
           "2.785 / |lambda|, follows d_z, close to a factor 1/2 when d_z doubles.")
    if np.any(np.abs(got - expected) > GROUND_FACTOR_TOLERANCE):
        extra = ""
        if np.any(np.abs(got - 1 / math.sqrt(2)) < GROUND_FACTOR_TOLERANCE):
            extra = " 1/sqrt(2) is the rule of a spring, omega = sqrt(k / m); a damper's rate is d / m."
        elif np.all(np.abs(got[::-1] - expected) <= GROUND_FACTOR_TOLERANCE):
            extra = " The two are swapped."
        raise _Wrong(f"{np.round(got, 3).tolist()} is not what the eigenvalues give: {measured}.{extra} {why}")
    return f"correct: {measured}. {why}"


FLOOR_OUTCOMES = ("walks", "falls")
"""The answers of "07.first_gait_on_coulomb_floor": it walks on for the whole run, or it falls within it."""


class GaitOnFloor(NamedTuple):
    """The first walking formulation (``WalkingNMPC(**FIRST_WALKING, v_target=...)``) on the report's floor and on a Coulomb floor,
    from the stored lever runs of ``benchmarks/nmpc_closed_loop_runs.py --levers`` (docs/results/nmpc_runs.json)."""

    need: float  # the largest |f_x| / f_z a loaded foot drew from the report's floor [-]
    mu: float  # the Coulomb floor's friction coefficient, from the package's COULOMB_PARAMS [-]
    speed: float  # the target speed of the runs [m/s]
    first_steps: int  # forward steps on the report's floor
    duration: float  # how long the run on the report's floor lasted (the duration asked; it completed) [s]
    outcome: str  # what the run on the Coulomb floor did: one of FLOOR_OUTCOMES
    end: float  # when the run on the Coulomb floor ended [s]
    steps: int  # its forward steps
    slip_time: float | None  # when the slip rule fired on the Coulomb floor [s], None if it did not
    flight_fraction: float  # its fraction of samples with no foot loaded [-]
    first_flight_fraction: float  # the same on the report's floor [-]
    converged: float  # its percentage of converged solves [%]


@functools.cache
def _first_gait_on_coulomb_floor() -> GaitOnFloor:
    """The two stored lever runs "first" (the report's floor) and "coulomb" (the same controller, the plant on
    COULOMB_PARAMS), read at check time; mu from the package. The outcome: "falls" when the fall rule or the
    slip rule fired on the Coulomb floor."""
    from bipedlab.continuous.params import COULOMB_PARAMS
    from bipedlab.course.results import load_result

    stored = load_result("nmpc_runs").results
    first, coulomb = stored["levers"]["first"], stored["levers"]["coulomb"]
    return GaitOnFloor(need=first["peak_friction_ratio"], mu=COULOMB_PARAMS.friction_coefficient,
                       speed=stored["levers_at_m_s"], first_steps=first["steps"], duration=first["duration_s"],
                       outcome="falls" if coulomb["fell"] or coulomb["slipped"] else "walks",
                       end=coulomb["duration_s"], steps=coulomb["steps"], slip_time=coulomb["slip_time_s"],
                       flight_fraction=coulomb["flight_fraction"], first_flight_fraction=first["flight_fraction"],
                       converged=coulomb["converged_percent"])


@_exercise(
    "07.first_gait_on_coulomb_floor",
    "Predict before you look at the lever table: the first walking NMPC (WalkingNMPC(**FIRST_WALKING, v_target=0.4), 15 s from "
    "standing) walks on the report's floor. Put its plant on a floor with Coulomb friction, mu = 0.8, the "
    "controller unchanged (its predictor still assumes the report's floor). Does the robot walk on for the "
    "15 s, or fall (or slip) within them? \"walks\" or \"falls\".",
    "Compare the peak |f_x| / f_z its stance feet drew from the report's floor with mu: can a floor with mu = 0.8 "
    "give that? And can the controller know, when its model of the floor has no cone?",
)
def _first_gait_on_coulomb_floor_judge(answer):
    got = _choice(answer, FLOOR_OUTCOMES)
    g = _first_gait_on_coulomb_floor()
    slip = f"the slip rule fired at {g.slip_time:.2f} s" if g.slip_time is not None else \
        "the slip rule, which watches loaded feet only, never fired"
    measured = (f"on the report's floor its loaded feet drew |f_x| / f_z up to {g.need:.2f}, {g.need / g.mu:.1f} "
                f"times what mu = {g.mu} allows, in {g.first_steps} forward steps over {g.duration:.0f} s; on the "
                f"Coulomb floor (stored run, {g.speed} m/s) it made {g.steps} forward steps and the run ended at "
                f"{g.end:.2f} s ({'a fall' if g.outcome == 'falls' else 'completed'}; {slip}); no foot was loaded in "
                f"{100 * g.flight_fraction:.0f} % of the samples (on the report's floor "
                f"{100 * g.first_flight_fraction:.0f} %) and {g.converged:.0f} % of its solves converged")
    why = ("The report's floor is a horizontal damper: it gives any horizontal force, however light the load on the "
           "foot, so the gait was planned and walked with forces no real floor can give. On the Coulomb floor the "
           "force is capped at mu f_z, and the controller's predictor, which has no cone, keeps planning with forces "
           "the floor refuses: its predictions are wrong at every touchdown and push-off.")
    if got != g.outcome:
        raise _Wrong(f"{got!r} is not what the stored runs show: {measured}. {why}")
    return f"correct: it {g.outcome}: {measured}. {why}"


__all__ = ["Exercise", "Feedback", "check", "evaluate", "exercises"]
