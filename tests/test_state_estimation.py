"""The state estimator between the sensor noise and the NMPC (bipedlab/controllers/estimation.py): its inputs'
checks, its law written out here by hand, the K = 1 loop that is the loop without it sample for sample, the
controller's prediction (the plan's state at the next boundary), and the estimate's error against the raw
noise's on a short noisy run (docs/state_estimation.md has the walks and the scan). The runs are of the robot with
rate-servo legs (RATE_SERVOS, the defaults until the fast gait's legs were force-controlled), on which the
estimator and its figures were measured."""
from __future__ import annotations

import numpy as np
import pytest

from bipedlab.controllers import nmpc
from bipedlab.controllers.estimation import UNPREDICTED_AFTER_TOUCHDOWN, StateEstimator
from bipedlab.controllers.loop_options import GROUP_INDICES, SensorNoise

ROBOT = dict(v_target=0.4, **nmpc.RATE_SERVOS)
"""The robot of the estimator's measurements: 0.4 m/s, every leg a rate servo."""
SHORT = 1.5
"""[s] The short runs: the first step from standing and two touchdowns (0.72 and 1.19 s at 0.4 m/s)."""
CHOSEN = StateEstimator()
"""The estimator's defaults: the gain chosen by the scan of docs/state_estimation.md."""


@pytest.mark.parametrize("value, error", [(0.0, ValueError), (-0.1, ValueError), (1.01, ValueError),
                                          (float("nan"), ValueError), ("0.3", TypeError), (True, TypeError),
                                          (None, TypeError)])
@pytest.mark.parametrize("group", list(GROUP_INDICES))
def test_a_gain_outside_0_1_or_not_a_number_is_refused_by_name(group, value, error):
    with pytest.raises(error, match=f"StateEstimator {group}"):
        StateEstimator(**{group: value})


def test_the_law_per_group_and_k_1_is_the_reading_bit_for_bit():
    """x_hat = x_pred + K (y - x_pred) per entry, the gains of the entry's group (x = [x_g, z_g, q1, q2, q3,
    x_g_dot, z_g_dot, q1_dot, q2_dot, q3_dot, L1, L2]); K = 1 returns the reading itself, even where
    x_pred + (y - x_pred) would round; no prediction returns the reading."""
    estimator = StateEstimator(position=0.5, angles=0.25, velocity=1.0, rates=0.75, lengths=0.125)
    reading, prediction = np.full(12, 1.0), np.full(12, 3.0)
    expected = [2.0, 2.0, 2.5, 2.5, 2.5, 1.0, 1.0, 1.5, 1.5, 1.5, 2.75, 2.75]
    assert estimator.estimate(reading, prediction).tolist() == expected
    rng = np.random.default_rng(1)
    reading, prediction = rng.normal(size=12) * 1e3, rng.normal(size=12) * 1e-7
    assert np.array_equal(StateEstimator.uniform(1.0).estimate(reading, prediction), reading)
    assert np.array_equal(estimator.estimate(reading, None), reading)
    with pytest.raises(ValueError, match="prediction"):
        estimator.estimate(reading, np.zeros(11))


def test_an_estimator_without_sensor_noise_is_refused():
    """Without noise the controller sees the true state; an estimator would blend it with the prediction
    (not a no-op), so closed_loop refuses the pair before it builds anything."""
    with pytest.raises(ValueError, match="sensor_noise"):
        nmpc.closed_loop(nmpc.WalkingNMPC(v_target=0.4), 0.1, estimator=StateEstimator())
    with pytest.raises(TypeError, match="estimator"):
        nmpc.closed_loop(nmpc.WalkingNMPC(v_target=0.4), 0.1, sensor_noise=SensorNoise(), estimator=0.5)


_RUNS = {}


def noisy_run(estimator, model="independent") -> nmpc.ClosedLoopResult:
    key = (estimator, model)
    if key not in _RUNS:
        _RUNS[key] = nmpc.closed_loop(nmpc.WalkingNMPC(**ROBOT), SHORT, estimator=estimator,
                                      sensor_noise=SensorNoise(seed=2, model=model))
    return _RUNS[key]


@pytest.mark.slow
def test_k_1_is_the_loop_without_an_estimator_sample_for_sample():
    raw, unit = noisy_run(None), noisy_run(StateEstimator.uniform(1.0))
    assert raw.estimator is None and unit.estimator == StateEstimator.uniform(1.0)
    assert len(raw.t) == len(unit.t) and raw.t[-1] == pytest.approx(SHORT)
    for name in ("x", "w", "forces"):
        assert np.array_equal(getattr(raw, name), getattr(unit, name)), name
    assert np.array_equal(unit.estimation.given, unit.estimation.reading)
    assert np.array_equal(raw.estimation.reading, unit.estimation.reading)


@pytest.mark.slow
def test_the_prediction_is_the_next_boundary_state_and_none_after_a_touchdown():
    """Noise-free (zero deviations, so the given state is the true one): at 0.4 m/s the body moves about
    10 mm per 25 ms interval, so a prediction of the next boundary is far nearer to the state there than to
    the state it was made from; and there is none before the first solve nor at the UNPREDICTED_AFTER_TOUCHDOWN
    boundaries from each touchdown on (the gait clock's touchdowns, the plant's foot switch), nor after a
    solve that did not converge."""
    controller = nmpc.WalkingNMPC(**ROBOT)
    assert controller.predicted_state() is None
    seen = []
    solve = controller.solve

    def recording_solve(t, x):
        seen.append((t, controller.predicted_state(), np.array(x)))
        return solve(t, x)

    controller.solve = recording_solve
    run = nmpc.closed_loop(controller, SHORT, sensor_noise=SensorNoise(0.0, 0.0, 0.0, 0.0, 0.0))
    assert run.status == "completed" and len(run.touchdowns) >= 2
    dt = controller.dt
    missing = [k for k, (_, prediction, _) in enumerate(seen) if prediction is None]
    after = sorted({int(np.ceil(td.time / dt - 1e-9)) + j for td in run.touchdowns
                    for j in range(UNPREDICTED_AFTER_TOUCHDOWN)})
    unconverged = [k + 1 for k, ok in enumerate(run.converged) if not ok]  # (an iterate need not fit the model)
    assert missing == sorted({0, *[k for k in after + unconverged if k < len(seen)]})
    to_next = [np.abs(p[0] - x[0]) for _, p, x in seen if p is not None]
    moved = [np.abs(b[2][0] - a[2][0]) for a, b in zip(seen, seen[1:]) if b[1] is not None]
    assert np.mean(to_next) < 0.1 * np.mean(moved)


@pytest.mark.slow
@pytest.mark.parametrize("model", ["independent", "stance kinematics"])
def test_the_chosen_estimate_is_nearer_the_truth_than_the_reading(model):
    """On the short noisy run (seed 2, the default deviations) the chosen gain's estimate has a smaller RMS
    error than the raw reading in the position, the velocity and the leg lengths by at least 10 % (their
    gains are 0.6 or below and the model predicts them to well under the noise, docs/state_estimation.md)
    and is no worse in the angles; the rates (gain 0.9: their one-interval prediction error is about the
    noise itself) within 10 % of the reading's."""
    record = noisy_run(CHOSEN, model).estimation
    given, raw = record.rms("given"), record.rms("reading")
    for group in ("position", "velocity", "lengths"):
        assert given[group] < 0.9 * raw[group], group
    assert given["angles"] < raw["angles"]
    assert given["rates"] < 1.1 * raw["rates"]
