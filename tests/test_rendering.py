"""The indexed PNG the live gain and VMC panels send (bipedlab.widgets.rendering.IndexedPNG), on small
figures: a valid PNG, close to the exact pixels, and a new palette when a colour appears."""
from __future__ import annotations

import io

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from bipedlab.widgets.rendering import IndexedPNG, encode_png


def _figure():
    figure = Figure(figsize=(3.0, 2.0), dpi=80)
    FigureCanvasAgg(figure)
    ax = figure.add_subplot()
    t = np.linspace(0.0, 6.0, 200)
    ax.plot(t, np.sin(t), color="#1f5fa8", lw=1.5, label="sin")
    ax.set_title("a title in black")
    ax.legend(loc="upper right")
    figure.canvas.draw()
    return figure, ax


def _decoded(png: bytes) -> tuple[Image.Image, np.ndarray]:
    image = Image.open(io.BytesIO(png))
    image.load()  # Pillow checks the chunks and the compressed data while decoding
    return image, np.asarray(image.convert("RGB")).astype(int)


def _exact(figure) -> np.ndarray:
    return np.asarray(figure.canvas.buffer_rgba())[..., :3].astype(int)


def test_the_exact_encoder_is_lossless():
    figure, _ = _figure()
    image, pixels = _decoded(encode_png(figure))
    assert image.mode == "RGBA"
    np.testing.assert_array_equal(pixels, _exact(figure))


def test_an_indexed_png_is_one_byte_a_pixel_and_close_to_the_exact_pixels():
    figure, _ = _figure()
    encoder = IndexedPNG()
    png = encoder.encode(figure, key="axes")
    image, pixels = _decoded(png)
    assert image.mode == "P" and image.size == figure.canvas.get_width_height()
    assert len(png) < len(encode_png(figure))
    error = np.abs(pixels - _exact(figure)).max(axis=2)
    assert error.mean() < 2.0 and error.max() <= 48
    assert np.all(pixels[error == 0] == _exact(figure)[error == 0])  # white, the line's blue: exact
    assert encoder.palettes_made == 1
    encoder.encode(figure, key="axes")
    assert encoder.palettes_made == 1  # same background, same palette


def test_a_colour_the_palette_lacks_makes_a_new_palette():
    figure, ax = _figure()
    encoder = IndexedPNG()
    encoder.encode(figure, key="axes")
    ax.axvspan(1.0, 3.0, color="#2ca02c")  # a large green patch: no green in the first frame
    figure.canvas.draw()
    _, pixels = _decoded(encoder.encode(figure, key="axes"))
    assert encoder.palettes_made == 2
    error = np.abs(pixels - _exact(figure)).max(axis=2)
    assert error.mean() < 2.0 and error.max() <= 48


def test_a_new_key_makes_a_new_palette():
    figure, _ = _figure()
    encoder = IndexedPNG()
    encoder.encode(figure, key="axes")
    encoder.encode(figure, key="other axes")
    assert encoder.palettes_made == 2


@pytest.mark.parametrize("kwargs, error", [({"colors": 1}, ValueError), ({"colors": 300}, ValueError),
                                           ({"colors": 2.5}, TypeError), ({"tolerance": -1}, ValueError),
                                           ({"level": 10}, ValueError), ({"check_stride": 0}, ValueError)])
def test_bad_settings_are_refused_by_name(kwargs, error):
    with pytest.raises(error, match=next(iter(kwargs))):
        IndexedPNG(**kwargs)
