"""The panels' canvas view (bipedlab.widgets.canvas_view): what the kernel sends the front end to draw.

The front end (canvas_view.js) only strokes, fills and writes what the scene says, so the scene must carry
matplotlib's own geometry: these tests check it against matplotlib's Agg drawing of the same figure, by
reading pixels of the full redraw where the scene puts an artist and by replaying the whole scene with Agg
over the background (the browser test draws it with the JavaScript). They also check the switch from the
PNG to the canvas view, and that a background goes out only when the axis limits change.
"""
from __future__ import annotations

import io

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from PIL import Image

from bipedlab.config import PANEL_VIEW_ENV_VAR, panel_view
from bipedlab.viz import LEG_COLORS
from bipedlab.widgets.canvas_view import PanelPicture, scene_of
from bipedlab.widgets.gains import VELOCITY_COLOR, GainFigure, gain_panel, gain_view
from bipedlab.widgets.rendering import full_draw, readout_html
from bipedlab.widgets.vmc_panel import VMCFigure, vmc_view
from tests.pictures import full_redraw_pixels

STEPS = 4
GAIT = (457.5, 77.05, 161.0, 5.0, 0.181514, 8.0)  # the course's walking gains


def _walked_gain_figure() -> GainFigure:
    figure = GainFigure()
    gain_view(*GAIT, num_steps=STEPS, target_velocity=0.4, figure=figure)  # the blitter has drawn the background
    return figure


def _points(scene, op) -> np.ndarray:
    n = sum(op["lengths"]) if op["kind"] == "paths" else op["count"]
    return scene.coords[op["start"]:op["start"] + 2 * n].reshape(-1, 2).astype(float)


def _near(pixels: np.ndarray, xy, radius: int = 1) -> np.ndarray:
    """The RGB pixels within ``radius`` of canvas point ``xy`` (x right, y down), as a (k, 3) array."""
    x, y = int(round(xy[0] - 0.5)), int(round(xy[1] - 0.5))
    return pixels[y - radius:y + radius + 1, x - radius:x + radius + 1].reshape(-1, 3)


def _distance_to(pixels: np.ndarray, color) -> float:
    """The smallest channel-wise distance (of 255) of ``pixels`` to ``color``."""
    target = 255 * np.array(to_rgb(color))
    return float(np.min(np.abs(pixels - target).max(axis=1)))


def test_the_scene_puts_lines_markers_and_title_where_a_full_agg_draw_does():
    figure = _walked_gain_figure()
    scene = scene_of(figure.figure, figure.blitter.dynamic)
    pixels = full_redraw_pixels(figure.figure)  # matplotlib's own picture of every artist
    velocity = next(op for op in scene.ops if op["kind"] == "paths"
                    and op["stroke"] == ["rgba(59,59,59,1)"] and sum(op["lengths"]) > 100)
    points = _points(scene, velocity)
    points = points[np.isfinite(points).all(axis=1)]
    for point in points[len(points) // 4::len(points) // 4]:  # points along the line (its start is on the spine)
        assert _distance_to(_near(pixels, point), VELOCITY_COLOR) < 40  # on the line's pixels
        assert _distance_to(_near(pixels, point + (0, 12), radius=0), VELOCITY_COLOR) > 100  # 12 px below: not
    markers = [op for op in scene.ops if op["kind"] == "markers"]
    assert len(markers) == 2
    for op, color in zip(markers, LEG_COLORS):  # each foothold triangle is filled in its leg's colour
        for centre in _points(scene, op):
            assert _distance_to(_near(pixels, centre + (0, 1), radius=0), color) < 25
    (title,) = [op for op in scene.ops if op["kind"] == "text"]
    assert title["lines"][0][0] == figure.ax_strip.get_title()
    box = figure.ax_strip.title.get_window_extent()  # where Agg wrote it (display, y up)
    height = figure.figure.bbox.height
    assert abs(title["x"] - (box.x0 + box.x1) / 2) < 1.0 and title["align"] == "center"
    assert height - box.y1 < title["y"] < height - box.y0  # the baseline lies inside the written text's box
    assert f"{10 * 93 / 72:.2f}px" in title["font"]  # the title's 10 pt at the panel's 93 dpi


def _replay(figure, scene) -> np.ndarray:
    """Draw ``scene`` with Agg over the Blitter's background and paste the legends back, as canvas_view.js
    does in the browser: the picture the front end should make, as RGB."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Polygon
    from matplotlib.text import Text
    from matplotlib.transforms import Bbox, IdentityTransform

    fig = figure.figure
    canvas, blitter = fig.canvas, figure.blitter
    blitter.background()
    canvas.restore_region(blitter._background)
    renderer = canvas.get_renderer()
    height, per_point = fig.bbox.height, fig.dpi / 72.0

    def display(xy):
        return np.column_stack((xy[:, 0], height - xy[:, 1]))

    def clipped(artist, op):
        artist.set_figure(fig)
        artist.set_transform(IdentityTransform())
        if op.get("clip"):
            x, y, w, h = op["clip"]
            artist.set_clip_box(Bbox.from_bounds(x, height - y - h, w, h))
        artist.draw(renderer)

    def rgba(css):
        r, g, b, a = (float(v) for v in css[5:-1].split(","))
        return r / 255, g / 255, b / 255, a

    for op in scene.ops:
        if op["kind"] == "paths":
            start = op["start"]
            for i, n in enumerate(op["lengths"]):
                xy = display(scene.coords[start:start + 2 * n].reshape(-1, 2).astype(float))
                start += 2 * n
                if op["fill"]:
                    clipped(Polygon(xy, closed=True, facecolor=rgba(op["fill"][min(i, len(op["fill"]) - 1)]),
                                    edgecolor="none", linewidth=0), op)
                if op["stroke"]:
                    width = op["width"] / per_point
                    style = (op["dash_offset"] / per_point / width, [d / per_point / width for d in op["dash"]]) \
                        if op["dash"] else "-"
                    cap = {"square": "projecting"}.get(op["cap"], op["cap"])
                    clipped(Line2D(xy[:, 0], xy[:, 1], color=rgba(op["stroke"][min(i, len(op["stroke"]) - 1)]),
                                   linewidth=width, linestyle=style, solid_capstyle=cap, dash_capstyle=cap,
                                   solid_joinstyle=op["join"], dash_joinstyle=op["join"]), op)
        elif op["kind"] == "markers":
            outline = np.array(op["outline"][0])
            for centre in _points(scene, op):
                clipped(Polygon(display(centre + outline), closed=True, facecolor=rgba(op["fill"]),
                                edgecolor=rgba(op["stroke"]), linewidth=op["width"] / per_point,
                                joinstyle=op["join"]), op)
        elif op["kind"] == "text":
            size = float(op["font"].split("px")[0].split()[-1]) / per_point
            va = {"alphabetic": "baseline", "middle": "center"}.get(op["baseline"], op["baseline"])
            for line, dy in op["lines"]:
                clipped(Text(op["x"], height - op["y"] - dy, line, fontsize=size, ha=op["align"], va=va,
                             color=rgba(op["color"])), op)
    for region in blitter._overlay_regions:
        canvas.restore_region(region)
    return np.asarray(canvas.buffer_rgba())[..., :3].astype(int)


@pytest.mark.parametrize("panel", ["gains", "vmc"])
def test_the_scene_replayed_by_agg_over_the_background_is_the_full_redraw(panel):
    if panel == "gains":
        figure = _walked_gain_figure()
    else:
        figure = VMCFigure()
        vmc_view(81.0, 100.0, 100.0, 0.2, -0.2, 0.05, 0.1, 50.0, -0.1, push_force=80.0, num_steps=8,
                 push_onset=0.5, figure=figure)
        assert any(op["fill"] for op in scene_of(figure.figure, figure.blitter.dynamic).ops
                   if op["kind"] == "paths")  # the shaded saturation and the push window are there
    scene = scene_of(figure.figure, figure.blitter.dynamic)
    replayed = _replay(figure, scene)
    expected = full_redraw_pixels(figure.figure)
    error = np.abs(replayed - expected).max(axis=2)
    # the same geometry, colours, widths, dashes, markers and text: differences only on few pixels, at
    # antialiased edges (Agg snaps a marker's centre to a pixel, a polygon's edges to the pixel grid; faint
    # overlapping segments are summed in another order). A wrong position, colour or width differs on
    # thousands: the gain panel's scene gives mean 0.04 and 166 pixels above 48 (of 404 271), the VMC
    # panel's 0.10 and 438; the gain panel's coordinates shifted by 1.5 px give 6.2 and 17 535, its line
    # widths 1.5 times 2.4 and 7 578.
    assert error.mean() < 0.5, error.mean()
    assert (error > 48).mean() < 0.002, int((error > 48).sum())


def test_the_canvas_view_takes_over_when_its_front_end_is_ready_and_sends_a_background_only_for_new_limits(
        monkeypatch):
    monkeypatch.setenv(PANEL_VIEW_ENV_VAR, "canvas")
    panel = gain_panel(target_velocity=0.4, num_steps=STEPS)
    picture, canvas = panel.picture, panel.picture.canvas
    assert canvas is not None and canvas in panel.children and picture.view == "png"
    panel.sliders["kp1"].value = 450.0
    assert bytes(panel.image.value).startswith(b"\x89PNG") and canvas.frame == 0  # no front end yet: the PNG
    picture.ready()  # what canvas_view.js sends when it has rendered
    assert picture.view == "canvas" and panel.image.layout.display == "none" and canvas.layout.display is None
    assert canvas.frame == 1 and canvas.scene and len(canvas.coords) % 8 == 0
    # the read-out goes with the picture, in the canvas widget's message; the HTML widget is hidden and empty
    assert "kP1" not in panel.readout.value and panel.readout.layout.display == "none"
    assert canvas.readout == readout_html(panel.view.text) == picture.readout_html
    messages = []
    panel.readout.observe(lambda change: messages.append(change), names="value")
    canvas.observe(lambda change: messages.append(change), names="readout")
    backgrounds = []
    canvas.observe(lambda change: backgrounds.append(change["new"]), names="background")
    image, full_draws = bytes(panel.image.value), panel.figure.blitter.full_draws
    panel.sliders["kp1"].value = 445.0  # a nearby gait: same limits
    assert canvas.frame == 2 and backgrounds == [] and panel.figure.blitter.full_draws == full_draws
    assert bytes(panel.image.value) == image  # no PNG encoded or sent any more
    assert panel.view.png_bytes == b""
    assert [change["name"] for change in messages] == ["readout"]  # no second widget message for the text
    assert canvas.readout == readout_html(panel.view.text)
    panel.sliders["kp1"].value = 0.0  # falls at once: new limits
    assert canvas.frame == 3 and len(backgrounds) == 1 and panel.figure.blitter.full_draws == full_draws + 1
    background = Image.open(io.BytesIO(backgrounds[0]))
    assert background.size == panel.figure.figure.canvas.get_width_height()
    assert canvas.overlays and all(len(box) == 4 for box in canvas.overlays)  # the legends to paste back
    picture.ready()  # a second view of the same panel: nothing changes
    assert canvas.frame == 3


def test_the_view_follows_the_environment(monkeypatch):
    monkeypatch.delenv(PANEL_VIEW_ENV_VAR, raising=False)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    assert panel_view() == "png"  # headless: nobody looks at the panel live
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    assert panel_view() == "canvas"
    monkeypatch.setenv(PANEL_VIEW_ENV_VAR, "png")
    assert panel_view() == "png"
    assert PanelPicture(GainFigure().blitter).canvas is None
    monkeypatch.setenv(PANEL_VIEW_ENV_VAR, "svg")
    with pytest.raises(ValueError, match=PANEL_VIEW_ENV_VAR):
        panel_view()


def test_an_artist_the_canvas_view_cannot_draw_is_refused_by_name():
    figure = GainFigure()
    image = figure.ax_strip.imshow(np.zeros((2, 2)))
    full_draw(figure.figure)
    with pytest.raises(TypeError, match="AxesImage"):
        scene_of(figure.figure, [image])


def _front_end_move(slider, value: float) -> list:
    """Move ``slider`` as its front end does (an "update" comm message) and return what the kernel sends back."""
    sent = []
    slider._send = lambda msg, buffers=None: sent.append(msg)
    slider._handle_msg({"content": {"data": {"method": "update", "state": {"value": value}, "buffer_paths": []}},
                        "buffers": []})
    return sent


def test_the_panels_sliders_are_not_echoed_to_the_front_end_but_still_drive_the_panel():
    import ipywidgets as widgets

    plain = widgets.FloatSlider(value=1.0, min=0.0, max=10.0)
    assert [m["method"] for m in _front_end_move(plain, 2.0)] == ["echo_update"]  # ipywidgets' default
    panel = gain_panel(target_velocity=0.4, num_steps=STEPS)
    slider = panel.sliders["kp2"]
    updates = panel.updates
    assert _front_end_move(slider, 150.0) == [] and slider.value == 150.0 and panel.updates == updates + 1
    # still bounded: a value the kernel changes goes back to the front end as an update
    assert _front_end_move(slider, 5000.0) == [{"method": "update", "state": {"value": slider.max},
                                                "buffer_paths": []}] and slider.value == slider.max
