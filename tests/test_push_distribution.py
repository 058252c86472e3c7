"""The NMPC push study: sensor noise, snapshot and resume, the threshold rule, the workers map.

Closed loops here are a few control intervals of WalkingNMPC (a few solves each); the study's bookkeeping is
tested on synthetic tables and a fake run, never on a full study."""
import concurrent.futures

import numpy as np
import pytest
from scipy.stats import binomtest

from bipedlab.analysis import push_distribution as study
from bipedlab.continuous.touchdown import Touchdown, forward_steps
from bipedlab.controllers import nmpc
from bipedlab.controllers.loop_options import ClosedLoopStart, ControllerState, SensorNoise


# ------------------------------------------------------------------------------------------ sensor noise


def test_sensor_noise_checks_its_arguments():
    with pytest.raises(ValueError, match="angles"):
        SensorNoise(angles=-0.01)
    with pytest.raises(ValueError, match="rates"):
        SensorNoise(rates=float("nan"))
    with pytest.raises(TypeError, match="lengths"):
        SensorNoise(lengths="1 mm")
    with pytest.raises(ValueError, match="seed"):
        SensorNoise(seed=-1)
    with pytest.raises(TypeError, match="seed"):
        SensorNoise(seed=1.5)
    with pytest.raises(TypeError, match="sensor_noise"):
        nmpc.closed_loop(nmpc.WalkingNMPC(), 0.05, sensor_noise=0.01)


def test_sensor_noise_covers_each_state_entry_once():
    noise = SensorNoise(angles=0.1, rates=0.2, lengths=0.03, position=0.04, velocity=0.5, seed=7)
    assert noise.std().tolist() == [0.04, 0.04, 0.1, 0.1, 0.1, 0.5, 0.5, 0.2, 0.2, 0.2, 0.03, 0.03]  # x = [x_g, z_g, q, x_g', z_g', q', L]
    again = noise.with_seed(8)
    assert again.seed == 8 and np.array_equal(again.std(), noise.std())


@pytest.mark.slow
def test_the_controller_sees_the_true_state_plus_seeded_draws():
    """Each solve sees the plant state plus the next draw of default_rng(seed).normal(0, std); the plant is
    not noisy; the same seed gives the same run; zero noise is the run without noise, to the bit."""
    noise = SensorNoise(seed=11)
    controller = nmpc.WalkingNMPC(**nmpc.FIRST_WALKING)
    seen, solve = [], controller.solve

    def recording_solve(t, x):  # on the instance: a subclass would compile an NLP of its own
        seen.append(np.array(x, dtype=float))
        return solve(t, x)

    controller.solve = recording_solve
    run = nmpc.closed_loop(controller, 3 * controller.dt, sensor_noise=noise)
    rng = np.random.default_rng(11)
    boundaries = run.x[:: 10][:3]  # the plant state at each interval boundary (10 samples per interval)
    assert len(seen) == 3
    for state, true in zip(seen, boundaries):
        assert np.array_equal(state, true + rng.normal(0.0, noise.std()))
    assert run.x[0].tolist() == controller.default_x0().tolist()  # the plant starts where it stood
    again = nmpc.closed_loop(nmpc.WalkingNMPC(**nmpc.FIRST_WALKING), 3 * controller.dt, sensor_noise=SensorNoise(seed=11))
    assert np.array_equal(again.x, run.x)
    clean = nmpc.closed_loop(nmpc.WalkingNMPC(**nmpc.FIRST_WALKING), 3 * controller.dt)
    silent = nmpc.closed_loop(nmpc.WalkingNMPC(**nmpc.FIRST_WALKING), 3 * controller.dt,
                              sensor_noise=SensorNoise(0.0, 0.0, 0.0, 0.0, 0.0, seed=11))
    assert np.array_equal(silent.x, clean.x) and np.array_equal(silent.w, clean.w)
    assert not np.array_equal(run.w, clean.w)  # the noise reached the controller


# ---------------------------------------------------------------------------------------- snapshot / resume


@pytest.mark.slow
@pytest.mark.parametrize("options", [dict(nmpc.FIRST_WALKING), dict(nmpc.FIRST_WALKING, delay=True), {}],
                         ids=["first", "first with the delay", "the robot (the defaults)"])
def test_a_run_resumed_from_its_snapshot_is_the_rest_of_the_run(options):
    """Determinism: the plant, the solver and the bookkeeping depend only on (t, x, controller state), so the
    run resumed from the snapshot at 0.1 s repeats the uninterrupted run's samples exactly (with the delay
    modelled the committed input is part of that state; with the scheduled contact, the gait clock's)."""
    whole = nmpc.closed_loop(nmpc.WalkingNMPC(**options), 0.2, snapshot_times=[0.1])
    (snap,) = whole.snapshots
    assert snap.t == pytest.approx(0.1, abs=1e-12)
    rest = nmpc.closed_loop(nmpc.WalkingNMPC(**options), 0.1, start=snap)
    k = int(np.argmin(np.abs(whole.t - snap.t)))
    assert np.array_equal(rest.t, whole.t[k:])
    assert np.array_equal(rest.x, whole.x[k:])
    assert np.array_equal(rest.w[1:], whole.w[k + 1:])  # w[0] of a run is the zero before its first input
    # the forces from the second sample on (the first is computed with the run's w[0] = 0: the foot velocity
    # of the ground law includes the leg rate, and no input precedes a run)
    assert np.array_equal(rest.forces[1:], whole.forces[k + 1:])


def test_snapshot_and_start_arguments_are_checked():
    c = nmpc.WalkingNMPC()
    state = c.state()
    start = ClosedLoopStart(0.05, c.default_x0(), state)
    with pytest.raises(ValueError, match="start"):
        nmpc.closed_loop(c, 0.05, x0=c.default_x0(), start=start)
    with pytest.raises(ValueError, match="interval boundary"):
        nmpc.closed_loop(c, 0.05, start=ClosedLoopStart(0.051, c.default_x0(), state))
    with pytest.raises(TypeError, match="start"):
        nmpc.closed_loop(c, 0.05, start=(0.0, c.default_x0()))
    with pytest.raises(ValueError, match="snapshot_times"):
        nmpc.closed_loop(c, 0.05, snapshot_times=[-1.0])
    with pytest.raises(ValueError, match="x must be 12"):
        ClosedLoopStart(0.0, np.zeros(5), state)
    with pytest.raises(ValueError, match="WalkingNMPC"):
        c.restore(ControllerState("ReportNMPC", {"_guess": None, "_committed": np.zeros(4)}))
    with pytest.raises(ValueError, match="horizon"):
        c.restore(ControllerState("WalkingNMPC", dict(state.values, _guess=np.zeros(7))))


def test_state_is_a_copy():
    c = nmpc.WalkingNMPC()
    state = c.state()
    c._lifted[0] = True
    c.stance = 0
    assert state.values["_lifted"] == [False, False] and state.values["stance"] == 1
    c.restore(state)
    assert c._lifted == [False, False] and c.stance == 1
    c._lifted[1] = True
    assert state.values["_lifted"] == [False, False]  # restore copied it in


def test_forward_steps_count_from_a_touchdown_before_the_stretch():
    before = Touchdown(1.0, 0, 0.50)
    after = [Touchdown(1.4, 1, 0.70), Touchdown(1.9, 0, 0.90), Touchdown(2.0, 0, 0.91), Touchdown(2.4, 1, 0.85)]
    assert forward_steps(after) == 1  # 0.70 -> 0.90; 0.91 repeats foot 1; 0.85 is behind
    assert forward_steps([before] + after) == 2


# ------------------------------------------------------------------------------------- the threshold rule


@pytest.mark.parametrize("survived, threshold, largest, monotone, capped", [
    ([24, 24, 22, 20, 5], 20.0, 20.0, True, False),     # 22 of 24 is 91.7 %: passes; 20 of 24 fails
    ([24, 21, 24, 24, 0], 0.0, 30.0, False, False),     # 21 of 24 (87.5 %) fails; the levels above do not count
    ([24, 24, 24, 24, 24], 40.0, 40.0, True, True),     # every level passes: at least the top
    ([10, 24, 24, 24, 24], None, 40.0, False, False),   # the smallest level fails: below it
    ([0, 0, 0, 0, 0], None, None, True, False),
])
def test_threshold_is_the_largest_level_with_every_level_below_at_90_percent(survived, threshold, largest,
                                                                             monotone, capped):
    th = study.survival_threshold([0.0, 10.0, 20.0, 30.0, 40.0], survived, [24] * 5)
    assert (th.threshold, th.largest_passing, th.monotone, th.capped) == (threshold, largest, monotone, capped)
    assert th.below_smallest == (threshold is None)


def test_the_survival_interval_is_wilsons():
    # Wilson's score interval, the textbook example: 81 of 263 at 95 % is 0.2553 to 0.3662 (Newcombe 1998,
    # Statistics in Medicine 17, 857, table I gives 0.2553-0.3662); scipy's binomtest computes it independently
    lower, upper = study.survival_interval([81, 21, 0, 24], [263, 24, 24, 24])
    assert abs(lower[0] - 0.2553) < 5e-5 and abs(upper[0] - 0.3662) < 5e-5
    for k, n, lo, hi in zip([81, 21, 0, 24], [263, 24, 24, 24], lower, upper):
        ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        assert abs(lo - ci.low) < 1e-12 and abs(hi - ci.high) < 1e-12
    assert lower[2] == 0.0 < upper[2] and lower[3] < upper[3] == 1.0  # never empty at 0 or n of n
    assert lower[1] < 0.8 and upper[1] > 0.9   # 21 of 24: not told apart from 80 % or from 90 %
    lower, upper = study.survival_interval([21, 210], [24, 240], confidence=0.9)   # ten times the runs: narrower
    assert lower[1] > lower[0] and upper[1] < upper[0]


def test_the_survival_interval_checks_its_table():
    with pytest.raises(ValueError, match="exceed"):
        study.survival_interval([3], [2])
    with pytest.raises(ValueError, match="one entry per level"):
        study.survival_interval([1, 2], [3])
    with pytest.raises(ValueError, match="confidence"):
        study.survival_interval([1], [2], confidence=1.0)
    with pytest.raises(ValueError, match="runs"):
        study.survival_interval([0], [0])


def test_threshold_rule_checks_its_table():
    with pytest.raises(ValueError, match="increasing"):
        study.survival_threshold([10.0, 5.0], [1, 1], [1, 1])
    with pytest.raises(ValueError, match="exceed"):
        study.survival_threshold([0.0, 5.0], [2, 1], [1, 1])
    with pytest.raises(ValueError, match="one entry per level"):
        study.survival_threshold([0.0, 5.0], [1], [1, 1])
    with pytest.raises(ValueError, match="required"):
        study.survival_threshold([0.0], [1], [1], required=1.5)


# ------------------------------------------------------------------------------------------ the workers map


def fake_reference(phases: int = 8) -> study.PushReference:
    state = ControllerState("WalkingNMPC", {})
    snaps = tuple(study.PushSnapshot(phase=j / phases, start=ClosedLoopStart(0.025 * j, np.zeros(12), state),
                                     preroll_t=np.zeros(0), preroll_x=np.zeros((0, 12)),
                                     preroll_forces=np.zeros((0, 2, 2))) for j in range(phases))
    return study.PushReference(controller_options={}, snapshots=snaps, stride=(0.0, 1.0), mean_speed=0.4,
                               mass=31.0, steps=10, duration=6.0, settle=3.0, touchdowns=())


def fake_run(case: study.PushCase) -> study.PushOutcome:
    """A run whose fate depends on the impulse, the phase and the seed (module level: picklable)."""
    margin = 20.0 + 3.0 * case.phase_index - (case.seed % 3)
    survived = case.impulse <= margin
    return study.PushOutcome(impulse=case.impulse, phase=case.phase_index / 8, phase_index=case.phase_index,
                             seed=case.seed, fell=not survived, fall_time=None if survived else 0.5,
                             steps_after_push=6 if survived else 1, slipped=False, status="completed",
                             survived=survived)


def test_every_workers_map_gives_the_serial_result():
    ref = fake_reference()
    levels = [0.0, 18.0, 21.0, 30.0, 45.0]
    serial = study.push_distribution(levels, reference=ref, runner=fake_run, workers=1)
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        mapped = study.push_distribution(levels, reference=ref, runner=fake_run, workers=pool.map)
    pooled = study.push_distribution(levels, reference=ref, runner=fake_run, workers=2)
    for other in (mapped, pooled):
        assert other.outcomes == serial.outcomes
        assert np.array_equal(other.survived, serial.survived) and other.threshold == serial.threshold
    # the table by hand: 24 runs per level; phase j, seed s survives up to 20 + 3 j - s % 3 N s: at 21 N s
    # phase 0 fails (3 runs), at 30 N s phases 0-3 (12 runs), at 45 N s all
    assert serial.runs.tolist() == [24] * 5
    assert serial.survived.tolist() == [24, 24, 21, 12, 0]
    assert serial.threshold.threshold == 18.0
    assert serial.equivalent_forces.tolist() == [0.0, 90.0, 105.0, 150.0, 225.0]  # N held for 0.2 s
    assert serial.threshold_per_momentum == pytest.approx(18.0 / (31.0 * 0.4))
    seeds = sorted({o.seed for o in serial.outcomes})
    assert seeds == list(range(24))  # 8 phases x 3 seeds, each run its own seed, the same at every level


def test_push_distribution_checks_its_arguments():
    ref = fake_reference()
    with pytest.raises(ValueError, match="increasing"):
        study.push_distribution([10.0, 0.0], reference=ref, runner=fake_run)
    with pytest.raises(ValueError, match="levels"):
        study.push_distribution([-5.0], reference=ref, runner=fake_run)
    with pytest.raises(ValueError, match="workers"):
        study.push_distribution([0.0], reference=ref, runner=fake_run, workers=0)
    with pytest.raises(TypeError, match="reference"):
        study.push_distribution([0.0], reference="ref", runner=fake_run)
    with pytest.raises(ValueError, match="not both"):
        study.push_distribution([0.0], reference=ref, controller_options={"v_target": 0.4}, runner=fake_run)
