"""Robustness of a gait to pushes and to sensor noise (report sections 2.3.8 and 2.3.9).

* :func:`push_threshold`: the largest horizontal push (F_x > 0) or pull (F_x < 0) on the hip, lasting
  0.2 s from a given onset, that the walker survives, found by bisection and then checked on a grid,
  because survival need not be monotone in the force. **Survived** means: at least
  :data:`IMPACTS_AFTER_PUSH` = 10 impacts after the push has ended, without a fall before them.
* :func:`push_phase_sweep`: that threshold for onsets spread over one gait cycle (:func:`gait_cycle`).
* :func:`noise_tolerance`: per state coordinate, the largest noise standard deviation sigma at which at
  least 5 of 6 seeds still walk 20 steps. The controller is sampled at 1 kHz with zero-order hold and
  one fresh, seeded Gaussian draw per sample (:class:`~bipedlab.SampledControl`); noise drawn at every
  integrator call would make the adaptive step size collapse.

Every search runs its candidates in batches through :func:`bipedlab.simulate_many` (compiled engine,
threads), under the hybrid rules given as ``rules`` (the course's by default; ``LEVEL_GROUND_RULES`` for the
walk on level ground). Results are small frozen dataclasses.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bipedlab.simulation.batch import simulate_many
from bipedlab.params import BipedParams
from bipedlab.simulation.hybrid import COURSE_DQ0
from bipedlab.simulation.hybrid import COURSE_Q0
from bipedlab.simulation.hybrid import check_controller, check_num_steps, simulate
from bipedlab.simulation.inputs import (
    MAX_NOISE_STD, MAX_PUSH_DURATION, MAX_PUSH_FORCE, PUSH_POINTS, SAMPLE_PERIOD_RANGE, STATE_NAMES, Push,
    SampledControl)
from bipedlab.simulation.results import Solution, StopReason
from bipedlab.three_link.rules import COURSE_RULES, HybridRules
from bipedlab.validation import (
    BISECTION_MAX_ROUNDS, as_vector, bisection_tolerance, choice, instance, integer, memory_budget, positive_int,
    real_number)

IMPACTS_AFTER_PUSH = 10
"""A push is survived when the walker makes this many impacts after the push ends, without falling first."""
PUSH_DURATION = 0.2
"""[s], report section 2.3.8."""
NOISE_STEPS = 20
"""A noisy run walks when it completes this many steps."""
NOISE_SEEDS = 6
NOISE_REQUIRED = 5
"""At least this many of :data:`NOISE_SEEDS` seeds must walk."""
MAX_GRID = 1001
"""Most grid values of a push or noise search (each is one batch of walks)."""
MAX_IMPACTS_AFTER_PUSH = 100
MAX_PHASES = 64
MAX_SEEDS = 1000
MAX_REFINE = 60
"""Most bisection steps of the noise search (60 halve any bracket below the float spacing)."""
WALK_BYTES = 1024
"""[bytes] What one metrics-only walk of a search holds, about: the basis of the memory estimates."""


# ------------------------------------------------------------------------------------------- gait cycle


@dataclass(frozen=True)
class GaitCycle:
    """The periodic pattern of a walk's impacts (the VMC gait repeats every few impacts, not every one).

    It gives the period and the timing of a simulated walk (what a push sweep over the cycle needs). The
    periodic state itself, the fixed point of the return map over ``impacts`` steps, and its stability come
    from :func:`bipedlab.analysis.limit_cycle.limit_cycle` (``impacts=cycle.impacts``).

    Attributes
    ----------
    impacts : int
        Impacts per cycle (1 for a one-step limit cycle; the report's optimised VMC set gives 3).
    duration : float
        Length of the chosen cycle (the one starting at ``start_time``) [s].
    start_time : float
        Absolute time of the impact that starts the chosen cycle [s].
    start_step : int
        Index (0-based) of the step that starts at ``start_time``.
    mismatch : float
        max |x_k - x_{k - impacts}| over the checked post-impact states (how periodic it is).
    """

    impacts: int
    duration: float
    start_time: float
    start_step: int
    mismatch: float


def gait_cycle(solution: Solution, *, max_period: int = 8, tol: float = 1e-3, after_time: float = 0.0,
               check: int = 3) -> GaitCycle:
    """Find the period (in impacts) of a walk's post-impact states, and a cycle starting after ``after_time``.

    The period is the smallest p <= max_period with |x_k - x_{k-p}| <= tol for the last ``check`` cycles'
    worth of post-impact states x_k (max norm over q [rad] and dq [rad/s]). Raises ValueError when the walk
    is too short or not periodic to that tolerance (simulate more steps, or loosen tol).
    """
    instance(solution, "solution", Solution)
    max_period = positive_int(max_period, "max_period")
    check = positive_int(check, "check")
    tol = real_number(tol, "tol", above=0.0)
    after_time = real_number(after_time, "after_time", unit="s")
    starts = [s for s in solution.steps[1:]]  # steps that begin with an impact
    x = np.array([np.concatenate((s.q[0], s.dq[0])) for s in starts])
    best = None
    for p in range(1, max_period + 1):
        n_check = check * p
        if len(x) < n_check + p:
            break
        mismatch = float(np.max(np.abs(x[-n_check:] - x[-n_check - p:-p])))
        if mismatch <= tol:
            best = (p, mismatch)
            break
    if best is None:
        raise ValueError(f"no period of at most {max_period} impacts found to tol = {tol} in "
                         f"{len(x)} post-impact states; simulate more steps or loosen tol")
    p, mismatch = best
    times = np.array([s.t[0] for s in starts])
    # the cycle's phase reference: the post-impact state of the cycle that matches the last one
    ref = len(x) - p
    candidates = [k for k in range(ref % p, len(x) - p + 1, p) if times[k] >= after_time]
    if not candidates:
        raise ValueError(f"no complete cycle starts after t = {after_time} s")
    k = candidates[0]
    duration = float(times[k + p] - times[k]) if k + p < len(times) else float(times[-1] - times[-1 - p])
    return GaitCycle(impacts=p, duration=duration, start_time=float(times[k]), start_step=k + 1,
                     mismatch=mismatch)


def step_midpoint(solution: Solution, step: int) -> float:
    """The time midpoint of step ``step`` (1-based; step 1 starts at the initial state) [s]."""
    instance(solution, "solution", Solution)
    step = positive_int(step, "step")
    if step > len(solution.steps) or solution.steps[step - 1].t_impact is None:
        raise ValueError(f"the walk has no complete step {step}")
    s = solution.steps[step - 1]
    return 0.5 * (float(s.t[0]) + float(s.t_impact))


# ----------------------------------------------------------------------------------------------- pushes


def push_survived(metrics, push_end: float, impacts_after: int = IMPACTS_AFTER_PUSH) -> bool:
    """The survival rule of section 2.3.8: at least ``impacts_after`` impacts after ``push_end`` [s].

    A fall ends the walk, so it leaves fewer impacts: the rule needs no separate fall test."""
    times = np.asarray(metrics.impact_times)
    return int(np.sum(times > push_end)) >= impacts_after


@dataclass(frozen=True)
class PushThreshold:
    """The largest push survived in one direction (report section 2.3.8).

    Attributes
    ----------
    direction : int
        +1: pushes (F_x > 0, forwards); -1: pulls (F_x < 0).
    threshold : float
        Signed force [N] (direction * |F|): every |F_x| up to it was survived (to within ``tol``).
    bracket : (float, float)
        |F| survived and the first |F| failed that bisection ended with [N] (threshold = direction * bracket[0]).
    onset : float
        Absolute start time of the push [s]; it lasts ``duration`` [s].
    duration : float
    grid_forces : (n,) array
        Signed forces of the grid check [N].
    grid_survived : (n,) bool array
    monotone : bool
        True when no grid force beyond the first failure is survived again.
    largest_survived_on_grid : float
        Signed largest grid force survived [N] (differs from ``threshold`` when survival is not monotone).
    capped : bool
        True when every grid force was survived (the threshold is then at least ``max_force``).
    simulations : int
    """

    direction: int
    threshold: float
    bracket: tuple[float, float]
    onset: float
    duration: float
    grid_forces: np.ndarray = field(repr=False)
    grid_survived: np.ndarray = field(repr=False)
    monotone: bool
    largest_survived_on_grid: float
    capped: bool
    simulations: int


def _survives_pushes(controller, forces, onset, duration, num_steps, q0, dq0, params, workers,
                     impacts_after, point, rules):
    pushes = [Push((float(f), 0.0), onset, duration, point) for f in forces]
    result = simulate_many(q0, dq0, controller, num_steps, params, workers=workers, metrics_only=True,
                           push=pushes, rules=rules)
    return np.array([push_survived(m, onset + duration, impacts_after) for m in result.metrics])


def _steps_needed(controller, onset, duration, q0, dq0, params, impacts_after, rules):
    """Steps to simulate so that the unpushed walk makes impacts_after impacts after the push, plus slack
    (a push can add corrective impacts)."""
    probe = simulate(q0, dq0, controller, 200, params, rules=rules)
    times = np.asarray(probe.impact_times)
    before = int(np.sum(times <= onset + duration))
    if probe.status is StopReason.COMPLETED and len(times) - before < impacts_after:
        latest = float(times[-impacts_after]) - duration if len(times) >= impacts_after else 0.0
        raise ValueError(f"onset must leave {impacts_after} impacts of the unpushed 200-step walk after the push "
                         f"ends: that walk ends at t = {float(probe.t[-1]):.3f} s, so onset must be at most about "
                         f"{max(latest, 0.0):.3f} s, got {onset!r}")
    return before + 2 * impacts_after + 5


def push_threshold(controller, direction: int = 1, *, onset: float, duration: float = PUSH_DURATION,
                   max_force: float = 400.0, tol: float = 1.0, grid: int = 41, q0=COURSE_Q0,
                   dq0=COURSE_DQ0, params: BipedParams | None = None, workers: int | None = None,
                   impacts_after: int = IMPACTS_AFTER_PUSH, point: str = "hip",
                   rules: HybridRules = COURSE_RULES) -> PushThreshold:
    """Largest push (direction +1) or pull (-1) on the hip survived: every |F| up to the threshold survives.

    A grid of ``grid`` forces over [0, max_force] finds the first failure; bisection between it and the
    grid force before it refines the threshold to ``tol`` [N]. Survival need not be monotone in F: any grid
    force above the threshold that survives is reported (``monotone`` False, ``largest_survived_on_grid``).

    onset : absolute time the push starts [s] (e.g. :func:`step_midpoint` of step 5). rules : the hybrid
    rules of every walk (the course's by default).
    """
    check_controller(controller)
    direction = int(choice(direction, "direction (+1 push, -1 pull)", (1, -1)))
    onset = real_number(onset, "onset", low=0.0, unit="s")
    duration = real_number(duration, "duration", above=0.0, high=MAX_PUSH_DURATION, unit="s")
    max_force = real_number(max_force, "max_force", above=0.0, high=MAX_PUSH_FORCE, unit="N")
    tol = real_number(tol, "tol", above=0.0, unit="N")
    grid = integer(grid, "grid", low=2, high=MAX_GRID)
    impacts_after = positive_int(impacts_after, "impacts_after", high=MAX_IMPACTS_AFTER_PUSH)
    choice(point, "point", PUSH_POINTS)
    q0, dq0 = as_vector(q0, 3, "q0"), as_vector(dq0, 3, "dq0")
    num_steps = _steps_needed(controller, onset, duration, q0, dq0, params, impacts_after, rules)

    def survived(magnitudes):
        return _survives_pushes(controller, direction * np.asarray(magnitudes, float), onset, duration,
                                num_steps, q0, dq0, params, workers, impacts_after, point, rules)

    magnitudes = np.linspace(0.0, max_force, grid)
    grid_ok = survived(magnitudes)
    simulations = grid
    if not grid_ok[0]:
        raise ValueError(f"the walk does not survive {impacts_after} impacts after t = {onset + duration:.3f} s "
                         "even without a push (a longer walk, or an earlier onset)")
    capped = bool(grid_ok.all())
    if capped:
        lo = hi = max_force
    else:
        first_fail = int(np.argmin(grid_ok))
        lo, hi = float(magnitudes[first_fail - 1]), float(magnitudes[first_fail])
        # bisection, three forces per round (one batch for the threads): the bracket shrinks 4x per round,
        # down to tol but never below the float spacing of the bracket (where it could shrink no more)
        rounds = 0
        while hi - lo > bisection_tolerance(tol, lo, hi) and rounds < BISECTION_MAX_ROUNDS:
            rounds += 1
            trial = lo + (hi - lo) * np.array([0.25, 0.5, 0.75])
            ok = survived(trial)
            simulations += 3
            k = int(np.argmin(ok)) if not ok.all() else 3
            lo, hi = (trial[k - 1] if k > 0 else lo), (trial[k] if k < 3 else hi)
    largest = float(magnitudes[grid_ok].max())
    monotone = bool(not grid_ok[magnitudes >= hi].any()) if not capped else True
    return PushThreshold(direction=direction, threshold=direction * float(lo), bracket=(float(lo), float(hi)),
                         onset=onset, duration=duration, grid_forces=direction * magnitudes,
                         grid_survived=grid_ok, monotone=monotone,
                         largest_survived_on_grid=direction * largest, capped=capped, simulations=simulations)


@dataclass(frozen=True)
class PhaseSweep:
    """Push and pull thresholds for onsets spread over one gait cycle.

    phases : (n,) fractions of the cycle in [0, 1); onsets : (n,) absolute onset times [s];
    push, pull : (n,) signed thresholds [N]; monotone : (n, 2) bool (push, pull); cycle : the GaitCycle.
    """

    phases: np.ndarray
    onsets: np.ndarray
    push: np.ndarray
    pull: np.ndarray
    monotone: np.ndarray
    capped: np.ndarray
    cycle: GaitCycle
    thresholds: tuple = field(repr=False)


def push_phase_sweep(controller, *, phases: int = 8, cycle: GaitCycle | None = None, after_time: float = 3.0,
                     max_push: float = 400.0, max_pull: float = 200.0, tol: float = 2.0, grid: int = 21,
                     q0=COURSE_Q0, dq0=COURSE_DQ0, params: BipedParams | None = None,
                     workers: int | None = None, rules: HybridRules = COURSE_RULES) -> PhaseSweep:
    """:func:`push_threshold` (both directions) at ``phases`` onsets equally spaced over the gait cycle
    that starts after ``after_time`` [s] (found by :func:`gait_cycle` on a 60-step walk if not given; the
    default 3 s lets the walk from the course start settle on its cycle first), every walk under ``rules``."""
    check_controller(controller)
    phases = positive_int(phases, "phases", high=MAX_PHASES)
    if cycle is not None:
        instance(cycle, "cycle (a GaitCycle, or None)", GaitCycle)
    after_time = real_number(after_time, "after_time", low=0.0, unit="s")
    for name, value in (("max_push", max_push), ("max_pull", max_pull)):
        real_number(value, name, above=0.0, high=MAX_PUSH_FORCE, unit="N")
    real_number(tol, "tol", above=0.0, unit="N")
    integer(grid, "grid", low=2, high=MAX_GRID)
    if cycle is None:
        cycle = gait_cycle(simulate(q0, dq0, controller, 60, params, rules=rules), after_time=after_time)
    fractions = np.arange(phases) / phases
    onsets = cycle.start_time + fractions * cycle.duration
    results = []
    for onset in onsets:
        for direction, fmax in ((1, max_push), (-1, max_pull)):
            results.append(push_threshold(controller, direction, onset=float(onset), max_force=fmax, tol=tol,
                                          grid=grid, q0=q0, dq0=dq0, params=params, workers=workers,
                                          rules=rules))
    push = np.array([r.threshold for r in results[0::2]])
    pull = np.array([r.threshold for r in results[1::2]])
    monotone = np.array([[a.monotone, b.monotone] for a, b in zip(results[0::2], results[1::2])])
    capped = np.array([[a.capped, b.capped] for a, b in zip(results[0::2], results[1::2])])
    return PhaseSweep(phases=fractions, onsets=onsets, push=push, pull=pull, monotone=monotone, capped=capped,
                      cycle=cycle, thresholds=tuple(results))


# ------------------------------------------------------------------------------------------------ noise


@dataclass(frozen=True)
class NoiseTolerance:
    """Largest noise standard deviation tolerated per state coordinate (report section 2.3.9).

    Attributes
    ----------
    coordinates : tuple of str
        ("q1", "q2", "q3", "dq1", "dq2", "dq3").
    sigma : (6,) array
        Largest sigma [rad or rad/s] with at least ``required`` of ``seeds`` seeds walking ``num_steps``
        steps, at every grid sigma up to it (refined by bisection between the last passing and the first
        failing grid value).
    largest_passing_on_grid : (6,) array
        The largest grid sigma that passes anywhere (> sigma when survival is not monotone in sigma).
    grid : (6, n) array of the sigmas tried per coordinate; walking : (6, n) int, seeds that walked.
    capped : (6,) bool: even the largest sigma tried passed.
    nothing_passed : (6,) bool: not even the smallest sigma tried passed (``sigma`` is then 0, which means
        "below ``smallest_tested``", not "no noise tolerated"); see :attr:`messages`.
    smallest_tested : (6,) array: the smallest sigma tried per coordinate (grid or bisection).
    simulations : int
    """

    coordinates: tuple
    sigma: np.ndarray
    largest_passing_on_grid: np.ndarray
    grid: np.ndarray = field(repr=False)
    walking: np.ndarray = field(repr=False)
    capped: np.ndarray
    seeds: int
    required: int
    num_steps: int
    period: float
    simulations: int
    nothing_passed: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    smallest_tested: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def messages(self) -> dict[str, str]:
        """For each coordinate where nothing passed: "nothing survived the smallest tested value sigma = ..."."""
        return {c: f"nothing survived the smallest tested value sigma = {low:.3g} (try a smaller sigma_max)"
                for c, failed, low in zip(self.coordinates, self.nothing_passed, self.smallest_tested) if failed}

    @property
    def monotone(self) -> np.ndarray:
        return self.largest_passing_on_grid <= self.sigma * (1 + 1e-12)

    def as_dict(self) -> dict[str, float]:
        return dict(zip(self.coordinates, self.sigma.tolist()))


DEFAULT_NOISE_MAX = (1.0, 1.0, 1.0, 30.0, 10.0, 10.0)
"""Largest sigma tried per coordinate [rad, rad, rad, rad/s, rad/s, rad/s]."""


def _walking_counts(controller, coordinate, sigmas, seeds, num_steps, q0, dq0, params, workers, period, rules):
    samplings = [SampledControl.with_noise(coordinate, float(s), seed=seed, period=period)
                 for s in sigmas for seed in range(seeds)]
    result = simulate_many(q0, dq0, controller, num_steps, params, workers=workers, metrics_only=True,
                           sampling=samplings, rules=rules)
    ok = np.array([m.status is StopReason.COMPLETED for m in result.metrics]).reshape(len(sigmas), seeds)
    return ok.sum(axis=1)


def noise_tolerance(controller, *, q0=COURSE_Q0, dq0=COURSE_DQ0, params: BipedParams | None = None,
                    coordinates=STATE_NAMES, sigma_max=DEFAULT_NOISE_MAX, grid: int = 14,
                    refine: int = 4, seeds: int = NOISE_SEEDS, required: int = NOISE_REQUIRED,
                    num_steps: int = NOISE_STEPS, period: float = 1e-3,
                    workers: int | None = None, rules: HybridRules = COURSE_RULES) -> NoiseTolerance:
    """Per coordinate, the largest sigma at which at least ``required`` of ``seeds`` seeds walk ``num_steps``
    steps under ``rules`` (the course's by default), with the controller sampled every ``period`` s
    (zero-order hold, one noise draw per sample).

    The sigmas tried are a geometric grid of ``grid`` values from sigma_max / 256 to sigma_max per coordinate;
    the interval between the last passing value before the first failure and that failure is then refined
    by ``refine`` bisection steps, each judged on all seeds (a single-seed bisection is not reliable).
    """
    check_controller(controller)
    q0, dq0 = as_vector(q0, 3, "q0"), as_vector(dq0, 3, "dq0")
    seeds = positive_int(seeds, "seeds", high=MAX_SEEDS)
    required = positive_int(required, "required (of the seeds)", high=seeds)
    grid = integer(grid, "grid", low=2, high=MAX_GRID)
    refine = integer(refine, "refine", low=0, high=MAX_REFINE)
    num_steps = check_num_steps(num_steps)
    period = real_number(period, "period", low=SAMPLE_PERIOD_RANGE[0], high=SAMPLE_PERIOD_RANGE[1], unit="s")
    if isinstance(coordinates, str):  # one coordinate
        coordinates = (coordinates,)
    coordinates = tuple(choice(c, "each of coordinates", STATE_NAMES) for c in coordinates)
    if not coordinates:
        raise ValueError(f"coordinates must name at least one of {STATE_NAMES}, got none")
    if np.ndim(sigma_max) == 0:  # one sigma for every coordinate
        sigma_max = [real_number(sigma_max, "sigma_max", above=0.0, high=MAX_NOISE_STD)] * len(STATE_NAMES)
    sigma_max = as_vector(sigma_max, len(STATE_NAMES), f"sigma_max {STATE_NAMES}")
    for name, sigma in zip(STATE_NAMES, sigma_max):
        real_number(sigma, f"sigma_max of {name}", above=0.0, high=MAX_NOISE_STD)
    memory_budget(grid * seeds, WALK_BYTES + 32 * num_steps, f"noise_tolerance with grid {grid} and {seeds} seeds")
    simulations = 0
    sig, largest, grids, counts, capped, smallest = [], [], [], [], [], []
    for c in coordinates:
        top = float(sigma_max[STATE_NAMES.index(c)])
        sigmas = top * np.geomspace(1.0 / 256.0, 1.0, grid)
        walking = _walking_counts(controller, c, sigmas, seeds, num_steps, q0, dq0, params, workers, period,
                                  rules)
        simulations += grid * seeds
        passing = walking >= required
        grids.append(sigmas)
        counts.append(walking)
        largest.append(float(sigmas[passing].max()) if passing.any() else 0.0)
        smallest.append(float(sigmas[0]))
        if passing.all():
            sig.append(top)
            capped.append(True)
            continue
        capped.append(False)
        first_fail = int(np.argmin(passing))
        lo = float(sigmas[first_fail - 1]) if first_fail > 0 else 0.0
        hi = float(sigmas[first_fail])
        for _ in range(refine):
            mid = 0.5 * (lo + hi)
            n_ok = _walking_counts(controller, c, [mid], seeds, num_steps, q0, dq0, params, workers, period,
                                   rules)[0]
            simulations += seeds
            lo, hi = (mid, hi) if n_ok >= required else (lo, mid)
            smallest[-1] = min(smallest[-1], mid)
        sig.append(lo)
    return NoiseTolerance(coordinates=coordinates, sigma=np.array(sig), largest_passing_on_grid=np.array(largest),
                          grid=np.array(grids), walking=np.array(counts), capped=np.array(capped), seeds=seeds,
                          required=required, num_steps=num_steps, period=float(period), simulations=simulations,
                          nothing_passed=np.array(sig) == 0.0, smallest_tested=np.array(smallest))


__all__ = [
    "DEFAULT_NOISE_MAX", "GaitCycle", "IMPACTS_AFTER_PUSH", "NoiseTolerance", "PUSH_DURATION", "PhaseSweep",
    "PushThreshold", "gait_cycle", "noise_tolerance", "push_phase_sweep", "push_survived", "push_threshold",
    "step_midpoint",
]
