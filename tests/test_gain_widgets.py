"""The live gain panel (bipedlab.widgets.gains), driven without a Jupyter kernel."""
from __future__ import annotations

import io

import numpy as np
import pytest

from bipedlab.optimization.pd_objective import GaitParameters
from bipedlab.widgets.gains import SLIDERS, GainView, gain_panel, gain_view
from tests.pictures import picture_error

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


def test_sliders_drive_the_update_and_the_outputs():
    panel = gain_panel(num_steps=STEPS, target_velocity=0.4)
    assert set(panel.sliders) == set(SLIDERS)
    assert all(s.continuous_update for s in panel.sliders.values())  # the picture follows a dragged handle
    assert panel.updates == 1 and panel.view is not None  # drawn once at start
    first_image, first_text = bytes(panel.image.value), panel.readout.value
    assert bytes(first_image).startswith(PNG)
    panel.sliders["dq3_0"].value = 5.0
    assert panel.updates == 2  # one update per value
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


# ------------------------------------------------------------------ issue 10: the read-out, units, speed levers

FALLS_LATE = (300.0, 77.05, 161.0, 5.0, 0.181514, 8.0)  # kP1 = 300: falls in step 10 of 10
FALLS_AT_ONCE = (0.0, 0.0, 0.0, 0.0, -0.785, -10.0)


def test_fall_readout_counts_completed_steps_and_hides_the_falling_steps_velocity():
    view = gain_view(*FALLS_LATE, num_steps=10, target_velocity=0.4)
    m = view.metrics
    assert m.fell and m.num_steps >= 2
    falling_mean = f"{m.mean_velocity:.3f} m/s"  # the mean of the step that fell: not a gait's velocity
    last_completed = f"{m.step_mean_velocities[m.num_steps - 1]:.3f} m/s"
    assert falling_mean != last_completed
    assert falling_mean not in view.text
    assert f"last completed step {last_completed}" in view.text
    assert f"during step {m.num_steps + 1}" in view.text and f"after {m.num_steps} completed steps" in view.text
    at_once = gain_view(*FALLS_AT_ONCE, num_steps=STEPS)
    assert at_once.metrics.fell and at_once.metrics.num_steps == 0
    assert "1 steps" not in at_once.text and "0 completed steps" in at_once.text
    assert "no completed step" in at_once.text


def test_the_velocity_plot_has_no_mean_for_the_step_that_fell():
    from matplotlib.figure import Figure

    from bipedlab.widgets.gains import draw_velocity

    view = gain_view(*FALLS_LATE, num_steps=10)
    velocity = draw_velocity(Figure().add_subplot(), view.solution, view.metrics)
    t_means = velocity.means.get_xdata()
    assert np.nanmax(t_means) <= view.solution.impact_times[-1] + 1e-12


def test_readout_gives_units_and_the_dimensionless_cost_of_transport():
    from bipedlab.analysis.energetics import dimensionless_cost_of_transport

    view = gain_view(457.5, 77.05, 161.0, 5.0, 0.181514, 8.0, num_steps=STEPS)
    assert "N·m/s per 1 ms sample" in view.text and "CoT = effort/d" in view.text
    c = dimensionless_cost_of_transport(view.solution)
    assert view.cost_of_transport == c and f"E/(m g d) {c:.3g}" in view.text


def test_fast_redraw_shows_the_picture_of_a_full_redraw():
    panel = gain_panel(target_velocity=0.4)
    moves = [450.0, 445.0, 0.0]  # two nearby gaits, then one that falls at once (new axes, a new palette)
    errors = []
    for kp1 in moves:
        full_draws = panel.figure.blitter.full_draws
        panel.sliders["kp1"].value = kp1
        if kp1 == 445.0:
            assert panel.figure.blitter.full_draws == full_draws  # this picture was blitted
        errors.append(picture_error(bytes(panel.image.value), panel.figure.figure))
    for kp1, error in zip(moves, errors):
        # the palette rounds about 1 of 255 on average and at most about 30 (antialiased edges); beyond
        # that only the pixels where a blitted picture always differed from a full redraw (legend borders:
        # 44 of 404 271 here; the 0.2 % this test allowed before the palette). A wrong or missing artist
        # differs on far more.
        assert error.mean() < 2.5, (kp1, error.mean())
        assert (error > 48).mean() < 0.002, (kp1, int((error > 48).sum()))


def test_a_nearby_gait_redraws_no_axes():
    panel = gain_panel(target_velocity=0.4)
    blitter = panel.figure.blitter
    panel.sliders["kp1"].value = 450.0
    before, image = blitter.full_draws, bytes(panel.image.value)
    panel.sliders["kp1"].value = 440.0
    assert blitter.full_draws == before  # ticks, labels and legends came from the cached background
    assert bytes(panel.image.value) != image


def test_strip_colours_the_legs_by_identity():
    from bipedlab.viz import LEG_COLORS
    from matplotlib.colors import to_rgb

    view = gain_view(457.5, 77.05, 161.0, 5.0, 0.181514, 8.0, num_steps=STEPS)
    strip = gain_panel(num_steps=STEPS).figure.strip
    strip.update(view.solution)
    feet = np.array([s.r0 for s in view.solution.steps])
    for leg, (collection, marker) in enumerate(zip(strip.legs, strip.footholds)):
        colours = {tuple(np.round(c[:3], 6)) for c in collection.get_colors()}
        assert colours == {tuple(np.round(to_rgb(LEG_COLORS[leg]), 6))}
        np.testing.assert_allclose(marker.get_xdata(), feet[leg::2])
        # each foothold of this leg is the lower end of one of its segments (the leg stands there)
        ends = np.concatenate([seg[[0]] for seg in collection.get_segments()])
        for x in feet[leg::2]:
            assert np.any(np.isclose(ends[:, 0], x) & np.isclose(ends[:, 1], 0.0))


# ------------------------------------------------------------------ issue 16: a penalised gait says why

WALKS_BACKWARDS = (457.5, 77.05, 401.0, 5.0, 0.181514, 8.0)  # kP2 = 401: completes 10 impacts, some backward


def test_a_penalised_gait_shows_the_penalty_and_its_reason():
    view = gain_view(*WALKS_BACKWARDS, num_steps=10, target_velocity=0.4)
    assert not view.metrics.fell and view.metrics.num_steps == 10
    assert view.reward == 1e4 and view.reward_reason == "walked backwards"
    backward = int(np.sum(np.asarray(view.metrics.step_lengths) <= 0))
    assert backward >= 1
    assert "the penalty 10000, not the formula (reason: walked backwards)" in view.text
    assert f"10 steps ({backward} of them backward)" in view.text
    assert f"({backward} of them backward)" in view.figure.axes[0].get_title()


def test_a_gait_that_scores_the_formula_shows_no_penalty():
    view = gain_view(457.5, 77.05, 161.0, 5.0, 0.181514, 8.0, num_steps=STEPS, target_velocity=0.4)
    assert view.reward_reason == "ok"
    assert "penalty" not in view.text and "backward" not in view.text


def test_the_panel_picture_is_shown_at_its_own_pixel_size():
    from PIL import Image

    panel = gain_panel(num_steps=STEPS)
    width, _ = Image.open(io.BytesIO(bytes(panel.image.value))).size
    assert width == 837  # 9 in x 93 dpi: JupyterLab's output width at 1280 px with the file browser open
    assert panel.image.layout.width == "837px" and panel.image.layout.max_width == "100%"  # never stretched


def test_gain_panel_takes_the_rules():
    from bipedlab.three_link.rules import LEVEL_GROUND_RULES

    # the course gait walks 20 steps on the course rules and falls on level ground (issue 16: it relied on
    # the clearance's energy)
    panel = gain_panel(rules=LEVEL_GROUND_RULES, num_steps=20)  # through gain_view
    assert panel.view.metrics.fell and "FELL" in panel.view.text
    p = GaitParameters()
    course = gain_view(p.kp1, p.kd1, p.kp2, p.kd2, p.alpha, p.dq0[2], num_steps=20, figure=panel.figure)
    assert not course.metrics.fell
    assert "19 strides among them" in course.text  # all but the course start's pseudo-step
