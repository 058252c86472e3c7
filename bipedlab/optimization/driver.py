"""One driver for every gait optimisation: methods, budget, seed, workers, progress and best-so-far.

:func:`minimize` minimises any objective ``f(p) -> float`` over a decision vector described by a
:class:`DecisionSpace` (its entry names and how to turn a vector into parameters). The two public entry
points differ only in their objective and its decision vector:

* :func:`optimize_gait`: the reward of report eq. 14 (:class:`~bipedlab.optimization.pd_objective.GaitObjective`)
  over the 11-vector of :class:`~bipedlab.optimization.pd_objective.GaitParameters`;
* :func:`optimize_vmc`: the cost of eq. 29 (:class:`~bipedlab.optimization.vmc_objective.VMCObjective`) over
  the nine parameters of :class:`~bipedlab.controllers.vmc.VMCOscillators`.

Methods (:data:`METHODS`, with the aliases of :data:`METHOD_ALIASES`): Nelder-Mead (local, as MATLAB's
``fminsearch`` that the course used), differential evolution (global, ``scipy.optimize.differential_evolution``)
and "multi-start", the honest analogue of MATLAB's GlobalSearch that the report used for eq. 29: a seeded
Latin-hypercube scatter of trial points scored in one batch, then Nelder-Mead runs from the best ones.
Every run has bounds, a seed, a hard evaluation budget, a progress bar, and returns the best so far when
the budget runs out or the user interrupts (Ctrl-C, the notebook's stop button). Evaluations go through a
map-like ``workers`` argument (scipy's convention): ``1`` serial, an int ``n > 1`` n threads of the
compiled batch engine (or a local process pool for an objective that cannot batch), or any
``map(func, iterable)`` callable, e.g. :func:`dask_map` for a Dask distributed cluster (the convention of
:mod:`bipedlab.workers`, shared with the NMPC push study). The bookkeeping
stays in the calling process, so every map gives the same result for the same seed.
"""
from __future__ import annotations

import math
import sys
import time
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, NamedTuple, Sequence

import numpy as np
from scipy import optimize as scipy_optimize
from scipy.stats import qmc

from bipedlab.analysis.metrics import GaitMetrics
from bipedlab.controllers.vmc import VMCOscillators
from bipedlab.optimization.pd_objective import PARAMETER_NAMES, GaitParameters, default_bounds
from bipedlab.optimization.scoring import PENALTY, Evaluation
from bipedlab.optimization.vmc_objective import VMC_PARAMETER_NAMES, VMCObjective, vmc_bounds
from bipedlab.params import BipedParams
from bipedlab.simulation.hybrid import Solution
from bipedlab.three_link.rules import COURSE_RULES, HybridRules
from bipedlab.validation import as_vector, positive_int, real_number
from bipedlab.workers import WorkerPool, dask_map  # noqa: F401 - dask_map is part of this module's API

METHODS = ("nelder-mead", "differential-evolution", "multi-start")
"""The driver's methods, by their canonical names."""

METHOD_ALIASES = {
    "nm": "nelder-mead", "fminsearch": "nelder-mead",
    "de": "differential-evolution",
    "multistart": "multi-start", "globalsearch": "multi-start",
}
"""Other names accepted for :data:`METHODS` (case, spaces and underscores do not matter)."""


def canonical_method(method: str) -> str:
    """The canonical name (one of :data:`METHODS`) of ``method`` or one of its :data:`METHOD_ALIASES`."""
    accepted = ", ".join(f"'{m}'" for m in METHODS)
    if not isinstance(method, str):
        raise TypeError(f"method must be one of {accepted} (or an alias: {sorted(METHOD_ALIASES)}), got {method!r}")
    key = method.lower().replace("_", "-").replace(" ", "-")
    key = METHOD_ALIASES.get(key, key)
    if key not in METHODS:
        raise ValueError(f"method must be one of {accepted} (or an alias: {sorted(METHOD_ALIASES)}), got {method!r}")
    return key


# ---------------------------------------------------------------------------------------------------------
# the decision vector and the result


@dataclass(frozen=True)
class DecisionSpace:
    """What the driver knows of a decision vector: the names of its entries, how a full vector becomes the
    caller's parameters (``decode``), and what to advise when the start scores the penalty."""

    names: tuple[str, ...]
    decode: Callable[[np.ndarray], Any]
    advice: str


@dataclass(kw_only=True)
class SearchResult:
    """What :func:`minimize` found: the best parameters (``best``, decoded), their value, metrics and reason
    (None and "" when the objective has no ``evaluate`` or nothing was evaluated), and the run's record.

    ``history`` is the best value after each evaluation; ``stop_reason`` is "converged", "budget exhausted"
    or "interrupted" (``interrupted`` is also a flag); ``start_value`` is the objective at x0, which is
    always evaluated first (NaN when nothing was).
    """

    best: Any
    best_value: float
    metrics: GaitMetrics | None
    reason: str
    evaluations: int
    history: np.ndarray = field(repr=False)
    stop_reason: str
    method: str
    wall_time: float
    message: str = ""
    start_value: float = float("nan")

    @property
    def interrupted(self) -> bool:
        return self.stop_reason == "interrupted"


# ---------------------------------------------------------------------------------------------------------
# bookkeeping: budget, best so far, progress


class _BudgetExhausted(Exception):
    """The run's evaluation budget is used up."""


class _LocalBudget(Exception):
    """One Nelder-Mead run of a multi-start used its share of the budget."""


class _LocalRun(NamedTuple):
    """How one Nelder-Mead run ended: converged (scipy's tolerances met) or not, and why."""

    converged: bool
    message: str


class _Tracker:
    """Counts evaluations, keeps the best, drives the progress bar and enforces the budget.

    It lives in the calling process (the workers only simulate), so the bookkeeping is identical for the
    serial, pool and Dask maps. ``full(z)`` maps the optimiser's reduced vector to the full p.
    """

    def __init__(self, objective, full, budget, progress, desc, caller, advice):
        self.objective, self.full, self.budget, self.method = objective, full, budget, desc
        self.caller, self.advice = caller, advice  # for the warning of a start in the penalty region
        self.count, self.best_value, self.best_z = 0, math.inf, None
        self.first_value = float("nan")  # x0 is always evaluated first (NM simplex vertex 0, DE member 0)
        self.history: list[float] = []
        self.bar = None
        if progress:
            from tqdm.auto import tqdm

            self.bar = tqdm(total=budget, desc=desc, unit="eval", leave=True)

    def remaining(self) -> int:
        return self.budget - self.count

    def record(self, zs, values) -> None:
        for z, v in zip(zs, values):
            v = float(v)
            if not math.isfinite(v):
                v = float(getattr(self.objective, "penalty", PENALTY))
            if self.count == 0:
                self.first_value = v
                self._warn_if_penalty(z, v)
            self.count += 1
            if v < self.best_value:  # strict: the first of equal values wins, whatever the map
                self.best_value, self.best_z = v, np.array(z, dtype=float)
            self.history.append(self.best_value)
        if self.bar is not None:
            self.bar.update(len(values))
            self.bar.set_postfix(best=f"{self.best_value:.5g}", refresh=False)

    def _warn_if_penalty(self, z, value) -> None:
        penalty = float(getattr(self.objective, "penalty", PENALTY))
        if value < penalty or self.method != "nelder-mead":
            return  # the global methods sample the whole bounds: a start in the penalty region does not stall them
        reason = ""
        if hasattr(self.objective, "evaluate"):
            try:  # one more run of x0, only in this case, to say why it is the penalty
                reason = f" ({self.objective.evaluate(self.full(z)).reason})"
            except Exception:  # noqa: BLE001 - the warning must not break the search
                reason = ""
        # point the warning at the student's line: the first frame outside this package
        frame, level = sys._getframe(1), 2
        while frame is not None and frame.f_globals.get("__name__", "").partition(".")[0] == "bipedlab":
            frame, level = frame.f_back, level + 1
        warnings.warn(
            f"{self.caller}: the search starts in the flat penalty region: x0 scores the penalty {penalty:g}"
            f"{reason}. Every nearby candidate scores the same, so Nelder-Mead has no slope to follow and "
            f"stops at the start. {self.advice}",
            UserWarning, stacklevel=level,
        )

    def close(self, complete: bool = False) -> None:
        """Close the bar; ``complete`` (a converged run) first sets its total to the evaluations made, so
        the bar ends at 100 % (green in JupyterLab) instead of at evaluations / budget (red)."""
        if self.bar is None:
            return
        if complete and self.bar.n < (self.bar.total or 0):
            self.bar.total = self.bar.n
            container = getattr(self.bar, "container", None)  # the JupyterLab bar keeps its own maximum
            if container is not None:
                container.children[1].max = self.bar.n
            self.bar.refresh()
        self.bar.close()


class _Reduced:
    """The objective over the free entries of p only (picklable: it goes to worker processes)."""

    def __init__(self, objective, template, free):
        self.objective, self.template, self.free = objective, np.asarray(template, float), np.asarray(free)

    def full(self, z) -> np.ndarray:
        p = self.template.copy()
        p[self.free] = z
        return p

    def __call__(self, z) -> float:
        return float(self.objective(self.full(z)))


def _evaluate_batch(tracker: _Tracker, reduced: _Reduced, pool: WorkerPool, zs) -> list[float]:
    """Evaluate candidates through the map, at most up to the budget, then record them."""
    zs = [np.asarray(z, dtype=float) for z in zs]
    if tracker.remaining() <= 0:
        raise _BudgetExhausted
    todo = zs[: tracker.remaining()]
    if pool.threads is not None and hasattr(reduced.objective, "evaluate_many"):
        # an int `workers` with the compiled batch engine: threads inside one process beat a process
        # pool (no start-up, no pickling) and give the same numbers
        evaluations = reduced.objective.evaluate_many([reduced.full(z) for z in todo], workers=pool.threads)
        values = [e.value for e in evaluations]
    elif pool.serial:
        # one at a time, recorded as they come: an interrupt keeps every finished evaluation
        values = []
        for z in todo:
            values.append(reduced(z))
            tracker.record([z], values[-1:])
        if len(todo) < len(zs):
            raise _BudgetExhausted
        return values
    else:
        values = list(pool.map(reduced, todo))
    tracker.record(todo, values)
    if len(todo) < len(zs):
        raise _BudgetExhausted
    return values


# ---------------------------------------------------------------------------------------------------------
# argument checks


def _check_bounds(bounds, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) arrays of one (low, high) pair per entry of p, or an error naming the bad pair."""
    try:
        bounds = None if isinstance(bounds, (str, bytes)) else list(bounds)
    except TypeError:
        bounds = None
    if bounds is None or len(bounds) != len(names):
        got = "not a sequence" if bounds is None else f"{len(bounds)}"
        raise ValueError(f"bounds needs {len(names)} (low, high) pairs, one per {tuple(names)}, got {got}")
    lower, upper = np.empty(len(bounds)), np.empty(len(bounds))
    for i, pair in enumerate(bounds):
        label = f"bounds[{i}] ({names[i]})"
        try:
            lo, hi = pair
        except (TypeError, ValueError):
            raise ValueError(f"{label} must be a (low, high) pair, got {pair!r}") from None
        lo = real_number(lo, f"{label} low", finite=False)
        hi = real_number(hi, f"{label} high", finite=False)
        if lo > hi:
            raise ValueError(f"{label} needs low <= high, got ({lo}, {hi})")
        lower[i], upper[i] = lo, hi
    return lower, upper


def _free_indices(free, names: Sequence[str], lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Indices of the entries named in ``free`` that the bounds leave free (low < high), in p's order."""
    names = tuple(names)
    if isinstance(free, str):
        free = [free]
    try:
        free = list(free)
    except TypeError:
        raise TypeError(f"free must be a list of parameter names from {names}, got {free!r}") from None
    if not free:
        raise ValueError(f"free must name at least one parameter to optimise; choose from {names}")
    unknown = [n for n in free if n not in names]
    if unknown:
        raise ValueError(f"unknown parameter names {unknown} in free; choose from {names}")
    free_idx = np.array([i for i, n in enumerate(names) if n in set(free)])
    # fixed-equal bounds are fixed parameters: differential evolution cannot sample a zero-width range
    free_idx = free_idx[lower[free_idx] < upper[free_idx]]
    if free_idx.size == 0:
        raise ValueError(f"free = {free}: every one of them is fixed by equal bounds (low == high), so there "
                         "is nothing to optimise; widen their bounds or free other parameters")
    return free_idx


def _initial_simplex(z0, lower, upper, scale=0.1):
    """x0 plus, per coordinate, a step of ``scale`` of the bounds' range (towards the roomier side).

    scipy's default steps 5 % of the value (0.00025 for a zero entry): with q3_0 = 0 and dq1_0 = 0 in the
    course start that would barely explore those directions.
    """
    n = len(z0)
    simplex = np.tile(z0, (n + 1, 1))
    for i in range(n):
        step = scale * (upper[i] - lower[i])
        if not math.isfinite(step) or step == 0:
            step = 0.05 * abs(z0[i]) or 0.00025
        simplex[i + 1, i] = z0[i] + step if z0[i] + step <= upper[i] else z0[i] - step
    return simplex


# ---------------------------------------------------------------------------------------------------------
# the driver


def minimize(
    objective: Callable[[np.ndarray], float],
    space: DecisionSpace,
    method: str,
    start: np.ndarray,
    bounds: Sequence[tuple[float, float]],
    free: Sequence[str],
    *,
    caller: str,
    seed: int | None,
    max_evaluations: int,
    workers: int | Callable,
    progress: bool,
    popsize: int,
    tol: float,
    options: dict[str, Any] | None,
    starts: int = 4,
    scatter: int | None = None,
) -> SearchResult:
    """Minimise ``objective`` over the full decision vector of ``space``, starting at ``start``.

    ``method`` is one of :data:`METHODS` or an alias; ``bounds`` one (low, high) pair per entry (``start``
    is clipped into them); ``free`` the names of the entries to optimise (the others stay at ``start``).
    ``caller`` names the public function in the warning of a start in the penalty region. The other
    arguments are described in :func:`optimize_gait` and :func:`optimize_vmc`. Every argument is checked
    before the first evaluation.
    """
    method_key = canonical_method(method)
    max_evaluations = positive_int(max_evaluations, "max_evaluations")
    popsize = positive_int(popsize, "popsize")
    starts = positive_int(starts, "starts")
    scatter = None if scatter is None else positive_int(scatter, "scatter")
    tol = real_number(tol, "tol")
    if tol <= 0:
        raise ValueError(f"tol must be positive, got {tol!r}")
    if options is not None and not isinstance(options, dict):
        raise TypeError(f"options must be a dict of scipy options or None, got {type(options).__name__}")
    lower, upper = _check_bounds(bounds, space.names)
    free_idx = _free_indices(free, space.names, lower, upper)
    if method_key != "nelder-mead":
        infinite = [f"bounds[{i}] ({space.names[i]})" for i in free_idx
                    if not (math.isfinite(lower[i]) and math.isfinite(upper[i]))]
        if infinite:
            raise ValueError(f"{method_key} samples inside the bounds, so they must be finite: "
                             f"{', '.join(infinite)} is not")
    pool = WorkerPool(workers)  # checked before the progress bar opens
    template = np.clip(np.asarray(start, dtype=float), lower, upper)
    reduced = _Reduced(objective, template, free_idx)
    z0, zl, zu = template[free_idx], lower[free_idx], upper[free_idx]
    penalty = float(getattr(objective, "penalty", PENALTY))
    tracker = _Tracker(objective, reduced.full, max_evaluations, progress, desc=method_key, caller=caller,
                       advice=space.advice)
    rng = np.random.default_rng(seed)  # the scatter of multi-start, the population of differential evolution

    def nelder_mead(z_start, budget: int) -> _LocalRun:
        """One Nelder-Mead run of at most ``budget`` evaluations after its initial simplex. The simplex is
        the only parallel part of Nelder-Mead."""
        simplex = _initial_simplex(z_start, zl, zu)
        values = _evaluate_batch(tracker, reduced, pool, simplex)
        simplex_values = {np.asarray(z, float).tobytes(): v for z, v in zip(simplex, values)}
        limit = tracker.count + budget

        def serial(z):
            key = np.asarray(z, float).tobytes()
            if key in simplex_values:  # scipy re-evaluates the initial simplex we already scored
                return simplex_values.pop(key)
            if tracker.count >= limit:
                raise _LocalBudget
            return _evaluate_batch(tracker, reduced, WorkerPool(1), [z])[0]

        # the driver enforces the budget; scipy's own limit sits above it and never ends a run
        opts = {"maxfev": 10 * budget, "xatol": tol, "fatol": tol, "initial_simplex": simplex,
                "adaptive": len(z_start) > 5}
        opts.update(options or {})
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # "initial guess is not within bounds" noise
            try:
                res = scipy_optimize.minimize(serial, z_start, method="Nelder-Mead", bounds=list(zip(zl, zu)),
                                              options=opts)
            except _LocalBudget:
                return _LocalRun(False, f"a Nelder-Mead run used its share of {budget} evaluations")
        return _LocalRun(bool(res.success), str(res.message))

    stop_reason, message, t_start, interrupted = "converged", "", time.perf_counter(), False
    try:
        if method_key == "nelder-mead":
            converged, message = nelder_mead(z0, max_evaluations)
        elif method_key == "multi-start":
            n_scatter = scatter if scatter is not None else max(4 * len(z0), max_evaluations // 4)
            trial = zl + qmc.LatinHypercube(d=len(z0), rng=rng).random(n_scatter) * (zu - zl)
            trial = np.vstack((z0[None, :], trial))  # x0 is one trial point: the result is at least as good
            values = np.asarray(_evaluate_batch(tracker, reduced, pool, trial))
            order = [k for k in np.argsort(values, kind="stable") if values[k] < penalty]
            chosen = [trial[k] for k in order[:starts]] or [z0]
            converged, runs = True, 0
            for j, z_start in enumerate(chosen):
                share = tracker.remaining() // (len(chosen) - j)
                if share <= len(z0) + 1:  # too little left for a simplex and a step
                    converged = False
                    break
                converged &= nelder_mead(np.asarray(z_start), share).converged
                runs += 1
            message = f"Nelder-Mead from {runs} of the best {len(chosen)} of {len(trial)} trial points"
        else:
            def batch_map(func, iterable):
                # scipy hands us its own wrapper of `reduced`; we evaluate `reduced` itself so the
                # workers receive one small picklable object per candidate
                return _evaluate_batch(tracker, reduced, pool, list(iterable))

            n_pop = max(5, popsize * len(z0))
            init = zl + qmc.LatinHypercube(d=len(z0), rng=rng).random(n_pop) * (zu - zl)
            init[0] = z0  # the start (e.g. the course gait) is one member: the result is at least as good
            opts = dict(strategy="best1bin", maxiter=max_evaluations, popsize=popsize, tol=tol, atol=0.0,
                        mutation=(0.5, 1.0), recombination=0.7, rng=rng, polish=False, init=init,
                        updating="deferred", workers=batch_map)
            opts.update(options or {})
            res = scipy_optimize.differential_evolution(reduced, list(zip(zl, zu)), **opts)
            converged, message = bool(res.success), str(res.message)
        stop_reason = "converged" if converged else "budget exhausted"
    except _BudgetExhausted:
        stop_reason, message = "budget exhausted", f"stopped after the budget of {max_evaluations} evaluations"
    except KeyboardInterrupt:
        interrupted = True
        stop_reason, message = "interrupted", f"interrupted after {tracker.count} evaluations"
    finally:
        pool.close(cancel=interrupted)
        tracker.close(complete=stop_reason == "converged")
    wall = time.perf_counter() - t_start

    evaluation: Evaluation | None = None
    if tracker.best_z is None:  # interrupted before the first evaluation finished
        best_vector, best_value = template, math.inf
    else:
        best_vector, best_value = reduced.full(tracker.best_z), tracker.best_value
        if hasattr(objective, "evaluate"):
            # one more (local) run for the metrics of the best; not counted against the budget
            try:
                evaluation = objective.evaluate(best_vector)
            except KeyboardInterrupt:  # a second Ctrl-C: the user really wants out; skip the metrics
                evaluation = None
    if stop_reason == "converged" and tracker.count >= max_evaluations:
        stop_reason = "budget exhausted"
    if tracker.count and best_value >= penalty:
        message += " (every evaluation scored the penalty: no walking gait was found)"
    return SearchResult(
        best=space.decode(best_vector), best_value=best_value,
        metrics=None if evaluation is None else evaluation.metrics,
        reason="" if evaluation is None else evaluation.reason,
        evaluations=tracker.count, history=np.array(tracker.history), stop_reason=stop_reason,
        method=method_key, wall_time=wall, message=message,
        start_value=tracker.first_value,
    )


# ---------------------------------------------------------------------------------------------------------
# the virtual-constraint gait (eq. 14)


@dataclass(kw_only=True)
class OptimizationResult(SearchResult):
    """What :func:`optimize_gait` found (see :class:`SearchResult`).

    ``best`` is the full decision vector as :class:`GaitParameters` (q2_0 already set to -q1_0 when the
    objective starts on the ground); ``num_steps`` and ``rules`` are the objective's, for :meth:`solution`.
    """

    best: GaitParameters
    num_steps: int = 10
    rules: HybridRules = COURSE_RULES

    @property
    def x(self) -> np.ndarray:
        return self.best.to_vector()

    def solution(self, num_steps: int | None = None, params: BipedParams | None = None) -> Solution:
        """Re-simulate the best gait (deterministic: the same run the optimiser scored)."""
        return self.best.simulate(num_steps if num_steps is not None else self.num_steps, params, self.rules)

    def summary(self) -> str:
        m = self.metrics
        text = (f"{self.method}: f = {self.best_value:.6g} after {self.evaluations} evaluations "
                f"({self.stop_reason}, {self.wall_time:.1f} s)")
        if m is not None:
            text += (f"\n  mean velocity {m.mean_velocity:.4f} m/s, effort {m.effort:.0f}, "
                     f"CoT {m.cost_of_transport:.0f}, d {m.distance:.4f} m, t_f {m.duration:.2f} s, {m.status.value}")
        return text


def optimize_gait(
    objective: Callable[[np.ndarray], float],
    method: str = "nelder-mead",
    x0: GaitParameters | Sequence[float] | None = None,
    bounds: Sequence[tuple[float, float]] | None = None,
    *,
    free: Sequence[str] | None = None,
    seed: int | None = 0,
    max_evaluations: int = 1000,
    workers: int | Callable = 1,
    progress: bool = True,
    popsize: int = 10,
    tol: float = 1e-6,
    starts: int = 4,
    scatter: int | None = None,
    options: dict[str, Any] | None = None,
) -> OptimizationResult:
    """Minimise ``objective`` (e.g. :class:`GaitObjective`, report eq. 14) over the decision vector p.

    Parameters
    ----------
    objective : callable p -> float on the 11-vector of :class:`GaitParameters` (picklable for a pool/Dask).
    method : "nelder-mead" (local, as MATLAB's fminsearch used by the course), "differential-evolution"
        (global, scipy's ``differential_evolution`` with ``updating='deferred'`` so a generation is one
        batch for the map) or "multi-start" (as in :func:`optimize_vmc`); aliases in :data:`METHOD_ALIASES`.
    x0 : the start (default: the course gait). Nelder-Mead starts there; differential evolution puts it
        in its initial population, multi-start among its trial points.
    bounds : one (low, high) per entry of p (default :func:`default_bounds`); x0 is clipped into them.
    free : names (from :data:`PARAMETER_NAMES`) of the entries to optimise; the others stay at x0.
        Default: all but q2_0 when the objective starts on the ground (it is then -q1_0 anyway).
    seed : makes the run reproducible (the initial population of differential evolution, the scatter of
        multi-start; Nelder-Mead is deterministic). Serial, pool and Dask maps give the same result.
    max_evaluations : hard budget on objective calls; when reached, the best so far is returned with
        ``stop_reason = "budget exhausted"``.
    workers : 1 (serial), an int n > 1 (n local workers, -1 for all cores), or a map-like callable
        ``map(func, iterable)`` such as :func:`dask_map` or ``ProcessPoolExecutor().map``. With an int, a
        :class:`GaitObjective` batches through :func:`bipedlab.simulation.batch.simulate_many` (compiled engine,
        n threads); another objective uses a process pool of n. Nelder-Mead is sequential: the workers
        only evaluate its initial simplex (n + 1 points) in parallel.
    progress : show a tqdm bar (terminal or JupyterLab) with the best value so far.
    popsize, tol, options : passed to the scipy optimiser (``options`` overrides).
    starts, scatter : of multi-start (see :func:`optimize_vmc`).

    A KeyboardInterrupt (Ctrl-C, the notebook's stop button) returns the best so far with
    ``stop_reason = "interrupted"``.

    Every argument is checked before the first evaluation (a NaN in x0 or a bound, ``free=[]``,
    ``max_evaluations=2.7``, ... raise ValueError or TypeError naming it). A start that already scores the
    penalty warns (UserWarning) that the search begins in the flat penalty region, and what to try.
    """
    if not callable(objective):
        raise TypeError(f"objective must be callable as objective(p) -> float, got {type(objective).__name__}")
    if x0 is None:
        start = GaitParameters()
    elif isinstance(x0, GaitParameters):
        start = x0
    else:
        start = GaitParameters.from_vector(x0, name="x0")
    on_ground = bool(getattr(objective, "on_ground", False))
    if on_ground:
        start = start.on_ground()
    if free is None:
        free = [n for n in PARAMETER_NAMES if not (on_ground and n == "q2_0")]

    def decode(p: np.ndarray) -> GaitParameters:
        gait = GaitParameters.from_vector(p)
        return gait.on_ground() if on_ground else gait

    space = DecisionSpace(PARAMETER_NAMES, decode, advice=(
        "Try a start that walks (the course gait GaitParameters() does), smaller initial rates or a torso "
        "lean alpha closer to the course's in x0, or method='differential-evolution', which samples the whole "
        "bounds."))
    search = minimize(objective, space, method, start.to_vector(), default_bounds() if bounds is None else bounds,
                      free, caller="optimize_gait", seed=seed, max_evaluations=max_evaluations, workers=workers,
                      progress=progress, popsize=popsize, tol=tol, options=options, starts=starts, scatter=scatter)
    return OptimizationResult(**vars(search), num_steps=int(getattr(objective, "num_steps", 10)),
                              rules=getattr(objective, "rules", COURSE_RULES))


# ---------------------------------------------------------------------------------------------------------
# the virtual-oscillator controller (eq. 29)


@dataclass(kw_only=True)
class VMCOptimizationResult(SearchResult):
    """What :func:`optimize_vmc` found (see :class:`SearchResult`): ``best`` is the controller."""

    best: VMCOscillators

    @property
    def x(self) -> np.ndarray:
        return self.best.parameter_vector()

    def summary(self) -> str:
        text = (f"{self.method}: f = {self.best_value:.6g} after {self.evaluations} evaluations "
                f"({self.stop_reason}, {self.wall_time:.1f} s)")
        m = self.metrics
        if m is not None:
            text += (f"\n  window velocity {m.window_velocity(10):.4f} m/s, d {m.distance:.3f} m in "
                     f"{m.num_steps} impacts, d/impacts {m.distance_per_impact:.3f} m, "
                     f"mean 1/T {m.mean_step_frequency:.2f} Hz, {m.impact_rate:.2f} impacts/s")
        return text


def optimize_vmc(
    objective: VMCObjective,
    method: str = "multi-start",
    x0: VMCOscillators | Sequence[float] | None = None,
    bounds: Sequence[tuple[float, float]] | None = None,
    *,
    free: Sequence[str] | None = None,
    seed: int | None = 0,
    max_evaluations: int = 400,
    workers: int | Callable = 1,
    progress: bool = True,
    starts: int = 4,
    scatter: int | None = None,
    popsize: int = 8,
    tol: float = 1e-6,
    options: dict[str, Any] | None = None,
) -> VMCOptimizationResult:
    """Minimise ``objective`` (:class:`VMCObjective`, eq. 29) over the nine VMC parameters.

    method : "multi-start" (default; GlobalSearch's analogue: ``scatter`` Latin-hypercube trial points plus
        x0 in one batch (default: a quarter of the budget, at least 4 per free parameter), then Nelder-Mead
        from the ``starts`` best that do not score the penalty, each with an equal share of the rest of the
        budget), "nelder-mead" (from x0), or "differential-evolution" (x0 in the initial population).
    x0 : the start (default: the report's optimised set); bounds default :func:`vmc_bounds`; free : names
        of the parameters to optimise (the others stay at x0). seed, max_evaluations, workers, progress,
        popsize, tol, options : as in :func:`optimize_gait`.
    """
    if not callable(objective):
        raise TypeError(f"objective must be callable as objective(p) -> float (a VMCObjective), "
                        f"got {type(objective).__name__}")
    if x0 is None:
        start = VMCOscillators()
    elif isinstance(x0, VMCOscillators):
        start = x0
    else:
        start = VMCOscillators(*as_vector(x0, len(VMC_PARAMETER_NAMES), f"x0 {VMC_PARAMETER_NAMES}").tolist())
    space = DecisionSpace(VMC_PARAMETER_NAMES, lambda p: VMCOscillators(*p.tolist()), advice=(
        "Try a start that walks (the report's set VMCOscillators() does), or method='multi-start' or "
        "'differential-evolution', which sample the whole bounds."))
    search = minimize(objective, space, method, start.parameter_vector(), vmc_bounds() if bounds is None else bounds,
                      VMC_PARAMETER_NAMES if free is None else free, caller="optimize_vmc", seed=seed,
                      max_evaluations=max_evaluations, workers=workers, progress=progress, popsize=popsize, tol=tol,
                      options=options, starts=starts, scatter=scatter)
    return VMCOptimizationResult(**vars(search))


__all__ = [
    "METHODS", "METHOD_ALIASES", "DecisionSpace", "OptimizationResult", "SearchResult", "VMCOptimizationResult",
    "canonical_method", "dask_map", "minimize", "optimize_gait", "optimize_vmc",
]
