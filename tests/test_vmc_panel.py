"""The live VMC panel: the pure update function and the widget wiring, without a kernel."""
import numpy as np

from bipedlab.controllers.vmc import VMCOscillators
from bipedlab.widgets.vmc_panel import SLIDERS, vmc_panel, vmc_view

DEFAULTS = {name: getattr(VMCOscillators(), name) for name in VMCOscillators.parameter_names()}


def test_view_walks_and_reports_the_metrics():
    view = vmc_view(**DEFAULTS)
    assert view.error is None and view.solution.num_impacts == 20
    assert "impacts/s" in view.text and "saturated: u1" in view.text
    assert view.png().startswith(b"\x89PNG")


def test_a_fall_and_a_bad_parameter_are_reported_not_raised():
    fallen = vmc_view(**{**DEFAULTS, "f_lift": 0.0})
    assert fallen.metrics.fell and "FELL" in fallen.text
    bad = vmc_view(**{**DEFAULTS, "sigma_swf": 0.0})
    assert bad.solution is None and "sigma_swf" in bad.text


def test_push_slider_changes_the_walk():
    pushed = vmc_view(**DEFAULTS, push_force=80.0)
    free = vmc_view(**DEFAULTS)
    assert not np.allclose(pushed.solution.hip_x[-1], free.solution.hip_x[-1])


def test_panel_sliders_drive_the_update():
    panel = vmc_panel()
    assert set(panel.sliders) == set(SLIDERS)
    first = panel.image.value
    panel.sliders["q_target_1"].value = 0.25
    assert panel.view.controller.q_target_1 == 0.25 and panel.image.value != first
