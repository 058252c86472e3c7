"""Global optimisation of the virtual-oscillator controller (report sections 2.3.2-2.3.7, eq. 29).

Decision vector: the nine parameters of :class:`~bipedlab.controllers.vmc.VMCOscillators`, in its field
order (:data:`VMC_PARAMETER_NAMES`): b_h, b_s, b_t, q_target_1, q_target_2, q_target_3, sigma_swf, f_lift,
q1_lift_trigger. The walk starts from a fixed state (the course start by default).

Cost (eq. 29), minimised::

    f = w1 |v_target - v| + w2 CoT - w3 d + w4 l_step^2 + w5 f_step^2,     CoT = effort / d

with v the hip advance / time over the last ``velocity_window`` impacts (the whole walk with None), d the
distance, l_step = d / impacts (the report's step length for this gait) and f_step the mean of
1 / (step duration) (``frequency="mean"``, the report's reading) or impacts / s (``"rate"``). A negative w4 or
w5 maximises the step length or frequency. A fall, no impact within 2 s, a diverged run, a negative
distance or velocity, or a non-finite value scores the report's constant 10000 (:data:`~bipedlab.optimization.pd.PENALTY`).
Optionally every evaluation also has to survive a push (re-optimising under the push, section 2.3.8): the
cost is then that of the pushed walk, which must make 10 impacts after the push, and the same controller
must also walk all its steps without the push.

:func:`optimize_vmc` is the machinery of :func:`bipedlab.optimization.pd.optimize_gait` (budget, seed, progress
bar, ``workers`` as an int, a process pool or a Dask map, best-so-far on interrupt) over this vector, with
three methods: Nelder-Mead (local), differential evolution (global), and "multi-start" - the honest
analogue of MATLAB's GlobalSearch that the report used: a seeded Latin-hypercube scatter of trial points
scored in one batch, then Nelder-Mead runs from the best distinct ones.
"""
from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from scipy import optimize as _sciopt
from scipy.stats import qmc as _qmc

from bipedlab.analysis.metrics import GaitMetrics
from bipedlab.simulation.batch import simulate_many
from bipedlab.controllers.vmc import VMCOscillators
from bipedlab.optimization.pd import (
    PENALTY,
    Evaluation,
    _BudgetExhausted,
    _evaluate_batch,
    _initial_simplex,
    _Pool,
    _Reduced,
    _Tracker,
)
from bipedlab.params import BipedParams
from bipedlab.analysis.robustness import IMPACTS_AFTER_PUSH
from bipedlab.analysis.robustness import _push_survived
from bipedlab.simulation.hybrid import COURSE_DQ0
from bipedlab.simulation.hybrid import COURSE_Q0
from bipedlab.simulation.inputs import Push
from bipedlab.simulation.results import StopReason
from bipedlab.validation import choice, instance, positive_int, real_number

VMC_PARAMETER_NAMES = VMCOscillators.parameter_names()
"""The nine entries of the decision vector, in the order of VMCOscillators' fields."""


def vmc_bounds() -> list[tuple[float, float]]:
    """Bounds of the nine parameters: dampings 20-200 N s/rad (below about 20 the swing spring k_s is
    negative: k = b^2/(m l) - m g / 2), stance target 0-0.6 rad, swing target -0.6-0 rad, torso -0.2-0.3 rad,
    sigma_swf 0.03-0.4 rad, f_lift 0-200 N, lift trigger -0.5-0 rad."""
    return [(20.0, 200.0), (20.0, 200.0), (20.0, 200.0), (0.0, 0.6), (-0.6, 0.0), (-0.2, 0.3),
            (0.03, 0.4), (0.0, 200.0), (-0.5, 0.0)]


@dataclass(frozen=True)
class VMCObjective:
    """Eq. 29 as a picklable callable on the 9-vector of :data:`VMC_PARAMETER_NAMES` (see the module doc).

    Attributes: w1..w5 [-]; target_velocity [m/s]; num_steps per evaluation; velocity_window (impacts, or
    None for the whole walk); frequency "mean" or "rate"; q0, dq0 the start [rad, rad/s]; push an optional
    :class:`~bipedlab.Push` the walk must survive (:data:`~bipedlab.analysis.robustness.IMPACTS_AFTER_PUSH` impacts
    after it; num_steps must leave room for them; the unpushed walk must complete too); penalty; params.
    """

    w1: float = 0.0
    w2: float = 0.0
    w3: float = 1.0
    w4: float = 0.0
    w5: float = 0.0
    target_velocity: float = 0.0
    num_steps: int = 20
    velocity_window: int | None = 10
    frequency: str = "mean"
    q0: tuple = COURSE_Q0
    dq0: tuple = COURSE_DQ0
    push: Push | None = None
    penalty: float = PENALTY
    params: BipedParams | None = None

    def __post_init__(self) -> None:
        for name in ("w1", "w2", "w3", "w4", "w5", "target_velocity", "penalty"):
            object.__setattr__(self, name, real_number(getattr(self, name), f"VMCObjective.{name}"))
        object.__setattr__(self, "num_steps", positive_int(self.num_steps, "VMCObjective.num_steps"))
        if self.velocity_window is not None:  # None: the whole walk
            object.__setattr__(self, "velocity_window",
                               positive_int(self.velocity_window, "VMCObjective.velocity_window (or None)"))
        choice(self.frequency, "VMCObjective.frequency", ("mean", "rate"))
        if self.push is not None:
            instance(self.push, "VMCObjective.push (or None)", Push)

    def controller(self, p) -> VMCOscillators:
        if isinstance(p, VMCOscillators):
            return p
        p = np.asarray(p, dtype=float).ravel()
        if p.shape != (len(VMC_PARAMETER_NAMES),):
            raise ValueError(f"p must have {len(VMC_PARAMETER_NAMES)} entries {VMC_PARAMETER_NAMES}, got {p.shape}")
        return VMCOscillators(*p.tolist())

    def velocity(self, metrics: GaitMetrics) -> float:
        """v of eq. 29: hip advance / time over the last ``velocity_window`` impacts (or the whole walk)."""
        if self.velocity_window is None:
            return metrics.average_velocity
        return metrics.window_velocity(self.velocity_window)

    def step_frequency(self, metrics: GaitMetrics) -> float:
        return metrics.mean_step_frequency if self.frequency == "mean" else metrics.impact_rate

    def reward(self, metrics: GaitMetrics) -> Evaluation:
        """Eq. 29 on given metrics, with the corner cases mapped to the penalty."""
        if metrics.status is StopReason.FELL:
            return Evaluation(self.penalty, "fell", metrics)
        if metrics.status is not StopReason.COMPLETED:
            return Evaluation(self.penalty, metrics.status.value, metrics)
        if self.push is not None and not _push_survived(metrics, self.push.end, IMPACTS_AFTER_PUSH):
            return Evaluation(self.penalty, "did not survive the push", metrics)
        v = self.velocity(metrics)
        if not metrics.distance > 0 or not v > 0:
            return Evaluation(self.penalty, "walked backwards", metrics)
        value = (self.w1 * abs(self.target_velocity - v)
                 + (self.w2 * metrics.cost_of_transport if self.w2 else 0.0)
                 - self.w3 * metrics.distance
                 + self.w4 * metrics.distance_per_impact ** 2
                 + (self.w5 * self.step_frequency(metrics) ** 2 if self.w5 else 0.0))
        if not math.isfinite(value):
            return Evaluation(self.penalty, "not finite", metrics)
        return Evaluation(float(value), "ok", metrics)

    def evaluate_many(self, ps, workers: int = 1) -> list[Evaluation]:
        """Score many parameter vectors in one :func:`bipedlab.simulate_many` batch (compiled, threads)."""
        out: list[Evaluation | None] = [None] * len(ps)
        runnable = []
        for i, p in enumerate(ps):
            try:
                runnable.append((i, self.controller(p)))
            except (TypeError, ValueError) as exc:
                out[i] = Evaluation(self.penalty, f"invalid parameters: {exc}", None)
        if runnable:
            controllers = [c for _, c in runnable]
            if self.push is None:
                result = simulate_many(self.q0, self.dq0, controllers, self.num_steps, self.params,
                                       workers=max(1, int(workers)), metrics_only=True)
                for (i, _), metrics in zip(runnable, result.metrics):
                    out[i] = self.reward(metrics)
            else:  # each controller twice: with the push, and without it
                result = simulate_many(self.q0, self.dq0, [c for c in controllers for _ in (0, 1)], self.num_steps,
                                       self.params, workers=max(1, int(workers)), metrics_only=True,
                                       push=[self.push, None] * len(controllers))
                for k, (i, _) in enumerate(runnable):
                    pushed, free = result.metrics[2 * k], result.metrics[2 * k + 1]
                    if free.status is not StopReason.COMPLETED:
                        out[i] = Evaluation(self.penalty, "does not walk without the push", pushed)
                    else:
                        out[i] = self.reward(pushed)
        return out

    def evaluate(self, p) -> Evaluation:
        return self.evaluate_many([p], workers=1)[0]

    def __call__(self, p) -> float:
        return self.evaluate(p).value


@dataclass
class VMCOptimizationResult:
    """What :func:`optimize_vmc` found: the best controller, its cost and metrics, and the run's record
    (``history``: best cost after each evaluation; ``stop_reason``: "converged", "budget exhausted" or
    "interrupted")."""

    best: VMCOscillators
    best_value: float
    metrics: GaitMetrics | None
    reason: str
    evaluations: int
    history: np.ndarray = field(repr=False)
    stop_reason: str
    method: str
    wall_time: float
    start_value: float = float("nan")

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


def _method_key(method: str) -> str:
    key = str(method).lower().replace("_", "-").replace(" ", "-")
    aliases = {"nm": "nelder-mead", "fminsearch": "nelder-mead", "nelder-mead": "nelder-mead",
               "de": "differential-evolution", "differential-evolution": "differential-evolution",
               "multi-start": "multi-start", "multistart": "multi-start", "globalsearch": "multi-start"}
    if key not in aliases:
        raise ValueError(f"method must be 'multi-start', 'nelder-mead' or 'differential-evolution', got {method!r}")
    return aliases[key]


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
        x0 in one batch, then Nelder-Mead from the ``starts`` best, each with an equal share of the rest of
        the budget), "nelder-mead" (from x0), or "differential-evolution" (x0 in the initial population).
    x0 : the start (default: the report's optimised set); bounds default :func:`vmc_bounds`; free : names
        of the parameters to optimise (the others stay at x0). seed, max_evaluations, workers, progress,
        popsize, tol, options : as in :func:`bipedlab.optimization.pd.optimize_gait`.
    """
    method_key = _method_key(method)
    max_evaluations = positive_int(max_evaluations, "max_evaluations")
    starts = positive_int(starts, "starts")
    start = x0 if isinstance(x0, VMCOscillators) else (VMCOscillators() if x0 is None else VMCOscillators(*x0))
    bounds = list(vmc_bounds() if bounds is None else bounds)
    if len(bounds) != len(VMC_PARAMETER_NAMES):
        raise ValueError(f"bounds needs {len(VMC_PARAMETER_NAMES)} (low, high) pairs, got {len(bounds)}")
    lower = np.array([b[0] for b in bounds], dtype=float)
    upper = np.array([b[1] for b in bounds], dtype=float)
    if np.any(lower > upper):
        raise ValueError("every bound needs low <= high")
    free = list(VMC_PARAMETER_NAMES if free is None else free)
    unknown = set(free) - set(VMC_PARAMETER_NAMES)
    if unknown:
        raise ValueError(f"unknown parameter names {sorted(unknown)}; choose from {VMC_PARAMETER_NAMES}")
    free_idx = np.array([i for i, n in enumerate(VMC_PARAMETER_NAMES) if n in set(free)], dtype=int)
    free_idx = free_idx[lower[free_idx] < upper[free_idx]]
    template = np.clip(start.parameter_vector(), lower, upper)
    reduced = _Reduced(objective, template, free_idx)
    z0, zl, zu = template[free_idx], lower[free_idx], upper[free_idx]
    tracker = _Tracker(objective, reduced.full, int(max_evaluations), progress, desc=method_key)
    pool = _Pool(workers)
    rng = np.random.default_rng(seed)
    stop_reason, t_start, interrupted = "converged", time.perf_counter(), False

    def nelder_mead(z_start, budget):
        simplex = _initial_simplex(z_start, zl, zu)
        values = _evaluate_batch(tracker, reduced, pool, simplex)
        cache = {np.asarray(z, float).tobytes(): v for z, v in zip(simplex, values)}
        limit = tracker.count + budget

        def serial(z):
            key = np.asarray(z, float).tobytes()
            if key in cache:
                return cache.pop(key)
            if tracker.count >= limit:
                raise _LocalBudget
            return _evaluate_batch(tracker, reduced, _Pool(1), [z])[0]

        opts = {"maxfev": 10 * budget, "xatol": tol, "fatol": tol, "initial_simplex": simplex,
                "adaptive": len(z_start) > 5}
        opts.update(options or {})
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            try:
                res = _sciopt.minimize(serial, z_start, method="Nelder-Mead", bounds=list(zip(zl, zu)),
                                       options=opts)
                return bool(res.success)
            except _LocalBudget:
                return False

    try:
        if method_key == "nelder-mead":
            if not nelder_mead(z0, int(max_evaluations)):
                stop_reason = "budget exhausted"
        elif method_key == "multi-start":
            n_scatter = scatter if scatter is not None else max(4 * len(z0), int(max_evaluations) // 4)
            trial = zl + _qmc.LatinHypercube(d=len(z0), rng=rng).random(int(n_scatter)) * (zu - zl)
            trial = np.vstack((z0[None, :], trial))
            values = np.asarray(_evaluate_batch(tracker, reduced, pool, trial))
            order = [k for k in np.argsort(values, kind="stable") if values[k] < objective.penalty]
            chosen = [trial[k] for k in order[:starts]] or [z0]
            converged = True
            for j, z_start in enumerate(chosen):
                share = tracker.remaining() // (len(chosen) - j)
                if share <= len(z0) + 1:
                    converged = False
                    break
                converged &= nelder_mead(np.asarray(z_start), share)
            if not converged:
                stop_reason = "budget exhausted"
        else:
            def batch_map(func, iterable):
                return _evaluate_batch(tracker, reduced, pool, list(iterable))

            n_pop = max(5, popsize * len(z0))
            init = zl + _qmc.LatinHypercube(d=len(z0), rng=rng).random(n_pop) * (zu - zl)
            init[0] = z0
            opts = dict(strategy="best1bin", maxiter=int(max_evaluations), popsize=popsize, tol=tol, atol=0.0,
                        mutation=(0.5, 1.0), recombination=0.7, rng=rng, polish=False, init=init,
                        updating="deferred", workers=batch_map)
            opts.update(options or {})
            res = _sciopt.differential_evolution(reduced, list(zip(zl, zu)), **opts)
            stop_reason = "converged" if res.success else "budget exhausted"
    except _BudgetExhausted:
        stop_reason = "budget exhausted"
    except KeyboardInterrupt:
        interrupted, stop_reason = True, "interrupted"
    finally:
        pool.close(cancel=interrupted)
        tracker.close()
    wall = time.perf_counter() - t_start
    if tracker.best_z is None:
        best, best_value, evaluation = start, math.inf, None
    else:
        best = VMCOscillators(*reduced.full(tracker.best_z).tolist())
        best_value = tracker.best_value
        evaluation = objective.evaluate(best)
    if stop_reason == "converged" and tracker.count >= max_evaluations:
        stop_reason = "budget exhausted"
    return VMCOptimizationResult(
        best=best, best_value=best_value, metrics=None if evaluation is None else evaluation.metrics,
        reason="" if evaluation is None else evaluation.reason, evaluations=tracker.count,
        history=np.array(tracker.history), stop_reason=stop_reason, method=method_key, wall_time=wall,
        start_value=tracker.first_value,
    )


class _LocalBudget(Exception):
    """One Nelder-Mead run of a multi-start used its share of the budget."""


__all__ = ["VMCObjective", "VMCOptimizationResult", "VMC_PARAMETER_NAMES", "optimize_vmc", "vmc_bounds"]
