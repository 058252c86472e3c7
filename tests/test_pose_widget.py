"""bipedlab.widgets.pose: the slider panel, driven without a kernel."""
import math

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from bipedlab.three_link.kinematics import forward_kinematics  # noqa: E402
from bipedlab.widgets.pose import SLIDER_RANGE, pose_panel, pose_readout  # noqa: E402


@pytest.fixture(scope="module")
def panel():
    return pose_panel()


def test_readout_matches_kinematics():
    q = [0.3, -0.2, 0.1]
    out = pose_readout(q)
    pts = forward_kinematics(q)
    np.testing.assert_allclose(out["hip"], pts.hip)
    np.testing.assert_allclose(out["swing_foot"], pts.swing_foot)
    np.testing.assert_allclose(out["torso_tip"], pts.torso_tip)
    assert out["swing_foot_height"] == pytest.approx(pts.swing_foot[1])
    assert out["ik_error"] < 1e-9
    np.testing.assert_allclose(out["ik_from_foot"], q, atol=1e-9)


def test_moving_a_slider_changes_the_outputs(panel):
    panel.update([0.2, -0.2, 0.0])
    image, html = panel.image.value, panel.readout.value
    assert abs(panel.last["swing_foot_height"]) < 1e-12  # double support
    panel.sliders[1].value = 0.4  # through the widget, as a user would
    assert panel.image.value != image
    assert panel.readout.value != html
    np.testing.assert_allclose(panel.last["q"], [0.2, 0.4, 0.0])
    assert panel.last["swing_foot"][1] == pytest.approx(0.5 * math.cos(0.2) - 0.5 * math.cos(0.4))


def test_update_with_q_moves_sliders(panel):
    readout = panel.update([0.1, -0.3, 0.25])
    np.testing.assert_allclose(panel.q, [0.1, -0.3, 0.25])
    assert readout is panel.last
    assert "swing foot" in panel.readout.value


@pytest.mark.parametrize("q", [
    [SLIDER_RANGE[0]] * 3,
    [SLIDER_RANGE[1]] * 3,
    [SLIDER_RANGE[1], SLIDER_RANGE[0], 0.0],
    [0.3, 0.3, 0.0],  # mid-swing scuffing pose
    [0.0, 0.0, 0.0],  # feet coincide: the foot-only inverse is undetermined
])
def test_extreme_and_degenerate_poses_do_not_raise(panel, q):
    readout = panel.update(q)
    assert readout["ik_error"] < 1e-6
    assert panel.image.value[:8] == b"\x89PNG\r\n\x1a\n"


def test_degenerate_foot_only_inverse_is_explained():
    out = pose_readout([0.0, 0.0, 0.0])
    assert out["ik_from_foot"] is None
    assert out["ik_foot_message"]


def test_panel_is_a_widget(panel):
    import ipywidgets

    assert isinstance(panel, ipywidgets.VBox)
    assert len(panel.sliders) == 3


def _px(value: str, default: float) -> float:
    return float(value[:-2]) if isinstance(value, str) and value.endswith("px") else default


def test_slider_track_is_long_enough_to_drag(panel):
    # issue 10: a ~130 px track for pi rad made a 60 px drag jump to the limit. The track is the slider's
    # width minus its description and its read-out (about 60 px).
    for slider in panel.sliders:
        width = _px(slider.layout.width, 0.0)
        description = _px(slider.style.description_width, 100.0)
        track = width - description - 60
        assert track / (slider.max - slider.min) >= 120, "at least 120 px per rad"
        assert slider.step <= 0.005


def test_fast_redraw_matches_a_full_redraw(panel):
    import io

    from PIL import Image

    from bipedlab.widgets.rendering import png_bytes

    panel.update([0.2, -0.1, 0.3])
    draws = panel.blitter.full_draws
    panel.update([0.25, -0.15, 0.35])
    assert panel.blitter.full_draws == draws  # fixed axes: only the biped was redrawn

    def pixels(png):
        return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)

    fast, full = pixels(bytes(panel.image.value)), pixels(png_bytes(panel.figure))
    assert np.any(fast != full, axis=2).mean() < 0.002
