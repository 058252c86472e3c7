"""The closed loop's shortcuts (issue 17, real time as a student meets it) give the numbers of the code they
replace: the samples' kinematics and leg forces in one call, the foot speeds of the slip rule, the standing
depth kept on disk, and a short walk from standing against the inputs stored by the code before them."""
import numpy as np
import pytest

from bipedlab import continuous as cm
from bipedlab import lambdify_cache
from bipedlab.continuous import actuator, contact, numeric, plant, touchdown
from bipedlab.continuous.params import COULOMB_PARAMS
from bipedlab.continuous.symbolic import POINT_NAMES
from bipedlab.controllers import nmpc
from bipedlab.course.results import load_result


def _samples(n: int, seed: int, params=cm.DEFAULT_CONTINUOUS_PARAMS) -> tuple[np.ndarray, np.ndarray]:
    """n states around the standing robot (feet in and above the ground, moving) and n inputs, seeded."""
    rng = np.random.default_rng(seed)
    x = np.tile(cm.standing_state(params, q_legs=0.2), (n, 1))
    x[:, :5] += rng.normal(0.0, [0.05, 0.01, 0.2, 0.2, 0.1], (n, 5))
    x[:, 5:10] += rng.normal(0.0, 0.5, (n, 5))
    x[:, 10:12] -= rng.uniform(0.0, 0.1, (n, 2))
    w = rng.normal(0.0, [10.0, 10.0, 0.5, 0.5], (n, 4))
    return x, w


def test_points_of_samples_are_forward_kinematics_per_sample_to_the_last_bit():
    p = cm.DEFAULT_CONTINUOUS_PARAMS
    x, _ = _samples(300, seed=1)
    batch = numeric.points_of_samples(x, p)
    per_sample = np.array([[getattr(numeric.forward_kinematics(xk[:5], p, xk[10:12]), name) for name in POINT_NAMES]
                           for xk in x])
    assert batch.shape == (300, len(POINT_NAMES), 2)
    np.testing.assert_array_equal(batch, per_sample)
    np.testing.assert_array_equal(touchdown.feet_of_samples(x, p), per_sample[:, 1:3])
    assert numeric.points_of_samples(x[:0], p).shape == (0, len(POINT_NAMES), 2)


@pytest.mark.parametrize("params", [cm.DEFAULT_CONTINUOUS_PARAMS, COULOMB_PARAMS], ids=["report floor", "coulomb"])
def test_leg_forces_of_samples_are_leg_forces_per_sample_to_the_last_bit(params):
    x, w = _samples(300, seed=2, params=params)
    per_sample = np.array([actuator.leg_forces(xk, params, wk[2:4]) for xk, wk in zip(x, w)])
    assert np.count_nonzero(per_sample) > 100  # feet in the ground: the law's forces, not only zeros
    np.testing.assert_array_equal(actuator.leg_forces_of_samples(x, w[:, 2:4], params), per_sample)


def test_foot_speeds_are_the_horizontal_foot_velocity_of_the_point_jacobians():
    """The slip rule's foot speed, |J_foot[0] q_dot - L_dot sin(q_leg)| (the foot velocity of the contact law,
    J q_dot - L_dot e(q)), written here with the public point_jacobian per foot and sample."""
    p = cm.DEFAULT_CONTINUOUS_PARAMS
    x, w = _samples(200, seed=3)
    expected = np.array([[abs(cm.point_jacobian(name, xk[:5], p, xk[10:12])[0] @ xk[5:10] - wk[2 + i] * np.sin(xk[2 + i]))
                          for i, name in enumerate(("foot1", "foot2"))] for xk, wk in zip(x, w)])
    np.testing.assert_array_equal(plant.foot_speeds(x, w, p), expected)


def test_the_samples_functions_refuse_bad_samples():
    p = cm.DEFAULT_CONTINUOUS_PARAMS
    x, w = _samples(5, seed=4)
    with pytest.raises(ValueError, match=r"shape \(n, 12\)"):
        numeric.points_of_samples(x[:, :11], p)
    with pytest.raises(ValueError, match=r"shape \(n, 12\)"):
        numeric.points_of_samples(x[0], p)
    with pytest.raises(TypeError, match="real numbers"):
        numeric.points_of_samples(x > 0, p)
    bad = x.copy()
    bad[3, 2] = np.nan
    with pytest.raises(ValueError, match="finite.*row 3"):
        actuator.leg_forces_of_samples(bad, w[:, 2:4], p)
    with pytest.raises(ValueError, match="one row per state"):
        actuator.leg_forces_of_samples(x, w[:4, 2:4], p)
    with pytest.raises(ValueError, match="one row per state"):
        plant.foot_speeds(x, w[:4], p)


def test_static_depth_is_computed_once_and_read_back_as_the_same_float(tmp_path, monkeypatch):
    """With an empty cache the depth is brentq's root (the ground carries the load there); a second call reads
    the same float from disk without calling brentq; with the cache off it is computed every time."""
    import scipy.optimize

    monkeypatch.setenv(lambdify_cache.CACHE_ENV_VAR, str(tmp_path))
    p = cm.DEFAULT_CONTINUOUS_PARAMS
    first = contact.static_depth(0.6 * p.weight, p)
    force = contact._point_force()(-first, 0.0, 0.0, p.contact_args())[1, 0]  # a foot at rest that deep
    assert force == pytest.approx(0.6 * p.weight, rel=1e-9)
    assert len(list(tmp_path.glob("static_depth-*.txt"))) == 1

    def refuse(*args, **kwargs):
        raise AssertionError("brentq was called although the depth is on disk")

    monkeypatch.setattr(scipy.optimize, "brentq", refuse)
    assert contact.static_depth(0.6 * p.weight, p) == first  # the same float, bit for bit
    with pytest.raises(AssertionError, match="brentq was called"):
        contact.static_depth(0.5 * p.weight, p)  # another load: another entry, computed
    monkeypatch.setenv(lambdify_cache.CACHE_ENV_VAR, "off")
    with pytest.raises(AssertionError, match="brentq was called"):
        contact.static_depth(0.6 * p.weight, p)


def test_cached_number_recomputes_a_damaged_entry(tmp_path, monkeypatch):
    monkeypatch.setenv(lambdify_cache.CACHE_ENV_VAR, str(tmp_path))
    calls = []

    def compute():
        calls.append(1)
        return 0.1 + 0.2  # 0.30000000000000004: repr keeps every bit

    value = lambdify_cache.cached_number("probe", (1.0, 2.0), compute, derived_in=lambdify_cache.__file__)
    assert lambdify_cache.cached_number("probe", (1.0, 2.0), compute, derived_in=lambdify_cache.__file__) == value
    assert len(calls) == 1 and value == 0.1 + 0.2
    (entry,) = tmp_path.glob("probe-*.txt")
    entry.write_text("not a number")
    assert lambdify_cache.cached_number("probe", (1.0, 2.0), compute, derived_in=lambdify_cache.__file__) == value
    assert len(calls) == 2


def test_a_short_walk_from_standing_gives_the_stored_inputs_of_the_code_before_the_shortcuts():
    """closed_loop(WalkingNMPC(v_target=0.4), 0.6) with the default IPOPT options (tuned_ipopt False):
    the inputs, iterations and touchdowns that the code of 0cad00c gave (stored by
    benchmarks/nmpc_reference_inputs.py). On the machine that stored them they are equal to the last bit;
    the tolerance allows another machine's BLAS kernels. 24 solves, 1-2 s."""
    stored = load_result("nmpc_reference_inputs").results
    controller = nmpc.WalkingNMPC(**nmpc.FIRST_WALKING, v_target=stored["v_target_m_s"])
    run = nmpc.closed_loop(controller, stored["duration_s"])
    samples = len(run.t[1:]) // len(run.solve_times)
    np.testing.assert_allclose(run.w[1::samples], stored["inputs"], rtol=0, atol=1e-7)
    assert run.iterations.tolist() == stored["iterations"]
    assert [[round(td.time, 9), td.foot] for td in run.touchdowns] == [[round(t, 9), f] for t, f, _ in stored["touchdowns"]]
    np.testing.assert_allclose(run.x[-1], stored["final_state"], rtol=0, atol=1e-9)
