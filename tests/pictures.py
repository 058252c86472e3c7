"""What the panels' pixel tests share: a figure redrawn from scratch by matplotlib, and how far a sent
picture is from it."""
from __future__ import annotations

import io

import numpy as np

from bipedlab.widgets.rendering import full_draw


def full_redraw_pixels(figure) -> np.ndarray:
    """The figure drawn from scratch by matplotlib, every artist included: its Agg buffer as RGB."""
    full_draw(figure)
    return np.asarray(figure.canvas.buffer_rgba())[..., :3].astype(int)


def picture_error(sent: bytes, figure) -> np.ndarray:
    """Per pixel, the largest channel difference (of 255) between the sent PNG and a full redraw."""
    from PIL import Image

    image = Image.open(io.BytesIO(sent))
    assert image.mode == "P"  # indexed: one byte a pixel
    return np.abs(np.asarray(image.convert("RGB")).astype(int) - full_redraw_pixels(figure)).max(axis=2)
