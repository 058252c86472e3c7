"""The panels' second view of the same figure: matplotlib lays it out, the front end draws the moving parts.

A live panel (05's gains, 06's VMC) spends most of a key press in the kernel drawing with Agg, encoding a PNG
and laying out its title's text, then in the browser inflating and decoding that PNG. In the canvas view the
kernel sends instead:

* the figure's static part (axes, ticks, labels, legends: the :class:`.rendering.Blitter`'s background) as
  one exact PNG, only when the axis limits change (the Blitter caches it per set of limits);
* the legends' rectangles, which the front end pastes back from that background over the moving artists,
  as the Blitter does on Agg;
* the Blitter's dynamic artists, in the Blitter's order, as draw operations (:func:`scene_of`): their
  coordinates in canvas pixels, computed by each artist's own matplotlib transform
  (``artist.get_transform().transform(...)``), in one float32 buffer, with their colours (alpha included),
  line widths and dash patterns (scaled to pixels as Agg scales them), caps, joins, clip boxes and marker
  outlines (matplotlib's marker paths); texts (the title, messages) as strings with their anchor, font
  and alignment, drawn by the browser's text engine instead of matplotlib's.

``canvas_view.js`` strokes, fills and writes them on a ``<canvas>``: a rasteriser of what matplotlib laid
out, with no plotting law of its own. The widget is an `anywidget <https://anywidget.dev>`_ (its JupyterLab
extension ships in its wheel).

:class:`PanelPicture` holds both views of a panel's figure: the PNG ``Image`` (the fallback and the static
figure: the course site, headless runs, ``MPLBACKEND=Agg``, a front end without anywidget) and, when
:func:`bipedlab.config.panel_view` says "canvas", the canvas view. The PNG is shown until the canvas view's
front end has rendered and said so ("ready"); from then on the kernel sends scenes and no PNG.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

CANVAS_JS = Path(__file__).with_name("canvas_view.js")
"""The front end (an ES module): draws a :class:`Scene` on a canvas."""

_CAPS = {"butt": "butt", "round": "round", "projecting": "square"}  # matplotlib's cap styles -> canvas lineCap
_BASELINES = {"baseline": "alphabetic", "center_baseline": "middle", "center": "middle", "top": "top",
              "bottom": "bottom"}


@dataclass
class Scene:
    """What the front end draws over the background: ``ops`` (JSON-able dicts, in drawing order) whose
    coordinates index ``coords`` (float32, x y pairs in canvas pixels, y from the top)."""

    ops: list = field(default_factory=list)
    coords: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.float32))


def _css(rgba) -> str:
    """A CSS colour of an RGBA colour (components 0..1)."""
    return _css_of(tuple(float(v) for v in rgba))


@functools.lru_cache(maxsize=4096)  # a panel's colours repeat from update to update (the strip's fading too)
def _css_of(rgba: tuple) -> str:
    r, g, b, a = rgba
    return f"rgba({round(255 * r)},{round(255 * g)},{round(255 * b)},{a:.4g})"


class _SceneBuilder:
    def __init__(self, figure):
        self.figure = figure
        self.height = figure.bbox.height
        self.px_per_point = figure.dpi / 72.0  # Agg's points_to_pixels
        self.ops: list = []
        self.chunks: list = []
        self.size = 0  # floats so far

    def points(self, xy_display: np.ndarray) -> int:
        """Append display points (y up) as canvas pixels (y down); return where they start in ``coords``."""
        xy = np.array(xy_display, dtype=np.float64).reshape(-1, 2)
        xy[:, 1] = self.height - xy[:, 1]
        start = self.size
        self.chunks.append(xy.astype(np.float32).ravel())
        self.size += xy.size
        return start

    def clip(self, artist):
        if not artist.get_clip_on() or artist.get_clip_box() is None:
            return None
        x0, y0, x1, y1 = artist.get_clip_box().extents
        return [float(x0), float(self.height - y1), float(x1 - x0), float(y1 - y0)]

    def dashes(self, pattern):
        """A matplotlib dash pattern (offset, on-off sequence in points, already scaled by the line width)
        in pixels."""
        offset, sequence = pattern if pattern is not None else (0.0, None)
        if not sequence:
            return [], 0.0
        return [float(v) * self.px_per_point for v in sequence], float(offset or 0.0) * self.px_per_point

    def scene(self) -> Scene:
        coords = np.concatenate(self.chunks) if self.chunks else np.zeros(0, dtype=np.float32)
        return Scene(self.ops, coords.astype(np.float32))

    # -- one method per kind of artist ------------------------------------------------------------------------

    def add(self, artist) -> None:
        from matplotlib.collections import LineCollection, PolyCollection
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch
        from matplotlib.text import Text

        if not artist.get_visible():
            return
        if isinstance(artist, Line2D):
            self.line(artist)
        elif isinstance(artist, LineCollection):
            self.collection(artist, closed=False)
        elif isinstance(artist, PolyCollection):
            self.collection(artist, closed=True)
        elif isinstance(artist, Patch):
            self.patch(artist)
        elif isinstance(artist, Text):
            self.text(artist)
        else:
            raise TypeError(f"the canvas view cannot draw a {type(artist).__name__} (artist {artist!r}); "
                            "draw it with Agg (the PNG view) or add it to bipedlab.widgets.canvas_view")

    def line(self, line) -> None:
        from matplotlib.colors import to_rgba

        from matplotlib.path import Path

        path = line.get_transform().transform_path(line.get_path())  # display coordinates
        if len(path.vertices) == 0:
            return
        alpha = line.get_alpha()
        if line.get_linestyle() not in ("None", " ", "", "none") and line.get_linewidth() > 0:
            vertices = path.vertices
            if path.should_simplify:  # a long line: simplified as Agg draws it (rcParams path.simplify_threshold)
                cleaned = path.cleaned(simplify=True, remove_nans=True)
                pieces = cleaned.codes[:-1] == Path.MOVETO  # the last code is STOP; each MOVETO starts a piece
                vertices = np.insert(cleaned.vertices[:-1], np.flatnonzero(pieces)[1:], np.nan, axis=0)
            start = self.points(vertices)
            solid = line.get_linestyle() in ("-", "solid")
            dash, offset = self.dashes(None if solid else line._dash_pattern)  # matplotlib's scaled pattern
            self.ops.append({
                "kind": "paths", "start": start, "lengths": [len(vertices)], "closed": False,
                "stroke": [_css(to_rgba(line.get_color(), alpha))], "fill": [],
                "width": line.get_linewidth() * self.px_per_point, "dash": dash, "dash_offset": offset,
                "cap": _CAPS[line.get_solid_capstyle() if solid else line.get_dash_capstyle()],
                "join": line.get_solid_joinstyle() if solid else line.get_dash_joinstyle(),
                "clip": self.clip(line)})
        marker = line._marker
        if marker.get_marker() not in (None, "None", "none", " ", ""):
            from matplotlib.transforms import Affine2D

            size = line.get_markersize() * self.px_per_point
            outline_transform = marker.get_transform() + Affine2D().scale(size, -size)  # y down on the canvas
            polygons = marker.get_path().to_polygons(outline_transform, closed_only=False)
            face, edge = line.get_markerfacecolor(), line.get_markeredgecolor()
            self.ops.append({
                "kind": "markers", "start": self.points(path.vertices), "count": len(path.vertices),
                "outline": [[[float(x), float(y)] for x, y in polygon] for polygon in polygons],
                "fill": None if marker.get_fillstyle() == "none" or face in ("none", "None") else
                _css(to_rgba(face, alpha)),
                "stroke": _css(to_rgba(edge, alpha)), "width": line.get_markeredgewidth() * self.px_per_point,
                "join": marker.get_joinstyle(), "clip": self.clip(line)})

    def collection(self, collection, closed: bool) -> None:
        paths = collection.get_paths()
        if not paths:
            return
        vertices = [path.vertices for path in paths]
        start = self.points(collection.get_transform().transform(np.concatenate(vertices)))  # one call: ~20 paths
        widths = collection.get_linewidths()
        dash, offset = self.dashes(collection.get_linestyle()[0])
        strokes = [_css(c) for c in collection.get_edgecolor()] if len(widths) and widths[0] > 0 else []
        fills = [_css(c) for c in collection.get_facecolor()] if closed else []
        capstyle = collection.get_capstyle() or "butt"  # a graphics context's defaults, as Agg draws them
        self.ops.append({
            "kind": "paths", "start": start, "lengths": [len(v) for v in vertices], "closed": closed,
            "stroke": strokes, "fill": fills, "width": float(widths[0]) * self.px_per_point if len(widths) else 0.0,
            "dash": dash, "dash_offset": offset, "cap": _CAPS[capstyle],
            "join": collection.get_joinstyle() or "round", "clip": self.clip(collection)})

    def patch(self, patch) -> None:
        polygons = patch.get_path().to_polygons(patch.get_transform())
        if not polygons:
            return
        start = self.points(np.concatenate(polygons))
        face, edge = patch.get_facecolor(), patch.get_edgecolor()
        width = patch.get_linewidth()
        dash, offset = self.dashes(patch._dash_pattern)
        self.ops.append({
            "kind": "paths", "start": start, "lengths": [len(p) for p in polygons], "closed": True,
            "stroke": [_css(edge)] if width > 0 else [], "fill": [_css(face)] if patch.get_fill() else [],
            "width": width * self.px_per_point, "dash": dash, "dash_offset": offset,
            "cap": _CAPS[patch.get_capstyle()], "join": patch.get_joinstyle(), "clip": self.clip(patch)})

    def text(self, text) -> None:
        from matplotlib.colors import to_rgba
        from matplotlib.font_manager import findfont, get_font

        content = text._get_wrapped_text() if text.get_wrap() else text.get_text()  # wraps only when set
        if not content:
            return
        x, y = text.get_transform().transform(text.get_unitless_position())
        props = text.get_fontproperties()
        family = get_font(findfont(props)).family_name  # the font matplotlib would draw with
        size = props.get_size_in_points() * self.px_per_point
        lines = content.split("\n")
        spacing = getattr(text, "_linespacing", 1.2)  # a multiple of the size (no public getter before 3.11)
        spacing = (spacing if isinstance(spacing, (int, float)) else 1.2) * size  # "normal" (3.11): about 1.2
        va = text.get_verticalalignment()
        first = {"top": 0.0, "bottom": -(len(lines) - 1), "baseline": -(len(lines) - 1)}.get(va, -(len(lines) - 1) / 2)
        self.ops.append({
            "kind": "text", "x": float(x), "y": float(self.height - y),
            "lines": [[line, (first + i) * spacing] for i, line in enumerate(lines)],
            "font": f"{props.get_style()} {props.get_weight()} {size:.2f}px '{family}', sans-serif",
            "align": {"center": "center", "left": "left", "right": "right"}[text.get_horizontalalignment()],
            "baseline": _BASELINES[va], "rotation": -math.radians(text.get_rotation()),
            "color": _css(to_rgba(text.get_color(), text.get_alpha())), "clip": None})


def scene_of(figure, artists) -> Scene:
    """The draw operations of ``artists`` (in this order; the invisible ones left out) on ``figure``, with
    canvas-pixel coordinates from each artist's own transform. Call it after the figure's layout is settled
    (the :class:`.rendering.Blitter` background drawn: it places the title)."""
    builder = _SceneBuilder(figure)
    for artist in artists:
        builder.add(artist)
    return builder.scene()


def _widget_class():
    import anywidget
    import traitlets

    class FigureCanvasView(anywidget.AnyWidget):
        """The canvas view (see the module docstring). ``frame`` counts the scenes sent; ``on_ready`` is
        called when a front end has rendered the view."""

        _esm = CANVAS_JS
        width = traitlets.Int(1).tag(sync=True)
        height = traitlets.Int(1).tag(sync=True)
        background = traitlets.Bytes(b"").tag(sync=True)
        background_id = traitlets.Int(0).tag(sync=True)
        overlays = traitlets.List([]).tag(sync=True)
        scene = traitlets.List([]).tag(sync=True)
        coords = traitlets.Bytes(b"").tag(sync=True)
        readout = traitlets.Unicode("").tag(sync=True)  # the panel's read-out (HTML), drawn above the canvas
        frame = traitlets.Int(0).tag(sync=True)

        def __init__(self, on_ready=None, **kwargs):
            super().__init__(**kwargs)
            self._on_ready = on_ready
            self.on_msg(self._message)

        def _message(self, _widget, content, _buffers) -> None:
            if isinstance(content, dict) and content.get("event") == "ready" and self._on_ready is not None:
                self._on_ready()

    return FigureCanvasView


_WIDGET_CLASS = None


def canvas_widget(**kwargs):
    """A new canvas view widget (the class is made on first use: importing this module needs no anywidget)."""
    global _WIDGET_CLASS
    if _WIDGET_CLASS is None:
        _WIDGET_CLASS = _widget_class()
    return _WIDGET_CLASS(**kwargs)


class PanelPicture:
    """A panel's figure and text read-out in their two views: the PNG ``image`` with the ``readout`` HTML
    widget, and (``view`` "canvas") the canvas view, which shows the read-out above its canvas.

    :meth:`render` rasterises the figure's current state for the view in use (the PNG, or the scene of
    the Blitter's dynamic artists over its background) and returns the PNG bytes (empty in the canvas
    view); :meth:`send` hands the result and the read-out to the widgets. In the canvas view the read-out
    travels in the picture's own message: one message and one change of the page per update, where two
    widgets took two (in the browser each message is handled, and the page laid out, on the main thread that
    also draws the picture). The canvas view takes over from the PNG when its front end says it has
    rendered (:meth:`ready`); until then the PNG and the HTML read-out are sent, so a front end that cannot
    show the canvas view (no anywidget) still shows every update. ``readout_html`` is the last read-out
    sent, in either view.
    """

    def __init__(self, blitter, view: str | None = None):
        from bipedlab.config import panel_view
        from bipedlab.widgets.rendering import panel_image

        import ipywidgets as widgets

        self.blitter = blitter
        self.image = panel_image(blitter.figure)
        self.readout = widgets.HTML()
        self.readout_html = ""
        self.requested = panel_view() if view is None else view
        self.canvas = None
        self.canvas_active = False  # True once the canvas view's front end said "ready"
        self._png = b""
        self._scene: Scene | None = None
        self._background_key = None
        self._next_background_id = 1
        self._background_ids: dict = {}  # Blitter key -> the id the front end caches its decoded background by
        if self.requested == "canvas":
            width, height = blitter.figure.canvas.get_width_height()
            self.canvas = canvas_widget(on_ready=self.ready, width=width, height=height)
            self.canvas.layout.display = "none"  # shown when its front end has rendered

    @property
    def widgets(self) -> list:
        """The widgets to put in the panel's box."""
        return [self.image] + ([self.canvas] if self.canvas is not None else [])

    @property
    def view(self) -> str:
        """The view the kernel sends to now: "canvas" or "png"."""
        return "canvas" if self.canvas_active else "png"

    def render(self) -> bytes:
        """Rasterise the figure for the view in use; the PNG bytes (b"" in the canvas view)."""
        if self.canvas_active:
            self._background_key = self.blitter.background()  # new limits: a new background (the title placed)
            self._scene = scene_of(self.blitter.figure, self.blitter.dynamic)
            self._png = b""
        else:
            self._png = self.blitter.png()
        return self._png

    def send(self, readout_html: str | None = None) -> None:
        """Show the last :meth:`render` in its view, with ``readout_html`` (None: the read-out unchanged)."""
        if readout_html is not None:
            self.readout_html = readout_html
        if not self.canvas_active:
            self.image.value = self._png
            if readout_html is not None:
                self.readout.value = readout_html
            return
        key = self._background_key  # render()'s: the limits have not changed since
        canvas = self.canvas
        with canvas.hold_sync():  # one message: background (when new), scene, coordinates, read-out, frame
            if key not in self._background_ids:
                if len(self._background_ids) >= self.blitter.cache_size:
                    self._background_ids.pop(next(iter(self._background_ids)))
                self._background_ids[key] = self._next_background_id
                self._next_background_id += 1
            background_id = self._background_ids[key]
            if canvas.background_id != background_id:
                canvas.background = self.blitter.background_png()
                canvas.background_id = background_id
                canvas.overlays = [list(box) for box in self.blitter.overlay_boxes]
            canvas.scene = self._scene.ops
            canvas.coords = self._scene.coords.tobytes()
            canvas.readout = self.readout_html
            canvas.frame = canvas.frame + 1

    def ready(self) -> None:
        """The canvas view's front end has rendered: switch to it (and draw the current state there)."""
        if self.canvas is None or self.canvas_active:
            return
        self.canvas_active = True
        self.render()
        self.send()
        self.canvas.layout.display = None
        self.image.layout.display = "none"
        self.readout.layout.display = "none"  # the canvas view shows the read-out from now on
        self.readout.value = ""


__all__ = ["CANVAS_JS", "PanelPicture", "Scene", "canvas_widget", "scene_of"]
