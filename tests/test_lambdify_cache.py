"""The on-disk cache of generated model code: a cached function is the lambdified one, a source edit
invalidates it, a damaged or switched-off cache only costs time."""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from bipedlab import lambdify_cache
from bipedlab.lambdify_cache import cached_lambdify, source_digest


@pytest.fixture
def cache(tmp_path, monkeypatch):
    directory = tmp_path / "cache"
    monkeypatch.setenv(lambdify_cache.CACHE_ENV_VAR, str(directory))
    return directory


def _counting_build(calls):
    x, y = sp.symbols("x y")

    def build():
        calls.append(1)
        return (x, y), [sp.sin(x) * y + sp.cos(x * y) ** 2, sp.exp(-x) * (sp.sin(x) * y)]

    return build


def _package(tmp_path, text="A = 1\n"):
    folder = tmp_path / "pkg"
    folder.mkdir(exist_ok=True)
    (folder / "derive.py").write_text(text)
    return folder


def test_a_warm_cache_derives_nothing_and_gives_the_same_function(cache, tmp_path):
    calls = []
    package = _package(tmp_path)
    cold = cached_lambdify("f", _counting_build(calls), "numpy", derived_in=package)
    warm = cached_lambdify("f", _counting_build(calls), "numpy", derived_in=package)
    assert len(calls) == 1  # the second call read the code from disk
    assert len(list(cache.glob("f-*.py"))) == 1
    x, y = sp.symbols("x y")
    reference = sp.lambdify((x, y), [sp.sin(x) * y + sp.cos(x * y) ** 2, sp.exp(-x) * sp.sin(x) * y], "numpy")
    for a, b in np.random.default_rng(0).uniform(-2, 2, (20, 2)):
        assert np.allclose(warm(a, b), reference(a, b), rtol=1e-14, atol=0)
        assert np.array_equal(warm(a, b), cold(a, b))


def test_editing_a_deriving_source_invalidates_the_entry(cache, tmp_path):
    calls = []
    package = _package(tmp_path)
    before = source_digest(str(package))
    cached_lambdify("f", _counting_build(calls), "numpy", derived_in=package)
    source_digest.cache_clear()
    _package(tmp_path, "A = 2\n")
    assert source_digest(str(package)) != before
    cached_lambdify("f", _counting_build(calls), "numpy", derived_in=package)
    assert len(calls) == 2  # derived again under a new key
    assert len(list(cache.glob("f-*.py"))) == 2


def test_the_modules_are_part_of_the_key(cache, tmp_path):
    calls = []
    package = _package(tmp_path)
    cached_lambdify("f", _counting_build(calls), "numpy", derived_in=package)
    as_math = cached_lambdify("f", _counting_build(calls), "math", derived_in=package)
    assert len(calls) == 2
    assert isinstance(as_math(0.3, 0.2)[0], float)


def test_a_damaged_entry_is_rebuilt(cache, tmp_path):
    calls = []
    package = _package(tmp_path)
    cached_lambdify("f", _counting_build(calls), "numpy", derived_in=package)
    (entry,) = cache.glob("f-*.py")
    entry.write_text("def _lambdifygenerated(:\n")
    function = cached_lambdify("f", _counting_build(calls), "numpy", derived_in=package)
    assert len(calls) == 2
    assert function(0.0, 1.0)[0] == pytest.approx(1.0)
    assert "def _lambdifygenerated(" in entry.read_text() and "(:" not in entry.read_text()


def test_switched_off_writes_nothing(monkeypatch, tmp_path):
    monkeypatch.setenv(lambdify_cache.CACHE_ENV_VAR, "off")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    calls = []
    package = _package(tmp_path)
    for _ in range(2):
        cached_lambdify("f", _counting_build(calls), "numpy", derived_in=package)
    assert len(calls) == 2
    assert not (tmp_path / "xdg").exists()


def test_an_unwritable_cache_still_gives_the_function(monkeypatch, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    monkeypatch.setenv(lambdify_cache.CACHE_ENV_VAR, str(blocker / "cache"))
    function = cached_lambdify("f", _counting_build([]), "numpy", derived_in=_package(tmp_path))
    assert function(0.0, 1.0)[0] == pytest.approx(1.0)


@pytest.mark.slow  # derives the continuous model (about 10 s)
def test_the_cached_continuous_mass_matrix_is_a_fresh_derivation(cache):
    """Regenerate-and-compare for the model itself: the code read back from disk against sympy's own."""
    from bipedlab import continuous as cm
    from bipedlab.continuous.symbolic import lambdified

    def build():
        s = cm.symbols()
        return (s.q, s.model), cm.symbolic_model().M

    lambdified("test_M", build)
    from_disk = lambdified("test_M", lambda: pytest.fail("derived although the cache holds it"))
    s = cm.symbols()
    fresh = sp.lambdify((s.q, s.model), cm.symbolic_model().M, "numpy")
    margs = cm.DEFAULT_CONTINUOUS_PARAMS.model_args()
    for q in np.random.default_rng(1).uniform(-1, 1, (10, 5)):
        assert np.allclose(from_disk(q, margs), fresh(q, margs), rtol=1e-13, atol=1e-13)


def test_the_three_link_functions_in_use_are_fresh_derivations():
    """Whatever the cache held when this process started: the mass matrix and the impact's momentum
    matrices the package evaluates equal sympy's own lambdification of the derivation."""
    from bipedlab import BipedParams
    from bipedlab.three_link import dynamics, impact
    from bipedlab.three_link.kinematics import symbols

    q, dq, par = symbols()
    model = dynamics.symbolic_model()
    fresh_M = sp.lambdify((q, par), model.M, "numpy")
    fresh_A = sp.lambdify((q, par), impact.symbolic_momentum_matrices()[0], "numpy")
    p = BipedParams()
    for angles in np.random.default_rng(2).uniform(-1, 1, (10, 3)):
        assert np.allclose(dynamics.mass_matrix(angles, p), fresh_M(angles, p.as_tuple()), rtol=1e-13, atol=1e-13)
        assert np.allclose(impact.momentum_matrices(angles, p)[0], fresh_A(angles, p.as_tuple()), rtol=1e-13,
                           atol=1e-13)
