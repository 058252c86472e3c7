"""bipedlab.optimization: the reward of report eq. 14, its corner cases, and the driver's contract
(budget, best so far, interrupt, same answer on every map)."""
from __future__ import annotations

import dataclasses
import importlib.util
import warnings
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

import bipedlab
from bipedlab.optimization.driver import canonical_method, dask_map, optimize_gait
from bipedlab.optimization.pd_objective import PARAMETER_NAMES, GaitObjective, GaitParameters, default_bounds
from bipedlab.optimization.scoring import PENALTY
from bipedlab.simulation.hybrid import StopReason
from tests.background import background_fixture, computed_in_a_process

STEPS = 3  # short runs keep the suite fast on the scipy engine too


@pytest.fixture(scope="module")
def course_metrics():
    return bipedlab.analyse(GaitParameters().simulate(STEPS))


def test_vector_round_trip_and_report_order():
    g = GaitParameters()
    p = g.to_vector()
    assert len(p) == len(PARAMETER_NAMES) == 11
    np.testing.assert_allclose(p, [np.pi / 9, -np.pi / 9, 0, 0, 0, 8, np.radians(10.4), 457.5, 77.05, 161, 5])
    assert GaitParameters.from_vector(p) == g
    c = g.controller()
    assert (c.kp1, c.kd1, c.kp2, c.kd2, c.alpha) == (457.5, 77.05, 161.0, 5.0, np.radians(10.4))
    q0, dq0 = g.initial_state()
    np.testing.assert_allclose(q0, bipedlab.COURSE_Q0)
    np.testing.assert_allclose(dq0, bipedlab.COURSE_DQ0)
    bounds = default_bounds()
    assert len(bounds) == 11 and all(lo <= v <= hi for (lo, hi), v in zip(bounds, p))
    assert all(lo >= 0 for lo, _ in bounds[7:])  # gains >= 0


def test_normal_gait_gives_the_formula(course_metrics):
    m = course_metrics
    assert m.status is StopReason.COMPLETED and m.distance > 0
    objective = GaitObjective(w1=1.0, w2=0.5, w3=0.2, target_velocity=0.4, num_steps=STEPS)
    by_hand = abs(0.4 - m.mean_velocity) + 0.5 * m.effort / m.distance - 0.2 * m.distance
    assert objective(GaitParameters().to_vector()) == pytest.approx(by_hand, rel=1e-9)
    assert objective.reward(m).value == pytest.approx(by_hand, rel=1e-12)


@pytest.mark.parametrize("status, reason", [
    (StopReason.FELL, "fell"), (StopReason.STOOD_STILL, "no impact"), (StopReason.DIVERGED, "diverged"),
])
def test_corner_cases_score_the_penalty(course_metrics, status, reason):
    bad = dataclasses.replace(course_metrics, status=status, fell=status is StopReason.FELL)
    evaluation = GaitObjective(w1=1, target_velocity=0.4).reward(bad)
    assert evaluation.value == PENALTY == 10000 and evaluation.reason == reason


def test_walking_backwards_scores_the_penalty(course_metrics):
    objective = GaitObjective(w1=0, w2=0, w3=1)  # -d would reward going backwards if unchecked
    for bad in (dataclasses.replace(course_metrics, distance=-0.3),
                dataclasses.replace(course_metrics, mean_velocity=-0.1),
                dataclasses.replace(course_metrics, step_lengths=np.array([0.3, -0.2, 0.3]))):
        evaluation = objective.reward(bad)
        assert evaluation.value == PENALTY and evaluation.reason == "walked backwards"


def test_a_real_fall_and_an_impossible_start_score_the_penalty():
    objective = GaitObjective(w1=1, target_velocity=0.4, num_steps=STEPS)
    falls = GaitParameters(kp1=0.0, kd1=0.0, kp2=0.0, kd2=0.0)  # passive: the torso drops
    evaluation = objective.evaluate(falls.to_vector())
    assert evaluation.metrics.status is StopReason.FELL and evaluation.value == PENALTY
    lying = GaitParameters(q0=(2.0, -2.0, 0.0))  # hip on the ground: simulate() refuses it
    assert objective(lying.to_vector()) == PENALTY


def test_on_ground_start_overrides_q2():
    objective = GaitObjective(num_steps=STEPS)
    assert objective.gait(GaitParameters(q0=(0.3, 0.1, 0.0)).to_vector()).q0 == (0.3, -0.3, 0.0)
    assert GaitObjective(on_ground=False).gait(GaitParameters(q0=(0.3, 0.1, 0.0))).q0 == (0.3, 0.1, 0.0)


@pytest.mark.parametrize("method", ["nelder-mead", "differential-evolution"])
def test_small_budget_improves_and_is_respected(method):
    objective = GaitObjective(w1=1.0, target_velocity=0.4, num_steps=STEPS)
    start = objective(GaitParameters().to_vector())
    result = optimize_gait(objective, method, max_evaluations=60, seed=2, popsize=2, progress=False)
    assert result.evaluations == 60 and len(result.history) == 60
    assert result.stop_reason == "budget exhausted"
    assert result.start_value == pytest.approx(start, rel=1e-9)  # x0 is evaluated first
    assert result.best_value < start  # Nelder-Mead from the course start, DE keeps it in its population
    assert np.all(np.diff(result.history) <= 0)
    assert result.best_value == pytest.approx(objective(result.x))  # the best is really that good
    assert result.metrics is not None and result.metrics.num_steps == STEPS
    assert result.best.q0[1] == -result.best.q0[0]


class CountingObjective:
    """A picklable stand-in objective; raises KeyboardInterrupt on the n-th call (the user's Ctrl-C)."""

    on_ground = True

    def __init__(self, interrupt_at=None):
        self.calls, self.interrupt_at = 0, interrupt_at
        self.inner = GaitObjective(w1=1.0, target_velocity=0.4, num_steps=STEPS)

    def __call__(self, p):
        self.calls += 1
        if self.calls == self.interrupt_at:
            raise KeyboardInterrupt
        return self.inner(p)


@pytest.mark.parametrize("method", ["nelder-mead", "differential-evolution"])
def test_budget_counts_every_call(method):
    objective = CountingObjective()
    result = optimize_gait(objective, method, max_evaluations=23, popsize=2, progress=False)
    assert objective.calls == result.evaluations == 23


@pytest.mark.parametrize("method", ["nelder-mead", "differential-evolution"])
def test_interrupt_returns_best_so_far(method):
    objective = CountingObjective(interrupt_at=15)
    result = optimize_gait(objective, method, max_evaluations=100, popsize=2, progress=False)
    assert result.stop_reason == "interrupted" and result.interrupted
    assert result.evaluations == 14  # the 15th never returned
    assert np.isfinite(result.best_value) and result.best_value == min(result.history)
    assert result.best_value <= result.history[0]


def test_bad_arguments():
    objective = GaitObjective(num_steps=STEPS)
    with pytest.raises(ValueError, match="method"):
        optimize_gait(objective, "simplex")
    with pytest.raises(ValueError, match="max_evaluations"):
        optimize_gait(objective, max_evaluations=0)
    with pytest.raises(ValueError, match="unknown parameter"):
        optimize_gait(objective, free=["kp9"])
    with pytest.raises(TypeError, match="workers"):
        optimize_gait(objective, workers="four", max_evaluations=5, progress=False)


def test_free_subset_keeps_the_rest_fixed():
    objective = GaitObjective(w1=1.0, target_velocity=0.5, num_steps=STEPS)
    result = optimize_gait(objective, "nelder-mead", free=["dq3_0", "alpha"], max_evaluations=15, progress=False)
    changed = {n for n, a, b in zip(PARAMETER_NAMES, result.x, GaitParameters().to_vector()) if a != b}
    assert changed <= {"dq3_0", "alpha"}


def _de_run(workers):
    objective = GaitObjective(w1=1.0, target_velocity=0.4, num_steps=STEPS)
    return optimize_gait(objective, "differential-evolution", max_evaluations=66, popsize=3, seed=7,
                         workers=workers, progress=False)


def serial_pool_and_dask_runs():
    """One differential-evolution run serial, then on workers=2, a process pool and a dask cluster."""
    from dask import distributed

    serial = _de_run(1)
    runs = {"workers=2": _de_run(2)}
    with ProcessPoolExecutor(max_workers=2) as executor:
        runs["process pool"] = _de_run(executor.map)
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        runs["dask"] = _de_run(dask_map(client))
    return serial, runs


@background_fixture
def pool_runs(runner, folder):
    """:func:`serial_pool_and_dask_runs` in the background, in a process of its own (tests/background.py:
    its pools and its cluster start processes for about 10 s, which the unit tests' core does not wait for)."""
    if importlib.util.find_spec("dask") is None or importlib.util.find_spec("dask.distributed") is None:
        pytest.skip("dask.distributed is not installed (the [distributed] extra)")
    return computed_in_a_process("tests.test_optimize", "serial_pool_and_dask_runs", folder)


@pytest.mark.slow
def test_serial_pool_and_dask_give_the_same_result(pool_runs):
    serial, runs = pool_runs
    for name, run in runs.items():
        assert run.evaluations == serial.evaluations, name
        np.testing.assert_array_equal(run.history, serial.history, err_msg=name)
        np.testing.assert_array_equal(run.x, serial.x, err_msg=name)
        assert run.best_value == serial.best_value, name


# --------------------------------------------------------------------------- bad input: clear errors (issue 12)

NAN = float("nan")


@pytest.mark.parametrize("kwargs, name", [
    (dict(num_steps=0), "num_steps"), (dict(num_steps=-3), "num_steps"), (dict(num_steps=2.5), "num_steps"),
    (dict(num_steps=True), "num_steps"), (dict(num_steps="10"), "num_steps"),
    (dict(target_velocity=NAN), "target_velocity"), (dict(target_velocity=np.inf), "target_velocity"),
    (dict(target_velocity="fast"), "target_velocity"), (dict(w1=NAN), "w1"), (dict(w2=None), "w2"),
    (dict(w3=True), "w3"), (dict(penalty=NAN), "penalty"), (dict(params="heavy"), "params"),
])
def test_objective_refuses_bad_fields(kwargs, name):
    with pytest.raises((ValueError, TypeError), match=f"GaitObjective.{name}"):
        GaitObjective(**kwargs)


@pytest.mark.parametrize("kwargs, name", [
    (dict(q0=(NAN, 0.0, 0.0)), "q0"), (dict(dq0=(0.0, np.inf, 0.0)), "dq0"), (dict(q0=(0.1, 0.2)), "q0"),
    (dict(q0="abc"), "q0"), (dict(alpha=NAN), "alpha"), (dict(kp1="abc"), "kp1"), (dict(kd2=None), "kd2"),
    (dict(kp2=True), "kp2"),
])
def test_gait_parameters_refuse_bad_fields(kwargs, name):
    with pytest.raises((ValueError, TypeError), match=f"GaitParameters.{name}"):
        GaitParameters(**kwargs)


def _nan_bounds():
    bounds = default_bounds()
    bounds[7] = (0.0, NAN)
    return bounds


@pytest.mark.parametrize("kwargs, pattern", [
    (dict(x0=[NAN] + [0.0] * 10), "x0"),
    (dict(x0=GaitParameters().to_vector()[:5]), "x0 must have 11 entries"),
    (dict(x0="abc"), "x0"),
    (dict(bounds=_nan_bounds()), r"bounds\[7\] \(kp1\)"),
    (dict(bounds=[(0, 1)] * 3), "bounds"),
    (dict(bounds=[1.0] * 11), r"bounds\[0\]"),
    (dict(method=None), "method"),
    (dict(method=3), "method"),
    (dict(free=[]), "free"),
    (dict(free=["kp1"], bounds=[(b[0], b[0]) if i == 7 else b for i, b in enumerate(default_bounds())]), "free"),
    (dict(max_evaluations="abc"), "max_evaluations"),
    (dict(max_evaluations=None), "max_evaluations"),
    (dict(max_evaluations=2.7), "max_evaluations"),
    (dict(max_evaluations=True), "max_evaluations"),
    (dict(workers=2.5), "workers"),
    (dict(workers=0), "workers"),
    (dict(popsize=0), "popsize"),
    (dict(tol=NAN), "tol"),
    (dict(tol=-1.0), "tol"),
    (dict(options="fast"), "options"),
    (dict(method="multi-start", starts=0), "starts"),
    (dict(method="multi-start", scatter=2.5), "scatter"),
    (dict(method="multi-start", bounds=[(lo, np.inf) if i == 7 else (lo, hi) for i, (lo, hi) in enumerate(default_bounds())]),
     r"finite: bounds\[7\] \(kp1\)"),
])
def test_optimize_gait_refuses_bad_arguments_before_running(kwargs, pattern):
    objective = CountingObjective()
    with pytest.raises((ValueError, TypeError), match=pattern):
        optimize_gait(objective, **{"max_evaluations": 5, "progress": False, **kwargs})
    assert objective.calls == 0  # refused up front, not after a search of a constant


def test_optimize_gait_refuses_a_non_callable_objective():
    with pytest.raises(TypeError, match="objective"):
        optimize_gait("reward", max_evaluations=5, progress=False)


def test_integral_float_budget_is_accepted():
    objective = CountingObjective()
    result = optimize_gait(objective, max_evaluations=13.0, progress=False)
    assert result.evaluations == objective.calls == 13


def test_evaluate_many_refuses_a_fractional_worker_count():
    with pytest.raises((ValueError, TypeError), match="workers"):
        GaitObjective(num_steps=STEPS).evaluate_many([GaitParameters().to_vector()], workers=2.5)


def test_start_in_the_penalty_region_warns_with_advice():
    objective = GaitObjective(w1=1.0, target_velocity=0.4, num_steps=STEPS)
    falls = GaitParameters(kp1=0.0, kd1=0.0, kp2=0.0, kd2=0.0)  # passive: the torso drops at once
    with pytest.warns(UserWarning, match=r"penalty region.*fell.*Try") as record:
        optimize_gait(objective, x0=falls, max_evaluations=5, progress=False)
    assert len([w for w in record if "penalty region" in str(w.message)]) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a start that walks does not warn
        optimize_gait(objective, max_evaluations=3, progress=False)


# --------------------------------------------------------------------------- one driver (issue 18)


@pytest.mark.parametrize("alias, method", [
    ("NM", "nelder-mead"), ("fminsearch", "nelder-mead"), ("Nelder_Mead", "nelder-mead"),
    ("DE", "differential-evolution"), ("differential evolution", "differential-evolution"),
    ("GlobalSearch", "multi-start"), ("multistart", "multi-start"), ("multi_start", "multi-start"),
])
def test_method_aliases(alias, method):
    assert canonical_method(alias) == method


def test_an_unknown_method_lists_the_accepted_ones():
    with pytest.raises(ValueError, match="'nelder-mead', 'differential-evolution', 'multi-start'.*'simplex'"):
        canonical_method("simplex")
    with pytest.raises(TypeError, match="method"):
        canonical_method(None)


def test_multi_start_on_the_gait_objective_keeps_the_budget_the_seed_and_the_start():
    objective = GaitObjective(w1=1.0, target_velocity=0.4, num_steps=STEPS)
    kwargs = dict(max_evaluations=40, scatter=8, starts=2, seed=1, progress=False)
    first = optimize_gait(objective, "multi-start", **kwargs)
    again = optimize_gait(objective, "multi-start", **kwargs)
    assert first.method == "multi-start" and first.evaluations == 40 and first.stop_reason == "budget exhausted"
    np.testing.assert_array_equal(first.x, again.x)
    np.testing.assert_array_equal(first.history, again.history)
    assert first.start_value == pytest.approx(objective(GaitParameters().to_vector()), rel=1e-9)  # x0 is scored first
    assert first.best_value <= first.start_value and first.best_value == pytest.approx(objective(first.x))
    assert first.reason == "ok" and first.best.q0[1] == -first.best.q0[0]
