import numpy as np
import pytest
from scipy.integrate import trapezoid  # numpy's own is numpy >= 2 only

from bipedlab import analyse, default_walk, simulate
from bipedlab.simulation.hybrid import SAMPLE_PERIOD


@pytest.fixture(scope="module")
def walk():
    return default_walk(num_steps=10)


def test_distance_is_the_sum_of_step_lengths_plus_the_hip_offsets(walk):
    m = analyse(walk)
    p = walk.params
    expected = sum(s.length for s in walk.steps[:-1]) + p.l1 * (np.sin(walk.q[-1, 0]) - np.sin(walk.q[0, 0]))
    assert m.distance == pytest.approx(expected, abs=1e-12)


def test_mean_velocity_of_the_last_step_matches_its_displacement(walk):
    last = walk.steps[-1]
    p = walk.params
    displacement = p.l1 * (np.sin(last.q[-1, 0]) - np.sin(last.q[0, 0]))
    assert analyse(walk).mean_velocity == pytest.approx(displacement / last.duration, rel=0.01)


def test_step_metrics(walk):
    m = analyse(walk)
    assert m.num_steps == 10 and len(m.step_lengths) == 10
    np.testing.assert_allclose(m.step_durations, np.diff(np.r_[0.0, walk.impact_times]))
    np.testing.assert_allclose(m.step_frequencies * m.step_durations, 1.0)
    assert m.min_velocity <= m.mean_velocity <= m.max_velocity


@pytest.mark.slow
def test_effort_of_a_constant_torque_is_its_closed_form():
    # u = (c, c) at every sample: effort = N * 2 c^2 / (2 T U_max) with N samples over T seconds
    c = 4.0
    sol = simulate([0.2, -0.2, 0.0], [0.5, 0.0, 0.0], lambda q, dq: np.array([c, c]), 2)
    m = analyse(sol)
    n = len(sol.t)
    assert m.effort == pytest.approx(n * 2 * c**2 / (2 * sol.duration * 30.0), rel=1e-12)
    # with 1 ms samples this is ~1000x the time average of (u1^2 + u2^2) / (2 U_max); each step's extra
    # event sample (and a step's shared start/end time) adds about one sample per step
    assert m.effort * SAMPLE_PERIOD == pytest.approx(2 * c**2 / 60.0, rel=(len(sol.steps) + 1) * SAMPLE_PERIOD / sol.duration + 1e-3)
    assert m.cost_of_transport == pytest.approx(m.effort / m.distance)


@pytest.mark.slow
def test_a_walker_that_does_not_advance_has_infinite_cost_of_transport():
    m = analyse(simulate([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], None, 1))
    assert m.distance == 0.0 and m.cost_of_transport == np.inf and m.num_steps == 0


def test_table_lists_the_metrics(walk):
    text = analyse(walk).table()
    for key in ("mean velocity", "distance", "effort", "cost of transport", "steps"):
        assert key in text


def test_analyse_rejects_other_things():
    with pytest.raises(TypeError, match="Solution"):
        analyse({"t": [0.0]})


def test_window_velocity_and_average_velocity(walk):
    m = analyse(walk)
    assert m.average_velocity == pytest.approx(m.distance / walk.duration)
    assert m.window_velocity(100) == m.average_velocity
    # the last 5 impacts: hip advance from the 6th impact to the end, over that time
    t_from = walk.impact_times[-5]
    hip_from = walk.hip_x[np.searchsorted(walk.t, t_from)]  # the impact state (first sample at that time)
    expected = (walk.hip_x[-1] - hip_from) / (walk.t[-1] - t_from)
    assert m.window_velocity(5) == pytest.approx(expected, rel=1e-9)
    with pytest.raises(ValueError, match="last_steps"):
        m.window_velocity(0)


def test_frequencies_lengths_and_saturation(walk):
    m = analyse(walk)
    assert m.impact_rate == pytest.approx(10 / walk.duration)
    assert m.mean_step_frequency == pytest.approx(np.mean(1 / m.step_durations))
    assert m.distance_per_impact == pytest.approx(m.distance / 10)
    assert m.peak_step_length == pytest.approx(max(m.step_lengths))
    at_limit = np.abs(walk.u) >= 30 * (1 - 1e-9)
    np.testing.assert_allclose(m.saturation_fraction, at_limit.mean(axis=0))
    assert 0 < m.saturation_fraction[0] < 1  # u1 saturates after each impact (notebook 05)


def test_dimensionless_cost_of_transport_is_work_over_weight_times_distance(walk):
    m = analyse(walk)
    p = walk.params
    work = 0.0
    for s in walk.steps:  # trapezoidal rule within each step, never across an impact
        power = np.abs(s.u[:, 0] * (s.dq[:, 0] - s.dq[:, 2])) + np.abs(s.u[:, 1] * (s.dq[:, 1] - s.dq[:, 2]))
        work += trapezoid(power, s.t)
    assert m.mechanical_work == pytest.approx(work, rel=1e-12)
    assert m.dimensionless_cost_of_transport == pytest.approx(work / ((p.m1 + p.m2 + p.m3) * p.g * m.distance))
    assert 0.01 < m.dimensionless_cost_of_transport < 2  # the order of walking machines and people
