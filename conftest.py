"""Test-session set-up shared by the unit tests and the notebooks run under nbval.

* The notebooks take their fast path (``BIPEDLAB_FAST=1``: same code, smaller optimisation budgets)
  unless the caller chose otherwise: ``BIPEDLAB_FAST=0 pytest`` executes the full runs. The kernels that
  nbval starts inherit this environment.
* Figures render off-screen.
"""
import os

os.environ.setdefault("BIPEDLAB_FAST", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

try:
    from hypothesis import HealthCheck, settings

    settings.register_profile(
        "bipedlab", deadline=None, max_examples=60, suppress_health_check=[HealthCheck.too_slow]
    )
    settings.load_profile("bipedlab")
except ImportError:  # hypothesis is a test dependency; without it only the property tests are missing
    pass
