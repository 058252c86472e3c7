"""Many hybrid simulations at once: :func:`simulate_many` for optimisers, robustness sweeps and sliders.

Each simulation is one call of the compiled engine (:mod:`bipedlab.simulation.compiled_engine`), which releases the GIL, so a
pool of threads runs them on all cores; only the light Python bookkeeping (building the
:class:`~bipedlab.simulation.results.Solution` objects and the :class:`~bipedlab.analysis.metrics.GaitMetrics`) holds the
GIL. The solutions are identical to calling :func:`bipedlab.simulation.hybrid.simulate` one by one (same engine,
same order of operations), whatever the number of workers; the metrics equal ``analyse`` to round-off.
"""
from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from bipedlab.config import default_workers
from bipedlab.params import params_or_default
from bipedlab.validation import positive_int
from bipedlab.analysis.metrics import GaitMetrics
from bipedlab.analysis.metrics import metrics_from_arrays
from bipedlab.controllers import VirtualConstraintPD
from bipedlab.controllers.base import LawLookup
from bipedlab.three_link.rules import COURSE_RULES
from bipedlab.three_link.rules import HybridRules
from bipedlab.params import BipedParams
from bipedlab.simulation.hybrid import (
    COURSE_DQ0, COURSE_Q0, check_engine, check_num_steps, check_rules, check_start, compiled_law_for, run_engine,
)
from bipedlab.simulation import compiled_engine as compiled
from bipedlab.simulation.inputs import push_table, sampling_array
from bipedlab.simulation.results import EngineRun, Solution, StopReason

__all__ = ["BatchResult", "simulate_many"]


@dataclass(frozen=True)
class BatchResult:
    """What :func:`simulate_many` returns; entry i belongs to the i-th (broadcast) simulation.

    Attributes
    ----------
    solutions : tuple of Solution, or None with ``metrics_only=True``
    metrics : tuple of GaitMetrics, what ``analyse(solutions[i])`` gives. For the compiled runs they are
        computed from the engine's arrays (the sums in machine code, without the GIL), so they equal
        ``analyse`` up to round-off in the sums (relative 1e-12 or better; the tests check it).
    """

    solutions: tuple[Solution, ...] | None
    metrics: tuple[GaitMetrics, ...]

    def __len__(self) -> int:
        return len(self.metrics)

    @property
    def mean_velocities(self) -> np.ndarray:
        """Mean hip velocity over the last step of each simulation [m/s] (the report's target)."""
        return np.array([m.mean_velocity for m in self.metrics])

    @property
    def costs_of_transport(self) -> np.ndarray:
        return np.array([m.cost_of_transport for m in self.metrics])

    @property
    def efforts(self) -> np.ndarray:
        return np.array([m.effort for m in self.metrics])

    @property
    def distances(self) -> np.ndarray:
        return np.array([m.distance for m in self.metrics])

    @property
    def statuses(self) -> tuple[StopReason, ...]:
        return tuple(m.status for m in self.metrics)

    @property
    def completed(self) -> np.ndarray:
        """Boolean mask: the simulation took all requested steps."""
        return np.array([m.status is StopReason.COMPLETED for m in self.metrics], dtype=bool)

    @property
    def fell(self) -> np.ndarray:
        return np.array([m.fell for m in self.metrics], dtype=bool)


def _states(value, default, name) -> np.ndarray:
    if value is None:
        value = default
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of shape (3,) or (n, 3), got {value!r}") from None
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (3,) or (n, 3), got shape {np.shape(value)}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name} must hold at least one state, got shape {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return np.ascontiguousarray(arr)


def _is_controller_like(c) -> bool:
    return c is None or callable(c)


def _controllers(value) -> list:
    """A list of controller objects (or None) from the accepted forms of ``controllers``."""
    if _is_controller_like(value):
        return [value]
    if isinstance(value, (list, tuple)) and len(value) > 0 and all(_is_controller_like(c) for c in value):
        return list(value)
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise TypeError(f"controllers must be a controller, a sequence of controllers, or an array of "
                        f"VirtualConstraintPD parameters; got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(
            "controllers must be a controller, a sequence of controllers, or an array of VirtualConstraintPD "
            f"parameters of shape (5,), (6,), (n, 5) or (n, 6); got {value!r}"
        ) from None
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] not in (5, 6) or arr.shape[0] == 0:
        raise ValueError(
            "controllers: a parameter array must have shape (5,), (6,), (n, 5) or (n, 6) "
            f"([kp1, kp2, kd1, kd2, alpha(, torque_limit)]), got shape {np.shape(value)}"
        )
    return [VirtualConstraintPD(*row) for row in arr.tolist()]


def _params_list(value) -> list[BipedParams]:
    if value is None or isinstance(value, BipedParams):
        return [params_or_default(value)]
    if isinstance(value, (list, tuple)) and len(value) > 0:
        return [params_or_default(p) for p in value]
    raise TypeError(f"params must be None, a BipedParams or a sequence of BipedParams, got {type(value).__name__}")


def _broadcast(named: dict) -> int:
    lengths = {name: len(v) for name, v in named.items()}
    n = max(lengths.values())
    bad = {name: k for name, k in lengths.items() if k not in (1, n)}
    if bad:
        raise ValueError(f"cannot broadcast the batch inputs: lengths {lengths} (each must be 1 or {n})")
    return n


_local = threading.local()
_pools: dict[int, ThreadPoolExecutor] = {}
_pools_lock = threading.Lock()
_THREAD_PREFIX = "bipedlab-batch"


def _forget_pools_after_fork() -> None:
    # A forked child inherits the pool objects but not their threads: submitting to them would wait
    # forever (e.g. simulate_many inside a multiprocessing "fork" worker). The child starts its own.
    global _pools_lock
    _pools.clear()
    _pools_lock = threading.Lock()
    _local.__dict__.clear()


os.register_at_fork(after_in_child=_forget_pools_after_fork)


def _pool(workers: int) -> ThreadPoolExecutor:
    """A persistent pool per worker count: its threads keep their sample buffers between calls, which
    matters for the small batches of an optimiser's generations."""
    with _pools_lock:
        pool = _pools.get(workers)
        if pool is None:
            pool = _pools[workers] = ThreadPoolExecutor(max_workers=workers, thread_name_prefix=_THREAD_PREFIX)
        return pool


def _run_buffered(q0, dq0, model, compiled_law: LawLookup, rules, pushes, sampling, num_steps) -> EngineRun:
    """compiled.run_into with this thread's reusable sample buffers; the EngineRun holds views of the
    filled rows (valid until this thread's next run)."""
    bufs = getattr(_local, "buffers", None)
    if bufs is None:
        cap = (rules.grid_points + 1) * 12
        bufs = (np.empty(cap), np.empty((cap, 6)), np.empty((cap, 2)))
    buffers = compiled.run_into_any(q0, dq0, model, compiled_law.law, compiled_law.gains, rules.as_array(),
                                    pushes, sampling, num_steps, *bufs)
    _local.buffers = (buffers.T, buffers.X, buffers.U)
    return EngineRun.from_buffers(buffers)


def _metrics(run: EngineRun, num_steps: int, params: BipedParams, rules: HybridRules) -> GaitMetrics:
    stop, _ = run.stop(num_steps, params, rules)
    return metrics_from_arrays(run.T, run.X, run.U, run.bounds, run.r0s, run.num_impacts, stop, params)


def _per_run(value, name, convert) -> list:
    """One value for every run, or a list/tuple of values, one per run."""
    if isinstance(value, list) and len(value) > 0:
        return [convert(v) for v in value]
    if isinstance(value, list):
        raise ValueError(f"{name} must not be an empty list")
    return [convert(value)]


def check_workers(workers) -> int:
    if workers is None:
        return default_workers()
    return positive_int(workers, "workers (or None: all cores)")


def simulate_many(
    q0s=None,
    dq0s=None,
    controllers=None,
    num_steps: int = 10,
    params=None,
    *,
    workers: int | None = None,
    metrics_only: bool = False,
    engine: str = "auto",
    push=None,
    sampling=None,
    rules: HybridRules = COURSE_RULES,
) -> BatchResult:
    """Run many hybrid simulations (each exactly as :func:`bipedlab.simulation.hybrid.simulate` would) in parallel.

    Parameters
    ----------
    q0s, dq0s : array_like, shape (3,) or (n, 3), optional
        Initial joint angles [rad] and rates [rad/s]; None means the course state (COURSE_Q0, COURSE_DQ0).
    controllers : optional
        One of
        * None (the passive walker) or one controller object, used for every simulation;
        * a sequence of n controllers (objects or None);
        * an array of VirtualConstraintPD parameters, shape (6,) or (n, 6) in the order of
          ``VirtualConstraintPD.parameter_vector()``: [kp1, kp2, kd1, kd2, alpha, torque_limit], or shape
          (5,) / (n, 5) without torque_limit (default 30 N m). Each row becomes ``VirtualConstraintPD(*row)``.
        Controllers with a compiled law run compiled; any other Python callable runs on the scipy path
        (serial in effect, it holds the GIL) unless ``engine="compiled"``, which then raises ValueError.
    num_steps : int
        Steps per simulation (a positive integer).
    params : BipedParams, or a sequence of n BipedParams, optional
        Model parameters (default ``BipedParams()``).
    workers : int, optional
        Threads to use (default: the cores available, :func:`default_workers`). 1 runs in the calling
        thread. The results do not depend on it.
    metrics_only : bool
        True skips building the Solution objects: ``BatchResult.solutions`` is None and only the metrics
        are returned (the same numbers). The light mode for optimisers.
    engine : "auto", "compiled" or "scipy"
        As in :func:`~bipedlab.simulation.hybrid.simulate`.
    push, sampling : as in :func:`~bipedlab.simulation.hybrid.simulate`, or a *list* with one entry per run
        (a list of pushes for one run is given as a tuple).
    rules : HybridRules
        As in :func:`~bipedlab.simulation.hybrid.simulate` (the same for every run).

    Broadcasting: every input given for one simulation (a single state, controller, parameter row,
    BipedParams, push or sampling) is used for all n; inputs given per simulation must all have length n.

    Returns
    -------
    BatchResult
        ``solutions[i]`` (Solution, or None in metrics-only mode) and ``metrics[i]`` (GaitMetrics) of the
        i-th simulation, plus array views (``mean_velocities``, ``costs_of_transport``, ``completed``, ...).

    Raises
    ------
    ValueError
        Malformed or non-finite inputs, lengths that do not broadcast, an initial state that has already
        fallen (naming its index), a bad ``num_steps`` or ``engine``, ``engine="compiled"`` with a Python
        controller. TypeError: a ``params`` entry that is not a BipedParams, a bad ``workers``.

    Example (an optimiser's generation: one initial state, many gain vectors)::

        gains = np.array([[457.5, 161.0, 77.05, 5.0, 0.18, 30.0], [400.0, 150.0, 70.0, 5.0, 0.2, 30.0]])
        result = simulate_many(COURSE_Q0, COURSE_DQ0, gains, num_steps=10, metrics_only=True)
        result.mean_velocities    # one per row of gains, [m/s]
        result.completed          # which of them walked all 10 steps
    """
    rules = check_rules(rules)
    num_steps = check_num_steps(num_steps, rules)
    check_engine(engine)
    workers = check_workers(workers)
    q0s = _states(q0s, COURSE_Q0, "q0s")
    dq0s = _states(dq0s, COURSE_DQ0, "dq0s")
    ctrls = _controllers(controllers)
    plist = _params_list(params)
    pushes = _per_run(push, "push", push_table)
    samplings = _per_run(sampling, "sampling", sampling_array)
    n = _broadcast({"q0s": q0s, "dq0s": dq0s, "controllers": ctrls, "params": plist, "push": pushes,
                    "sampling": samplings})

    def pick(seq, i):
        return seq[0] if len(seq) == 1 else seq[i]

    for c in ctrls:
        if c is not None and not callable(c):
            raise TypeError(f"controller must be callable as controller(q, dq) -> u, got {type(c).__name__}")
    laws = [compiled_law_for(c, engine) for c in ctrls]
    for i in range(n):
        check_start(pick(q0s, i), pick(plist, i), rules, what=f"initial state {i}")

    models = [p.as_array() for p in plist]
    solutions: list = [None] * n
    metrics: list = [None] * n

    def one(i):
        p = pick(plist, i)
        compiled_law = pick(laws, i)
        if compiled_law is None:
            run = run_engine(pick(q0s, i), pick(dq0s, i), pick(ctrls, i), num_steps, p, rules, pick(pushes, i),
                             pick(samplings, i), None)
        else:
            run = _run_buffered(pick(q0s, i), pick(dq0s, i), pick(models, i), compiled_law, rules,
                                pick(pushes, i), pick(samplings, i), num_steps)
        metrics[i] = _metrics(run, num_steps, p, rules)
        if not metrics_only:
            solutions[i] = run.owned().to_solution(num_steps, p, rules)

    def chunk(indices):
        for i in indices:
            one(i)

    workers = min(workers, n)
    if workers == 1 or threading.current_thread().name.startswith(_THREAD_PREFIX):
        chunk(range(n))  # serial (also when called from inside a batch worker: no nested pools)
    else:
        # Several chunks per worker balance uneven run lengths (falls end early).
        size = max(1, n // (4 * workers))
        pieces = [range(a, min(a + size, n)) for a in range(0, n, size)]
        pool = _pool(workers)
        for future in [pool.submit(chunk, piece) for piece in pieces]:
            future.result()
    return BatchResult(solutions=None if metrics_only else tuple(solutions), metrics=tuple(metrics))
