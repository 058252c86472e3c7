"""Optimising the virtual-constraint gait: the reward of report eq. 14 and two optimisers behind one function.

Decision vector (the report's order, section "Introduction of a first controller", after eq. 13)::

    p = [q0 (3), dq0 (3), alpha, kP1, kD1, kP2, kD2]
         index 0-2  3-5    6      7    8    9    10     (13 numbers)

Note that :class:`~bipedlab.VirtualConstraintPD` takes its gains as keywords in a different order
(kp1, kp2, kd1, kd2, alpha); :class:`GaitParameters` converts between the two.

Reward (report eq. 14), minimised::

    f(p) = w1 |xdot_target - xbar_dot| + w2 CoT - w3 d

with xbar_dot the mean hip velocity over the last step, CoT = effort / d and d the distance walked
(definitions in :mod:`bipedlab.analysis.metrics`). A run that falls, walks backwards, stands still (no impact
within 2 s), diverges, or cannot be simulated at all scores the report's large constant
:data:`PENALTY` = 10000 instead.

:func:`optimize_gait` runs a local search (Nelder-Mead, as MATLAB's ``fminsearch`` that the course used)
or a global one (``scipy.optimize.differential_evolution``) with bounds, a seed, a hard evaluation budget,
a progress bar and a best-so-far result when the budget runs out or the user interrupts (Ctrl-C /
the notebook's stop button). Evaluations go through a map-like ``workers`` argument (scipy's convention):
``1`` serial, an int ``n > 1`` a local process pool, or any ``map(func, iterable)`` callable, e.g.
:func:`dask_map` for a Dask distributed cluster.
"""
from __future__ import annotations

import concurrent.futures
import math
import sys
import time
import warnings
from dataclasses import dataclass, replace
from typing import Any, Callable, Iterable, Sequence

import numpy as np
from scipy import optimize as _sciopt
from scipy.stats import qmc as _qmc

from bipedlab.validation import positive_int, real_number
from bipedlab.analysis.metrics import GaitMetrics
from bipedlab.analysis.metrics import analyse
from bipedlab.simulation.batch import simulate_many
from bipedlab.controllers import VirtualConstraintPD
from bipedlab.three_link.rules import COURSE_RULES
from bipedlab.three_link.rules import HybridRules
from bipedlab.params import BipedParams
from bipedlab.simulation.hybrid import COURSE_DQ0
from bipedlab.simulation.hybrid import COURSE_Q0
from bipedlab.simulation.hybrid import Solution
from bipedlab.simulation.hybrid import StopReason
from bipedlab.simulation.hybrid import has_fallen
from bipedlab.simulation.hybrid import simulate

_COURSE_PD = VirtualConstraintPD()  # the course gains, defined once in the controller

PENALTY = 10000.0
"""The report's large constant for a gait that falls, walks backwards or does not step."""

PARAMETER_NAMES = ("q1_0", "q2_0", "q3_0", "dq1_0", "dq2_0", "dq3_0", "alpha", "kp1", "kd1", "kp2", "kd2")
"""Names of the 11 entries of p, in the report's order (q0 and dq0 are three entries each)."""

ANGLE_LIMIT = math.pi / 4  # |angles| below 45 degrees keep the start (and the torso lean) upright
RATE_LIMIT = 10.0  # [rad/s]; the course start has the torso at 8 rad/s
KP_MAX, KD_MAX = 1000.0, 150.0  # about twice the course gains: beyond that the torque clip dominates


@dataclass(frozen=True)
class GaitParameters:
    """The decision vector p of report eq. 14: initial state and controller parameters.

    Units: angles [rad], rates [rad/s], kP [N m/rad], kD [N m s/rad]. The defaults are the course's
    (docs/model.md): q0 = [pi/9, -pi/9, 0], dq0 = [0, 0, 8], alpha = 10.4 deg, kP1 = 457.5, kD1 = 77.05,
    kP2 = 161, kD2 = 5.
    """

    q0: tuple[float, float, float] = COURSE_Q0
    dq0: tuple[float, float, float] = COURSE_DQ0
    alpha: float = _COURSE_PD.alpha
    kp1: float = _COURSE_PD.kp1
    kd1: float = _COURSE_PD.kd1
    kp2: float = _COURSE_PD.kp2
    kd2: float = _COURSE_PD.kd2

    def __post_init__(self) -> None:
        for name in ("q0", "dq0"):
            value = getattr(self, name)
            try:
                items = None if isinstance(value, (str, bytes)) else list(value)
            except TypeError:
                items = None
            if items is None:
                raise TypeError(f"GaitParameters.{name} must be a sequence of 3 real numbers, got {value!r}")
            if len(items) != 3:
                raise ValueError(f"GaitParameters.{name} must have 3 entries, got {len(items)}: {value!r}")
            object.__setattr__(self, name, tuple(
                real_number(v, f"GaitParameters.{name}[{i}]") for i, v in enumerate(items)))
        for name in ("alpha", "kp1", "kd1", "kp2", "kd2"):
            object.__setattr__(self, name, real_number(getattr(self, name), f"GaitParameters.{name}"))

    def to_vector(self) -> np.ndarray:
        """p = [q0, dq0, alpha, kP1, kD1, kP2, kD2] (11 numbers, the report's order)."""
        return np.array([*self.q0, *self.dq0, self.alpha, self.kp1, self.kd1, self.kp2, self.kd2])

    @classmethod
    def from_vector(cls, p: Sequence[float], name: str = "p") -> "GaitParameters":
        """Inverse of :meth:`to_vector`; ``name`` is the argument named in the error of a bad ``p``."""
        if isinstance(p, (str, bytes)) or (isinstance(p, np.ndarray) and p.dtype.kind not in "iuf"):
            raise TypeError(f"{name} must be a sequence of {len(PARAMETER_NAMES)} real numbers, got {p!r}")
        try:
            p = np.asarray(p, dtype=float).ravel()
        except (TypeError, ValueError):
            raise TypeError(f"{name} must be a sequence of {len(PARAMETER_NAMES)} real numbers, got {p!r}") from None
        if p.shape != (len(PARAMETER_NAMES),):
            raise ValueError(f"{name} must have {len(PARAMETER_NAMES)} entries {PARAMETER_NAMES}, got {p.shape}")
        bad = [f"{name}[{i}] ({n}) = {v}" for i, (n, v) in enumerate(zip(PARAMETER_NAMES, p)) if not np.isfinite(v)]
        if bad:
            raise ValueError(f"{name} must be finite: {', '.join(bad)}")
        return cls(tuple(p[0:3]), tuple(p[3:6]), *p[6:11])

    def on_ground(self) -> "GaitParameters":
        """The same parameters with q2 = -q1: both feet on the ground at the start, as the course's q0."""
        return replace(self, q0=(self.q0[0], -self.q0[0], self.q0[2]))

    def controller(self) -> VirtualConstraintPD:
        """The eq. 13 controller with these gains."""
        return VirtualConstraintPD(kp1=self.kp1, kp2=self.kp2, kd1=self.kd1, kd2=self.kd2, alpha=self.alpha)

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q0, dq0) as arrays."""
        return np.array(self.q0), np.array(self.dq0)

    def simulate(self, num_steps: int = 10, params: BipedParams | None = None,
                 rules: HybridRules = COURSE_RULES) -> Solution:
        """Simulate this gait (see :func:`bipedlab.simulate`)."""
        q0, dq0 = self.initial_state()
        return simulate(q0, dq0, self.controller(), num_steps, params, rules=rules)

    def as_dict(self) -> dict[str, float]:
        return dict(zip(PARAMETER_NAMES, self.to_vector().tolist()))


def default_bounds() -> list[tuple[float, float]]:
    """Bounds on p that keep the gait physical: |angles| <= pi/4, |rates| <= 10 rad/s, gains >= 0.

    The stance angle q1_0 is kept positive (hip ahead of the stance foot, as at the end of a step);
    q2_0 is free within +-pi/4 (it is overridden by -q1_0 when the objective starts on the ground).
    Upper gain bounds are about twice the course gains, beyond which the 30 N m clip saturates anyway.
    """
    a, r = ANGLE_LIMIT, RATE_LIMIT
    return [
        (0.0, a), (-a, a), (-a, a),  # q0
        (-r, r), (-r, r), (-r, r),  # dq0
        (-a, a),  # alpha
        (0.0, KP_MAX), (0.0, KD_MAX), (0.0, KP_MAX), (0.0, KD_MAX),  # kP1, kD1, kP2, kD2
    ]


# ---------------------------------------------------------------------------------------------------------
# the reward


@dataclass(frozen=True)
class Evaluation:
    """One evaluation of the reward: its value, why it is what it is, and the metrics (None if no run)."""

    value: float
    reason: str  # "ok", or the corner case that gave PENALTY
    metrics: GaitMetrics | None


@dataclass(frozen=True)
class GaitObjective:
    """The reward of report eq. 14, f = w1 |xdot_target - xbar_dot| + w2 CoT - w3 d, as a picklable callable.

    ``objective(p)`` takes the 11-vector p of :class:`GaitParameters` and returns f, or :data:`PENALTY`
    for the corner cases (a fall, walking backwards, no impact within 2 s, a diverged or impossible
    simulation, a non-finite value). "Walking backwards" is a negative distance or last-step velocity
    (:attr:`GaitMetrics.walked_backwards`) and, with ``forward_steps_only`` (default), any step that
    lands behind the stance foot (step length <= 0). With ``on_ground=True`` (the default, as the course's q0) the start
    has both feet on the ground: p's q2_0 is ignored and replaced by -q1_0.
    """

    w1: float = 1.0
    w2: float = 0.0
    w3: float = 0.0
    target_velocity: float = 0.0  # xdot_target [m/s]
    num_steps: int = 10  # the report's runs are 10 steps (docs/model.md)
    on_ground: bool = True
    forward_steps_only: bool = True
    penalty: float = PENALTY
    params: BipedParams | None = None
    rules: HybridRules = COURSE_RULES  # the fall rule etc.; GROUND_FALL_RULES is the earlier hip-at-ground rule

    def __post_init__(self) -> None:
        # a NaN weight or target, or num_steps = 0, would make every evaluation the penalty: the optimiser
        # would then "optimise" a constant and return the start with best_value = 10000
        for name in ("w1", "w2", "w3", "target_velocity", "penalty"):
            object.__setattr__(self, name, real_number(getattr(self, name), f"GaitObjective.{name}"))
        object.__setattr__(self, "num_steps", positive_int(self.num_steps, "GaitObjective.num_steps"))
        for name in ("on_ground", "forward_steps_only"):
            value = getattr(self, name)
            if not isinstance(value, (bool, np.bool_)):
                raise TypeError(f"GaitObjective.{name} must be True or False, got {value!r}")
            object.__setattr__(self, name, bool(value))
        if self.params is not None and not isinstance(self.params, BipedParams):
            raise TypeError(f"GaitObjective.params must be a BipedParams or None, got {type(self.params).__name__}")

    def gait(self, p) -> GaitParameters:
        g = p if isinstance(p, GaitParameters) else GaitParameters.from_vector(p)
        return g.on_ground() if self.on_ground else g

    def reward(self, metrics: GaitMetrics) -> Evaluation:
        """Eq. 14 on given metrics, with the corner cases mapped to the penalty."""
        if metrics.status is StopReason.FELL:
            return Evaluation(self.penalty, "fell", metrics)
        if metrics.status is StopReason.STOOD_STILL:
            return Evaluation(self.penalty, "no impact", metrics)
        if metrics.status is StopReason.DIVERGED:
            return Evaluation(self.penalty, "diverged", metrics)
        if metrics.status is StopReason.BUDGET:
            return Evaluation(self.penalty, "integrator budget ran out", metrics)
        if metrics.walked_backwards or metrics.distance <= 0:
            # d <= 0 also makes CoT infinite; neither is walking
            return Evaluation(self.penalty, "walked backwards", metrics)
        if self.forward_steps_only and np.any(np.asarray(metrics.step_lengths) <= 0):
            # a foot landing behind the hip's stance foot is a backward step: without this, a shuffle
            # back and forth meets a velocity target on the last step while going nowhere
            return Evaluation(self.penalty, "walked backwards", metrics)
        value = (
            self.w1 * abs(self.target_velocity - metrics.mean_velocity)
            + (self.w2 * metrics.cost_of_transport if self.w2 else 0.0)
            - self.w3 * metrics.distance
        )
        if not math.isfinite(value):
            return Evaluation(self.penalty, "not finite", metrics)
        return Evaluation(float(value), "ok", metrics)

    def evaluate(self, p) -> Evaluation:
        """Simulate p and score it (a simulation that raises, e.g. a start that has already fallen, is a
        corner case too: an optimiser must be able to probe anywhere inside the bounds)."""
        return self.evaluate_many([p], workers=1)[0]

    def evaluate_many(self, ps, workers: int = 1) -> list[Evaluation]:
        """Score many p at once with :func:`bipedlab.simulation.batch.simulate_many` (compiled engine, threads).

        A batch that raises is redone one :func:`~bipedlab.simulate` at a time, to score the offending
        candidate. Single evaluations take the same route, so a batch and a one-by-one (pool, Dask)
        evaluation give bit-identical metrics."""
        workers = positive_int(workers, "workers")
        gaits = [self.gait(p) for p in ps]
        out: list[Evaluation | None] = [None] * len(gaits)
        runnable = []
        for i, g in enumerate(gaits):
            try:
                controller = g.controller()
                q0, dq0 = g.initial_state()
                if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(dq0))):
                    raise ValueError("non-finite initial state")
                if has_fallen(q0, self.params, self.rules):
                    raise ValueError(f"the initial state has already fallen (q0 = {q0.tolist()})")
            except ValueError as exc:
                out[i] = Evaluation(self.penalty, f"simulation failed: {exc}", None)
                continue
            runnable.append((i, q0, dq0, controller))
        many = simulate_many
        if runnable and many is not None:
            try:
                result = many(
                    np.array([r[1] for r in runnable]), np.array([r[2] for r in runnable]),
                    [r[3] for r in runnable], self.num_steps, self.params,
                    workers=workers, metrics_only=True, rules=self.rules,
                )
            except (ValueError, ArithmeticError, np.linalg.LinAlgError):
                many = None  # let the one-by-one path find and score the offending candidate
            else:
                for (i, *_), metrics in zip(runnable, result.metrics):
                    out[i] = self.reward(metrics)
        if runnable and many is None:
            for i, q0, dq0, controller in runnable:
                try:
                    solution = simulate(q0, dq0, controller, self.num_steps, self.params, rules=self.rules)
                except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
                    out[i] = Evaluation(self.penalty, f"simulation failed: {exc}", None)
                else:
                    out[i] = self.reward(analyse(solution))
        return out

    def evaluate_solution(self, solution: Solution) -> Evaluation:
        """Score an existing simulation."""
        return self.reward(analyse(solution))

    def __call__(self, p) -> float:
        return self.evaluate(p).value


# ---------------------------------------------------------------------------------------------------------
# maps (scipy's ``workers`` convention)


def dask_map(client) -> Callable[[Callable, Iterable], list]:
    """A map-like callable over a ``dask.distributed.Client``: ``client.map`` then ``client.gather``.

    Results come back in input order, so an optimiser gives the same answer as with a serial map.
    ``pure=False`` stops Dask from de-duplicating identical candidates by hash (harmless but surprising).
    """

    def _map(func, iterable):
        items = list(iterable)
        if not items:
            return []
        futures = client.map(func, items, pure=False)
        return client.gather(futures)

    return _map


class _Pool:
    """An int ``workers`` as a map: 1 is the builtin serial map, n > 1 a process pool (closed on exit)."""

    def __init__(self, workers):
        self.executor = None
        self.threads = None  # the int, for objectives that batch through simulate_many
        self.serial = False
        if callable(workers):
            self.map = workers
        elif isinstance(workers, (int, np.integer)) and not isinstance(workers, bool):
            if workers == -1:
                import os

                workers = os.cpu_count() or 1
            if workers < 1:
                raise ValueError(f"workers must be >= 1 or -1 (all cores), got {workers}")
            self.threads = int(workers)
            if workers == 1:
                self.serial = True
                self.map = lambda func, iterable: list(map(func, iterable))
            else:
                self._start_executor = lambda: concurrent.futures.ProcessPoolExecutor(max_workers=int(workers))

                def _map(func, iterable):
                    if self.executor is None:  # started lazily: unused when simulate_many batches
                        self.executor = self._start_executor()
                    items = list(iterable)
                    chunk = max(1, len(items) // (4 * int(workers)))
                    return list(self.executor.map(func, items, chunksize=chunk))

                self.map = _map
        else:
            raise TypeError(f"workers must be an int or a map-like callable, got {type(workers).__name__}")

    def close(self, cancel: bool = False) -> None:
        if self.executor is not None:
            self.executor.shutdown(wait=not cancel, cancel_futures=cancel)
            self.executor = None


# ---------------------------------------------------------------------------------------------------------
# the optimiser


@dataclass
class OptimizationResult:
    """What :func:`optimize_gait` found.

    ``best`` is the full decision vector as :class:`GaitParameters` (q2_0 already set to -q1_0 when the
    objective starts on the ground); ``history`` the best objective after each evaluation;
    ``stop_reason`` is "converged", "budget exhausted" or "interrupted" (``interrupted`` is also a flag).
    """

    best: GaitParameters
    best_value: float
    metrics: GaitMetrics | None
    evaluations: int
    history: np.ndarray
    stop_reason: str
    method: str
    wall_time: float
    message: str = ""
    start_value: float = float("nan")  # the objective at x0 (the first evaluation)
    num_steps: int = 10  # the objective's steps per run, for :meth:`solution`
    rules: HybridRules = COURSE_RULES  # the objective's simulation rules, for :meth:`solution`

    @property
    def interrupted(self) -> bool:
        return self.stop_reason == "interrupted"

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


START_ADVICE = {
    "optimize_gait": "a start that walks (the course gait GaitParameters() does), smaller initial rates or a "
                     "torso lean alpha closer to the course's in x0",
    "optimize_vmc": "a start that survives the objective's walk (the report's optimised set VMCOscillators() "
                    "walks unpushed), or a weaker push in the objective",
}
"""What to try when a Nelder-Mead search starts in the penalty region, per optimiser (the PD gains and torso
lean of eq. 13 for :func:`optimize_gait`, the oscillators of eq. 18-27 for ``optimize_vmc``)."""


class _BudgetExhausted(Exception):
    pass


class _Tracker:
    """Counts evaluations, keeps the best, drives the progress bar and enforces the budget.

    It lives in the calling process (the workers only simulate), so the bookkeeping is identical for the
    serial, pool and Dask maps. ``full(z)`` maps the optimiser's reduced vector to the full p.
    """

    def __init__(self, objective, full, budget, progress, desc):
        self.objective, self.full, self.budget, self.method = objective, full, budget, desc
        self.count, self.best_value, self.best_z = 0, math.inf, None
        self.first_value = float("nan")  # x0 is always evaluated first (NM simplex vertex 0, DE member 0)
        self.history: list[float] = []
        self.cache: dict[bytes, float] = {}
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
        # point the warning at the student's line, and name the function called there: the first frame
        # outside this package and the bipedlab function it called
        frame, level, called = sys._getframe(1), 2, "the optimiser"
        while frame is not None and frame.f_globals.get("__name__", "").partition(".")[0] == "bipedlab":
            called, frame, level = frame.f_code.co_name, frame.f_back, level + 1
        advice = START_ADVICE.get(called, "a start that walks")
        warnings.warn(
            f"{called}: the search starts in the flat penalty region: x0 scores the penalty {penalty:g}"
            f"{reason}. Every nearby candidate scores the same, so Nelder-Mead has no slope to follow and "
            f"stops at the start. Try {advice}, or a global method, which samples the whole bounds.",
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


def _evaluate_batch(tracker: _Tracker, reduced: _Reduced, pool: _Pool, zs) -> list[float]:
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


def _check_bounds(bounds) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) arrays of one (low, high) pair per entry of p, or an error naming the bad pair."""
    try:
        bounds = None if isinstance(bounds, (str, bytes)) else list(bounds)
    except TypeError:
        bounds = None
    if bounds is None or len(bounds) != len(PARAMETER_NAMES):
        got = "not a sequence" if bounds is None else f"{len(bounds)}"
        raise ValueError(f"bounds needs {len(PARAMETER_NAMES)} (low, high) pairs, one per {PARAMETER_NAMES}, "
                         f"got {got}")
    lower, upper = np.empty(len(bounds)), np.empty(len(bounds))
    for i, pair in enumerate(bounds):
        label = f"bounds[{i}] ({PARAMETER_NAMES[i]})"
        try:
            lo, hi = pair
        except (TypeError, ValueError):
            raise ValueError(f"{label} must be a (low, high) pair, got {pair!r}") from None
        lo = real_number(lo, f"{label} low", finite=False)
        hi = real_number(hi, f"{label} high", finite=False)
        if math.isnan(lo) or math.isnan(hi):
            raise ValueError(f"{label} must not be NaN, got ({lo}, {hi})")
        if lo > hi:
            raise ValueError(f"{label} needs low <= high, got ({lo}, {hi})")
        lower[i], upper[i] = lo, hi
    return lower, upper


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
    options: dict[str, Any] | None = None,
) -> OptimizationResult:
    """Minimise ``objective`` (e.g. :class:`GaitObjective`, report eq. 14) over the decision vector p.

    Parameters
    ----------
    objective : callable p -> float on the 11-vector of :class:`GaitParameters` (picklable for a pool/Dask).
    method : "nelder-mead" (local, as MATLAB's fminsearch used by the course) or "differential-evolution"
        (global, scipy's ``differential_evolution`` with ``updating='deferred'`` so a generation is one
        batch for the map).
    x0 : the start (default: the course gait). Nelder-Mead starts there; differential evolution puts it
        in its initial population.
    bounds : one (low, high) per entry of p (default :func:`default_bounds`); x0 is clipped into them.
    free : names (from :data:`PARAMETER_NAMES`) of the entries to optimise; the others stay at x0.
        Default: all but q2_0 when the objective starts on the ground (it is then -q1_0 anyway).
    seed : makes the run reproducible (the initial population of differential evolution; Nelder-Mead is
        deterministic). Serial, pool and Dask maps give the same result for the same seed.
    max_evaluations : hard budget on objective calls; when reached, the best so far is returned with
        ``stop_reason = "budget exhausted"``.
    workers : 1 (serial), an int n > 1 (n local workers, -1 for all cores), or a map-like callable
        ``map(func, iterable)`` such as :func:`dask_map` or ``ProcessPoolExecutor().map``. With an int, a
        :class:`GaitObjective` batches through :func:`bipedlab.simulation.batch.simulate_many` (compiled engine,
        n threads) when it is installed, and otherwise uses a process pool of n. Nelder-Mead is
        sequential: the workers only evaluate its initial simplex (n + 1 points) in parallel.
    progress : show a tqdm bar (terminal or JupyterLab) with the best value so far.
    popsize, tol, options : passed to the scipy optimiser (``options`` overrides).

    A KeyboardInterrupt (Ctrl-C, the notebook's stop button) returns the best so far with
    ``stop_reason = "interrupted"``.

    Every argument is checked before the first evaluation (a NaN in x0 or a bound, ``free=[]``,
    ``max_evaluations=2.7``, ... raise ValueError or TypeError naming it). A start that already scores the
    penalty warns (UserWarning) that the search begins in the flat penalty region, and what to try.
    """
    if not callable(objective):
        raise TypeError(f"objective must be callable as objective(p) -> float, got {type(objective).__name__}")
    if not isinstance(method, str):
        raise TypeError(f"method must be 'nelder-mead' or 'differential-evolution', got {method!r}")
    method_key = method.lower().replace("_", "-").replace(" ", "-")
    if method_key in ("nm", "nelder-mead", "fminsearch"):
        method_key = "nelder-mead"
    elif method_key in ("de", "differential-evolution"):
        method_key = "differential-evolution"
    else:
        raise ValueError(f"method must be 'nelder-mead' or 'differential-evolution', got {method!r}")
    max_evaluations = positive_int(max_evaluations, "max_evaluations")
    popsize = positive_int(popsize, "popsize")
    tol = real_number(tol, "tol")
    if tol <= 0:
        raise ValueError(f"tol must be positive, got {tol!r}")
    if options is not None and not isinstance(options, dict):
        raise TypeError(f"options must be a dict of scipy options or None, got {type(options).__name__}")

    if x0 is None:
        start = GaitParameters()
    elif isinstance(x0, GaitParameters):
        start = x0
    else:
        start = GaitParameters.from_vector(x0, name="x0")
    on_ground = bool(getattr(objective, "on_ground", False))
    if on_ground:
        start = start.on_ground()
    lower, upper = _check_bounds(default_bounds() if bounds is None else bounds)
    if free is None:
        free = [n for n in PARAMETER_NAMES if not (on_ground and n == "q2_0")]
    elif isinstance(free, str):
        free = [free]
    try:
        free = list(free)
    except TypeError:
        raise TypeError(f"free must be a list of parameter names from {PARAMETER_NAMES}, got {free!r}") from None
    if not free:
        raise ValueError(f"free must name at least one parameter to optimise; choose from {PARAMETER_NAMES}")
    unknown = [n for n in free if n not in PARAMETER_NAMES]
    if unknown:
        raise ValueError(f"unknown parameter names {unknown} in free; choose from {PARAMETER_NAMES}")
    free_idx = np.array([i for i, n in enumerate(PARAMETER_NAMES) if n in set(free)])
    # fixed-equal bounds are fixed parameters: differential evolution cannot sample a zero-width range
    free_idx = free_idx[lower[free_idx] < upper[free_idx]]
    if free_idx.size == 0:
        raise ValueError(f"free = {free}: every one of them is fixed by equal bounds (low == high), so there "
                         "is nothing to optimise; widen their bounds or free other parameters")
    if method_key == "differential-evolution":
        infinite = [f"bounds[{i}] ({PARAMETER_NAMES[i]})" for i in free_idx
                    if not (math.isfinite(lower[i]) and math.isfinite(upper[i]))]
        if infinite:
            raise ValueError(f"differential-evolution samples inside the bounds, so they must be finite: "
                             f"{', '.join(infinite)} is not")
    pool = _Pool(workers)  # checked before the progress bar opens
    template = np.clip(start.to_vector(), lower, upper)
    reduced = _Reduced(objective, template, free_idx)
    z0, zl, zu = template[free_idx], lower[free_idx], upper[free_idx]

    tracker = _Tracker(objective, reduced.full, max_evaluations, progress, desc=method_key)
    stop_reason, message, t_start = "converged", "", time.perf_counter()
    interrupted = False
    try:
        if method_key == "nelder-mead":
            simplex = _initial_simplex(z0, zl, zu)
            # the only parallel part of Nelder-Mead: the n + 1 vertices of the initial simplex
            values = _evaluate_batch(tracker, reduced, pool, simplex)
            for z, v in zip(simplex, values):
                tracker.cache[np.asarray(z, float).tobytes()] = v

            def serial(z):
                key = np.asarray(z, float).tobytes()
                if key in tracker.cache:  # scipy re-evaluates the initial simplex we already scored
                    return tracker.cache.pop(key)
                return _evaluate_batch(tracker, reduced, _Pool(1), [z])[0]

            opts = {"maxfev": max_evaluations * 2, "maxiter": max_evaluations * 2, "xatol": tol,
                    "fatol": tol, "initial_simplex": simplex, "adaptive": len(z0) > 5}
            opts.update(options or {})
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # "initial guess is not within bounds" noise
                res = _sciopt.minimize(serial, z0, method="Nelder-Mead", bounds=list(zip(zl, zu)), options=opts)
            message = str(res.message)
            stop_reason = "converged" if res.success else "budget exhausted"
        else:
            def batch_map(func, iterable):
                # scipy hands us its own wrapper of `reduced`; we evaluate `reduced` itself so the
                # workers receive one small picklable object per candidate
                return _evaluate_batch(tracker, reduced, pool, list(iterable))

            rng = np.random.default_rng(seed)
            n_pop = max(5, popsize * len(z0))
            init = _qmc.LatinHypercube(d=len(z0), rng=rng).random(n_pop)
            init = zl + init * (zu - zl)
            init[0] = z0  # the start (e.g. the course gait) is one member: the result is at least as good
            opts = dict(strategy="best1bin", maxiter=max_evaluations, popsize=popsize, tol=tol, atol=0.0,
                        mutation=(0.5, 1.0), recombination=0.7, rng=rng, polish=False, init=init,
                        updating="deferred", workers=batch_map)
            opts.update(options or {})
            res = _sciopt.differential_evolution(reduced, list(zip(zl, zu)), **opts)
            message = str(res.message)
            stop_reason = "converged" if res.success else "budget exhausted"
    except _BudgetExhausted:
        stop_reason, message = "budget exhausted", f"stopped after the budget of {max_evaluations} evaluations"
    except KeyboardInterrupt:
        interrupted = True
        stop_reason, message = "interrupted", f"interrupted after {tracker.count} evaluations"
    finally:
        pool.close(cancel=interrupted)
        tracker.close(complete=stop_reason == "converged")
    wall = time.perf_counter() - t_start
    start_value = tracker.first_value

    if tracker.best_z is None:  # interrupted before the first evaluation finished
        best = GaitParameters.from_vector(template)
        best_value, metrics = math.inf, None
    else:
        best = GaitParameters.from_vector(reduced.full(tracker.best_z))
        best_value = tracker.best_value
        metrics = None
        if hasattr(objective, "evaluate"):
            # one more (local) run for the metrics of the best gait; not counted against the budget
            try:
                metrics = objective.evaluate(best.to_vector()).metrics
            except KeyboardInterrupt:  # a second Ctrl-C: the user really wants out; skip the metrics
                metrics = None
        if on_ground:
            best = best.on_ground()
    if stop_reason == "converged" and tracker.count >= max_evaluations:
        stop_reason = "budget exhausted"
    if tracker.count and best_value >= float(getattr(objective, "penalty", PENALTY)):
        message += " (every evaluation scored the penalty: no walking gait was found)"
    return OptimizationResult(
        best=best, best_value=best_value, metrics=metrics, evaluations=tracker.count,
        history=np.array(tracker.history), stop_reason=stop_reason, method=method_key, wall_time=wall,
        message=message, start_value=start_value if tracker.count else float("nan"),
        num_steps=int(getattr(objective, "num_steps", 10)),
        rules=getattr(objective, "rules", COURSE_RULES),
    )


__all__ = [
    "PARAMETER_NAMES",
    "PENALTY",
    "Evaluation",
    "GaitObjective",
    "GaitParameters",
    "OptimizationResult",
    "dask_map",
    "default_bounds",
    "optimize_gait",
]


# ---------------------------------------------------------------------------------------------------------
# slow gaits: Table 1 at 0.05 m/s

def lowest_hip(solution: Solution) -> float:
    """The lowest hip height l1 cos q1 over every sample of a walk [m]."""
    return float(np.min(solution.params.l1 * np.cos(solution.q[:, 0])))


@dataclass(frozen=True)
class ConstrainedGaitObjective(GaitObjective):
    """The reward of eq. 14 (:class:`GaitObjective`) with three more corner cases that score the penalty:

    * the hip drops below ``min_hip_height`` [m] at any sample (reason "hip too low"; default None: the
      course fall rule's height, COURSE_RULES.fall_hip_fraction * l1 = 0.25 m for the course legs, which
      makes a gait valid under both fall
      rules, "hip at the ground" and "hip below half the leg length", and excludes the "splits" gaits of
      notebook 05, section 2.4; 0 switches the check off);
    * a step lasts longer than ``max_step_duration`` [s] (reason "step too long"; None: only the 2 s rule
      of the simulator). A margin below 2 s keeps a search away from gaits that just make the 2 s rule;
    * a step is shorter than ``min_step_length`` [m] (reason "step too short"; default 0: any forward step).
      Without it a search for a slow last step finds "tap dancing": the swing foot grazing the virtual
      clearance every few tens of milliseconds, centimetre steps that go nowhere.

    The hip check re-simulates the candidates that pass every other test (one more batch of
    :func:`bipedlab.simulation.batch.simulate_many`, keeping the trajectories).
    """

    min_hip_height: float | None = None
    max_step_duration: float | None = None
    min_step_length: float = 0.0

    def hip_limit(self) -> float:
        """The lowest hip height allowed [m] (``min_hip_height``, or the course fall height when it is None)."""
        if self.min_hip_height is None:
            return COURSE_RULES.fall_hip_fraction * (self.params or BipedParams()).l1
        return float(self.min_hip_height)

    def evaluate_many(self, ps, workers: int = 1) -> list[Evaluation]:
        evaluations = super().evaluate_many(ps, workers)
        ok = []
        for i, e in enumerate(evaluations):
            if e.reason != "ok":
                continue
            if self.max_step_duration is not None and np.any(e.metrics.step_durations > self.max_step_duration):
                evaluations[i] = Evaluation(self.penalty, "step too long", e.metrics)
            elif self.min_step_length > 0 and np.any(e.metrics.step_lengths < self.min_step_length):
                evaluations[i] = Evaluation(self.penalty, "step too short", e.metrics)
            else:
                ok.append(i)
        limit = self.hip_limit()
        if ok and limit > 0:
            gaits = [self.gait(ps[i]) for i in ok]
            result = simulate_many(
                np.array([g.q0 for g in gaits]), np.array([g.dq0 for g in gaits]),
                [g.controller() for g in gaits], self.num_steps, self.params, workers=max(1, int(workers)),
            )
            for i, solution in zip(ok, result.solutions):
                if lowest_hip(solution) < limit:
                    evaluations[i] = Evaluation(self.penalty, "hip too low", evaluations[i].metrics)
        return evaluations


__all__ += ["ConstrainedGaitObjective", "lowest_hip"]


@dataclass
class SlowGaitSearch:
    """What :func:`find_slow_gait` found: the final (local) result, the global stage (None when skipped),
    the objective both used, and the checks of the best walk (lowest hip [m], longest step [s])."""

    result: OptimizationResult
    global_result: OptimizationResult | None
    objective: ConstrainedGaitObjective
    lowest_hip: float
    longest_step: float

    @property
    def best(self) -> GaitParameters:
        return self.result.best

    @property
    def metrics(self) -> GaitMetrics | None:
        return self.result.metrics

    def solution(self) -> Solution:
        return self.result.solution()


def find_slow_gait(
    target_velocity: float = 0.05,
    start: GaitParameters | Sequence[float] | None = None,
    *,
    global_evaluations: int = 60000,
    local_evaluations: int = 3000,
    seed: int | None = 0,
    popsize: int = 15,
    free: Sequence[str] | None = None,
    max_step_duration: float | None = 1.9,
    min_step_length: float = 0.05,
    min_hip_height: float | None = None,
    on_ground: bool = True,
    workers: int = 1,
    progress: bool = True,
    options: dict[str, Any] | None = None,
) -> SlowGaitSearch:
    """A 10-step gait whose last step walks at ``target_velocity`` (report Table 1, w = (1, 0, 0)).

    Two stages on the eq. 14 reward with w = (1, 0, 0), as :class:`ConstrainedGaitObjective` (hip never
    below ``min_hip_height``, default l1 / 2, no step longer than ``max_step_duration`` (default 1.9 s, a margin under the
    2 s rule) or shorter than ``min_step_length``): a global search, differential evolution over the decision space of
    :func:`default_bounds` *including the initial state* (``global_evaluations``, ``popsize``, ``seed``;
    ``start`` is one member of its first population), then Nelder-Mead from its best
    (``local_evaluations``). ``global_evaluations=0`` skips the global stage: Nelder-Mead starts at
    ``start`` (e.g. a stored result, to verify and polish it). ``free`` as in :func:`optimize_gait`;
    ``options`` go to the global stage's scipy optimiser (e.g. ``{"strategy": "rand1bin"}``).
    """
    if isinstance(global_evaluations, bool) or int(global_evaluations) < 0:
        raise ValueError(f"global_evaluations must be a non-negative integer, got {global_evaluations!r}")
    objective = ConstrainedGaitObjective(
        w1=1.0, target_velocity=float(target_velocity), num_steps=10, on_ground=on_ground,
        min_hip_height=min_hip_height, max_step_duration=max_step_duration, min_step_length=min_step_length,
    )
    x0 = GaitParameters() if start is None else start
    global_result = None
    if int(global_evaluations) > 0:
        global_result = optimize_gait(objective, "differential-evolution", x0=x0, free=free, seed=seed,
                                      max_evaluations=int(global_evaluations), popsize=popsize, workers=workers,
                                      progress=progress, options=options)
        x0 = global_result.best
    result = optimize_gait(objective, "nelder-mead", x0=x0, free=free, max_evaluations=local_evaluations,
                           workers=workers, progress=progress)
    if global_result is not None and global_result.best_value < result.best_value:
        result = global_result  # cannot happen (NM starts at the DE best), but never return a worse gait
    solution = result.solution()
    durations = [s.duration for s in solution.steps]
    return SlowGaitSearch(result=result, global_result=global_result, objective=objective,
                          lowest_hip=lowest_hip(solution), longest_step=float(max(durations)))


__all__ += ["SlowGaitSearch", "find_slow_gait"]


SLOW_GAIT_START = GaitParameters.from_vector([
    0.05473397593178625, -0.05473397593178625, -0.06795627857430699, -1.5502773284548488, -4.552117656161205,
    4.599659735003829, -0.2678789801988728, 114.1218801510787, 34.740807708227486, 5.6704571745646035,
    3.6053572915893,
])
"""A slow start for Table 1 at 0.05 m/s: the best of a global search over the whole decision space,
initial state included, under the default rules of :func:`find_slow_gait`:
``find_slow_gait(0.05, global_evaluations=200000, seed=30).global_result.best`` (differential evolution,
200000 evaluations, about 7 minutes on one core; stored so that notebook 05 need not rerun it). That call
reproduces this vector and :data:`SLOW_GAIT` exactly (checked: 400 s).
Slow steps of 12 cm that take 1.3-1.9 s; the last one walks at 0.062 m/s."""

SLOW_GAIT = GaitParameters.from_vector([
    0.054725657462909964, -0.054725657462909964, -0.06795322724496437, -1.550129826537706, -4.552409428282098,
    4.599946770675523, -0.26790281943080335, 114.11409901177971, 34.743637882943986, 5.670320505386875,
    3.6056974626634406,
])
"""Nelder-Mead from :data:`SLOW_GAIT_START` under the same rules (the local stage of that call; 2239
evaluations, converged): the slowest last step we found that obeys them, 0.061 m/s. Under the report's rules
alone (backward steps allowed, no minimum step length) :data:`TABLE1_SLOW_GAIT` reaches 0.05 m/s."""

__all__ += ["SLOW_GAIT", "SLOW_GAIT_START"]


TABLE1_SLOW_GAIT = GaitParameters.from_vector([
    0.34922617991373606, 0.21497996892466292, -0.2324192404660529, 7.743582891200544, 9.167268090179716,
    -9.599789482299117, -0.03543977395083656, 889.6968796492309, 73.33251620332477, 197.1654150863679,
    7.089199975887922,
])
"""Table 1 at 0.05 m/s under the report's rules: the last step of the 10-step walk averages 0.0503 m/s.

The rules it obeys (:data:`TABLE1_RULES`, checked in tests/test_slow_gait.py by re-simulation): both feet on the
ground at the start (q2_0 is replaced by -q1_0), no step of 1.9 s or more (a margin under the 2 s rule; its
longest step takes 0.91 s), the hip never below l1 / 2 and the torso never past horizontal, a forward distance
and a forward last step. After a first impact at 3 ms (the start is almost a touchdown) it walks three steps
of 34-38 cm, then rocks: steps 5, 7 and 9 land *behind* the stance foot (-0.33 m), so the walker ends 1.11 m
ahead after 5.72 s (report: 1.10 m, 5.71 s), in the report's words "starts far too fast, stops and
oscillates to fit the velocity at the last frame". The default objective forbids such backward steps (``GaitObjective.forward_steps_only``, a bipedlab
rule, not the report's); it also has none shorter than 5 cm (:func:`find_slow_gait`'s ``min_step_length``).

Found by differential evolution over :func:`default_bounds` (initial state included) on
``ConstrainedGaitObjective(**TABLE1_RULES)``, plus a steering term 0.02 (|t_f - 5.71 s| + |d - 1.1047 m|)
towards the report's row among the many gaits with f ~ 0 (the row's d and t_f, used as a search aid only;
``benchmarks/search_table1_slow_gait.py``, seed 51, 50000 evaluations, about 3 minutes)."""

TABLE1_RULES = dict(w1=1.0, target_velocity=0.05, num_steps=10, max_step_duration=1.9, min_step_length=0.0,
                    forward_steps_only=False)
"""The arguments of :class:`ConstrainedGaitObjective` for :data:`TABLE1_SLOW_GAIT`: eq. 14 with w = (1, 0, 0) and
target 0.05 m/s, the report's rules (2 s with a 0.1 s margin, fall = hip below l1 / 2 or torso past horizontal,
forward distance and last step), and no bipedlab rule on top (no minimum step length, backward steps
allowed)."""

__all__ += ["TABLE1_RULES", "TABLE1_SLOW_GAIT"]
