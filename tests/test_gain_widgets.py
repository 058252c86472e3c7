"""The live gain panel (bipedlab.widgets.gains), driven without a Jupyter kernel."""
from __future__ import annotations

import pytest

from bipedlab.optimize import GaitParameters
from bipedlab.widgets.gains import SLIDERS, GainView, gain_panel, gain_view

STEPS = 3
PNG = b"\x89PNG"


def test_gain_view_is_pure_and_shows_the_metrics():
    view = gain_view(457.5, 77.05, 161.0, 5.0, 0.181514, 8.0, num_steps=STEPS, target_velocity=0.4)
    assert isinstance(view, GainView) and view.error is None
    assert view.metrics.num_steps == STEPS and not view.metrics.fell
    assert view.png().startswith(PNG)
    assert f"{view.metrics.mean_velocity:.3f} m/s" in view.text and "update took" in view.text
    assert view.reward == pytest.approx(abs(0.4 - view.metrics.mean_velocity))
    again = gain_view(457.5, 77.05, 161.0, 5.0, 0.181514, 8.0, num_steps=STEPS, target_velocity=0.4)
    assert again.metrics.distance == view.metrics.distance  # deterministic


def test_sliders_drive_the_interactive_and_update_the_outputs():
    panel = gain_panel(num_steps=STEPS, target_velocity=0.4)
    assert set(panel.sliders) == set(SLIDERS)
    assert all(not s.continuous_update for s in panel.sliders.values())  # one update per release
    assert panel.updates == 1 and panel.interactive.result is panel.view  # drawn once at start
    first_image, first_text = bytes(panel.image.value), panel.readout.value
    assert bytes(first_image).startswith(PNG)
    panel.sliders["dq3_0"].value = 5.0
    assert panel.updates == 2 and panel.interactive.result is panel.view
    assert panel.view.gait.dq0[2] == 5.0
    assert bytes(panel.image.value) != first_image and panel.readout.value != first_text
    panel.sliders["kp1"].value = 300.0
    assert panel.updates == 3 and panel.view.gait.kp1 == 300.0


@pytest.mark.parametrize("extreme", ["min", "max"])
def test_extreme_slider_values_show_a_fall_not_an_error(extreme):
    panel = gain_panel(num_steps=STEPS)
    for slider in panel.sliders.values():
        slider.value = getattr(slider, extreme)
    view = panel.view
    assert bytes(panel.image.value).startswith(PNG)
    assert view.metrics is not None and view.metrics.fell
    assert "FELL" in panel.readout.value


def test_a_start_that_cannot_be_simulated_is_reported():
    lying = GaitParameters(q0=(2.0, -2.0, 0.0))
    view = gain_view(457.5, 77.05, 161.0, 5.0, 0.18, 8.0, start=lying, num_steps=STEPS)
    assert view.metrics is None and "could not simulate" in view.text and view.png().startswith(PNG)


def test_panel_starts_from_given_parameters():
    start = GaitParameters(kp1=400.0, alpha=0.2, dq0=(0.0, 0.0, 6.0))
    panel = gain_panel(start, num_steps=STEPS)
    assert panel.sliders["kp1"].value == 400.0 and panel.sliders["dq3_0"].value == 6.0
    assert panel.view.gait == start
