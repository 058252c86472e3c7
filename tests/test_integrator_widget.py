"""The integrators explorer (notebook 04) redraws fast and shows what a full redraw shows."""
import io
import math

import numpy as np
import pytest
from PIL import Image

from bipedlab.widgets.rendering import png_bytes
from bipedlab.widgets.integrators import integrator_explorer


def _pixels(png: bytes):
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def test_moving_dt_redraws_only_the_lines_and_matches_a_full_redraw():
    panel = integrator_explorer()
    first = bytes(panel.image.value)
    draws = panel.blitter.full_draws
    panel.children[0].value = 0.5  # dt: the axes keep their limits
    assert panel.blitter.full_draws == draws
    assert bytes(panel.image.value) != first
    assert panel.result["explicit_euler"]["spectral_radius"] == pytest.approx(math.sqrt(1 + 5 * 0.25), rel=1e-12)
    assert f"ρ = {math.sqrt(1 + 5 * 0.25):.4f}" in panel.table.value
    fast, full = _pixels(bytes(panel.image.value)), _pixels(png_bytes(panel.figure))
    assert np.any(fast != full, axis=2).mean() < 0.002


def test_damping_changes_the_axes_and_still_draws_them():
    panel = integrator_explorer()
    draws = panel.blitter.full_draws
    panel.children[1].value = 3.0  # the exact solution's velocity range changes: new limits
    assert panel.blitter.full_draws == draws + 1
    fast, full = _pixels(bytes(panel.image.value)), _pixels(png_bytes(panel.figure))
    assert np.any(fast != full, axis=2).mean() < 0.002
