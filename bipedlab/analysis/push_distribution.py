"""Push recovery of the walking NMPC as a distribution (issue 17), compared with the VMC walker of notebook 06.

One push run is not a threshold: whether the robot walks on depends on where in the gait the push lands and
on what the controller happens to see. So the study applies each horizontal hip impulse (N s) at
``phases`` (8) phases of a stride of the steady gait, with ``seeds`` (3) seeds of sensor noise each
(:class:`~bipedlab.controllers.loop_options.SensorNoise` on the state the controller sees; the plant is
exact), 24 runs per impulse level, and reports the survival probability per level.

* **The reference** (:func:`push_reference`): the gait walks once from standing for ``duration`` (6 s); a
  stride (two steps) is the span of the last three alternating touchdowns after ``settle`` (3 s), and the
  phases are equally spaced fractions of it, each moved to the first control-interval boundary at or after
  it (the push acts at an interval boundary). At each, the run's snapshot (plant state and controller
  state: warm start, committed input, gait clock) is kept, so a push run resumes there instead of walking
  from standing again (:class:`~bipedlab.controllers.loop_options.ClosedLoopStart`; a resumed noise-free
  run is the rest of the reference, sample for sample).
* **A push run** (:class:`PushRunner`): from the snapshot, the impulse at once (``closed_loop(...,
  push=(t, P))``: dq += M^-1 J_hip^T [P, 0]), then ``horizon`` (3 s) of closed loop with the sensor noise.
  **Survived**: no fall within the horizon and at least ``steps_after`` (4) forward steps after the push
  (counted by :func:`bipedlab.continuous.touchdown.forward_steps` from the last touchdown before the push).
  A run that ends otherwise (integrator failure, wall budget) is not survived; its status is kept. A slip
  (the plant's slip rule) is recorded, not counted as a failure.
* **The threshold** (:func:`survival_threshold`): the largest impulse level survived in at least
  ``required`` (90 %) of its runs **with every smaller level also at 90 %**: a level above a failed level
  does not raise it, however many of its runs survive (the curve need not be monotone, and it is reported as
  measured: ``largest_passing`` is the largest level at 90 % anywhere, and ``monotone`` says whether the two
  agree). Per unit of body momentum: threshold / (m v_mean), v_mean the reference's mean hip speed over whole
  steps after ``settle``. How sure a level's survival is: :func:`survival_interval` (Wilson's 95 % interval).
* **The VMC** (:func:`vmc_push_reference`): notebook 06's threshold, the largest force held 0.2 s on the hip
  (:func:`bipedlab.analysis.robustness.push_threshold` at the midpoint of step 5, and the smallest over 8
  onsets of its gait cycle, :func:`~bipedlab.analysis.robustness.push_phase_sweep`), as the impulse F x 0.2 s,
  per unit of its body momentum (m times its mean hip speed over whole gait cycles).

The runs are independent: they go through a ``workers`` map (:class:`bipedlab.workers.WorkerPool`, the
optimisers' convention: 1, an int n, or ``dask_map(client)``). Every run's noise has its own seed; the
bookkeeping stays in the calling process, so every map gives the same result.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bipedlab.analysis.robustness import PUSH_DURATION, gait_cycle, push_phase_sweep, push_threshold, step_midpoint
from bipedlab.continuous.numeric import forward_kinematics
from bipedlab.continuous.touchdown import alternating_touchdowns, detect_touchdowns, forward_steps
from bipedlab.controllers.estimation import StateEstimator
from bipedlab.controllers.loop_options import ClosedLoopStart, SensorNoise
from bipedlab.controllers.nmpc import MAX_IMPULSE, WalkingNMPC, closed_loop
from bipedlab.validation import boolean, instance, integer, positive_int, real_number, real_sequence
from bipedlab.workers import WorkerPool

PHASES = 8
"""Push phases per stride (two steps) of the reference gait."""
SEEDS = 3
"""Noise seeds per phase: PHASES x SEEDS = 24 runs per impulse level."""
PUSH_HORIZON = 3.0
"""[s] A push run lasts this long after the push."""
STEPS_AFTER_PUSH = 4
"""A survived push is followed by at least this many forward steps (within PUSH_HORIZON, without a fall)."""
SURVIVAL_REQUIRED = 0.9
"""The threshold is the largest impulse survived in at least this fraction of its runs."""
REFERENCE_DURATION = 6.0
"""[s] The reference gait walks this long from standing."""
REFERENCE_SETTLE = 3.0
"""[s] The stride of the phases starts after this (the start-up from rest is over by then)."""
PREROLL = 1.0
"""[s] Reference samples kept before each snapshot, so that the step count of a push run knows which foot
was lifted (the touchdown rule needs a foot's lift before its touchdown)."""
MAX_PHASES = 64
MAX_SEEDS = 100
MAX_LEVELS = 50


# -------------------------------------------------------------------------------------------- the reference


@dataclass(frozen=True)
class PushSnapshot:
    """One phase of the reference: ``phase`` (fraction of the stride, after snapping to the interval
    boundary), ``start`` (the :class:`ClosedLoopStart` there), the reference samples of the ``PREROLL``
    before it, its own sample included (``preroll_t`` (n,), ``preroll_x`` (n, 12), ``preroll_forces``
    (n, 2, 2)), for the step count."""

    phase: float
    start: ClosedLoopStart = field(repr=False)
    preroll_t: np.ndarray = field(repr=False)
    preroll_x: np.ndarray = field(repr=False)
    preroll_forces: np.ndarray = field(repr=False)

    @property
    def t(self) -> float:
        return self.start.t


@dataclass(frozen=True)
class PushReference:
    """The steady gait the pushes interrupt: ``controller_options`` (WalkingNMPC's keyword arguments),
    ``snapshots`` (one :class:`PushSnapshot` per phase), ``stride`` (start, end) [s] from the touchdowns,
    ``mean_speed`` [m/s] (hip advance / time over whole steps after ``settle``), ``mass`` [kg], the
    reference run's ``steps`` (forward), ``duration`` [s], ``settle`` [s] and ``touchdowns``."""

    controller_options: dict
    snapshots: tuple = field(repr=False)
    stride: tuple
    mean_speed: float
    mass: float
    steps: int
    duration: float
    settle: float
    touchdowns: tuple = field(repr=False)
    plan_first: bool = False

    @property
    def phases(self) -> np.ndarray:
        return np.array([s.phase for s in self.snapshots])

    @property
    def body_momentum(self) -> float:
        """m v_mean [N s]: the body's forward momentum in the steady gait."""
        return self.mass * self.mean_speed


def _controller_options(options) -> dict:
    if options is None:
        return {}
    if not isinstance(options, dict) or not all(isinstance(k, str) for k in options):
        raise TypeError(f"controller_options must be a dict of WalkingNMPC keyword arguments, got {options!r}")
    WalkingNMPC(**options)  # a bad option fails here, with WalkingNMPC's own message
    return dict(options)


def push_reference(controller_options: dict | None = None, *, phases: int = PHASES,
                   duration: float = REFERENCE_DURATION, settle: float = REFERENCE_SETTLE,
                   plan_first: bool = False) -> PushReference:
    """Walk ``WalkingNMPC(**controller_options)`` once from standing for ``duration`` [s] and keep its snapshots
    at ``phases`` equally spaced phases of the last stride (three alternating touchdowns) that starts after
    ``settle`` [s]. ValueError when the gait falls or makes no such stride (walk longer, or settle earlier)."""
    options = _controller_options(controller_options)
    phases = positive_int(phases, "phases", high=MAX_PHASES)
    duration = real_number(duration, "duration", above=0.0, high=600.0, unit="s")
    settle = real_number(settle, "settle", low=0.0, below=duration, unit="s")
    plan_first = boolean(plan_first, "plan_first")
    controller = WalkingNMPC(**options)
    dt = controller.dt
    boundaries = dt * np.arange(int(np.ceil(settle / dt - 1e-9)), int(round(duration / dt)))
    run = closed_loop(controller, duration, snapshot_times=boundaries, plan_first=plan_first)
    if run.status not in ("completed", "slipped"):
        raise ValueError(f"the reference gait did not walk {duration:g} s: {run.message} (another configuration, "
                         "or a shorter duration)")
    chain = [td for td in alternating_touchdowns(run.touchdowns) if td.time >= settle]
    if len(chain) < 3:
        raise ValueError(f"the reference gait makes {len(chain)} alternating touchdowns after settle = {settle:g} s "
                         f"in {duration:g} s; a stride needs 3 (walk longer, or settle earlier)")
    a, b = chain[-3].time, chain[-1].time
    by_time = {round(s.t / dt): s for s in run.snapshots}
    snapshots = []
    for j in range(phases):
        target = a + (b - a) * j / phases
        start = by_time[int(np.ceil(target / dt - 1e-9))]  # the first boundary at or after the phase
        keep = (run.t >= start.t - PREROLL) & (run.t <= start.t + 1e-12)  # up to the snapshot's own sample
        snapshots.append(PushSnapshot(phase=float((start.t - a) / (b - a)), start=start, preroll_t=run.t[keep],
                                      preroll_x=run.x[keep], preroll_forces=run.forces[keep]))
    p = run.params
    k0, k1 = (int(np.argmin(np.abs(run.t - chain[i].time))) for i in (0, -1))
    hip0, hip1 = (forward_kinematics(run.x[k, :5], p, run.x[k, 10:12]).hip[0] for k in (k0, k1))
    mean_speed = float((hip1 - hip0) / (run.t[k1] - run.t[k0]))
    return PushReference(controller_options=options, snapshots=tuple(snapshots), stride=(float(a), float(b)),
                         mean_speed=mean_speed, mass=float(p.total_mass), steps=int(run.steps),
                         duration=float(run.t[-1]), settle=float(settle), touchdowns=tuple(run.touchdowns),
                         plan_first=plan_first)


# ---------------------------------------------------------------------------------------------- the runs


@dataclass(frozen=True)
class PushCase:
    """One push run to make: the ``impulse`` [N s] at the snapshot ``phase_index`` with noise ``seed``."""

    impulse: float
    phase_index: int
    seed: int


@dataclass(frozen=True)
class PushOutcome:
    """One push run: ``impulse`` [N s], ``phase`` (fraction of the stride) and ``phase_index``, the noise
    ``seed``; ``fell`` and ``fall_time`` [s after the push, or None]; ``steps_after_push`` (forward);
    ``slipped``; ``status`` (closed_loop's); ``survived`` (no fall within the horizon, a completed run, at
    least the required forward steps)."""

    impulse: float
    phase: float
    phase_index: int
    seed: int
    fell: bool
    fall_time: float | None
    steps_after_push: int
    slipped: bool
    status: str
    survived: bool

    def as_dict(self) -> dict:
        return dict(vars(self))


_CONTROLLERS: dict = {}
"""Each process's built controllers, by their options (a build loads the compiled NLP; a run restores the
controller's state, so one controller serves every run of a process)."""


def _controller(options: dict) -> WalkingNMPC:
    key = repr(sorted(options.items()))
    if key not in _CONTROLLERS:
        _CONTROLLERS[key] = WalkingNMPC(**options).build()
    return _CONTROLLERS[key]


class PushRunner:
    """``runner(case) -> PushOutcome``: one push run from the reference's snapshot (picklable, for a process
    pool or Dask; each process builds its controller once)."""

    def __init__(self, reference: PushReference, horizon: float = PUSH_HORIZON, steps_after: int = STEPS_AFTER_PUSH,
                 sensor_noise: SensorNoise | None = None, estimator: StateEstimator | None = None):
        self.reference = instance(reference, "reference (a PushReference)", PushReference)
        self.horizon = real_number(horizon, "horizon", above=0.0, high=600.0, unit="s")
        self.steps_after = integer(steps_after, "steps_after", low=0, high=1000)
        if sensor_noise is not None:
            instance(sensor_noise, "sensor_noise (a SensorNoise, or None)", SensorNoise)
        self.sensor_noise = sensor_noise
        if estimator is not None:  # (closed_loop refuses it without sensor_noise)
            instance(estimator, "estimator (a StateEstimator, or None)", StateEstimator)
        self.estimator = estimator

    def __call__(self, case: PushCase) -> PushOutcome:
        snap = self.reference.snapshots[case.phase_index]
        noise = None if self.sensor_noise is None else self.sensor_noise.with_seed(case.seed)
        run = closed_loop(_controller(self.reference.controller_options), self.horizon, start=snap.start,
                          push=(snap.t, case.impulse), sensor_noise=noise, estimator=self.estimator)
        # the step count over the pre-roll and the run, so the touchdown rule knows which foot was lifted; the
        # sample at the push time is the reference's (the run's first sample has its forces with w = 0)
        footfalls = detect_touchdowns(np.r_[snap.preroll_t, run.t[1:]], np.vstack((snap.preroll_x, run.x[1:])),
                                      np.concatenate((snap.preroll_forces, run.forces[1:])), run.params)
        before = [td for td in footfalls.touchdowns if td.time <= snap.t]
        after = [td for td in footfalls.touchdowns if td.time > snap.t]
        steps = forward_steps(before[-1:] + after)
        completed = run.status in ("completed", "slipped")
        return PushOutcome(impulse=float(case.impulse), phase=snap.phase, phase_index=int(case.phase_index),
                           seed=int(case.seed), fell=bool(run.fell),
                           fall_time=None if run.fall_time is None else float(run.fall_time - snap.t),
                           steps_after_push=int(steps), slipped=bool(run.slipped), status=run.status,
                           survived=bool(completed and steps >= self.steps_after))


# ------------------------------------------------------------------------------------------ the threshold


@dataclass(frozen=True)
class SurvivalThreshold:
    """The threshold rule on a survival table: ``threshold`` the largest level with at least ``required`` of
    its runs survived and every smaller level too (None: the smallest level already fails, ``below_smallest``);
    ``largest_passing`` the largest level at ``required`` anywhere (None if none); ``monotone``: no level
    passes above the first failing one; ``capped``: every level passes (the threshold is at least the top)."""

    threshold: float | None
    largest_passing: float | None
    monotone: bool
    capped: bool
    below_smallest: bool
    required: float


def _survival_table(survived, runs) -> tuple[np.ndarray, np.ndarray]:
    """``survived`` and ``runs`` per level as integer arrays, checked: one entry each per level, runs >= 1,
    0 <= survived <= runs."""
    survived = np.array([integer(s, f"survived[{i}]", low=0) for i, s in enumerate(np.ravel(survived))], dtype=int)
    runs = np.array([integer(r, f"runs[{i}]", low=1) for i, r in enumerate(np.ravel(runs))], dtype=int)
    if len(survived) != len(runs):
        raise ValueError(f"survived and runs need one entry per level, got {len(survived)} and {len(runs)}")
    if np.any(survived > runs):
        raise ValueError(f"survived cannot exceed runs, got {survived.tolist()} of {runs.tolist()}")
    return survived, runs


def survival_threshold(levels, survived, runs, required: float = SURVIVAL_REQUIRED) -> SurvivalThreshold:
    """:class:`SurvivalThreshold` of ``levels`` (increasing) with ``survived`` of ``runs`` runs each."""
    levels = np.array(real_sequence(levels, "levels", max_size=10_000, finite=True))
    if np.any(np.diff(levels) <= 0):
        raise ValueError(f"levels must be strictly increasing, got {levels.tolist()}")
    survived, runs = _survival_table(survived, runs)
    if len(survived) != len(levels):
        raise ValueError(f"levels, survived and runs need one entry per level, got {len(levels)} levels and "
                         f"{len(survived)} entries")
    required = real_number(required, "required (a fraction of the runs)", above=0.0, high=1.0)
    passing = survived >= required * runs - 1e-9  # 90 % of 24 runs: 22 (21.6 rounded up)
    largest = float(levels[passing].max()) if passing.any() else None
    if passing.all():
        return SurvivalThreshold(float(levels[-1]), largest, True, True, False, required)
    first_fail = int(np.argmin(passing))
    monotone = not bool(passing[first_fail:].any())
    threshold = float(levels[first_fail - 1]) if first_fail > 0 else None
    return SurvivalThreshold(threshold, largest, monotone, False, first_fail == 0, required)


CONFIDENCE = 0.95
"""The confidence of :func:`survival_interval`."""


def survival_interval(survived, runs, confidence: float = CONFIDENCE) -> tuple[np.ndarray, np.ndarray]:
    """The Wilson score interval (lower, upper) of each level's survival probability, ``survived`` of ``runs``.

    What a table of 24 runs per level can tell: 21 of 24 (87.5 %) has a 95 % interval of about 0.69 to 0.96,
    so it does not tell a walker that survives 90 % of such pushes from one that survives 80 %, and one run
    more or less moves a level across the threshold rule's 90 % line. (Wilson's interval rather than the
    normal approximation: it stays inside [0, 1] and is not empty at 0 or n of n.)"""
    survived, runs = (a.astype(float) for a in _survival_table(survived, runs))
    confidence = real_number(confidence, "confidence", above=0.0, below=1.0)
    from scipy.stats import norm

    z = float(norm.ppf(0.5 + confidence / 2))
    p = survived / runs
    centre = (p + z**2 / (2 * runs)) / (1 + z**2 / runs)
    half = z / (1 + z**2 / runs) * np.sqrt(p * (1 - p) / runs + z**2 / (4 * runs**2))
    lower = np.where(survived == 0, 0.0, np.clip(centre - half, 0.0, 1.0))  # exactly 0 and 1 there (round-off)
    upper = np.where(survived == runs, 1.0, np.clip(centre + half, 0.0, 1.0))
    return lower, upper


@dataclass(frozen=True)
class PushDistribution:
    """The survival of pushes per impulse level: ``levels`` [N s], ``runs`` and ``survived`` per level,
    ``outcomes`` (every :class:`PushOutcome`), ``threshold`` (:class:`SurvivalThreshold`), the
    ``reference`` gait, the run ``horizon`` [s], ``steps_after`` required and the ``sensor_noise``."""

    levels: np.ndarray
    runs: np.ndarray
    survived: np.ndarray
    outcomes: tuple = field(repr=False)
    threshold: SurvivalThreshold
    reference: PushReference = field(repr=False)
    horizon: float
    steps_after: int
    sensor_noise: SensorNoise | None

    @classmethod
    def from_outcomes(cls, outcomes, reference: PushReference, horizon: float, steps_after: int,
                      sensor_noise: SensorNoise | None, required: float = SURVIVAL_REQUIRED) -> "PushDistribution":
        """The table of ``outcomes`` (any order; one level per distinct impulse), and its threshold."""
        outcomes = tuple(outcomes)
        levels = np.array(sorted({o.impulse for o in outcomes}))
        runs = np.array([sum(1 for o in outcomes if o.impulse == v) for v in levels])
        survived = np.array([sum(1 for o in outcomes if o.impulse == v and o.survived) for v in levels])
        return cls(levels=levels, runs=runs, survived=survived, outcomes=outcomes,
                   threshold=survival_threshold(levels, survived, runs, required), reference=reference,
                   horizon=float(horizon), steps_after=int(steps_after), sensor_noise=sensor_noise)

    @property
    def probability(self) -> np.ndarray:
        """Survived fraction per level."""
        return self.survived / self.runs

    @property
    def interval(self) -> tuple[np.ndarray, np.ndarray]:
        """The 95 % interval (lower, upper) of each level's survival probability (:func:`survival_interval`)."""
        return survival_interval(self.survived, self.runs)

    @property
    def equivalent_forces(self) -> np.ndarray:
        """[N] Each level as the force held for notebook 06's 0.2 s that gives the same impulse."""
        return self.levels / PUSH_DURATION

    @property
    def body_momentum(self) -> float:
        return self.reference.body_momentum

    @property
    def threshold_per_momentum(self) -> float | None:
        """The threshold impulse per unit of the body's momentum m v_mean (None below the smallest level)."""
        th = self.threshold.threshold
        return None if th is None else th / self.body_momentum


def push_cases(levels, phases: int, seeds: int, seed: int = 0) -> list[PushCase]:
    """Every run of a study: each level at each phase with ``seeds`` noise seeds; the noise seed of phase j,
    draw k is ``seed + j * seeds + k`` (the same at every level: the levels see the same noise)."""
    return [PushCase(float(v), j, seed + j * seeds + k) for v in levels for j in range(phases) for k in range(seeds)]


def push_distribution(levels, *, reference: PushReference | None = None, controller_options: dict | None = None,
                      seeds: int = SEEDS, seed: int = 0, horizon: float = PUSH_HORIZON,
                      steps_after: int = STEPS_AFTER_PUSH, sensor_noise: SensorNoise | None = SensorNoise(),
                      required: float = SURVIVAL_REQUIRED, workers=1, runner=None,
                      estimator: StateEstimator | None = None) -> PushDistribution:
    """Push the gait at every phase of ``reference`` (default :func:`push_reference` of ``controller_options``)
    with each impulse of ``levels`` [N s] (increasing, >= 0: forward pushes) and ``seeds`` seeds of
    ``sensor_noise`` (None: the true state, one run per phase is then enough), runs of ``horizon`` [s] after
    the push; returns the :class:`PushDistribution`. ``workers``: 1, an int n (a process pool), or a map such
    as :func:`bipedlab.workers.dask_map`. ``runner`` replaces :class:`PushRunner` (a test's fake run).
    ``estimator``: a :class:`~bipedlab.controllers.estimation.StateEstimator` in every run (with ``sensor_noise``)."""
    levels = real_sequence(levels, "levels", max_size=MAX_LEVELS, low=0.0, high=MAX_IMPULSE, unit="N s")
    if np.any(np.diff(levels) <= 0):
        raise ValueError(f"levels must be strictly increasing, got {levels}")
    seeds = positive_int(seeds, "seeds", high=MAX_SEEDS)
    seed = integer(seed, "seed", low=0, high=2**62)
    if reference is None:
        reference = push_reference(controller_options)
    elif controller_options is not None:
        raise ValueError("give reference or controller_options, not both (a reference has its options)")
    instance(reference, "reference (a PushReference)", PushReference)
    if runner is None:
        runner = PushRunner(reference, horizon, steps_after, sensor_noise, estimator)
    elif not callable(runner):
        raise TypeError(f"runner must be callable as runner(PushCase) -> PushOutcome, got {type(runner).__name__}")
    cases = push_cases(levels, len(reference.snapshots), seeds, seed)
    pool = WorkerPool(workers)
    try:
        outcomes = list(pool.map(runner, cases))
    finally:
        pool.close()
    return PushDistribution.from_outcomes(outcomes, reference, horizon, steps_after, sensor_noise, required)


# ------------------------------------------------------------------------------------------------ the VMC


@dataclass(frozen=True)
class VMCPushReference:
    """Notebook 06's push threshold of the VMC walker in the study's units: ``force`` [N] held
    ``duration`` (0.2 s) from ``onset`` [s] (the midpoint of step 5), ``phase_min_force`` [N] the smallest of
    the thresholds at 8 onsets over its gait cycle (None if not computed), ``mass`` [kg], ``mean_speed``
    [m/s] (hip advance over the last whole gait cycles of a 60-step walk)."""

    force: float
    onset: float
    duration: float
    phase_min_force: float | None
    mass: float
    mean_speed: float
    cycle_impacts: int

    @property
    def impulse(self) -> float:
        """[N s] F x duration."""
        return self.force * self.duration

    @property
    def body_momentum(self) -> float:
        return self.mass * self.mean_speed

    @property
    def per_momentum(self) -> float:
        return self.impulse / self.body_momentum

    @property
    def phase_min_per_momentum(self) -> float | None:
        if self.phase_min_force is None:
            return None
        return self.phase_min_force * self.duration / self.body_momentum


def vmc_push_reference(*, phase_sweep: bool = True, workers: int | None = None) -> VMCPushReference:
    """The VMC walker of notebook 06 (``VMCOscillators()``, the course start), its push threshold as 06
    computes it (``push_threshold(vmc, +1, onset=midpoint of step 5, max_force=400, tol=1, grid=41)``) and,
    with ``phase_sweep``, the smallest push threshold of 06's sweep over 8 onsets of the gait cycle
    (``push_phase_sweep(vmc, phases=8, tol=2, grid=21)``). Tens of seconds to minutes (compiled engine)."""
    from bipedlab.analysis.metrics import analyse
    from bipedlab.controllers.vmc import VMCOscillators
    from bipedlab.params import BipedParams
    from bipedlab.simulation.hybrid import COURSE_DQ0, COURSE_Q0, simulate

    phase_sweep = boolean(phase_sweep, "phase_sweep")
    vmc = VMCOscillators()
    nominal = simulate(COURSE_Q0, COURSE_DQ0, vmc, 60)
    onset = step_midpoint(nominal, 5)
    push = push_threshold(vmc, +1, onset=onset, max_force=400.0, tol=1.0, grid=41, workers=workers)
    cycle = gait_cycle(nominal)
    speed = analyse(nominal).window_velocity(4 * cycle.impacts)  # whole cycles: the long step and its scuffs
    phase_min = None
    if phase_sweep:
        sweep = push_phase_sweep(vmc, phases=8, tol=2.0, grid=21, workers=workers)
        phase_min = float(np.min(sweep.push))
    b = BipedParams()
    return VMCPushReference(force=float(push.threshold), onset=float(onset), duration=float(push.duration),
                            phase_min_force=phase_min, mass=float(b.m1 + b.m2 + b.m3), mean_speed=float(speed),
                            cycle_impacts=int(cycle.impacts))


__all__ = [
    "PHASES", "PUSH_HORIZON", "PushCase", "PushDistribution", "PushOutcome", "PushReference", "PushRunner",
    "PushSnapshot", "REFERENCE_DURATION", "REFERENCE_SETTLE", "SEEDS", "STEPS_AFTER_PUSH", "SURVIVAL_REQUIRED",
    "SurvivalThreshold", "VMCPushReference", "push_cases", "push_distribution", "push_reference",
    "survival_threshold", "vmc_push_reference",
]
