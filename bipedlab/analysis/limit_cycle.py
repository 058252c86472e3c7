"""Limit-cycle stability of a gait: the Poincaré return map at the post-impact section (beyond the report).

A periodic gait is a closed orbit of the hybrid model (swing phase, eq. 4, joined by the impact map,
eq. 5-8). Cut every orbit at the **post-impact section** S, the set of states right after an impact, and
follow one step: from x on S, integrate the swing phase until the next impact, apply the impact map, and
land on S again at P(x). P is the (Poincaré) **return map** and a periodic one-step gait is a **fixed
point** x* = P(x*). Small deviations evolve as dx_{k+1} = J dx_k with J = dP/dx at x*: the gait is a
(locally) **stable limit cycle** when every eigenvalue of J has |lambda| < 1, and the largest |lambda| is the
factor by which a deviation shrinks per step.

The section is 5-dimensional, not 6. Right after an impact the configuration is that of the impact event
(the swing foot touching the virtual ground, ``bipedlab.simulation.hybrid.impact_event_value(q-, rules=rules) = 0``
for the rules of the walk: 1 cm below the ground on the course, at the ground on level ground) with the
legs relabelled (q+ = [q2-, q1-, q3-]). So q2+ is not free: given q1+ it is the root q2+ in (0, pi/2) of
``impact_event_value([q2+, q1+, q3])`` = 0 (the old stance leg, now the swing leg, trails behind the hip),
found here numerically from the package's event function rather than by retyping it. The coordinates of S
are therefore

    x = (q1, q3, dq1, dq2, dq3)          (:data:`SECTION_COORDINATES`)

and :func:`lift` / :func:`project` convert between x and the full state (q, dq). Working on S removes the
eigenvalue 1 that a 6-D map would carry along the orbit (a shift along the flow changes nothing), so the five
eigenvalues of J are the Floquet multipliers that decide stability.

Every evaluation of P is one step of :func:`bipedlab.simulate` on the compiled engine, batched through
:func:`bipedlab.simulation.batch.simulate_many`: the finite-difference Jacobian (central differences, 2 n + 1 states)
is a single batch. Newton's method solves P(x) - x = 0:  x <- x - (J - I)^-1 (P(x) - x).

The simulator integrates at rtol = 1e-5 (the course's ode45 setting), so P itself carries an integration
error of about 1e-6 that also changes, in small jumps, with x (the adaptive step sequence changes). Newton
therefore stops at that level (``residual`` ~ 1e-7-1e-6, not machine precision), and the difference step of
the Jacobian is 1e-3, large enough for those jumps not to matter (checked against 3e-4 and 3e-3 in the
tests) and small enough for the O(h^2) error of central differences to be negligible.

A gait that repeats only every few impacts (the VMC's long step and two corrective scuffs, notebook 06) has no
one-step fixed point; ``impacts=n`` takes the return map over n steps, P^n, cut at one phase of the cycle
(:func:`gait_start` picks the start of the longest step). Where the course tolerance leaves P^n noisy at the
scale of a difference step, :data:`PRECISE_RULES` (rtol 1e-10) makes it smooth; ``method="iteration"``
(x <- P(x)) is the derivative-free alternative to Newton for a stable cycle.

:func:`basin_of_attraction` scans two coordinates of the initial state on a grid and classifies each
walk (metrics-only batch runs): attracted to the cycle, another gait, a fall, or standing still.
"""
from __future__ import annotations

import numbers
from dataclasses import dataclass, field, replace
from typing import Callable, Sequence

import numpy as np
from scipy.optimize import brentq

from bipedlab.params import params_or_default
from bipedlab.validation import (
    as_vector, choice, instance, integer, memory_budget, positive_int, real_number)
from bipedlab.simulation.batch import check_workers, simulate_many
from bipedlab.controllers import VirtualConstraintPD
from bipedlab.three_link.impact import impact_map
from bipedlab.params import BipedParams
from bipedlab.three_link.rules import COURSE_RULES
from bipedlab.three_link.rules import HybridRules
from bipedlab.simulation.hybrid import COURSE_DQ0
from bipedlab.simulation.hybrid import COURSE_Q0
from bipedlab.simulation.hybrid import StopReason
from bipedlab.three_link.rules import has_fallen
from bipedlab.simulation.hybrid import impact_event_value
from bipedlab.simulation.hybrid import check_controller, check_num_steps, check_rules, simulate
from bipedlab.simulation.inputs import STATE_NAMES

SECTION_COORDINATES = ("q1", "q3", "dq1", "dq2", "dq3")
"""Coordinates x of the post-impact section (q2 follows from q1 through the impact event)."""

BASIN_OUTCOMES = ("attracted", "other gait", "fell", "stood still", "fallen at start")
"""Meaning of the codes 0-4 in :attr:`Basin.outcome`."""

PRECISE_RULES = replace(COURSE_RULES, rtol=1e-10, atol=1e-11)
"""The course's hybrid rules with the integrator tightened from rtol 1e-5 to 1e-10 (atol 1e-11): for a return
map, such as the VMC's, whose integration noise at the course tolerance hides the effect of a difference step."""

FD_STEP = 1e-3  # difference step of the Jacobian [rad, rad/s]; see the module docstring
MAX_FD_STEP = 0.1
"""[rad, rad/s] Largest difference step accepted (beyond it the 'derivative' spans a different gait)."""
MAX_IMPACTS = 20
"""Longest gait period, in impacts, a return map is taken over."""
MAX_WARMUP_STEPS = 1000
MAX_ITERATIONS = 200
"""Most Newton / fixed-point iterations (each one costs 2 n + 1 walks of ``impacts`` steps)."""
MAX_BASIN_RESOLUTION = 501
"""Most grid points per coordinate of :func:`basin_of_attraction`."""
BASIN_BYTES_PER_START = 6 * 8 + 8 + 512
"""[bytes] What one start of :func:`basin_of_attraction` holds (its state, outcome and metrics, before the
steps' own arrays): the basis of its memory estimate."""


class ReturnMapError(ValueError):
    """The return map is undefined at a state: the step starting there ends without an impact."""


# ---------------------------------------------------------------------------------------------------------
# the section


def section_q2(q1: float, q3: float = 0.0, params: BipedParams | None = None,
               rules: HybridRules = COURSE_RULES) -> float:
    """q2 right after an impact of ``rules``, given q1 (and q3, which the event does not involve) [rad].

    The root in (0, pi/2) of ``impact_event_value([q2, q1, q3], params, rules) = 0``: the pre-impact
    configuration is the relabelled post-impact one, q- = [q2+, q1+, q3+], and it sits exactly on the impact
    event of those rules (a section taken on the course's event would start a level-ground step with the
    swing foot 1 cm inside the floor).
    """
    p = params_or_default(params)
    q1 = real_number(q1, "q1 (post-impact stance angle)", above=-np.pi / 2, below=np.pi / 2, unit="rad")
    q3 = real_number(q3, "q3 (torso angle)", unit="rad")

    def event(a):
        return float(impact_event_value(np.array([a, q1, q3]), p, rules))

    lo, hi = 0.0, np.pi / 2
    if event(lo) * event(hi) > 0:
        raise ValueError(f"no post-impact configuration with q1 = {q1!r}: the impact event has no root in (0, pi/2)")
    return float(brentq(event, lo, hi, xtol=1e-15, rtol=1e-15))


def lift(x, params: BipedParams | None = None, rules: HybridRules = COURSE_RULES) -> tuple[np.ndarray, np.ndarray]:
    """(q, dq) on the post-impact section of ``rules``' impact event for the section coordinates
    x = (q1, q3, dq1, dq2, dq3)."""
    x = as_vector(x, len(SECTION_COORDINATES), "x")
    q = np.array([x[0], section_q2(x[0], x[1], params, rules), x[1]])
    return q, x[2:5].copy()


def project(q, dq) -> np.ndarray:
    """Section coordinates x = (q1, q3, dq1, dq2, dq3) of a post-impact state (q2 is dropped)."""
    q, dq = as_vector(q, 3, "q"), as_vector(dq, 3, "dq")
    return np.array([q[0], q[2], dq[0], dq[1], dq[2]])


# ---------------------------------------------------------------------------------------------------------
# the return map


@dataclass(frozen=True)
class ReturnMap:
    """The return map P of the post-impact section for one controller (one step of the hybrid walk, or
    ``impacts`` steps: the map over a gait that repeats every few impacts, such as the VMC's long step and
    two corrective scuffs, whose one-step map has no fixed point). ``rules`` are the simulator's (a tighter
    ``rtol`` makes P smooth where the course's 1e-5 leaves integration noise larger than a difference step's
    effect, as for the VMC map).

    ``P(x)`` maps section coordinates to section coordinates; ``P.many(xs)`` a batch (n, 5) -> (n, 5) in
    one :func:`~bipedlab.simulation.batch.simulate_many` call (compiled engine, ``workers`` threads). A state whose
    step ends without an impact (a fall, or no impact within 2 s) raises :class:`ReturnMapError`.
    """

    controller: Callable | None = field(default_factory=VirtualConstraintPD)
    params: BipedParams | None = None
    workers: int = 1
    impacts: int = 1
    rules: HybridRules = COURSE_RULES

    def __post_init__(self) -> None:
        check_controller(self.controller)
        params_or_default(self.params)
        object.__setattr__(self, "workers", check_workers(self.workers))
        object.__setattr__(self, "impacts", positive_int(self.impacts, "ReturnMap.impacts", high=MAX_IMPACTS))
        check_rules(self.rules)

    def __call__(self, x) -> np.ndarray:
        return self.many(np.atleast_2d(np.asarray(x, dtype=float)))[0]

    def states(self, xs) -> tuple[np.ndarray, np.ndarray]:
        """Full initial states (q, dq), each (n, 3), of the section points xs; a :class:`ReturnMapError` for
        a point with no post-impact configuration or one that has already fallen."""
        xs = np.atleast_2d(np.asarray(xs, dtype=float))
        p = params_or_default(self.params)
        lifted = []
        for x in xs:
            try:
                q, dq = lift(x, p, self.rules)
            except ValueError as exc:
                raise ReturnMapError(f"the section point x = {np.round(x, 6).tolist()} has no post-impact "
                                     f"configuration: {exc}") from None
            if has_fallen(q, p, self.rules):
                raise ReturnMapError(f"the section point x = {np.round(x, 6).tolist()} is a fallen configuration "
                                     f"(q = {np.round(q, 6).tolist()})")
            lifted.append((q, dq))
        return np.array([q for q, _ in lifted]), np.array([dq for _, dq in lifted])

    def steps(self, xs):
        """The Solutions of ``impacts`` steps from the section points xs."""
        q0s, dq0s = self.states(xs)
        try:
            return simulate_many(q0s, dq0s, self.controller, int(self.impacts), self.params,
                                 workers=self.workers, rules=self.rules).solutions
        except ValueError as exc:  # a start the simulation refuses (the swing foot under the ground, ...)
            raise ReturnMapError(f"no step from the section points: {exc}") from None

    def many(self, xs) -> np.ndarray:
        out = []
        for x, solution in zip(np.atleast_2d(xs), self.steps(xs)):
            step = solution.steps[-1]
            if solution.num_impacts < self.impacts or step.q_minus is None:
                raise ReturnMapError(f"no impact from the section point x = {np.round(x, 6).tolist()}: {solution.message}")
            q_plus, dq_plus = impact_map(step.q_minus, step.dq_minus, solution.params)
            out.append(project(q_plus, dq_plus))
        return np.array(out)


def _batched(func) -> Callable[[np.ndarray], np.ndarray]:
    """A map R^n -> R^n as a batch function (n_points, n) -> (n_points, n)."""
    if hasattr(func, "many"):
        return func.many
    return lambda xs: np.array([np.asarray(func(x), dtype=float) for x in xs])


def jacobian(func, x, step: float = FD_STEP) -> np.ndarray:
    """dP/dx at x by central differences (one batch of 2 n + 1 evaluations; the centre is unused)."""
    x = as_vector(x, np.size(x), "x")
    step = real_number(step, "step", above=0.0, high=MAX_FD_STEP)
    n = len(x)
    pts = np.vstack([x + step * e for e in np.eye(n)] + [x - step * e for e in np.eye(n)])
    values = _finite_images(_batched(func), pts)
    return ((values[:n] - values[n:]) / (2 * step)).T


def _finite_images(many, points) -> np.ndarray:
    """P at a batch of points; a :class:`ReturnMapError` when an image is not finite (never a silent NaN)."""
    values = np.asarray(many(points), dtype=float)
    bad = ~np.all(np.isfinite(values), axis=-1) if values.ndim == 2 else np.array([True])
    if values.shape != np.shape(points) or np.any(bad):
        at = np.asarray(points)[int(np.argmax(bad))] if values.shape == np.shape(points) else np.asarray(points)[0]
        raise ReturnMapError(f"the map has no finite image of the shape of its argument at x = "
                             f"{np.round(at, 6).tolist()}")
    return values


@dataclass(frozen=True)
class LimitCycle:
    """A fixed point of a return map and its stability.

    Attributes
    ----------
    fixed_point : (n,) x* with P(x*) = x* (for the gait: section coordinates :data:`SECTION_COORDINATES`)
    eigenvalues : (n,) complex eigenvalues of J = dP/dx at x*, largest modulus first (Floquet multipliers)
    jacobian : (n, n) J (central differences)
    stable : all |lambda| < 1
    spectral_radius : max |lambda|, the per-step contraction of a small deviation
    iterations : Newton iterations taken
    residual : max |P(x*) - x*| at the returned point
    converged : residual <= the tolerance asked for
    message : how the search ended, in words (why it stopped when it did not converge)
    q, dq : the full post-impact state of the gait [rad, rad/s] (None for a generic map)
    step_duration, step_length : of the periodic step [s], [m] (None for a generic map); for a cycle of
        several impacts, the cycle's duration and the sum of its step lengths (its hip advance)
    impacts : steps per period of the gait (1 for a one-step gait and for a generic map)
    """

    fixed_point: np.ndarray
    eigenvalues: np.ndarray
    jacobian: np.ndarray
    stable: bool
    spectral_radius: float
    iterations: int
    residual: float
    converged: bool
    message: str = ""
    q: np.ndarray | None = None
    dq: np.ndarray | None = None
    step_duration: float | None = None
    step_length: float | None = None
    impacts: int = 1
    controller: Callable | None = field(default=None, repr=False, compare=False)
    params: BipedParams | None = field(default=None, repr=False, compare=False)
    rules: HybridRules = field(default=COURSE_RULES, repr=False, compare=False)

    @property
    def moduli(self) -> np.ndarray:
        return np.abs(self.eigenvalues)


FIXED_POINT_METHODS = ("newton", "iteration")
"""How :func:`find_fixed_point` solves P(x) = x."""


def find_fixed_point(
    func,
    x0,
    *,
    step: float = FD_STEP,
    tol: float = 1e-6,
    max_iterations: int = 20,
    method: str = "newton",
) -> LimitCycle:
    """Solve P(x) = x for any map ``func`` (R^n -> R^n, or an object with ``many``).

    ``method="newton"``: each iteration builds J by central differences (:func:`jacobian`) and steps
    x <- x - (J - I)^-1 r with r = P(x) - x. It stops when max |r| <= tol, or when the Newton step is below
    tol / 10 (the map's own noise level), or after ``max_iterations``.

    ``method="iteration"``: x <- P(x), the walk itself, until max |r| <= tol or ``max_iterations``. It
    converges only to a stable fixed point, but it needs no derivative: the choice for a map that is not
    smooth at the scale of a difference step (the VMC's three-impact map, whose scuff impacts and
    bang-bang torques make the finite-difference Jacobian depend on the step; notebook 06).

    Either way the eigenvalues come from J (central differences, ``step``) at the returned point. A map that
    is undefined at x0 (:class:`ReturnMapError`: no impact, a non-finite image) raises, naming x0; an
    iterate that leaves the map's domain later ends the search at the best point so far, ``converged``
    False and the reason in ``message``.
    """
    choice(method, "method", FIXED_POINT_METHODS)
    max_iterations = integer(max_iterations, "max_iterations", low=0, high=MAX_ITERATIONS)
    tol = real_number(tol, "tol", above=0.0)
    step = real_number(step, "step", above=0.0, high=MAX_FD_STEP)
    x = as_vector(x0, np.size(x0), "x0")
    x_start = x
    many = _batched(func)
    n = len(x)
    iterations = 0
    best_x, best_r, best_J = x, np.inf, None
    stopped = ""
    try:
        if method == "iteration":
            while True:
                image = _finite_images(many, x[None, :])[0]
                res = float(np.max(np.abs(image - x)))
                if res < best_r:
                    best_x, best_r = x, res
                if res <= tol or iterations >= max_iterations:
                    break
                x = image
                iterations += 1
            best_J = jacobian(func, best_x, step)
        while method == "newton":
            J = jacobian(func, x, step)
            r = _finite_images(many, x[None, :])[0] - x
            res = float(np.max(np.abs(r)))
            if res < best_r:
                best_x, best_r, best_J = x, res, J
            if res <= tol or iterations >= max_iterations:
                break
            try:
                dx = np.linalg.solve(J - np.eye(n), -r)
            except np.linalg.LinAlgError:
                stopped = f"J - I is singular at iteration {iterations} (a multiplier equal to 1)"
                break
            x = x + dx
            iterations += 1
            if float(np.max(np.abs(dx))) < tol / 10:
                # the step is below the map's noise: evaluate once more and stop
                r = _finite_images(many, x[None, :])[0] - x
                res = float(np.max(np.abs(r)))
                if res < best_r:
                    best_x, best_r, best_J = x, res, jacobian(func, x, step)
                break
    except ReturnMapError as exc:
        if best_J is None and np.isfinite(best_r):  # method "iteration": J at the best point reached
            try:
                best_J = jacobian(func, best_x, step)
            except ReturnMapError:
                pass
        if best_J is None:  # nothing usable was evaluated: the start itself is the problem
            raise ReturnMapError(f"x0 = {np.round(x_start, 6).tolist()} is no start for the fixed-point search: "
                                 f"{exc}") from None
        stopped = f"iteration {iterations} left the map's domain ({exc})"
    converged = bool(best_r <= tol)
    message = ("converged" if converged else
               f"not converged: {stopped}; returned the best point found" if stopped else
               f"not converged: residual {best_r:.3g} > tol {tol:g} after {iterations} iterations")
    eig = np.linalg.eigvals(best_J)
    eig = eig[np.argsort(-np.abs(eig), kind="stable")]
    radius = float(np.max(np.abs(eig)))
    return LimitCycle(
        fixed_point=best_x, eigenvalues=eig, jacobian=best_J, stable=bool(radius < 1.0),
        spectral_radius=radius, iterations=iterations, residual=best_r, converged=converged, message=message,
    )


def gait_start(controller=None, params: BipedParams | None = None, warmup_steps: int = 10,
               impacts: int = 1, rules: HybridRules = COURSE_RULES) -> np.ndarray:
    """A first guess of the fixed point: a post-impact state after ``warmup_steps`` steps from the course's
    initial state (the walk has usually settled by then).

    With ``impacts`` > 1 (a gait that repeats every few impacts) it is the post-impact state, among the
    ``impacts`` that follow the warm-up, that starts the longest step: the phase of the cycle where the old
    stance leg trails behind the hip (q2 > 0), as the section requires.
    """
    controller = VirtualConstraintPD() if controller is None else controller
    warmup_steps = integer(warmup_steps, "warmup_steps", low=0, high=MAX_WARMUP_STEPS)
    impacts = ReturnMap(controller, params, impacts=impacts, rules=rules).impacts  # validates the rest
    solution = simulate(COURSE_Q0, COURSE_DQ0, controller, warmup_steps + impacts + 1, params, rules=rules)
    if solution.num_impacts < warmup_steps + impacts:
        raise ReturnMapError(f"the course start does not walk {warmup_steps + impacts} steps with this "
                             f"controller: {solution.message}")
    candidates = solution.steps[warmup_steps:warmup_steps + impacts]
    step = max(candidates, key=lambda s: float(s.t_impact - s.t[0]))
    return project(step.q[0], step.dq[0])


def limit_cycle(
    controller=None,
    x0=None,
    params: BipedParams | None = None,
    *,
    impacts: int = 1,
    warmup_steps: int = 10,
    method: str = "newton",
    rules: HybridRules = COURSE_RULES,
    step: float = FD_STEP,
    tol: float = 1e-6,
    max_iterations: int = 20,
    workers: int = 1,
) -> LimitCycle:
    """The periodic gait of ``controller`` (default: the course's :class:`VirtualConstraintPD`) and its
    stability.

    impacts : the period of the gait in impacts; the return map is taken over that many steps (1 for a
        one-step gait; 3 for the VMC's settled cycle of one long step and two scuffs).
    x0 : first guess in section coordinates (default :func:`gait_start`, a state ``warmup_steps`` steps
        after the course start). method : "newton" (default) or "iteration", see :func:`find_fixed_point`.
        Returns a :class:`LimitCycle` with the fixed point, the five eigenvalues of
        the return-map Jacobian, and the periodic step's (or cycle's) full state, duration and length.
    """
    controller = VirtualConstraintPD() if controller is None else controller
    p = params_or_default(params)
    P = ReturnMap(controller, p, workers, impacts, rules)
    warmup_steps = integer(warmup_steps, "warmup_steps", low=0, high=MAX_WARMUP_STEPS)
    choice(method, "method", FIXED_POINT_METHODS)
    real_number(step, "step", above=0.0, high=MAX_FD_STEP)
    real_number(tol, "tol", above=0.0)
    integer(max_iterations, "max_iterations", low=0, high=MAX_ITERATIONS)
    if x0 is None:
        x0 = gait_start(controller, p, warmup_steps, P.impacts, rules)
    else:
        x0 = as_vector(x0, len(SECTION_COORDINATES), f"x0 {SECTION_COORDINATES}")
        try:
            P.states(x0)
        except ReturnMapError as exc:
            raise ValueError(f"x0 = {x0.tolist()} is no start on the post-impact section: {exc}") from None
    cycle = find_fixed_point(P, x0, step=step, tol=tol, max_iterations=max_iterations, method=method)
    q, dq = lift(cycle.fixed_point, p, rules)
    steps = P.steps(cycle.fixed_point[None, :])[0].steps
    return LimitCycle(
        **{k: getattr(cycle, k) for k in ("fixed_point", "eigenvalues", "jacobian", "stable", "spectral_radius",
                                          "iterations", "residual", "converged", "message")},
        q=q, dq=dq, step_duration=float(sum(s.t_impact - s.t[0] for s in steps)),
        step_length=float(sum(s.length for s in steps)), impacts=P.impacts,
        controller=controller, params=p, rules=rules,
    )


# ---------------------------------------------------------------------------------------------------------
# basin of attraction


@dataclass(frozen=True)
class Basin:
    """Outcome of walks started on a grid of two initial-state coordinates.

    Attributes
    ----------
    coordinates : the two varied entries of the state (names from :data:`STATE_NAMES`)
    values : the grid values of each coordinate [rad or rad/s]; ``outcome[j, i]`` belongs to
        (values[0][i], values[1][j])
    outcome : (n1, n0) int codes, see :data:`BASIN_OUTCOMES` (0 = attracted to the cycle)
    num_steps : steps walked from each start
    tolerance : relative match of the last step's length and duration to the cycle's, for "attracted"
    centre : the cycle's state the other coordinates are held at
    """

    coordinates: tuple[str, str]
    values: tuple[np.ndarray, np.ndarray]
    outcome: np.ndarray
    num_steps: int
    tolerance: float
    centre: np.ndarray

    @property
    def attracted(self) -> np.ndarray:
        return self.outcome == 0

    @property
    def fraction(self) -> float:
        """Share of the grid attracted to the cycle."""
        return float(np.mean(self.attracted))

    def counts(self) -> dict[str, int]:
        return {name: int(np.sum(self.outcome == k)) for k, name in enumerate(BASIN_OUTCOMES)}


def basin_of_attraction(
    cycle: LimitCycle,
    coordinates: Sequence[str] = ("dq1", "dq3"),
    ranges: Sequence[tuple[float, float]] | None = None,
    resolution: int | Sequence[int] = 21,
    *,
    num_steps: int = 20,
    tolerance: float = 0.01,
    workers: int = 1,
) -> Basin:
    """Walk ``num_steps`` steps from every point of a grid over two state coordinates around the cycle.

    The other coordinates stay at the cycle's post-impact state; when q1 is varied and q2 is not, q2
    follows the post-impact section (:func:`section_q2`) so every start is a configuration right after an
    impact. A start counts as attracted when all steps are taken and the last period's length and duration (its last
    ``cycle.impacts`` steps)
    match the cycle's within the relative ``tolerance``. ``ranges`` default to +-0.15 rad for angles and
    +-1.5 rad/s for rates around the cycle. Runs are metrics-only batches of
    :func:`~bipedlab.simulation.batch.simulate_many` (compiled engine).
    """
    instance(cycle, "cycle (a LimitCycle from limit_cycle())", LimitCycle)
    if cycle.q is None or cycle.step_length is None:
        raise ValueError("cycle must come from limit_cycle() (a gait's cycle, with its state and step)")
    if isinstance(coordinates, str) or not isinstance(coordinates, Sequence):
        raise TypeError(f"coordinates must be a pair of names from {STATE_NAMES}, got {coordinates!r}")
    names = tuple(coordinates)
    if len(names) != 2 or len(set(names)) != 2 or not set(names) <= set(STATE_NAMES):
        raise ValueError(f"coordinates must be two different names from {STATE_NAMES}, got {coordinates!r}")
    if isinstance(resolution, (numbers.Real, np.generic)) and not isinstance(resolution, (str, bytes)):
        per_coordinate = (resolution, resolution)
    elif isinstance(resolution, Sequence) and not isinstance(resolution, (str, bytes)):
        per_coordinate = tuple(resolution)
    else:
        raise TypeError(f"resolution must be one count or a pair of counts, got {resolution!r}")
    if len(per_coordinate) != 2:
        raise ValueError(f"resolution must be one count or a pair of counts, got {resolution!r}")
    n0, n1 = (integer(r, "resolution (points per coordinate)", low=2, high=MAX_BASIN_RESOLUTION)
              for r in per_coordinate)
    num_steps = check_num_steps(num_steps, cycle.rules)
    memory_budget(n0 * n1, BASIN_BYTES_PER_START + 32 * num_steps,
                  f"basin_of_attraction with resolution {n0} x {n1} and {num_steps} steps")
    tolerance = real_number(tolerance, "tolerance", above=0.0)
    workers = check_workers(workers)
    centre = np.concatenate([cycle.q, cycle.dq])
    idx = [STATE_NAMES.index(n) for n in names]
    if ranges is None:
        ranges = [(centre[i] - (0.15 if i < 3 else 1.5), centre[i] + (0.15 if i < 3 else 1.5)) for i in idx]
    if isinstance(ranges, (str, bytes)) or not isinstance(ranges, (Sequence, np.ndarray)) or len(ranges) != 2 or any(
            isinstance(r, (str, bytes)) or not isinstance(r, (Sequence, np.ndarray)) or len(r) != 2 for r in ranges):
        raise TypeError(f"ranges must be two (low, high) pairs of numbers, got {ranges!r}")
    ranges = [tuple(real_number(v, f"ranges[{k}][{j}]") for j, v in enumerate(r)) for k, r in enumerate(ranges)]
    if any(not r[0] < r[1] for r in ranges):
        raise ValueError(f"ranges must be two (low, high) pairs with low < high, got {ranges!r}")
    v0, v1 = np.linspace(*ranges[0], n0), np.linspace(*ranges[1], n1)
    p = params_or_default(cycle.params)
    states = np.tile(centre, (n1, n0, 1))
    states[:, :, idx[0]] = v0[None, :]
    states[:, :, idx[1]] = v1[:, None]
    states = states.reshape(-1, 6)
    if "q1" in names and "q2" not in names:
        for s in states:
            try:
                s[1] = section_q2(s[0], s[2], p, cycle.rules)
            except ValueError:
                s[1] = np.nan
    outcome = np.full(len(states), 4, dtype=int)
    ok = np.array([np.all(np.isfinite(s)) and not has_fallen(s[:3], p) for s in states], dtype=bool)
    if np.any(ok):
        result = simulate_many(states[ok, :3], states[ok, 3:], cycle.controller, int(num_steps), p,
                               workers=workers, metrics_only=True, rules=cycle.rules)
        codes = []
        for m in result.metrics:
            if m.status is StopReason.COMPLETED:
                n = cycle.impacts  # a full period: its sums do not depend on the phase the walk ends in
                close = (abs(np.sum(m.step_lengths[-n:]) - cycle.step_length) <= tolerance * abs(cycle.step_length)
                         and abs(np.sum(m.step_durations[-n:]) - cycle.step_duration)
                         <= tolerance * cycle.step_duration)
                codes.append(0 if close else 1)
            else:
                codes.append(2 if m.status is StopReason.FELL else 3)
        outcome[ok] = codes
    return Basin(coordinates=names, values=(v0, v1), outcome=outcome.reshape(n1, n0), num_steps=int(num_steps),
                 tolerance=float(tolerance), centre=centre)


__all__ = [
    "BASIN_OUTCOMES",
    "FIXED_POINT_METHODS",
    "PRECISE_RULES",
    "Basin",
    "LimitCycle",
    "ReturnMap",
    "ReturnMapError",
    "SECTION_COORDINATES",
    "STATE_NAMES",
    "basin_of_attraction",
    "find_fixed_point",
    "gait_start",
    "jacobian",
    "lift",
    "limit_cycle",
    "project",
    "section_q2",
]
