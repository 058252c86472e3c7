"""The package's public surface: every exported name resolves, and a walk imports only what it needs."""
import subprocess
import sys

import bipedlab


def test_every_public_name_resolves():
    for name in bipedlab.__all__:
        assert getattr(bipedlab, name) is not None, name
    assert set(bipedlab.__all__) <= set(dir(bipedlab))


def test_simulate_is_the_function_even_after_its_submodule_is_imported():
    import bipedlab.simulation.batch  # noqa: F401
    import bipedlab.simulation.hybrid  # noqa: F401

    assert callable(bipedlab.simulate) and bipedlab.simulate.__name__ == "simulate"


def test_unknown_name_is_an_attribute_error():
    try:
        bipedlab.no_such_thing  # noqa: B018
    except AttributeError as error:
        assert "no_such_thing" in str(error)
    else:
        raise AssertionError("no AttributeError")


def test_importing_the_walk_imports_neither_sympy_nor_scipy_integrate_nor_matplotlib():
    # (the walk itself may import more: numba's cache index unpickles the types of every cached variant)
    code = ("import sys; from bipedlab import default_walk; "
            "print(sorted(m for m in ('sympy', 'scipy.integrate', 'matplotlib', 'casadi') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
