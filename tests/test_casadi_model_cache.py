"""The CasADi model functions kept on disk (bipedlab.continuous.casadi_model): a warm cache converts nothing
from sympy, a damaged entry is rebuilt, a loaded function is the converted one, the parameters substituted
into the stored function give the numpy back-end's numbers, a switched-off or unwritable cache only costs time."""
from __future__ import annotations

import numpy as np
import pytest

from bipedlab import config
from bipedlab import continuous as cm
from bipedlab.continuous import casadi_model


@pytest.fixture
def fresh(monkeypatch, tmp_path):
    """An empty CasADi cache directory, and no function remembered by this process."""
    directory = tmp_path / "casadi"
    monkeypatch.setenv(config.CASADI_CACHE_ENV_VAR, str(directory))
    casadi_model.model_function.cache_clear()
    casadi_model.casadi_dynamics.cache_clear()
    yield directory
    casadi_model.model_function.cache_clear()
    casadi_model.casadi_dynamics.cache_clear()


def _inputs(n=20, seed=0):
    """States near standing (feet about on the ground, legs near full length) and inputs, (12, n), (4, n)."""
    rng = np.random.default_rng(seed)
    x = cm.standing_state(q_legs=0.2)[:, None] + 0.003 * rng.standard_normal((12, n))
    return x, rng.uniform(-1, 1, (4, n))


def _forget():
    casadi_model.model_function.cache_clear()
    casadi_model.casadi_dynamics.cache_clear()


def test_a_warm_cache_converts_nothing_and_gives_the_stored_function(fresh, monkeypatch):
    cold = casadi_model.model_function("dynamics", 0.01)
    (entry,) = fresh.glob("model_dynamics_*.casadi")
    _forget()
    monkeypatch.setattr(casadi_model, "build_model_function", lambda *a: pytest.fail("converted from sympy"))
    warm = casadi_model.model_function("dynamics", 0.01)
    p = cm.DEFAULT_CONTINUOUS_PARAMS
    x, w = _inputs()
    args = (x, w, np.tile(p.model_args(), (x.shape[1], 1)).T, np.tile(p.contact_args(), (x.shape[1], 1)).T)
    assert np.array_equal(np.asarray(warm(*args)), np.asarray(cold(*args)))
    assert warm.n_instructions() == cold.n_instructions()
    casadi_model.casadi_dynamics(p, 0.01)  # the plant's and the predictor's functions come from the file too
    assert list(fresh.glob("model_dynamics_*.casadi")) == [entry]


def test_the_smoothing_is_part_of_the_key(fresh):
    casadi_model.model_function("dynamics", None)
    casadi_model.model_function("dynamics", 0.01)
    casadi_model.model_function("points", None)
    assert len(list(fresh.glob("model_dynamics_*.casadi"))) == 2
    assert len(list(fresh.glob("model_points_*.casadi"))) == 1
    with pytest.raises(ValueError, match="kind"):
        casadi_model.model_function("mass")


def test_a_damaged_entry_is_rebuilt(fresh):
    casadi_model.model_function("points")
    (entry,) = fresh.glob("model_points_*.casadi")
    entry.write_bytes(entry.read_bytes()[:100])  # a truncated file, as after a crash mid-write
    _forget()
    points = casadi_model.casadi_points()
    x, _ = _inputs(1)
    expected = cm.forward_kinematics(x[:5, 0], cm.DEFAULT_CONTINUOUS_PARAMS, x[10:12, 0])
    assert np.allclose(np.asarray(points(x[:, 0]))[0], expected.hip, rtol=1e-13, atol=1e-13)
    _forget()
    import casadi as ca

    assert ca.Function.load(str(entry)).n_instructions() > 0  # the entry was written again, whole


@pytest.mark.parametrize("params", [cm.DEFAULT_CONTINUOUS_PARAMS, cm.REPORT_PARAMS,
                                    cm.DEFAULT_CONTINUOUS_PARAMS.replace(k=2000.0, beta=200.0, d_x=2000.0)],
                         ids=["default", "report", "softer contact"])
def test_the_substituted_parameters_give_the_numpy_model(params):
    """One stored function serves every ContinuousParams: with each one's numbers substituted, x_dot equals
    the numpy back-end's (lambdified separately from the same sympy expressions)."""
    f = casadi_model.casadi_dynamics(params)
    x, w = _inputs(10, seed=1)
    for k in range(x.shape[1]):
        expected = cm.state_derivative(x[:, k], w[:, k], params)
        assert np.allclose(np.asarray(f(x[:, k], w[:, k])).ravel(), expected, rtol=1e-10, atol=1e-9)


def test_switched_off_writes_nothing(monkeypatch, tmp_path):
    from bipedlab import lambdify_cache

    # the generated sympy code stays where it was (deriving the model afresh would cost 10-20 s)
    monkeypatch.setenv(lambdify_cache.CACHE_ENV_VAR, str(lambdify_cache.cache_dir() or "off"))
    monkeypatch.setenv(config.CASADI_CACHE_ENV_VAR, "off")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    _forget()
    try:
        assert casadi_model.model_function_path("points", None) is None
        assert casadi_model.casadi_points()(cm.standing_state()).shape == (8, 2)
        assert not (tmp_path / "xdg").exists()
    finally:
        _forget()


def test_an_unwritable_cache_still_gives_the_function(monkeypatch, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    monkeypatch.setenv(config.CASADI_CACHE_ENV_VAR, str(blocker / "casadi"))
    _forget()
    try:
        assert casadi_model.casadi_points()(cm.standing_state()).shape == (8, 2)
    finally:
        _forget()


def test_the_casadi_ground_forces_are_the_numpy_ones_also_mapped_over_samples():
    """The closed loop takes an interval's forces from one mapped CasADi call: the same numbers, sample by
    sample and in the same layout, as the numpy back-end's ground_forces."""
    p = cm.DEFAULT_CONTINUOUS_PARAMS
    x, w = _inputs(6, seed=2)
    w[2:] *= 0.3  # leg rates of a walking controller
    mapped = np.asarray(casadi_model.casadi_ground_forces(p).map(6)(x, w)).reshape(2, 6, 2).transpose(1, 0, 2)
    expected = np.array([cm.ground_forces(x[:, k], p, w[2:, k]) for k in range(6)])
    assert expected[:, :, 1].max() > 0.2 * p.weight  # loaded feet: the law is exercised
    assert np.allclose(mapped, expected, rtol=1e-10, atol=1e-9)
