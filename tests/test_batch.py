"""simulate_many: broadcasting, equality with one-by-one simulate(), the metrics-only mode, validation."""
from __future__ import annotations

import numpy as np
import pytest

from bipedlab import BipedParams, StopReason, VirtualConstraintPD, analyse, simulate
from bipedlab.simulation.batch import BatchResult, simulate_many
from bipedlab.simulation.hybrid import COURSE_DQ0, COURSE_Q0

SCALARS = ("mean_velocity", "min_velocity", "max_velocity", "distance", "effort", "cost_of_transport", "duration")
ARRAYS = ("step_mean_velocities", "step_lengths", "step_durations", "step_frequencies")


def assert_metrics_close(a, b, rtol=1e-12):
    for f in SCALARS:
        assert np.isclose(getattr(a, f), getattr(b, f), rtol=rtol, atol=1e-12), f
    for f in ARRAYS:
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=rtol, atol=1e-12)
    assert a.status is b.status and a.num_steps == b.num_steps and a.fell == b.fell


@pytest.fixture(scope="module")
def states():
    rng = np.random.default_rng(7)
    n = 12
    q0s = np.asarray(COURSE_Q0) + rng.normal(0, 0.02, (n, 3))
    dq0s = np.asarray(COURSE_DQ0) + rng.normal(0, 0.5, (n, 3))
    dq0s[0] = (0.0, 0.0, 30.0)  # falls
    return q0s, dq0s


@pytest.mark.parametrize("workers", [1, 2, 3])
def test_equals_one_by_one(states, workers):
    q0s, dq0s = states
    pd = VirtualConstraintPD()
    result = simulate_many(q0s, dq0s, pd, num_steps=6, workers=workers)
    assert isinstance(result, BatchResult) and len(result) == len(q0s)
    for i, (q0, dq0) in enumerate(zip(q0s, dq0s)):
        ref = simulate(q0, dq0, pd, 6)
        sol = result.solutions[i]
        assert sol.status is ref.status and sol.message == ref.message
        np.testing.assert_array_equal(sol.t, ref.t)
        np.testing.assert_array_equal(sol.q, ref.q)
        np.testing.assert_array_equal(sol.u, ref.u)
        assert_metrics_close(result.metrics[i], analyse(ref))
    assert result.statuses[0] is StopReason.FELL and result.fell[0]
    assert result.completed.sum() >= 1
    np.testing.assert_array_equal(result.mean_velocities, [m.mean_velocity for m in result.metrics])


def test_metrics_only_matches_analyse(states):
    q0s, dq0s = states
    full = simulate_many(q0s, dq0s, VirtualConstraintPD(), num_steps=6)
    light = simulate_many(q0s, dq0s, VirtualConstraintPD(), num_steps=6, metrics_only=True)
    assert light.solutions is None
    for a, b in zip(full.metrics, light.metrics):
        assert_metrics_close(a, b)


def test_parameter_arrays_broadcast_against_one_state():
    rows = np.array([
        [457.5, 161.0, 77.05, 5.0, 0.181514, 30.0],
        [400.0, 150.0, 70.0, 5.0, 0.2, 30.0],
        [457.5, 161.0, 77.05, 5.0, 0.181514, 20.0],
    ])
    result = simulate_many(COURSE_Q0, COURSE_DQ0, rows, num_steps=4)
    assert len(result) == 3
    for row, sol in zip(rows, result.solutions):
        ref = simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(*row), 4)
        np.testing.assert_array_equal(sol.q, ref.q)
    five = simulate_many(None, None, rows[:, :5], num_steps=4)  # torque_limit defaults to 30
    np.testing.assert_array_equal(five.solutions[0].q, result.solutions[0].q)
    single = simulate_many(controllers=rows[0], num_steps=4)
    np.testing.assert_array_equal(single.solutions[0].q, result.solutions[0].q)


@pytest.mark.slow
def test_controller_list_params_list_and_python_controller():
    pd = VirtualConstraintPD()
    heavy = BipedParams(m3=15.0)

    def student(q, dq):
        return pd(q, dq)

    result = simulate_many(controllers=[pd, None, student], num_steps=3, params=[BipedParams(), heavy, heavy])
    refs = [
        simulate(COURSE_Q0, COURSE_DQ0, pd, 3),
        simulate(COURSE_Q0, COURSE_DQ0, None, 3, heavy),
        simulate(COURSE_Q0, COURSE_DQ0, student, 3, heavy, engine="scipy"),
    ]
    for sol, ref in zip(result.solutions, refs):
        np.testing.assert_array_equal(sol.q, ref.q)
        assert sol.params == ref.params
    with pytest.raises(ValueError, match="engine='compiled'"):
        simulate_many(controllers=[pd, student], num_steps=2, engine="compiled")
    scipy_path = simulate_many(controllers=pd, num_steps=2, engine="scipy")
    np.testing.assert_allclose(scipy_path.solutions[0].q, simulate(COURSE_Q0, COURSE_DQ0, pd, 2).q, atol=1e-5)


def test_validation():
    with pytest.raises(ValueError, match="broadcast"):
        simulate_many(np.zeros((2, 3)) + 0.1, np.zeros((3, 3)))
    with pytest.raises(ValueError):
        simulate_many(np.zeros((2, 4)))
    with pytest.raises(ValueError):
        simulate_many(dq0s=[0.0, np.inf, 0.0])
    with pytest.raises(ValueError, match="shape"):
        simulate_many(controllers=np.ones((2, 4)))
    with pytest.raises(ValueError):
        simulate_many(controllers=[[1.0, 2.0, 3.0, 4.0, np.nan]])
    with pytest.raises(ValueError, match="num_steps"):
        simulate_many(num_steps=0)
    with pytest.raises(ValueError, match="engine"):
        simulate_many(engine="gpu")
    with pytest.raises(ValueError, match="workers"):
        simulate_many(workers=0)
    with pytest.raises(ValueError, match="initial state 1 has already fallen"):
        simulate_many([[0.1, -0.1, 0.0], [2.0, 0.0, 0.0]])
    with pytest.raises(TypeError):
        simulate_many(params=[BipedParams(), "heavy"])


def test_concurrent_callers_get_their_own_results():
    """Two user threads calling simulate_many at once (the shared pool, per-thread buffers)."""
    import threading

    rows = [np.array([457.5, 161.0, 77.05, 5.0, a, 30.0]) for a in (0.15, 0.181514, 0.21)]
    expected = [simulate_many(controllers=r, num_steps=3, workers=1).solutions[0].q for r in rows]
    got = [None] * len(rows)

    def call(i):
        got[i] = simulate_many(controllers=np.stack([rows[i]] * 4), num_steps=3, workers=2)

    threads = [threading.Thread(target=call, args=(i,)) for i in range(len(rows))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for i, res in enumerate(got):
        for sol in res.solutions:
            np.testing.assert_array_equal(sol.q, expected[i])
    assert got[0].efforts.shape == (4,) and got[0].distances.shape == (4,)
    assert np.all(np.isfinite(got[0].costs_of_transport))


def test_simulate_many_works_in_a_forked_child_after_the_parent_used_its_pool():
    """A forked process inherits the thread pool objects but not their threads: it must not hang."""
    import multiprocessing

    simulate_many(q0s=[COURSE_Q0, COURSE_Q0], num_steps=2, workers=2)  # the parent's persistent pool now exists
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(1) as pool:
        result = pool.apply_async(_two_runs_in_a_child)
        assert result.get(timeout=120) == 2


def _two_runs_in_a_child():
    return len(simulate_many(q0s=[COURSE_Q0, COURSE_Q0], num_steps=2, workers=2, metrics_only=True))
