"""Many hybrid simulations at once: :func:`simulate_many` for optimisers, robustness sweeps and sliders.

Each simulation is one call of the compiled engine (:mod:`bipedlab.engine`), which releases the GIL, so a
pool of threads runs them on all cores; only the light Python bookkeeping (building the
:class:`~bipedlab.simulate.Solution` objects and the :class:`~bipedlab.analysis.GaitMetrics`) holds the
GIL. The solutions are identical to calling :func:`bipedlab.simulate.simulate` one by one (same engine,
same order of operations), whatever the number of workers; the metrics equal ``analyse`` to round-off.
"""
from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from . import _engine_hook
from ._validate import params_or_default
from .analysis import GaitMetrics, analyse
from .controllers import VirtualConstraintPD
from .params import BipedParams
from .simulate import COURSE_DQ0, COURSE_Q0, Solution, StopReason, has_fallen, simulate

__all__ = ["BatchResult", "simulate_many", "default_workers"]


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


def default_workers() -> int:
    """The number of cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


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
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            "controllers must be a controller, a sequence of controllers, or an array of VirtualConstraintPD "
            f"parameters of shape (5,), (6,), (n, 5) or (n, 6); got {value!r}"
        ) from None
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] not in (5, 6) or arr.shape[0] == 0:
        raise ValueError(
            "a controller parameter array must have shape (5,), (6,), (n, 5) or (n, 6) "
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


def _pool(workers: int) -> ThreadPoolExecutor:
    """A persistent pool per worker count: its threads keep their sample buffers between calls, which
    matters for the small batches of an optimiser's generations."""
    with _pools_lock:
        pool = _pools.get(workers)
        if pool is None:
            pool = _pools[workers] = ThreadPoolExecutor(max_workers=workers, thread_name_prefix=_THREAD_PREFIX)
        return pool


def _run_buffered(q0, dq0, par, kind, cpar, limit, num_steps):
    """engine.run_into with this thread's reusable sample buffers; returns views of the filled rows
    (valid until this thread's next run) in the layout of engine.run."""
    from . import engine

    bufs = getattr(_local, "buffers", None)
    if bufs is None:
        cap = (engine.GRID_POINTS + 1) * 12
        bufs = (np.empty(cap), np.empty((cap, 6)), np.empty((cap, 2)))
    T, X, U, n, bounds, r0s, status, which, t_event, k_last = engine.run_into(
        q0, dq0, par, np.int64(kind), cpar, float(limit), np.int64(num_steps), *bufs)
    _local.buffers = (T, X, U)
    return T[:n], X[:n], U[:n], bounds[: k_last + 1], r0s[:k_last], status, which, t_event, k_last


def _fast_metrics(result, num_steps: int, params: BipedParams) -> GaitMetrics:
    """GaitMetrics straight from the engine's arrays (what analyse() computes, without a Solution)."""
    from . import engine

    T, X, U, bounds, r0s, status, which, t_event, k_last = result
    stop, _ = _engine_hook.solution_status(result, num_steps, params)
    step_means, v_min, v_max, hip_start, hip_end, usq = engine.summarize(T, X, U, bounds, r0s, params.l1)
    impacts = k_last if status == engine.STATUS_COMPLETED else k_last - 1
    ends = bounds[1 : impacts + 1] - 1
    starts = bounds[:impacts]
    lengths = params.l1 * np.sin(X[ends, 0]) - params.l2 * np.sin(X[ends, 1])
    durations = T[ends] - T[starts]
    with np.errstate(divide="ignore"):
        frequencies = np.where(durations > 0, 1.0 / np.maximum(durations, 1e-300), np.inf)
    duration = float(T[-1] - T[0])
    distance = float(hip_end - hip_start)
    eff = 0.0 if duration <= 0 else float(usq / (2.0 * duration * params.torque_limit))
    return GaitMetrics(
        mean_velocity=float(step_means[-1]),
        step_mean_velocities=step_means,
        min_velocity=float(v_min),
        max_velocity=float(v_max),
        distance=distance,
        effort=eff,
        cost_of_transport=eff / distance if distance > 0 else float("inf"),
        step_lengths=lengths,
        step_durations=durations,
        step_frequencies=frequencies,
        num_steps=int(impacts),
        duration=duration,
        fell=stop is StopReason.FELL,
        status=stop,
    )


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
) -> BatchResult:
    """Run many hybrid simulations (each exactly as :func:`bipedlab.simulate.simulate` would) in parallel.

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
          (5,) / (n, 5) without torque_limit (default 30 N m). Each row becomes ``VirtualConstraintPD(*row)``
          (non-finite values are a ValueError).
        The package's controllers run compiled; any other Python callable runs on the scipy path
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
        As in :func:`~bipedlab.simulate.simulate`.

    Broadcasting: every input given for one simulation (a single state, controller, parameter row or
    BipedParams) is used for all n; inputs given per simulation must all have the same length n.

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
        controller. TypeError: a ``params`` entry that is not a BipedParams.

    Example (an optimiser's generation: one initial state, many gain vectors)::

        gains = np.array([[457.5, 161.0, 77.05, 5.0, 0.18, 30.0], [400.0, 150.0, 70.0, 5.0, 0.2, 30.0]])
        result = simulate_many(COURSE_Q0, COURSE_DQ0, gains, num_steps=10, metrics_only=True)
        result.mean_velocities    # one per row of gains, [m/s]
        result.completed          # which of them walked all 10 steps
    """
    if isinstance(num_steps, bool) or not isinstance(num_steps, (int, np.integer)) or num_steps < 1:
        raise ValueError(f"num_steps must be a positive integer, got {num_steps!r}")
    if engine not in ("auto", "scipy", "compiled"):
        raise ValueError(f"engine must be 'auto', 'scipy' or 'compiled', got {engine!r}")
    num_steps = int(num_steps)
    q0s = _states(q0s, COURSE_Q0, "q0s")
    dq0s = _states(dq0s, COURSE_DQ0, "dq0s")
    ctrls = _controllers(controllers)
    plist = _params_list(params)
    n = _broadcast({"q0s": q0s, "dq0s": dq0s, "controllers": ctrls, "params": plist})

    def pick(seq, i):
        return seq[0] if len(seq) == 1 else seq[i]

    specs = []
    for c in ctrls:
        if c is not None and not callable(c):
            raise TypeError(f"controller must be callable as controller(q, dq) -> u, got {type(c).__name__}")
        spec = None if engine == "scipy" else _engine_hook.compiled_controller(c)
        if spec is None and engine == "compiled":
            raise ValueError(_engine_hook.unsupported_message(c))
        specs.append(spec)
    for i in range(n):
        q0 = pick(q0s, i)
        if has_fallen(q0, pick(plist, i)):
            raise ValueError(f"initial state {i} has already fallen (q0 = {q0.tolist()})")

    pars = [np.asarray(p.as_tuple(), dtype=np.float64) for p in plist]
    solutions: list = [None] * n
    metrics: list = [None] * n

    def one(i):
        p = pick(plist, i)
        spec = pick(specs, i)
        if spec is None:
            sol = simulate(pick(q0s, i), pick(dq0s, i), pick(ctrls, i), num_steps, p, engine="scipy")
            solutions[i] = None if metrics_only else sol
            metrics[i] = analyse(sol)
            return
        kind, cpar = spec
        result = _run_buffered(pick(q0s, i), pick(dq0s, i), pick(pars, i), kind, cpar, p.torque_limit, num_steps)
        metrics[i] = _fast_metrics(result, num_steps, p)
        if not metrics_only:
            owned = tuple(a.copy() for a in result[:3]) + result[3:]
            solutions[i] = _engine_hook.solution_from_run(owned, num_steps, p)

    def chunk(indices):
        for i in indices:
            one(i)

    workers = default_workers() if workers is None else int(workers)
    if workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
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
