"""bipedlab.analysis.strides: each impact a stride, a scuff or a backward impact, carried by every walk's
GaitMetrics (analyse and simulate_many alike)."""
import numpy as np
import pytest

import bipedlab
from bipedlab import VMCOscillators, simulate
from bipedlab.analysis.strides import ImpactKind, classify_impact, classify_impacts
from bipedlab.simulation.hybrid import COURSE_DQ0, COURSE_Q0


@pytest.mark.parametrize("length, interval, kind", [
    (0.30, 0.36, ImpactKind.STRIDE),
    (0.05, 0.05, ImpactKind.STRIDE),  # the limits themselves count as a stride
    (0.049, 0.36, ImpactKind.SCUFF),
    (-0.04, 0.36, ImpactKind.SCUFF),  # a few cm behind is a scuff, not a step back
    (0.24, 0.022, ImpactKind.SCUFF),  # long, but 22 ms after the previous impact
    (-0.26, 0.032, ImpactKind.BACKWARD),
    (-0.05, 0.5, ImpactKind.BACKWARD),
])
def test_classify_impact(length, interval, kind):
    assert classify_impact(length, interval) is kind


def test_the_pd_gait_strides_after_its_pseudo_step():
    walk = bipedlab.default_walk(num_steps=10)
    metrics = bipedlab.analyse(walk)
    report = metrics.strides
    assert report.kinds[0] is ImpactKind.SCUFF and report.intervals[0] < 0.05  # the course's start
    assert report.kinds[1:] == (ImpactKind.STRIDE,) * 9
    assert report.num_strides == 9 and report.num_scuffs == 1 and report.num_backward == 0
    # the walk's own records: the step lengths of its Steps, the time between their impacts
    np.testing.assert_allclose(report.lengths, [s.length for s in walk.steps])
    np.testing.assert_allclose(report.intervals, np.diff(np.concatenate(([0.0], walk.impact_times))))
    assert report.stride_length == pytest.approx(np.mean(metrics.step_lengths[1:]))
    assert report.stride_period == pytest.approx(np.mean(np.diff(metrics.impact_times[1:])))
    span = metrics.impact_times[-1] - metrics.impact_times[1]
    assert report.stride_speed == pytest.approx((metrics.impact_hip_x[-1] - metrics.impact_hip_x[1]) / span)


def test_the_vmc_gait_is_a_stride_a_step_back_and_a_scuff():
    # issue 16, measured on main: every three impacts, a 0.32 m stride, a -0.26 m impact 32 ms later and a
    # +0.24 m impact 22 ms after that
    walk = simulate(COURSE_Q0, COURSE_DQ0, VMCOscillators(), 60)
    report = bipedlab.analyse(walk).strides
    tail = report.kinds[-30:]
    first = tail.index(ImpactKind.STRIDE)
    cycle = (ImpactKind.STRIDE, ImpactKind.BACKWARD, ImpactKind.SCUFF)
    assert all(tail[i] is cycle[(i - first) % 3] for i in range(len(tail)))
    assert 0.3 < report.stride_fraction < 0.4
    np.testing.assert_allclose(report.lengths[-3:][np.argsort([cycle.index(k) for k in report.kinds[-3:]])],
                               [0.319, -0.263, 0.242], atol=1e-3)
    stride_times = report.times[report.is_stride]
    np.testing.assert_allclose(np.diff(stride_times)[-5:], 0.362 + 0.032 + 0.022, atol=2e-3)
    assert report.stride_length == pytest.approx(0.319, abs=0.02)  # the mean, with the first strides


def test_simulate_many_metrics_carry_the_same_classes():
    walk = simulate(COURSE_Q0, COURSE_DQ0, VMCOscillators(), 12)
    batch = bipedlab.simulate_many([COURSE_Q0], [COURSE_DQ0], VMCOscillators(), 12, metrics_only=True)
    assert batch.metrics[0].strides.kinds == bipedlab.analyse(walk).strides.kinds
    assert bipedlab.analyse(walk).as_dict()["strides"] == bipedlab.analyse(walk).strides.num_strides


def test_reclassified_with_other_thresholds():
    report = classify_impacts([0.30, 0.08, -0.06], [0.36, 0.30, 0.30], [0.36, 0.66, 0.96], [0.2, 0.4, 0.3],
                              min_length=0.1)
    assert report.kinds == (ImpactKind.STRIDE, ImpactKind.SCUFF, ImpactKind.SCUFF)
    assert np.isnan(report.stride_period) and report.stride_fraction == pytest.approx(1 / 3)


def test_classify_impacts_refuses_bad_input():
    args = ([0.3], [0.36], [0.36], [0.2])
    with pytest.raises(ValueError, match="min_length"):
        classify_impacts(*args, min_length=-0.01)
    with pytest.raises(TypeError, match="min_interval"):
        classify_impacts(*args, min_interval="50 ms")
    with pytest.raises(ValueError, match="one entry per impact"):
        classify_impacts([0.3, 0.2], *args[1:])


def test_the_last_impacts_and_a_shuffle_in_place():
    # a walk that strides three times, then shuffles: 2 cm scuffs 20 ms apart and a step back
    report = classify_impacts([0.3, 0.3, 0.3, 0.02, -0.01, 0.02, -0.06], [0.36] * 3 + [0.02] * 4,
                              np.arange(7.0), np.arange(7.0))
    assert not report.shuffles_in_place and report.num_strides == 3
    tail = report.last(4)
    assert tail.kinds == (ImpactKind.SCUFF,) * 3 + (ImpactKind.BACKWARD,) and tail.shuffles_in_place
    np.testing.assert_array_equal(tail.lengths, [0.02, -0.01, 0.02, -0.06])
    assert report.last(5).num_strides == 1 and not report.last(5).shuffles_in_place
    assert report.last(100).kinds == report.kinds
    assert not classify_impacts([], [], [], []).shuffles_in_place  # no impact at all: standing, not shuffling
    with pytest.raises(ValueError, match="impacts"):
        report.last(0)
