"""The notebook-07 panels (passive drop, gallery of NMPC runs) and the run animation, without a kernel."""
import numpy as np
import pytest

from bipedlab.controllers import nmpc
from bipedlab import continuous as cm
from bipedlab.continuous.touchdown import FOOT_DOWN_FRACTION
from bipedlab.widgets import nmpc_panel as npn

REPORT = cm.DEFAULT_CONTINUOUS_PARAMS


def test_drop_view_checks_the_report_claim_with_the_report_constants():
    view = npn.drop_view(REPORT.k, REPORT.d_x, REPORT.d_z, 0.02)
    assert view.error is None
    m = view.metrics
    assert -0.005 < m.lowest < 0.0 and m.slip < 0.01 and m.rebound < 1e-3 and m.claim_holds
    assert "holds" in view.text and view.png().startswith(b"\x89PNG")


def test_soft_damping_makes_the_drop_bounce_and_slide():
    soft = npn.drop_view(REPORT.k, 1e2, 1e3, 0.04)
    assert soft.error is None and not soft.metrics.claim_holds
    assert soft.metrics.slip > 0.05 and soft.metrics.rebound > 1e-3 and "FAILS" in soft.text


def test_bad_contact_constant_is_reported_not_raised():
    bad = npn.drop_view(-1.0, REPORT.d_x, REPORT.d_z)
    assert bad.solution is None and "k" in bad.error and "could not simulate" in bad.text
    assert npn.drop_view(REPORT.k, REPORT.d_x, REPORT.d_z, height=-1.0).error.startswith("height")


def test_drop_panel_sliders_drive_the_update():
    panel = npn.drop_panel()
    assert set(panel.sliders) == {"k", "d_x", "d_z", "height"}
    first = panel.image.value
    panel.sliders["d_z"].value = 1e4
    assert panel.view.params.d_z == pytest.approx(1e4) and panel.image.value != first


@pytest.fixture(scope="module")
def short_runs():
    return nmpc.velocity_sweep([0.35, 0.45], 4 * 0.025)


def test_gallery_slider_shows_each_precomputed_run(short_runs):
    panel = npn.gallery_panel(short_runs)
    assert panel.view.result is short_runs[0.45]  # the middle one first
    first = panel.image.value
    panel.slider.value = 0.35
    assert panel.view.result is short_runs[0.35] and panel.image.value != first
    assert "forward steps" in panel.view.text and "whole call" in panel.view.text
    with pytest.raises(ValueError, match="runs"):
        npn.gallery_panel({})


@pytest.mark.slow
def test_animation_marks_the_loaded_feet_and_follows_the_hip(short_runs):
    r = short_runs[0.45]
    anim = npn.animate_run(r.t, r.x, r.forces, r.params, fps=200.0, touchdowns=r.touchdowns)
    assert anim.num_frames == len(np.arange(r.t[0], r.t[-1] + 1e-9, 1 / 200.0))
    loaded = r.forces[:, :, 1] > FOOT_DOWN_FRACTION * r.params.total_mass * r.params.biped.g
    for i in (0, anim.num_frames - 1):
        artists = anim.animation._func(i)
        feet = artists[4:6]  # RobotArtists: two legs, torso, masses, then the two foot markers
        assert [f.get_visible() for f in feet] == list(loaded[anim.frame_indices[i]])
    assert "<img" in anim.to_jshtml() or "data:image" in anim.to_jshtml()
    with pytest.raises(ValueError, match="shapes"):
        npn.animate_run(r.t, r.x[:, :5], r.forces, r.params)
    with pytest.raises(ValueError, match="fps"):
        npn.animate_run(r.t, r.x, r.forces, r.params, fps=0)


# ------------------------------------------------------------------ issue 16: what the student sees

def test_the_drop_panel_force_axis_holds_the_peak_and_names_the_quantities():
    view = npn.drop_view(REPORT.k, REPORT.d_x, REPORT.d_z, 0.02)
    peak = float(view.solution.forces()[:, :, 1].max())
    assert peak > 1000.0  # the report's stiff contact peaks above 1 kN from 2 cm (it was clipped at ~480 N)
    ax_z, ax_f = view.figure.axes
    assert ax_f.get_ylim()[1] >= peak
    assert ax_f.get_ylabel() == "normal force f_z [N]" and ax_z.get_ylabel() == "foot z, slip x [mm]"
    assert not any(ax.get_ylabel().startswith("[") for ax in view.figure.axes)


def test_a_gentle_drop_keeps_the_default_force_axis():
    figure = npn.DropFigure()
    default_top = figure.ax_f.get_ylim()[1]
    view = npn.drop_view(REPORT.k, REPORT.d_x, REPORT.d_z, 0.0, figure=figure)
    assert view.metrics.peak_force < default_top / 1.35
    assert figure.ax_f.get_ylim()[1] == default_top
