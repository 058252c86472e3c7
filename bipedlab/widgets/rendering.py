"""Fast redraws of a panel's figure on its Agg canvas (blitting), and PNG encoding for an ``Image`` widget.

Drawing the axes (ticks, tick labels, legends) is most of what a matplotlib redraw costs, and it only
changes when the axis limits do. :class:`Blitter` draws the static part of the figure once per set of
limits and keeps it as a bitmap; an update restores that bitmap, draws only the artists that move (the
``dynamic`` ones, flagged ``animated`` so a full draw leaves them out) and pastes the legends back on top.
The pixels are those of a full redraw (the tests compare the two).
"""
from __future__ import annotations

import functools
import html
import math
import struct
import zlib

import numpy as np

from bipedlab.validation import integer


class Blitter:
    """Redraw ``figure`` with its ``dynamic`` artists over a cached static background.

    The axes' legends are static artists that must stay on top of the dynamic ones: their pixels are
    saved with the background and pasted back after the dynamic artists are drawn (give them an opaque
    frame). Call :meth:`draw` after moving the artists; the background is redrawn when the axis limits,
    a legend or the figure size change. A front end that draws the dynamic artists itself (the canvas
    view, :mod:`bipedlab.widgets.canvas_view`) takes :meth:`background_png` and :attr:`overlay_boxes`
    instead, after :meth:`background`.
    """

    def __init__(self, figure, dynamic=(), cache_size: int = 8, encoder: IndexedPNG | None = None):
        self.figure = figure
        self.encoder = encoder  # None: an exact RGBA PNG (encode_png); a panel that sends many passes IndexedPNG
        self.dynamic: list = []
        self._key = None
        self._background = None
        self._overlay_regions: list = []
        self._overlay_boxes: list = []
        self._cache: dict = {}  # state -> (background, legend regions, their boxes): earlier limits are free
        self._background_pngs: dict = {}  # state -> the background as PNG (for a front end that draws the rest)
        self.cache_size = int(cache_size)
        self.full_draws = 0  # how often the background had to be redrawn (for tests and benchmarks)
        self.add(*dynamic)

    def add(self, *artists) -> None:
        """Register more dynamic artists (e.g. ones made after the first draw)."""
        for artist in artists:
            artist.set_animated(True)
            self.dynamic.append(artist)
        self.invalidate()

    def remove(self, *artists) -> None:
        for artist in artists:
            if artist in self.dynamic:
                self.dynamic.remove(artist)

    def invalidate(self) -> None:
        """Force a full redraw of the background next time (after changing a static artist)."""
        self._key = None
        self._cache.clear()
        self._background_pngs.clear()

    def _state(self):
        axes = tuple((ax.get_xlim(), ax.get_ylim(), ax.get_position().bounds, id(ax.get_legend()))
                     for ax in self.figure.axes)
        return axes, self.figure.bbox.bounds

    def background(self):
        """Make sure the static background of the current axis limits is cached (drawn when they are new) and
        return its key; the Agg buffer then holds the background (after a new draw) or anything."""
        canvas = self.figure.canvas
        key = self._state()
        if key != self._key and key in self._cache:
            self._background, self._overlay_regions, self._overlay_boxes = self._cache[key]
            self._key = key
        if key != self._key:
            canvas.draw()  # the static part only: the dynamic artists are animated
            self._background = canvas.copy_from_bbox(self.figure.bbox)
            legends = [ax.get_legend() for ax in self.figure.axes]
            boxes = [legend.get_window_extent().padded(1) for legend in legends
                     if legend is not None and legend.get_visible()]
            self._overlay_regions = [canvas.copy_from_bbox(box) for box in boxes]
            self._overlay_boxes = [self._pixel_box(region) for region in self._overlay_regions]
            self._key = self._state()  # a draw can settle limits (aspect ratios): key on the settled ones
            if len(self._cache) >= self.cache_size:
                self._cache.pop(next(iter(self._cache)))
            self._cache[self._key] = (self._background, self._overlay_regions, self._overlay_boxes)
            self.full_draws += 1
        return self._key

    @staticmethod
    def _pixel_box(region) -> tuple[int, int, int, int]:
        """(x, y, width, height) of a saved region in the buffer's pixels (y from the top)."""
        x0, y0, x1, y1 = region.get_extents()
        return int(x0), int(y0), int(x1 - x0), int(y1 - y0)

    @property
    def overlay_boxes(self) -> list[tuple[int, int, int, int]]:
        """The legends' rectangles (x, y, width, height in pixels, y from the top) pasted back over the
        dynamic artists: a front end that draws the dynamic artists itself pastes the same ones."""
        return list(self._overlay_boxes)

    def background_png(self) -> bytes:
        """The current background (axes, ticks, labels, legends; no dynamic artist) as an exact PNG, encoded
        once per set of limits."""
        key = self.background()
        if key not in self._background_pngs:
            self.figure.canvas.restore_region(self._background)
            if len(self._background_pngs) >= self.cache_size:
                self._background_pngs.pop(next(iter(self._background_pngs)))
            self._background_pngs[key] = encode_png(self.figure)
        return self._background_pngs[key]

    def draw(self) -> None:
        canvas = self.figure.canvas
        draws = self.full_draws
        self.background()
        if self.full_draws == draws:  # a cached background: put it back (a new one is in the buffer already)
            canvas.restore_region(self._background)
        renderer = canvas.get_renderer()
        for artist in self.dynamic:
            if artist.get_visible():
                artist.draw(renderer)
        for region in self._overlay_regions:
            canvas.restore_region(region)

    def png(self) -> bytes:
        """Redraw and encode the figure as PNG (with the ``encoder``, its palette kept per background)."""
        self.draw()
        if self.encoder is None:
            return encode_png(self.figure)
        return self.encoder.encode(self.figure, key=self._key)


def _up_filtered(rows: np.ndarray) -> bytes:
    """PNG scanlines from (height, bytes per row) ``rows``: each row stored as its difference from the row
    above (filter "Up", one numpy subtraction over the whole buffer; the first row has no row above: "None").
    On these mostly white pictures the differences are mostly zero and compress fast."""
    height = rows.shape[0]
    raw = np.empty((height, rows.shape[1] + 1), dtype=np.uint8)
    raw[:, 0] = 2
    raw[0, 0] = 0
    raw[0, 1:] = rows[0]
    np.subtract(rows[1:], rows[:-1], out=raw[1:, 1:])  # modulo 256, as PNG defines it
    return raw.tobytes()


def _png(width: int, height: int, color_type: int, compressed: bytes, palette: bytes = b"") -> bytes:
    """A PNG file: 8 bits a sample, ``compressed`` the zlib stream of the filtered scanlines, ``palette``
    the PLTE chunk's RGB triples (colour type 3)."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", width, height, 8, color_type, 0, 0, 0)  # 8 bits a sample, no interlace
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + (chunk(b"PLTE", palette) if palette else b"")
            + chunk(b"IDAT", compressed) + chunk(b"IEND", b""))


def encode_png(figure, level: int = 1) -> bytes:
    """The figure's current Agg buffer as an RGBA PNG, exactly (every pixel as drawn).

    Written directly: rows "Up"-filtered (:func:`_up_filtered`), then zlib ``level``; this takes about 9 ms
    for an 837 x 483 panel, against 14 ms for unfiltered RGB rows (the copy out of the RGBA buffer cost as
    much as the compression) and twice that for Pillow's encoder, whose adaptive row filtering dominates
    its cost. The live gain and VMC panels send an indexed PNG instead (:class:`IndexedPNG`).
    """
    rgba = np.asarray(figure.canvas.buffer_rgba())
    height, width, _ = rgba.shape
    scanlines = _up_filtered(rgba.reshape(height, -1))
    return _png(width, height, 6, zlib.compress(scanlines, level))


class IndexedPNG:
    """Encode an opaque figure as an 8-bit indexed (palette) PNG, keeping the palette between updates.

    A live panel sends one picture per slider move, and the browser inflates and unfilters every byte of
    it before painting. Indexed, a pixel is one byte instead of four: the gain panel's picture is about
    35 kB instead of 87 kB, the browser inflates a quarter of the bytes (in JupyterLab its decode took
    half as long: README, "Sliders"), and encoding costs about three quarters of the exact RGBA PNG's (mapping to the
    palette costs most of what the smaller compression saves; ``benchmarks/bench_widgets.py --breakdown``).

    The palette (at most ``colors`` entries) is Pillow's fast octree of one frame, made again when the
    caller's ``key`` changes (a panel passes its :class:`Blitter`'s background: new axes, new colours)
    and whenever a frame strays from it: every ``check_stride``-th pixel of each frame is compared with
    its palette colour, and a difference above ``tolerance`` (of 255, in any channel) makes a new palette
    from that frame. Each pixel is mapped to (about) the nearest palette colour, Pillow's mapping, without
    dithering (dither noise
    would compress badly): lossy, but only in the antialiased edges. On the gain and VMC panels over
    gaits that walk, fall and get pushed, the mean difference from the exact picture is about 1 of 255 and
    the largest about 30 on a handful of pixels (``tests/test_gain_widgets.py`` and
    ``tests/test_vmc_panel.py`` check the panels' pictures against a full matplotlib redraw).
    The figure must be opaque (its alpha channel is dropped), as the panels' white figures are.
    """

    def __init__(self, colors: int = 256, tolerance: int = 48, check_stride: int = 6, level: int = 1):
        self.colors = integer(colors, "colors", low=2, high=256)
        self.tolerance = integer(tolerance, "tolerance", low=0, high=255)
        self.check_stride = integer(check_stride, "check_stride", low=1)
        self.level = integer(level, "level", low=0, high=9)  # zlib's compression levels
        self._palette = None  # a Pillow "P" image whose palette the frames are mapped to
        self._palette_rgb: np.ndarray | None = None  # (entries, 3) uint8
        self._key = None
        self.palettes_made = 0  # how often a palette was made (for tests and benchmarks)

    def _make_palette(self, rgb_image) -> None:
        from PIL import Image

        self._palette = rgb_image.quantize(self.colors, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
        entries = np.frombuffer(bytes(self._palette.getpalette("RGB")), dtype=np.uint8).reshape(-1, 3)
        self._palette_rgb = np.ascontiguousarray(entries)
        self.palettes_made += 1

    def _map(self, rgb_image) -> np.ndarray:
        from PIL import Image

        return np.asarray(rgb_image.quantize(palette=self._palette, dither=Image.Dither.NONE))

    def encode(self, figure, key=None) -> bytes:
        """The figure's current Agg buffer as an indexed PNG; ``key`` identifies what the palette was made
        for (a new key makes a new palette)."""
        from PIL import Image

        buffer = figure.canvas.buffer_rgba()
        rgba = np.asarray(buffer)
        height, width, _ = rgba.shape
        # the RGB image unpacked from the RGBA buffer (a quarter of the time of Image.convert)
        rgb_image = Image.frombytes("RGB", (width, height), buffer, "raw", "RGBX")
        if self._palette is None or key != self._key:
            self._make_palette(rgb_image)
            self._key = key
        indices = self._map(rgb_image)
        step = self.check_stride
        sample = rgba[::step, ::step, :3]
        mapped = self._palette_rgb[indices[::step, ::step]]
        if np.max(np.abs(sample.astype(np.int16) - mapped)) > self.tolerance:  # a colour the palette lacks
            self._make_palette(rgb_image)
            indices = self._map(rgb_image)
        scanlines = _up_filtered(indices)
        compressor = zlib.compressobj(self.level, zlib.DEFLATED, 15, 9, zlib.Z_RLE)  # runs of zeros: RLE is enough
        return _png(width, height, 3, compressor.compress(scanlines) + compressor.flush(), self._palette_rgb.tobytes())


def full_draw(figure) -> None:
    """Draw ``figure`` from scratch on its Agg canvas, its animated (blitted) artists included."""
    animated = [a for a in figure.findobj() if a.get_animated()]
    for artist in animated:
        artist.set_animated(False)
    try:
        figure.canvas.draw()
    finally:
        for artist in animated:
            artist.set_animated(True)


def png_bytes(figure) -> bytes:
    """Fully draw ``figure`` (:func:`full_draw`) and encode it as PNG."""
    full_draw(figure)
    return encode_png(figure)


def _ceil_to_grid(x: float, q: float) -> float:
    return q * math.ceil(x / q - 1e-9)


def _floor_to_grid(x: float, q: float) -> float:
    return q * math.floor(x / q + 1e-9)


def grid_limits(current, lo: float, hi: float, step: float, sticky: bool, shrink: float = 0.4,
                headroom: float = 0.15):
    """Axis limits covering [lo, hi] on a ``step`` grid.

    ``sticky`` (a panel): keep the ``current`` limits while they cover the data and the data fill at least
    ``shrink`` of them, and leave ``headroom`` (a fraction of the span) above when they must change: most
    slider moves then keep the axes, so the cached background of :class:`Blitter` is reused.
    """
    if sticky and current is not None:
        c_lo, c_hi = current
        if c_lo <= lo and hi <= c_hi and (hi - lo) >= shrink * (c_hi - c_lo):
            return current
        hi = hi + headroom * (hi - lo)
    return _floor_to_grid(lo, step), max(_ceil_to_grid(hi, step), _floor_to_grid(lo, step) + step)


def set_limits(ax, xlim, ylim) -> None:
    """Set ``ax``'s limits, only those that change: ``set_xlim`` / ``set_ylim`` cost about as much with the
    same values (callbacks, units, stale flags), and a panel's sticky limits rarely change."""
    if tuple(ax.get_xlim()) != tuple(xlim):
        ax.set_xlim(*xlim)
    if tuple(ax.get_ylim()) != tuple(ylim):
        ax.set_ylim(*ylim)


PANEL_FIGSIZE = (9.0, 5.2)
"""[in] of a panel's figure."""
PANEL_DPI = 93
"""A panel's figure is 9 in x 93 dpi = 837 px wide: about the width of a notebook's output area in
JupyterLab at 1280 px with the file browser open (844 px, measured in Chromium). :func:`panel_image` shows it
at that size, so the browser never stretches it (at 80 dpi, 720 px stretched to 844, the text was soft).
Drawing at 2x instead would sharpen it on high-density screens, but costs about 1.7x per update."""


@functools.cache
def _live_slider_class():
    import ipywidgets as widgets
    import traitlets

    class LiveSlider(widgets.FloatSlider):
        """A FloatSlider whose moves in the front end the kernel does not echo back (``echo_update=False``)."""

        value = traitlets.CFloat(0.0, help="Float value").tag(sync=True, echo_update=False)

    return LiveSlider


def live_slider(**options) -> "widgets.FloatSlider":
    """A panel's ``FloatSlider`` (``options`` as for ipywidgets') that the kernel does not echo: ipywidgets 8
    answers every move with an "echo_update" message of the new value, for other front ends showing the same
    widget. A panel's browser would only handle it (on the main thread that then draws the picture) and drop
    it, so the panels' sliders leave it out; a second browser tab on the same kernel does not follow their moves."""
    return _live_slider_class()(**options)


def panel_image(figure) -> "widgets.Image":
    """The ``Image`` widget a panel shows ``figure`` in: at the figure's own pixel size, shrunk (never
    stretched) when the notebook is narrower."""
    import ipywidgets as widgets

    width, _ = figure.canvas.get_width_height()
    return widgets.Image(format="png", layout=widgets.Layout(width=f"{width}px", max_width="100%", height="auto"))


def two_row_figure(figsize=PANEL_FIGSIZE, dpi=PANEL_DPI):
    """(figure, top axes, bottom axes) on their own Agg canvas, with fixed margins: the layout the panels
    share (a constrained layout would double the drawing time of every update)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(figure)
    grid = figure.add_gridspec(2, 1, height_ratios=(1.15, 1.0), left=0.08, right=0.98, bottom=0.1, top=0.94,
                               hspace=0.35)
    return figure, figure.add_subplot(grid[0]), figure.add_subplot(grid[1])


def readout_html(text: str) -> str:
    """A panel's text read-out as HTML: monospace lines that never wrap (a wrap inside a number misreads
    it), scrolled sideways when the notebook is narrower than a line."""
    return ("<pre style='line-height:1.3; white-space:pre; overflow-x:auto; margin:2px 0'>" + html.escape(text)
            + "</pre>")
