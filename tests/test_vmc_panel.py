"""The live VMC panel: the pure update function and the widget wiring, without a kernel."""
import numpy as np
import pytest

from bipedlab.controllers.vmc import VMCOscillators
from bipedlab.widgets.vmc_panel import SLIDERS, vmc_panel, vmc_view
from tests.pictures import picture_error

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


def test_fast_redraw_shows_the_picture_of_a_full_redraw():
    panel = vmc_panel()
    moves = [("push_force", 50.0), ("push_force", 55.0), ("b_h", 110.0)]
    errors = []
    for name, value in moves:  # pushed (the push window's colour appears), nearby, a fall before the push
        full_draws = panel.figure.blitter.full_draws
        panel.sliders[name].value = value
        if (name, value) == ("push_force", 55.0):
            assert panel.figure.blitter.full_draws == full_draws  # this picture was blitted
        errors.append(picture_error(bytes(panel.image.value), panel.figure.figure))
    for move, error in zip(moves, errors):
        # the palette's rounding (see tests/test_gain_widgets.py); a wrong or missing artist differs more
        assert error.mean() < 2.5, (move, error.mean())
        assert (error > 48).mean() < 0.002, (move, int((error > 48).sum()))


def test_torques_show_the_limits_the_saturated_stretches_and_the_push_window():
    panel = vmc_panel()
    panel.sliders["push_force"].value = 50.0
    view, torques = panel.view, panel.figure.torques
    limit = view.solution.params.torque_limit
    assert [line.get_ydata()[0] for line in torques.limits] == [limit, -limit]
    for i, (line, shade) in enumerate(zip(torques.torques, torques.shading)):
        np.testing.assert_array_equal(line.get_ydata(), view.solution.u[::torques.every, i])
        boxes = [path.vertices for path in shade.get_paths()]
        assert boxes and all(np.allclose(np.abs(b[:4, 1]), limit) for b in boxes)
        # each shaded stretch is saturated throughout (u1 is at the limit most of the time, report 2.4.1)
        t, u = line.get_xdata(), line.get_ydata()
        for b in boxes:
            inside = (t >= b[:, 0].min()) & (t <= b[:, 0].max())
            assert np.all(np.abs(u[inside]) >= limit * (1 - 1e-9))
    assert torques.push.get_visible()
    assert torques.push.get_x() == pytest.approx(0.83) and torques.push.get_width() == pytest.approx(0.2)
    assert "push" in [t.get_text() for t in panel.figure.ax_torque.get_legend().get_texts()]
    panel.sliders["push_force"].value = 0.0
    assert not torques.push.get_visible()
    assert "push" not in [t.get_text() for t in panel.figure.ax_torque.get_legend().get_texts()]


def test_a_bad_parameter_after_a_walk_clears_the_shared_figure():
    panel = vmc_panel()
    bad = vmc_view(**{**DEFAULTS, "sigma_swf": 0.0}, figure=panel.figure)
    assert bad.solution is None and bad.png().startswith(b"\x89PNG")
    assert all(len(line.get_xdata()) == 0 for line in panel.figure.torques.torques)
    assert panel.figure.ax_strip.get_title() == "could not simulate"
    assert "sigma_swf" in panel.figure.torques.message.get_text()


# ------------------------------------------------------------------ issue 16: what the student sees

def test_a_walker_that_falls_before_the_push_says_the_push_never_happened():
    view = vmc_view(**{**DEFAULTS, "b_h": 110.0}, push_force=50.0)  # falls at about 0.73 s, push at 0.83 s
    end = float(view.solution.t[-1])
    assert view.metrics.fell and end < 0.83
    message = f"no push: the walker fell at t = {end:.2f} s, before the push at 0.83 s"
    assert message in view.text and message in view.figure.axes[0].get_title()
    legend = [t.get_text() for t in view.figure.axes[1].get_legend().get_texts()]
    assert "push (not reached)" in legend


def test_a_push_that_acts_is_not_called_missed():
    view = vmc_view(**DEFAULTS, push_force=50.0)
    assert float(view.solution.t[-1]) > 0.83 + 0.2
    assert "no push" not in view.text and "no push" not in view.figure.axes[0].get_title()
    assert "push" in [t.get_text() for t in view.figure.axes[1].get_legend().get_texts()]


def test_slider_steps_are_fine_enough_for_the_fragile_gait_and_the_readouts_fit():
    panel = vmc_panel()
    # PageUp moves five steps: from the optimised b_h = 100 it must not jump past 100.75, where it falls
    assert 5 * panel.sliders["b_h"].step <= 0.5
    for name, slider in panel.sliders.items():
        shown = format(slider.max, slider.readout_format), format(slider.min, slider.readout_format)
        assert max(len(text) for text in shown) <= 7, name  # fits the 72-px read-out box of ipywidgets
    assert all(len(line) <= 90 for line in panel.view.text.splitlines())  # read-out lines do not wrap


def test_vmc_panel_takes_the_rules():
    from bipedlab import COURSE_DQ0, COURSE_Q0, simulate
    from bipedlab.optimization.level_ground import LEVEL_GROUND_VMC
    from bipedlab.three_link.rules import LEVEL_GROUND_RULES

    walk = simulate(COURSE_Q0, COURSE_DQ0, LEVEL_GROUND_VMC, 6, rules=LEVEL_GROUND_RULES)
    view = vmc_panel(LEVEL_GROUND_VMC, rules=LEVEL_GROUND_RULES, num_steps=6).view  # through vmc_view
    np.testing.assert_array_equal(view.solution.impact_times, walk.impact_times)
    # the set re-optimised on level ground strides there, after the course start's pseudo-step
    assert "5 strides of 6 impacts (1 scuff, 0 backward)" in view.text
